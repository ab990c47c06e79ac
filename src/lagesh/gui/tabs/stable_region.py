"""Stable Region tab: stability maps over the V–e or V–Fz plane.

The map is computed by :func:`lagesh.analysis.maps.iter_stability_map` in a
worker thread (progress per chunk, cancellable between chunks) and drawn
with :func:`lagesh.plotting.draw_stability_map`. Clicking the map reports
the stability of the nearest grid point and can send it to the Stability
or controller tab.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.backend_bases import MouseEvent
from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QWidget,
)

from lagesh.analysis.maps import GridAxis, StabilityMap, check_map_request, iter_stability_map
from lagesh.analysis.stability import PointStability, point_stability
from lagesh.errors import LageshInputError
from lagesh.export import write_map_csv
from lagesh.gui.fields import FieldError, NumberField, NumberSpec
from lagesh.gui.tabs.base import AnalysisTab, TabContext, field_label
from lagesh.models import MODEL_TITLES, SPECS, GearParameters
from lagesh.plotting import draw_stability_map


@dataclass(frozen=True)
class Plane:
    """A map plane: the parameter on x (swept with V on y)."""

    key: str
    label: str
    x: str
    y: str = "V"


PLANES: tuple[Plane, ...] = (
    Plane("V-e", "V–e (caster length × speed)", "e"),
    Plane("V-Fz", "V–Fz (tyre load × speed)", "Fz"),
)
PLANE_BY_KEY = {p.key: p for p in PLANES}
#: The thesis's standard ranges; resolutions match the CLI reference map (501 × 400).
DEFAULT_RANGES: dict[str, tuple[float, float, int]] = {
    "e": (-0.1, 0.4, 501),
    "Fz": (0.0, 50000.0, 501),
    "V": (1.0, 200.0, 400),
}
METHOD_LABELS = {"eigen": "Eigenvalue", "routh": "Routh-Hurwitz"}


def _range_spec(name: str, end: str) -> NumberSpec:
    s = SPECS[name]
    positive = " (> 0)" if s.positive and end == "min" else ""
    word = "smallest" if end == "min" else "largest"
    return NumberSpec(
        f"{name} {end}", f"{word} {s.description} of the map", s.unit,
        f"a finite number{positive}",
        check=(lambda v, n=name: _check_range_end(n, v)) if end == "min" else None,
    )


def _check_range_end(name: str, value: float) -> None:
    s = SPECS[name]
    if s.positive and not value > 0:
        raise LageshInputError(f"{name} min = {value:g}; allowed: a value > 0 ({s.unit})")


def _points_spec(name: str) -> NumberSpec:
    return NumberSpec(f"{name} points", f"number of grid values of {name}", "",
                      "a whole number ≥ 2", check=_check_points, integer=True)


def _check_points(n: float) -> None:
    if n < 2:
        raise LageshInputError(f"{int(n)} points; allowed: a whole number ≥ 2")


@dataclass(frozen=True)
class MapRequest:
    model: str
    params: GearParameters
    x: GridAxis
    y: GridAxis
    method: str


@dataclass(frozen=True)
class PickedPoint:
    """A grid point the user clicked, with its eigen-analysis."""

    model: str
    values: dict[str, float]  #: the two axis parameters at the grid point
    grid_stable: bool  #: the map's verdict at that point
    stability: PointStability


class StableRegionTab(AnalysisTab):
    """Model, plane and ranges; Eigenvalue and Routh-Hurwitz draw the map."""

    key = "stable_region"
    title = "Stable Region"
    placeholder = "Press “Eigenvalue” or “Routh-Hurwitz” to draw the stable region."

    #: The user asked to study a map point elsewhere: (target tab key, model, values).
    pointSent = Signal(str, str, dict)

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.result: StabilityMap | None = None
        self.picked: PickedPoint | None = None
        self._marker: Any = None

        setup = self.group("Model and plane")
        self.model_field = self.add_model_field(setup)
        self.plane_field = self.form.choice(
            "plane", [(p.key, p.label) for p in PLANES], default="V-e",
            tooltip="Map plane: speed V on the vertical axis against caster length e or "
                    "tyre load Fz on the horizontal axis. No unit.")
        plane_label = QLabel("Plane")
        plane_label.setToolTip(self.plane_field.toolTip())
        setup.addRow(plane_label, self.plane_field)
        self.plane_field.currentIndexChanged.connect(lambda _i: self._show_plane_rows())

        box = QGroupBox("Ranges and resolution")
        box.setToolTip("Each swept parameter runs from min to max over the given number of "
                       "evenly spaced points; every other parameter comes from the Parameters tab.")
        grid = QGridLayout(box)
        for col, text in enumerate(("", "min", "max", "points")):
            if text:
                grid.addWidget(QLabel(text), 0, col)
        self._range_rows: dict[str, list[QWidget]] = {}
        for row, name in enumerate(("e", "Fz", "V"), start=1):
            lo, hi, n = DEFAULT_RANGES[name]
            widgets: list[QWidget] = [field_label(name)]
            widgets.append(self.form.number(f"{name}_min", _range_spec(name, "min"), lo))
            widgets.append(self.form.number(f"{name}_max", _range_spec(name, "max"), hi))
            widgets.append(self.form.number(f"{name}_n", _points_spec(name), n))
            for col, w in enumerate(widgets):
                grid.addWidget(w, row, col)
            self._range_rows[name] = widgets
        grid.setColumnStretch(1, 1)
        grid.setColumnStretch(2, 1)
        grid.setColumnStretch(3, 1)
        self.points_label = QLabel()
        grid.addWidget(self.points_label, 4, 0, 1, 4)
        self.inputs.addWidget(box)
        self.form.changed.connect(self._update_points_label)

        run = self.group("Draw the map")
        self.eigen_button = QPushButton("Eigenvalue")
        self.eigen_button.setToolTip("Map by the eigenvalues of A: stable ⇔ every real part < 0")
        self.eigen_button.clicked.connect(lambda: self.compute("eigen"))
        self.routh_button = QPushButton("Routh-Hurwitz")
        self.routh_button.setToolTip(
            "Map by the Routh–Hurwitz criterion on det(sI − A): stable ⇔ no sign change "
            "in the first column of the Routh array")
        self.routh_button.clicked.connect(lambda: self.compute("routh"))
        buttons = QHBoxLayout()
        buttons.addWidget(self.eigen_button)
        buttons.addWidget(self.routh_button)
        run.addRow(buttons)
        self.finish_inputs()

        # Point report under the map.
        self.point_label = QLabel("Click the map to check one point.")
        self.point_label.setWordWrap(True)
        self.to_stability_button = QPushButton("Open in Stability tab")
        self.to_stability_button.setToolTip("Copy the clicked point into the Stability tab and show it")
        self.to_stability_button.clicked.connect(lambda: self.send_point("stability"))
        self.to_controller_button = QPushButton("Open in Controller tab")
        self.to_controller_button.setToolTip(
            "Copy the clicked point into the controller tab of the map's model and show it")
        self.to_controller_button.clicked.connect(lambda: self.send_point("controller"))
        point_row = QHBoxLayout()
        point_row.addWidget(self.point_label, 1)
        point_row.addWidget(self.to_stability_button)
        point_row.addWidget(self.to_controller_button)
        self.below_plot.addLayout(point_row)
        self._set_point_buttons(False)

        self.plot.canvas.mpl_connect("button_press_event", self._on_click)
        self._show_plane_rows()
        self._update_points_label()

    # -- inputs ---------------------------------------------------------------
    @property
    def plane(self) -> Plane:
        return PLANE_BY_KEY[self.plane_field.value()]

    def _show_plane_rows(self) -> None:
        x = self.plane.x
        for name, widgets in self._range_rows.items():
            for w in widgets:
                w.setVisible(name in (x, "V"))
        self._update_points_label()

    def _update_points_label(self) -> None:
        p = self.plane
        nx, ny = self.form[f"{p.x}_n"], self.form[f"{p.y}_n"]
        if nx.is_valid() and ny.is_valid():
            self.points_label.setText(f"{nx.value()} × {ny.value()} = {nx.value() * ny.value():,} points")
        else:
            self.points_label.setText("")

    def axis(self, name: str) -> GridAxis:
        """The grid axis of ``name`` from its fields (marks the fields on a problem)."""
        keys = [f"{name}_min", f"{name}_max", f"{name}_n"]
        v = self.form.values(keys)
        try:
            return GridAxis(name, v[keys[0]], v[keys[1]], v[keys[2]])
        except LageshInputError as exc:
            fields = [self.form[k] for k in keys[:2]]
            for f in fields:
                assert isinstance(f, NumberField)
                f.set_error(str(exc))
            raise FieldError(str(exc), fields) from None

    def request(self, method: str) -> MapRequest:
        """Everything a map needs, checked; raises :class:`LageshInputError`."""
        p = self.plane
        x, y = self.axis(p.x), self.axis(p.y)
        try:
            check_map_request(x, y)
        except LageshInputError as exc:
            fields = [self.form[f"{p.x}_n"], self.form[f"{p.y}_n"]]
            for f in fields:
                assert isinstance(f, NumberField)
                f.set_error(str(exc))
            raise FieldError(str(exc), fields) from None
        model = self.model_field.value()
        params = self.session.parameters(model, exclude=(x.name, y.name))
        return MapRequest(model, params, x, y, method)

    # -- computing ------------------------------------------------------------
    def compute(self, method: str) -> None:
        """Start a map by ``method`` ("eigen" or "routh") on the current inputs."""
        req = self.collect(lambda: self.request(method))
        if req is None:
            return
        label = f"{METHOD_LABELS[method]} map, {req.x.n * req.y.n:,} points"
        self.start(iter_stability_map, req.model, req.params, req.x, req.y, req.method,
                   label=label, on_done=self.show_map)

    def show_map(self, result: StabilityMap) -> None:
        """Draw ``result`` (called on the GUI thread when a map is done)."""
        self.result = result
        self.picked = None
        self._marker = None
        self._set_point_buttons(False)
        self.point_label.setText("Click the map to check one point.")
        self.plot.draw(lambda fig: draw_stability_map(fig.add_subplot(), result),
                       lambda path: write_map_csv(path, result))
        self.summary.setText(
            f"<b>{MODEL_TITLES[result.model]}, {METHOD_LABELS[result.method]} method:</b> "
            f"stable share <b>{result.stable_percent:.2f} %</b> of {result.n_points:,} grid points "
            f"({result.x.text()} × {result.y.text()})."
        )
        self.feedback.note(f"map done: stable {result.stable_percent:.2f} %")
        self.resultShown.emit(result)

    # -- clicking the map ---------------------------------------------------------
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

    def pick(self, x: float, y: float) -> PickedPoint:
        """Report the grid point nearest to (x, y) of the current map."""
        r = self.result
        if r is None:
            raise LageshInputError("draw a map first")
        xs, ys = r.x_values, r.y_values
        ix = int(np.argmin(np.abs(xs - x)))
        iy = int(np.argmin(np.abs(ys - y)))
        values = {r.x.name: float(xs[ix]), r.y.name: float(ys[iy])}
        params = GearParameters.from_mapping({**r.fixed, **values})
        ps = point_stability(r.model, params)
        self.picked = PickedPoint(r.model, values, bool(r.stable[iy, ix]), ps)
        self._mark(values[r.x.name], values[r.y.name])
        where = ", ".join(f"{k} = {v:.6g} {SPECS[k].unit}" for k, v in values.items())
        verdict = "stable" if ps.stable else "unstable (shimmy)"
        freq = ("no oscillatory mode" if math.isnan(ps.shimmy_frequency)
                else f"shimmy mode {ps.shimmy_frequency:.2f} Hz")
        text = (f"<b>{where}</b>: {verdict} — largest real part {ps.max_real:+.4g} 1/s, {freq}.")
        if ps.stable != self.picked.grid_stable:
            text += " (On the boundary: the map's method classified it the other way.)"
        self.point_label.setText(text)
        self._set_point_buttons(True)
        return self.picked

    def _mark(self, x: float, y: float) -> None:
        ax = self.plot.figure.axes[0]
        if self._marker is not None:
            self._marker.remove()
        (self._marker,) = ax.plot([x], [y], marker="+", markersize=14, mew=2, color="black",
                                  linestyle="none", label="_picked point")
        self.plot.canvas.draw_idle()

    def _set_point_buttons(self, enabled: bool) -> None:
        self.to_stability_button.setEnabled(enabled)
        self.to_controller_button.setEnabled(enabled)

    def send_point(self, target: str) -> None:
        if self.picked is not None:
            self.pointSent.emit(target, self.picked.model, dict(self.picked.values))

    # -- project file ---------------------------------------------------------
    def apply_settings(self, settings: dict[str, Any]) -> None:
        super().apply_settings(settings)
        self._show_plane_rows()
