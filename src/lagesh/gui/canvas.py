"""An embedded matplotlib figure with navigation toolbar and export.

The figure is a plain :class:`matplotlib.figure.Figure` (no pyplot) drawn by
the same :mod:`lagesh.plotting` functions the CLI's ``--png`` uses. The
toolbar's own "save" is replaced by two exports: the figure as PNG/SVG/PDF
(through :func:`lagesh.plotting.figures.save_figure`) and the plotted data
as CSV. Both run off the GUI thread with progress and Cancel, like
computations: the data writers are pure functions of immutable results, and
the figure is saved from a copy (matplotlib is not thread-safe, so the
worker never touches the figure on screen).
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Generator, Sequence
from pathlib import Path
from typing import Any, ClassVar

from matplotlib.artist import Artist
from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg, NavigationToolbar2QT
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.transforms import IdentityTransform, blended_transform_factory
from PySide6.QtCore import Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import QFileDialog, QSizePolicy, QVBoxLayout, QWidget

from lagesh.errors import LageshInputError
from lagesh.gui.worker import ProgressPanel, TaskRunner
from lagesh.plotting.figures import FIGURE_FORMATS, save_figure

#: Writes the plotted data to a path; may return a progress generator (see lagesh.export).
DataWriter = Callable[[str], Generator[float, None, None] | None]

_FORMAT_FILTERS = {
    "png": "PNG image (*.png)",
    "svg": "SVG vector image (*.svg)",
    "pdf": "PDF document (*.pdf)",
}


def _save_copy(figure_pickle: bytes, path: str) -> Generator[float, None, None]:
    """Worker task: unpickle the figure copy and save it."""
    yield 0.0
    save_figure(pickle.loads(figure_pickle), path)


def _write_data(writer: DataWriter, path: str) -> Generator[float, None, None]:
    """Worker task: run a data writer, forwarding its progress if it reports any."""
    yield 0.0
    progress = writer(path)
    if progress is not None:
        yield from progress


class NavigationToolbar(NavigationToolbar2QT):
    """matplotlib's toolbar without its save button (the panel offers exports instead)."""

    toolitems: ClassVar[list[tuple]] = [t for t in NavigationToolbar2QT.toolitems if t[0] != "Save"]


class PlotPanel(QWidget):
    """A figure canvas with toolbar, "Export figure…" and "Export data (CSV)…"."""

    #: An export finished: the path written.
    exported = Signal(str)
    #: An export failed: the exception (the owning tab reports it).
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
        #: Exports run here, never on the GUI thread (nor on the tab's computation runner).
        self.runner = TaskRunner(self)
        self.runner.failed.connect(self.exportFailed)
        # In the toolbar, so that showing it never resizes (and so redraws) the figure.
        self.export_progress = ProgressPanel(self.runner, compact=True)
        self._progress_action = self.toolbar.addWidget(self.export_progress)
        self._progress_action.setVisible(False)
        self.runner.busyChanged.connect(self._progress_action.setVisible)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.toolbar)
        layout.addWidget(self.canvas, 1)
        self._data_writer: DataWriter | None = None
        self._has_plot = False
        self._background: Any = None  #: the figure under a live frame's artists
        self._live_key: tuple[Any, ...] | None = None
        self._laid_out = False  #: the figure has been drawn since :meth:`draw` changed it
        self._frozen_lines: tuple[int, ...] = ()  #: title lines when the layout was frozen
        self.canvas.mpl_connect("draw_event", lambda _e: setattr(self, "_laid_out", True))
        self.canvas.mpl_connect("resize_event", lambda _e: self._lay_out_again())
        self.show_placeholder(placeholder)

    @property
    def has_plot(self) -> bool:
        """True once a result has been drawn (not just the placeholder)."""
        return self._has_plot

    def show_placeholder(self, text: str) -> None:
        """An empty figure with a hint of what to press."""
        self.figure.clear()
        self._background = None
        self.figure.text(0.5, 0.5, text, ha="center", va="center", fontsize=12, color="0.35",
                         wrap=True)
        self._data_writer = None
        self._has_plot = False
        self._sync_actions()
        self.canvas.draw_idle()

    def draw(self, paint: Callable[[Figure], Any], data_writer: DataWriter | None = None) -> Any:
        """Clear the figure, let ``paint(figure)`` draw on it, and show it."""
        self.figure.clear()
        self.figure.set_layout_engine("constrained")  # (a live sequence froze it)
        self._background = None
        self._laid_out = False
        out = paint(self.figure)
        self._data_writer = data_writer
        self._has_plot = True
        self._sync_actions()
        self.toolbar.update()  # forget the zoom history of the previous plot
        self.canvas.draw_idle()
        return out

    def redraw_live(self, artists: Sequence[Artist], data_writer: DataWriter | None = None,
                    relayout: bool = False) -> None:
        """Render a live frame: only ``artists`` (updated in place) are redrawn, over the rest
        of the figure kept as a bitmap — ticks, labels and the other artists are not
        re-rendered for every frame. The bitmap is taken again whenever the canvas size, the
        artists or the axes' limits change; the layout is frozen where the first frame put
        it (constrained layout would cost a frame's budget each time), and the next
        :meth:`draw` lays out again; ``relayout``: lay out again now (the first frame
        changed the figure's texts)."""
        if relayout:
            self.figure.set_layout_engine("constrained")
            self._laid_out = False
            self._background = None
        if data_writer is not None:
            had = self._data_writer is not None
            self._data_writer = data_writer
            if not had:
                self._sync_actions()
        fig, canvas = self.figure, self.canvas
        key = (canvas.width(), canvas.height(), canvas.device_pixel_ratio,
               tuple(id(a) for a in artists),
               tuple((ax.get_xlim(), ax.get_ylim()) for ax in fig.axes))
        if key != self._live_key or self._background is None:
            if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):
                if not self._laid_out:
                    canvas.draw()  # laid out once, with every artist
                fig.set_layout_engine("none")
            for a in artists:
                a.set_visible(False)
            canvas.draw()
            self._background = canvas.copy_from_bbox(fig.bbox)
            for a in artists:
                a.set_visible(True)
            self._live_key = key
        else:
            canvas.restore_region(self._background)
        for a in artists:
            fig.draw_artist(a)
        canvas.blit(fig.bbox)

    def redraw_now(self, data_writer: DataWriter | None = None) -> None:
        """Render the whole figure now: a live frame whose artists were updated in place but
        whose axes limits (and so ticks) change, which a bitmap under the artists cannot
        hold. The layout is frozen where the first frame put it (constrained layout would
        double a frame's time), with each y label pinned where it was, so that wider tick
        labels cannot push it off the figure; the next :meth:`draw` lays out again."""
        if data_writer is not None:
            self._data_writer = data_writer
        fig = self.figure
        if not isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine) and \
                self._title_lines() != self._frozen_lines:
            # a title grew (or shrank) by a line: the frozen layout would push it off the top
            self._unfreeze()
        if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine) and self._laid_out:
            self._frozen_lines = self._title_lines()
            for ax in fig.axes:
                if ax.yaxis.label.get_transform() is ax.transAxes:
                    continue  # pinned already (its x in axes units)
                # (after a draw the label's x is in display pixels, its y in axes units)
                x_px = ax.yaxis.label.get_position()[0]
                ax.yaxis.set_label_coords(ax.transAxes.inverted().transform((x_px, 0))[0], 0.5)
            fig.set_layout_engine("none")
        self._background = None
        self.canvas.draw()

    def _title_lines(self) -> tuple[int, ...]:
        """How many lines each title of the figure has (what a frozen layout made room for)."""
        fig = self.figure
        texts = [ax.title.get_text() for ax in fig.axes]
        texts.append(fig._suptitle.get_text() if fig._suptitle is not None else "")
        return tuple(t.count("\n") + 1 if t else 0 for t in texts)

    def _lay_out_again(self) -> None:
        """The canvas changed size (a note shown above it, the window resized): a layout a
        live sequence froze no longer fits it — the titles would leave the top — so the
        figure is laid out again at its next draw."""
        if self._has_plot and not isinstance(self.figure.get_layout_engine(),
                                             ConstrainedLayoutEngine):
            self._unfreeze()
            self._background = None

    def _unfreeze(self) -> None:
        """Lay the figure out again at its next draw, the y labels :meth:`redraw_now` pinned
        placed by the layout again (pinned where the old layout had them, a new one would
        leave them there: off the figure, or over the tick labels)."""
        self.figure.set_layout_engine("constrained")
        self._laid_out = False
        for ax in self.figure.axes:
            label = ax.yaxis.label
            if label.get_transform() is ax.transAxes:
                label.set_transform(blended_transform_factory(IdentityTransform(), ax.transAxes))
                label.set_position((0.0, 0.5))
                ax.yaxis._autolabelpos = True

    def export_figure(self, path: str | Path) -> None:
        """Save the figure (format by suffix: png, svg, pdf) off the GUI thread.

        Emits :attr:`exported` when the file is written, :attr:`exportFailed` if not.
        """
        if not self._has_plot:
            raise LageshInputError("nothing to export yet: draw a plot first")
        copy = pickle.dumps(self.figure)  # the worker saves a copy, never the live figure
        self.runner.start(_save_copy, copy, str(path), label=f"Exporting {Path(path).name}",
                          on_done=lambda _r: self.exported.emit(str(path)))

    def export_data(self, path: str | Path) -> None:
        """Write the plotted data as CSV off the GUI thread (signals as :meth:`export_figure`)."""
        writer = self._data_writer
        if writer is None:
            raise LageshInputError("nothing to export yet: draw a plot first")
        self.runner.start(_write_data, writer, str(path), label=f"Exporting {Path(path).name}",
                          on_done=lambda _r: self.exported.emit(str(path)))

    def shutdown(self, msecs: int = 10000) -> bool:
        return self.runner.shutdown(msecs)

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
