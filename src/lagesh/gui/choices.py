"""Input fields that offer a choice: a combo box over fixed keys, and a check box.

Same interface as the line fields of :mod:`lagesh.gui.fields` — ``value()``,
``set_value()``, ``check_value()`` and an ``edited`` signal — so a
:class:`~lagesh.gui.fields.Form` validates, saves and restores them alike.
"""

from __future__ import annotations

from collections.abc import Sequence

from PySide6.QtCore import QSignalBlocker, Qt, Signal
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import QCheckBox, QComboBox, QWidget

from lagesh.errors import LageshInputError


def wheel_needs_focus(widget: QWidget) -> None:
    """Let the mouse wheel change ``widget`` (a combo box, a slider) only once it has the
    focus, and not give it the focus either: turning the wheel over a scrolling settings
    panel scrolls the panel, whatever passes under the pointer. The widget's
    ``wheelEvent`` ignores the event while unfocused, so that it goes to the panel."""
    widget.setFocusPolicy(Qt.FocusPolicy.StrongFocus)


class ChoiceField(QComboBox):
    """A combo box over fixed keys, shown by their labels. The mouse wheel changes it only
    when it has the focus (see :func:`wheel_needs_focus`)."""

    edited = Signal()

    def __init__(
        self, options: Sequence[tuple[str, str]], value: str, tooltip: str,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        for key, label in options:
            self.addItem(label, key)
        self.setToolTip(tooltip)
        # Long labels must not widen the input column: show them elided, list them in full.
        self.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.setMinimumContentsLength(12)
        wheel_needs_focus(self)
        self.set_value(value)
        self.activated.connect(lambda _i: self.edited.emit())

    def wheelEvent(self, event: QWheelEvent) -> None:
        if not self.hasFocus():
            event.ignore()  # the settings panel behind scrolls instead
            return
        super().wheelEvent(event)

    def keys(self) -> list[str]:
        return [self.itemData(i) for i in range(self.count())]

    def offers(self, key: str) -> bool:
        return self.findData(key) >= 0

    def set_options(self, options: Sequence[tuple[str, str]], fallback: str | None = None) -> None:
        """Offer ``options`` instead; the current key stays if it is among them, else
        ``fallback`` (default: the first). ``currentIndexChanged`` is emitted once, and only
        if the current key changed."""
        before = self.value() if self.count() else None
        if [(k, t) for k, t in options] == [(self.itemData(i), self.itemText(i))
                                           for i in range(self.count())]:
            return
        keys = [k for k, _ in options]
        key = before if before in keys else (fallback if fallback in keys else
                                             (keys[0] if keys else None))
        with QSignalBlocker(self):
            self.clear()
            for k, label in options:
                self.addItem(label, k)
            if key is not None:
                self.setCurrentIndex(self.findData(key))
        if key != before:
            self.currentIndexChanged.emit(self.currentIndex())

    def value(self) -> str:
        return str(self.currentData())

    def set_value(self, key: str) -> None:
        i = self.findData(key)
        if i < 0:
            raise LageshInputError(f"{key!r} is not one of {', '.join(self.keys())}")
        self.setCurrentIndex(i)

    def check_value(self, key: object) -> None:
        if key not in self.keys():
            raise LageshInputError(f"{key!r}; allowed: {', '.join(map(repr, self.keys()))}")


class CheckField(QCheckBox):
    """A check box for an on/off setting, saved as a JSON boolean."""

    edited = Signal()

    def __init__(self, text: str, value: bool, tooltip: str, parent: QWidget | None = None) -> None:
        super().__init__(text, parent)
        self.setToolTip(tooltip)
        self.set_value(value)
        self.clicked.connect(lambda _checked: self.edited.emit())

    def value(self) -> bool:
        return self.isChecked()

    def set_value(self, value: bool) -> None:
        self.setChecked(bool(value))

    def check_value(self, value: object) -> None:
        if not isinstance(value, bool):
            raise LageshInputError(f"{value!r}; allowed: true or false")
