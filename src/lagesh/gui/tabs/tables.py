"""Result tables that fit their room: every column readable, none cut at the right edge."""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import QEvent, QObject, QTimer
from PySide6.QtWidgets import QHeaderView, QTableWidget, QWidget


def fit_columns(table: QTableWidget) -> None:
    """Share the table's width among its columns: each as wide as its contents (header
    included) where they all fit, the spare width spread evenly; where they do not, the
    widest columns are narrowed (their text elided, in full in the tooltip) until the last
    column ends at the right edge."""
    header = table.horizontalHeader()
    n = table.columnCount()
    if n == 0:
        return
    header.setSectionResizeMode(QHeaderView.ResizeMode.Interactive)
    header.setStretchLastSection(False)
    table.resizeColumnsToContents()
    want = [max(table.sizeHintForColumn(j), header.sectionSizeHint(j)) for j in range(n)]
    room = table.viewport().width()
    if room <= 0:
        return
    if sum(want) <= room:
        extra, rest = divmod(room - sum(want), n)
        widths = [w + extra + (1 if j < rest else 0) for j, w in enumerate(want)]
    else:  # a cap on the widest columns, so that the widths add up to the room
        order = sorted(want)
        cap, used = order[-1], 0
        for k, w in enumerate(order):
            if used + w * (n - k) >= room:
                cap = max(24, (room - used) // (n - k))
                break
            used += w
        widths = [min(w, cap) for w in want]
        widths[-1] += max(0, room - sum(widths))
    for j, w in enumerate(widths):
        header.resizeSection(j, w)


class _Refit(QObject):
    """Fits a table's columns again whenever it is resized or shown."""

    def __init__(self, table: QTableWidget) -> None:
        super().__init__(table)
        self._table = table
        table.installEventFilter(self)

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        if watched is self._table and event.type() in (QEvent.Type.Resize, QEvent.Type.Show):
            QTimer.singleShot(0, lambda: fit_columns(self._table))
        return False


def keep_columns_fitted(table: QTableWidget) -> None:
    """Fit ``table``'s columns now and at every resize (see :func:`fit_columns`)."""
    _Refit(table)
    fit_columns(table)


class _Watch(QObject):
    def __init__(self, widget: QWidget, callback: Callable[[], object]) -> None:
        super().__init__(widget)
        self._callback = callback
        widget.installEventFilter(self)

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        if event.type() == QEvent.Type.Resize:
            QTimer.singleShot(0, self._callback)
        return False


def on_resize(widget: QWidget, callback: Callable[[], object]) -> None:
    """Call ``callback()`` (after the event) whenever ``widget`` is resized."""
    _Watch(widget, callback)
