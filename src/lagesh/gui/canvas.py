"""An embedded matplotlib figure with navigation toolbar and export.

The figure is a plain :class:`matplotlib.figure.Figure` (no pyplot) drawn by
the same :mod:`lagesh.plotting` functions the CLI's ``--png`` uses. The
toolbar's own "save" is replaced by two exports: the figure as PNG/SVG/PDF
(through :func:`lagesh.plotting.save_figure`) and the plotted data as CSV.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg, NavigationToolbar2QT
from matplotlib.figure import Figure
from PySide6.QtCore import Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import QFileDialog, QSizePolicy, QVBoxLayout, QWidget

from lagesh.errors import LageshInputError
from lagesh.plotting.figures import FIGURE_FORMATS, save_figure

DataWriter = Callable[[str], None]

_FORMAT_FILTERS = {
    "png": "PNG image (*.png)",
    "svg": "SVG vector image (*.svg)",
    "pdf": "PDF document (*.pdf)",
}


class NavigationToolbar(NavigationToolbar2QT):
    """matplotlib's toolbar without its save button (the panel offers exports instead)."""

    toolitems: ClassVar[list[tuple]] = [t for t in NavigationToolbar2QT.toolitems if t[0] != "Save"]


class PlotPanel(QWidget):
    """A figure canvas with toolbar, "Export figure…" and "Export data (CSV)…"."""

    #: The user exported something: the path written.
    exported = Signal(str)
    #: An export from the toolbar failed: the exception (the owning tab reports it).
    exportFailed = Signal(object)

    def __init__(self, placeholder: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.figure = Figure(figsize=(8.0, 6.0), dpi=100, layout="constrained")
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.canvas.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.canvas.setMinimumSize(320, 240)
        self.toolbar = NavigationToolbar(self.canvas, self)
        self.toolbar.addSeparator()
        self.export_figure_action = QAction("Export figure…", self)
        self.export_figure_action.setToolTip("Save this figure as PNG, SVG or PDF")
        self.export_figure_action.triggered.connect(self.ask_export_figure)
        self.export_data_action = QAction("Export data (CSV)…", self)
        self.export_data_action.setToolTip("Save the numbers behind this figure as CSV")
        self.export_data_action.triggered.connect(self.ask_export_data)
        self.toolbar.addAction(self.export_figure_action)
        self.toolbar.addAction(self.export_data_action)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.toolbar)
        layout.addWidget(self.canvas, 1)
        self._data_writer: DataWriter | None = None
        self._has_plot = False
        self.show_placeholder(placeholder)

    @property
    def has_plot(self) -> bool:
        """True once a result has been drawn (not just the placeholder)."""
        return self._has_plot

    def show_placeholder(self, text: str) -> None:
        """An empty figure with a hint of what to press."""
        self.figure.clear()
        self.figure.text(0.5, 0.5, text, ha="center", va="center", fontsize=12, color="0.35",
                         wrap=True)
        self._data_writer = None
        self._has_plot = False
        self._sync_actions()
        self.canvas.draw_idle()

    def draw(self, paint: Callable[[Figure], Any], data_writer: DataWriter | None = None) -> Any:
        """Clear the figure, let ``paint(figure)`` draw on it, and show it."""
        self.figure.clear()
        out = paint(self.figure)
        self._data_writer = data_writer
        self._has_plot = True
        self._sync_actions()
        self.toolbar.update()  # forget the zoom history of the previous plot
        self.canvas.draw_idle()
        return out

    def export_figure(self, path: str | Path) -> None:
        """Save the figure; the format follows the suffix (png, svg, pdf)."""
        if not self._has_plot:
            raise LageshInputError("nothing to export yet: draw a plot first")
        save_figure(self.figure, path)
        self.exported.emit(str(path))

    def export_data(self, path: str | Path) -> None:
        """Write the plotted data as CSV."""
        if self._data_writer is None:
            raise LageshInputError("nothing to export yet: draw a plot first")
        self._data_writer(str(path))
        self.exported.emit(str(path))

    # -- dialogs ---------------------------------------------------------------
    def ask_export_figure(self) -> None:
        filters = ";;".join(_FORMAT_FILTERS[f] for f in FIGURE_FORMATS)
        path, chosen = QFileDialog.getSaveFileName(self, "Export figure", "figure.png", filters)
        if not path:
            return
        if not Path(path).suffix:
            fmt = next((f for f, text in _FORMAT_FILTERS.items() if text == chosen), "png")
            path = f"{path}.{fmt}"
        self._report(self.export_figure, path)

    def ask_export_data(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export data", "data.csv", "CSV table (*.csv)")
        if path:
            if not Path(path).suffix:
                path += ".csv"
            self._report(self.export_data, path)

    def _report(self, action: Callable[[str], None], path: str) -> None:
        try:
            action(path)
        except Exception as exc:  # noqa: BLE001 — the owning tab shows it to the user
            self.exportFailed.emit(exc)

    def _sync_actions(self) -> None:
        self.export_figure_action.setEnabled(self._has_plot)
        self.export_data_action.setEnabled(self._data_writer is not None)
