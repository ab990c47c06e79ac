"""The Stable Region tab's clicked point: a view of :mod:`lagesh.app.points`.

Clicking the map reports the stability of the nearest grid point and the
critical values through it in words (for a clicked e, the speeds at which
that gear shimmies), marks it, and offers to send it to the Stability or a
controller tab.
"""

from __future__ import annotations

from typing import Any

from matplotlib.backend_bases import MouseEvent
from PySide6.QtCore import Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton

from lagesh.analysis.stability.maps import StabilityMap
from lagesh.app.maps import CriticalLine, critical_axes
from lagesh.app.points import PointReport, clicked_point, point_report
from lagesh.errors import LageshInputError
from lagesh.gui.tabs.base import AnalysisTab
from lagesh.gui.tabs.operating_point import OperatingPoint
from lagesh.plotting.maps import KEEP_PREFIX


class MapPointReport(AnalysisTab):
    """The point report under a map tab's plot (mixed into the tab, which sets
    :attr:`result` to the map shown)."""

    #: The user asked to study a map point elsewhere: (target tab key, model, values).
    pointSent = Signal(str, str, dict)

    result: StabilityMap | None
    #: The clicked point's report (None: none clicked on the map shown).
    picked: PointReport | None = None
    #: Its critical lines (speed first).
    critical: tuple[CriticalLine, ...] = ()

    def add_point_report(self) -> None:
        """The point's labels and send buttons under the plot; clicks on the map report."""
        self._marker: Any = None
        self.point_label = QLabel("Click the map to check one point.")
        self.point_label.setWordWrap(True)
        self.to_stability_button = QPushButton("Open in Stability tab")
        self.to_stability_button.clicked.connect(lambda: self.send_point("stability"))
        self.to_controller_button = QPushButton("Open in Controller tab")
        self.to_controller_button.clicked.connect(lambda: self.send_point("controller"))
        point_row = QHBoxLayout()
        point_row.addWidget(self.point_label, 1)
        point_row.addWidget(self.to_stability_button)
        point_row.addWidget(self.to_controller_button)
        self.below_plot.addLayout(point_row)
        self.critical_label = QLabel()
        self.critical_label.setWordWrap(True)
        self.critical_label.setToolTip(
            "Where the gear starts and stops shimmying along each axis through the clicked point, "
            "located exactly on the characteristic polynomial (not limited by the map's grid)")
        self.critical_label.setTextInteractionFlags(
            self.summary.textInteractionFlags())
        self.below_plot.addWidget(self.critical_label)
        # Room for the clicked point's report from the start, so the map does not jump
        # (shrink) when the report appears.
        lines = self.fontMetrics().lineSpacing()
        self.point_label.setMinimumHeight(2 * lines)
        self.critical_label.setMinimumHeight(3 * lines)
        self._set_point_buttons(False)
        self.plot.canvas.mpl_connect("button_press_event", self._on_click)

    def forget_point(self, result: StabilityMap) -> None:
        """A new map ``result`` is shown: no point is clicked on it yet."""
        self.picked = None
        self.critical = ()
        self._marker = None
        self._set_point_buttons(False)
        self.point_label.setText("Click the map to check one point.")
        self.critical_label.setText(self._critical_hint(result))

    @staticmethod
    def _critical_hint(result: StabilityMap) -> str:
        swept, held = critical_axes(result)
        what = "the speeds" if swept == "V" else f"the values of {swept}"
        return f"Click the map to see {what} at which the gear shimmies for the clicked {held}."

    def _on_click(self, event: MouseEvent) -> None:
        if self.result is None or self.plot.toolbar.mode.value:  # zooming/panning
            return
        axes = self.plot.figure.axes
        if not axes or event.inaxes is not axes[0] or event.xdata is None or event.ydata is None:
            return
        try:
            self.pick(float(event.xdata), float(event.ydata))
        except Exception as exc:  # noqa: BLE001 — a matplotlib callback: report, don't lose it
            self.report(exc)

    def pick(self, x: float, y: float) -> PointReport:
        """Report the grid point nearest to (x, y) of the current map, and the critical values
        through it (a few milliseconds of exact root finding, so done right here)."""
        r = self.result
        if r is None:
            raise LageshInputError("draw a map first")
        report = clicked_point(r, x, y)
        self._show_point(report)
        self._mark(report.values[r.x.name], report.values[r.y.name])
        return report

    def follow_point(self, preview: StabilityMap) -> None:
        """The clicked point's verdict and critical values on ``preview`` (a few milliseconds),
        if it is a point of that map's model and plane."""
        picked = self.picked
        if picked is not None and picked.model.name == preview.model.name and \
                set(picked.values) == {preview.x.name, preview.y.name}:
            self._show_point(point_report(preview, picked.values))

    def _show_point(self, report: PointReport) -> None:
        self.picked = report
        self.critical = report.critical
        self.point_label.setText(f"<b>{report.where}</b>: {report.verdict_text}")
        self.critical_label.setText("<br>".join(
            f"<b>{c.title}:</b> {c.sentence}" for c in self.critical))
        self._set_point_buttons(True)

    def _mark(self, x: float, y: float) -> None:
        ax = self.plot.figure.axes[0]
        if self._marker is not None:
            self._marker.remove()
        (self._marker,) = ax.plot([x], [y], marker="+", markersize=14, mew=2, color="black",
                                  linestyle="none", label=f"{KEEP_PREFIX} picked point")
        self.plot.canvas.draw_idle()

    def _set_point_buttons(self, enabled: bool) -> None:
        """Enable sending a clicked point — if the receiving tabs have fields for its values."""
        names = set(self.picked.values) if self.picked else set()
        foreign = sorted(names - set(OperatingPoint.NAMES))
        ok = enabled and not foreign
        no_input = self.picked is not None and self.picked.model.input is None
        for button, where in ((self.to_stability_button, "the Stability tab"),
                              (self.to_controller_button, "a controller tab, on the map's model")):
            tip = f"Copy the clicked point into {where} and show it"
            if foreign:
                tip += (f" — not for this point: that tab sets only "
                        f"{', '.join(OperatingPoint.NAMES)}; set {', '.join(foreign)} on the "
                        "Parameters tab instead")
            elif button is self.to_controller_button and no_input:
                tip += " — not for this model: it has no actuator input to design a controller for"
            button.setEnabled(ok and not (button is self.to_controller_button and no_input))
            button.setToolTip(tip)

    def send_point(self, target: str) -> None:
        if self.picked is not None:
            self.pointSent.emit(target, self.picked.model.name, dict(self.picked.values))
