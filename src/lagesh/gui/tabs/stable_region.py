"""Stable Region tab: stability maps over the V–e or V–Fz plane, or any two parameters.

The map is computed by :func:`lagesh.analysis.stability.maps.iter_stability_map` in a
worker thread (progress per chunk, cancellable between chunks), followed in
the same task by its exact stability boundary
(:func:`lagesh.analysis.stability.boundary.map_boundary`); both are drawn with
:func:`lagesh.plotting.maps.draw_stability_map` and
:func:`lagesh.plotting.maps.draw_boundaries`. Clicking the map reports the
stability of the nearest grid point, the critical values through it in words
(:func:`lagesh.analysis.stability.critical.describe_unstable_intervals`: for a clicked
e, the speeds at which that gear shimmies), and can send it to the Stability
or controller tab.
"""

from __future__ import annotations

import html
import time
from collections.abc import Generator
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

from lagesh.analysis.axes import GridAxis, every_nth
from lagesh.analysis.dynamics.bistable import BISTABLE_LINES, BistableRegion, iter_bistable_region
from lagesh.analysis.stability.boundary import StabilityBoundary, map_boundary
from lagesh.analysis.stability.critical import (
    CriticalValues,
    critical_values,
    describe_unstable_intervals,
)
from lagesh.analysis.stability.maps import (
    StabilityMap,
    check_map_request,
    iter_stability_map,
    quick_stability_map,
)
from lagesh.analysis.stability.verdict import PointStability, point_stability
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.export import iter_write_map_csv
from lagesh.gui.fields import FieldError, NumberField
from lagesh.gui.live import FrameBudget, LiveLoop, LiveParameter, coarse_text
from lagesh.gui.tabs.axes import (
    THESIS_RANGES,
    ChosenAxis,
    choice_label,
    grid_axis,
    points_spec,
    range_spec,
)
from lagesh.gui.tabs.base import (
    AnalysisTab,
    OperatingPoint,
    TabContext,
    field_label,
    set_field_label,
    unit_text,
)
from lagesh.models import MODEL_TITLES, GearParameters, ModelLike, get_model, spec
from lagesh.plotting.maps import (
    KEEP_PREFIX,
    draw_boundaries,
    draw_stability_map,
    show_preview,
)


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


#: The axis the bistable region's continuations run along: the map's vertical one.
BISTABLE_ALONG = "the vertical axis"


def planes_of(model: ModelLike) -> tuple[Plane, ...]:
    """The preset planes ``model`` has both parameters of."""
    m = get_model(model)
    return tuple(p for p in PLANES if m.uses(p.x) and m.uses(p.y))
#: The plane choice that lets the user pick both axes.
CUSTOM = "custom"
CUSTOM_LABEL = "Custom (any two parameters)"
#: The custom plane's starting axes.
CUSTOM_DEFAULTS = ("k_psi", "V")
#: The thesis's standard ranges; resolutions match the CLI reference map (501 × 400).
DEFAULT_RANGES = THESIS_RANGES
METHOD_LABELS = {"eigen": "Eigenvalue", "routh": "Routh-Hurwitz"}
#: Share of a task's progress bar given to the map (the boundary takes the rest).
MAP_SHARE = 0.9


@dataclass(frozen=True)
class MapRequest:
    model: str
    params: GearParameters
    x: GridAxis
    y: GridAxis
    method: str


@dataclass(frozen=True)
class MapResult:
    """What one press of Eigenvalue or Routh-Hurwitz computes."""

    map: StabilityMap
    boundary: StabilityBoundary


def map_with_boundary(model: str, params: GearParameters, x: GridAxis, y: GridAxis,
                      method: str) -> Generator[float, None, MapResult]:
    """Worker task: the map chunk by chunk, then its exact boundary (one more step)."""
    gen = iter_stability_map(model, params, x, y, method)
    try:
        while True:
            try:
                frac = next(gen)
            except StopIteration as stop:
                result: StabilityMap = stop.value
                break
            yield MAP_SHARE * frac
    finally:
        gen.close()
    boundary = map_boundary(result)
    yield 1.0
    return MapResult(result, boundary)


@dataclass(frozen=True)
class CriticalLine:
    """Critical values along one axis through a clicked point."""

    swept: str  #: the swept parameter
    held: str  #: the other axis, held at the clicked value
    held_value: float
    result: CriticalValues

    @property
    def title(self) -> str:
        what = "Critical speeds" if self.swept == "V" else f"Critical {self.swept}"
        unit = spec(self.held, self.result.model).unit
        return f"{what} at {self.held} = {self.held_value:.6g}{' ' + unit if unit else ''}"

    @property
    def sentence(self) -> str:
        return describe_unstable_intervals(self.result)


def critical_lines(result: StabilityMap, values: dict[str, float]) -> list[CriticalLine]:
    """Critical values through a point along both axes of ``result``, speed first.

    Along V (if it is an axis, else along y) at the point's other coordinate
    — "for this e, the speeds at which the gear shimmies" — then along the
    other axis at the point's value of the first.
    """
    names = [result.x.name, result.y.name]
    first = "V" if "V" in names else result.y.name
    lines = []
    model = get_model(result.model)
    for swept in (first, names[0] if first == names[1] else names[1]):
        axis = result.x if swept == result.x.name else result.y
        held = names[1] if swept == names[0] else names[0]
        params = model.defaults(**{**result.fixed, held: values[held], swept: axis.lo})
        cv = critical_values(result.model, params, swept, axis.lo, axis.hi)
        lines.append(CriticalLine(swept, held, values[held], cv))
    return lines


def preview_method_text(preview: StabilityMap) -> str:
    """How a live preview was computed, in a few words (and why, for a large model)."""
    if preview.method == "routh":
        return "Routh–Hurwitz recurrence"
    note = preview.extras.get("method_note")
    return f"eigenvalues{f': {note}' if note else ''}"


def boundary_text(boundary: StabilityBoundary) -> str:
    """The boundary in one phrase: its curves by kind, and the Hopf frequency range."""
    digest = boundary.summary()
    curves = digest["curves"]
    assert isinstance(curves, dict)
    parts = []
    if curves["hopf"]:
        f = digest["hopf_frequency_hz"]
        freq = ""
        if isinstance(f, list):
            freq = (f", shimmy onset at {f[0]:.1f} Hz" if f[1] - f[0] < 0.05
                    else f", shimmy onset at {f[0]:.1f}–{f[1]:.1f} Hz")
        n = curves["hopf"]
        parts.append(f"{n} Hopf curve{'s' if n > 1 else ''}{freq}")
    if curves["divergence"]:
        n = curves["divergence"]
        parts.append(f"{n} divergence curve{'s' if n > 1 else ''} (a real root crosses zero)")
    text = " and ".join(parts) if parts else "no stability change inside this plane"
    if boundary.unresolved:
        text += (f" — but {boundary.unresolved} exact crossings along the sampling lines lie "
                 f"closer together than {boundary.resolution} lines per direction can separate: "
                 "a feature smaller than a cell is not drawn; narrow the range to see it")
    return text


@dataclass(frozen=True)
class PickedPoint:
    """A grid point the user clicked, with its eigen-analysis."""

    model: str
    values: dict[str, float]  #: the two axis parameters at the grid point
    grid_stable: bool  #: the map's verdict at that point
    stability: PointStability


class StableRegionTab(AnalysisTab):
    """Model, plane and ranges; Eigenvalue and Routh-Hurwitz draw the map and its boundary."""

    key = "stable_region"
    title = "Stable Region"
    placeholder = "Press “Eigenvalue” or “Routh-Hurwitz” to draw the stable region."
    recompute_hint = "press Eigenvalue or Routh-Hurwitz"

    #: The user asked to study a map point elsewhere: (target tab key, model, values).
    pointSent = Signal(str, str, dict)

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.result: StabilityMap | None = None
        self.boundary: StabilityBoundary | None = None
        self.region: BistableRegion | None = None
        self.picked: PickedPoint | None = None
        self.critical: list[CriticalLine] = []
        self._marker: Any = None

        setup = self.group("Model and plane")
        self.model_field = self.add_model_field(setup)
        self.plane_field = self.form.choice(
            "plane", self._plane_options(self.model_field.value()),
            default=lambda: self.default_plane(self.model_field.value()),
            tooltip="Map plane: speed V on the vertical axis against caster length e or "
                    "tyre load Fz on the horizontal axis (where the model has them), or any "
                    "two parameters of the model (custom). No unit.")
        plane_label = QLabel("Plane")
        plane_label.setToolTip(self.plane_field.toolTip())
        setup.addRow(plane_label, self.plane_field)
        self.plane_field.currentIndexChanged.connect(lambda _i: self._show_plane_rows())
        # The custom plane's axes: any two parameters of the model, each with its own range.
        self.custom: dict[str, ChosenAxis] = {}
        for which, default, other in zip(("x", "y"), CUSTOM_DEFAULTS, ("y", "x")):
            axis = ChosenAxis(self.form, which, which, default, "of the custom map plane",
                              model=self.model_field.value,
                              taken=lambda o=other: ([self.custom[o].name] if o in self.custom
                                                     else [CUSTOM_DEFAULTS[1]]))
            label = QLabel(f"{which} axis")
            label.setToolTip(axis.choice.toolTip())
            setup.addRow(label, axis.choice)
            axis.picked.append(lambda _name: self._show_plane_rows())
            self.custom[which] = axis
        self._setup = setup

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
            widgets.append(self.form.number(f"{name}_min", range_spec(name, "min"), lo))
            widgets.append(self.form.number(f"{name}_max", range_spec(name, "max"), hi))
            widgets.append(self.form.number(f"{name}_n", points_spec(name), n))
            # (ranges of a preset plane: the thesis's; the model's own bounds apply)
            for col, w in enumerate(widgets):
                grid.addWidget(w, row, col)
            self._range_rows[name] = widgets
        self._custom_labels: dict[str, QLabel] = {}
        for row, (which, axis) in enumerate(self.custom.items(), start=4):
            label = QLabel()
            self._custom_labels[which] = label
            widgets = [label, axis.min, axis.max, axis.n]
            for col, w in enumerate(widgets):
                grid.addWidget(w, row, col)
            self._range_rows[which] = widgets
        grid.setColumnStretch(1, 1)
        grid.setColumnStretch(2, 1)
        grid.setColumnStretch(3, 1)
        self.points_label = QLabel()
        self.points_label.setWordWrap(True)
        grid.addWidget(self.points_label, 6, 0, 1, 4)
        self.inputs.addWidget(box)
        self.form.changed.connect(self._update_points_label)
        for name in ("e", "Fz", "V", "x", "y"):  # (a value set from a project or a script too)
            field = self.form[f"{name}_n"]
            assert isinstance(field, NumberField)
            field.textChanged.connect(lambda _t: self._update_points_label())

        # A parameter moved continuously: the map follows while it moves (a preview), and is
        # recomputed exactly — the chosen method, the exact boundary — when it comes to rest.
        self.live = LiveParameter("Move a parameter", self.model_field.value,
                                  self._live_candidates, self._live_base)
        self.live.moved.connect(self._on_live_move)
        self.session.parameterChanged.connect(lambda name, _v: self.live.follow(name))
        self.session.modelChanged.connect(lambda _m: self.live.refresh())
        self.inputs.addWidget(self.live)
        self.loop = LiveLoop(self._live_frame, self._live_rest, self)
        self.budget = FrameBudget()
        self._image: Any = None
        self._method = "routh"  #: the method of the last exact map (the one a rest recomputes)
        #: Seconds each live frame took to compute and draw (newest last; for the benchmark).
        self.frame_times: list[float] = []

        run = self.pinned_group("Draw the map")
        self.eigen_button = QPushButton("Eigenvalue")
        self.eigen_button.setToolTip("Map by the eigenvalues of A: stable ⇔ every real part < 0; "
                                     "the exact stability boundary is drawn over it")
        self.eigen_button.clicked.connect(lambda: self.compute("eigen"))
        self.routh_button = QPushButton("Routh-Hurwitz")
        self.routh_button.setToolTip(
            "Map by the Routh–Hurwitz criterion on det(sI − A): stable ⇔ no sign change "
            "in the first column of the Routh array; the exact stability boundary is drawn over it")
        self.routh_button.clicked.connect(lambda: self.compute("routh"))
        buttons = QHBoxLayout()
        buttons.addWidget(self.eigen_button)
        buttons.addWidget(self.routh_button)
        run.addRow(buttons)
        self.bistable_button = QPushButton("Bistable region")
        self.bistable_button.setToolTip(
            "Over the map drawn: where the gear is stable and yet a stable limit cycle exists "
            "beside it — a large disturbance (a bump) starts a shimmy that never stops. Limit "
            f"cycles are continued along {BISTABLE_ALONG} at {BISTABLE_LINES} values of the "
            "other axis, and the folds of cycles continued in both parameters; it takes a while "
            "(progress below, Cancel stops it)")
        self.bistable_button.clicked.connect(self.compute_bistable)
        self.bistable_button.setEnabled(False)
        run.addRow(self.bistable_button)
        self.finish_inputs()

        # Point report under the map.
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
        self.model_changed(self.model_field.value())

    # -- inputs ---------------------------------------------------------------
    @property
    def is_custom(self) -> bool:
        return self.plane_field.value() == CUSTOM

    @property
    def plane(self) -> Plane:
        """The plane shown: a preset, or the custom axes' current parameters."""
        if self.is_custom:
            return Plane(CUSTOM, CUSTOM_LABEL, self.custom["x"].name, self.custom["y"].name)
        return PLANE_BY_KEY[self.plane_field.value()]

    def _prefixes(self) -> tuple[str, str]:
        """Field-key prefixes of the x and y ranges in use ("e", "V" or "x", "y")."""
        if self.is_custom:
            return "x", "y"
        p = self.plane
        return p.x, p.y

    @staticmethod
    def _plane_options(model: str) -> list[tuple[str, str]]:
        return [(p.key, p.label) for p in planes_of(model)] + [(CUSTOM, CUSTOM_LABEL)]

    @staticmethod
    def default_plane(model: str) -> str:
        """V–e where the model has e and V, else the first preset it has, else custom."""
        presets = planes_of(model)
        return presets[0].key if presets else CUSTOM

    def model_changed(self, model: str) -> None:
        """Offer the planes and parameters ``model`` has; its bounds hold the ranges."""
        self.plane_field.set_options(self._plane_options(model), fallback=CUSTOM)
        for axis in self.custom.values():
            axis.set_model(model)
        if hasattr(self, "live"):
            self.live.refresh()
        m = get_model(model)
        for name in ("e", "Fz", "V"):
            owner = m if m.uses(name) else None
            widgets = self._range_rows[name]
            set_field_label(widgets[0], name, model=owner)  # type: ignore[arg-type]
            for w, end in zip(widgets[1:3], ("min", "max")):
                assert isinstance(w, NumberField)
                w.set_spec(range_spec(name, end, model=owner))
        self._show_plane_rows()

    def _show_plane_rows(self) -> None:
        if hasattr(self, "live"):
            self.live.refresh()  # the axes are not offered to move
        shown = self._prefixes()
        for prefix, widgets in self._range_rows.items():
            for w in widgets:
                w.setVisible(prefix in shown)
        model = self.model_field.value()
        for which, axis in self.custom.items():
            self._setup.setRowVisible(axis.choice, self.is_custom)
            if not get_model(model).uses(axis.name):
                continue  # mid-way through a change of model: set_model shows it again
            label = self._custom_labels[which]
            label.setText(f"{which}: {choice_label(axis.name, model)}")
            s = spec(axis.name, model)
            label.setToolTip(f"{which} axis: {axis.name}, {s.description}"
                             f"{unit_text(s.unit) or ' (no unit)'}")
        self._update_points_label()

    def _update_points_label(self) -> None:
        px, py = self._prefixes()
        nx, ny = self.form[f"{px}_n"], self.form[f"{py}_n"]
        if nx.is_valid() and ny.is_valid():
            self.points_label.setText(f"{nx.value()} × {ny.value()} = {nx.value() * ny.value():,} points")
        else:
            self.points_label.setText("")

    def axis(self, name: str, prefix: str | None = None) -> GridAxis:
        """The grid axis of ``name`` from its fields, checked for the tab's model (marks the
        fields on a problem)."""
        prefix = prefix or name
        fields = [self.form[f"{prefix}_{k}"] for k in ("min", "max", "n")]
        assert all(isinstance(f, NumberField) for f in fields)
        return grid_axis(name, tuple(fields), self.model_field.value())  # type: ignore[arg-type]

    def request(self, method: str) -> MapRequest:
        """Everything a map needs, checked; raises :class:`LageshInputError`."""
        model = self.model_field.value()
        if self.is_custom:
            x, y = self.custom["x"].axis(model), self.custom["y"].axis(model)
            if x.name == y.name:
                raise FieldError(f"x and y must be different parameters, both are {x.name}",
                                 [self.custom["y"].choice])
        else:
            p = self.plane
            x, y = self.axis(p.x), self.axis(p.y)
        px, py = self._prefixes()
        try:
            check_map_request(x, y)
        except LageshInputError as exc:
            fields = [self.form[f"{px}_n"], self.form[f"{py}_n"]]
            for f in fields:
                assert isinstance(f, NumberField)
                f.set_error(str(exc))
            raise FieldError(str(exc), fields) from None
        moved = self.live.overrides()
        params = self.session.parameters(model, exclude=(x.name, y.name, *moved))
        return MapRequest(model, params.replace(**moved), x, y, method)

    def swept_parameters(self) -> set[str]:
        p = self.plane
        return {p.x, p.y}

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """As every tab's, with the value moved here instead of the Parameters tab's."""
        return {**super().result_inputs(), **self.live.described()}

    # -- moving a parameter -------------------------------------------------------
    def _live_candidates(self) -> list[str]:
        m = get_model(self.model_field.value())
        axes = {self.plane.x, self.plane.y} if hasattr(self, "custom") else set()
        return [s.name for s in m.parameters if s.name not in axes]

    def _live_base(self, name: str) -> float:
        return self.session.values_for(self.model_field.value())[name]

    def _on_live_move(self, name: str, value: float, phase: str) -> None:
        if self.runner.busy:
            self.runner.cancel()  # an exact map of an older value must not land after this
        self.loop.move(value, phase)

    def _live_frame(self, _value: float) -> None:
        """Recompute and redraw the map for the moved value, within a frame's budget."""
        t0 = time.perf_counter()
        req = self.collect(lambda: self.request("routh"))
        if req is None:
            return
        stride = self.budget.stride(req.x.n * req.y.n)
        x, y = every_nth(req.x, stride), every_nth(req.y, stride)
        try:
            preview = self.budget.timed(
                x.n * y.n, lambda: quick_stability_map(req.model, req.params, x, y))
        except LageshInputError as exc:
            self.show_problem(str(exc))
            return
        assert isinstance(preview, StabilityMap)
        self._show_preview(preview, stride)
        self.frame_times.append(time.perf_counter() - t0)

    def _show_preview(self, preview: StabilityMap, stride: int) -> None:
        image, shown = self._image, self.result
        same = (image is not None and shown is not None and image.axes in self.plot.figure.axes
                and (shown.x.name, shown.y.name) == (preview.x.name, preview.y.name)
                and shown.model == preview.model)
        first = not same or not (shown is not None and shown.extras.get("preview"))
        self.result, self.boundary, self.region = preview, None, None
        writer = (lambda path: iter_write_map_csv(path, preview, None))
        if not same:
            self._marker = None
            self._image = self.plot.draw(
                lambda fig: draw_stability_map(fig.add_subplot(), preview, edges=True))
            if self.picked is not None and self.picked.model == preview.model and \
                    set(self.picked.values) == {preview.x.name, preview.y.name}:
                self._mark(self.picked.values[preview.x.name], self.picked.values[preview.y.name])
        # Over the exact map the first frame drops its curves; after that only the pixels
        # and the headline change (no new artist).
        artists = show_preview(self._image, preview, self.live.name, first=first)
        if self._marker is not None:
            artists.append(self._marker)
        self.plot.redraw_live(artists, writer, relayout=first)
        self.summary.setText(
            f"<b>Preview while {self.live.moved_text() or 'a parameter'} moves:</b> stable "
            f"<b>{preview.stable_percent:.2f} %</b> of {preview.n_points:,} points"
            f"{coarse_text(stride)} "
            f"({preview_method_text(preview)}; the boundary as the grid sees it). The exact "
            "map and boundary follow when the slider comes to rest.")
        picked = self.picked
        if picked is not None and picked.model == preview.model and \
                set(picked.values) == {preview.x.name, preview.y.name}:
            # the point's verdict and critical values follow too (a few milliseconds)
            ix = int(np.argmin(np.abs(preview.x_values - picked.values[preview.x.name])))
            iy = int(np.argmin(np.abs(preview.y_values - picked.values[preview.y.name])))
            self._report_point(preview, picked.values, bool(preview.stable[iy, ix]))
        self.bistable_button.setEnabled(False)  # (on the exact map only)
        self.result_drawn()

    def _live_rest(self, _value: float) -> None:
        """The slider came to rest: the exact map by the last method, and its boundary."""
        self.compute(self._method, keep_point=True)

    # -- computing ------------------------------------------------------------
    def compute(self, method: str, keep_point: bool = False) -> None:
        """Start a map by ``method`` ("eigen" or "routh") on the current inputs;
        ``keep_point``: report the clicked point again on the new map."""
        req = self.collect(lambda: self.request(method))
        if req is None:
            return
        self._method = method
        picked = self.picked.values if keep_point and self.picked is not None else None

        def done(r: MapResult) -> None:
            self.show_map(r.map, r.boundary)
            if picked is not None and set(picked) == {r.map.x.name, r.map.y.name}:
                self.pick(picked[r.map.x.name], picked[r.map.y.name])

        label = f"{METHOD_LABELS[method]} map, {req.x.n * req.y.n:,} points"
        self.start(map_with_boundary, req.model, req.params, req.x, req.y, req.method,
                   label=label, on_done=done)

    def compute_bistable(self) -> None:
        """Start the bistable region of the map shown (its model, plane and parameters)."""
        result, boundary = self.result, self.boundary
        if result is None:
            self.show_problem("draw a map first")
            return
        m = get_model(result.model)
        params = m.defaults().replace(**result.fixed)
        self.start(iter_bistable_region, m, params, result, BISTABLE_LINES,
                   label=f"bistable region, {BISTABLE_LINES} continuations along "
                         f"{result.y.name}",
                   on_done=lambda region: self.show_map(result, boundary, region))

    def show_map(self, result: StabilityMap, boundary: StabilityBoundary | None = None,
                 region: BistableRegion | None = None) -> None:
        """Draw ``result``, its exact boundary, and the bistable region if there is one
        (on the GUI thread when a map is done)."""
        self.result = result
        self.boundary = boundary
        self.region = region
        self.bistable_button.setEnabled(True)
        self.picked = None
        self.critical = []
        self._marker = None
        self._set_point_buttons(False)
        self.point_label.setText("Click the map to check one point.")
        self.critical_label.setText(self._critical_hint(result))

        def paint(fig: Any) -> None:
            ax = fig.add_subplot()
            self._image = draw_stability_map(ax, result, region)
            if boundary is not None:
                draw_boundaries(ax, boundary)

        mask = None if region is None else region.mask
        self.plot.draw(paint, lambda path: iter_write_map_csv(path, result, mask))
        edge = f" Exact boundary (lines): {boundary_text(boundary)}." if boundary else ""
        if boundary is not None and boundary.problem:
            edge = f" No boundary curves: {html.escape(boundary.problem)}."
        if region is not None:
            edge += (f" <span style='color:#6a1b9a'><b>Bistable (stable, but a large "
                     f"disturbance shimmies): {region.bistable_percent:.2f} %</b></span> of the "
                     f"points; {len(region.curves)} fold-of-cycles curve(s) from "
                     f"{len(region.lines)} continuations along {region.y_name}.")
            if region.undetermined.any():
                edge += (f" {region.undetermined_percent:.2f} % of the points not determined "
                         "(no continuation crossed them).")
        self.summary.setText(
            f"<b>{MODEL_TITLES[result.model]}, {METHOD_LABELS[result.method]} method:</b> "
            f"stable share <b>{result.stable_percent:.2f} %</b> of {result.n_points:,} grid points "
            f"({result.x.text()} × {result.y.text()}).{edge}"
        )
        self.feedback.note(f"map done: stable {result.stable_percent:.2f} %")
        self.resultShown.emit(result)

    @staticmethod
    def _critical_hint(result: StabilityMap) -> str:
        names = [result.x.name, result.y.name]
        swept = "V" if "V" in names else result.y.name
        held = names[0] if swept == names[1] else names[1]
        what = "the speeds" if swept == "V" else f"the values of {swept}"
        return f"Click the map to see {what} at which the gear shimmies for the clicked {held}."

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
        """Report the grid point nearest to (x, y) of the current map, and the critical values
        through it (a few milliseconds of exact root finding, so done right here)."""
        r = self.result
        if r is None:
            raise LageshInputError("draw a map first")
        xs, ys = r.x_values, r.y_values
        ix = int(np.argmin(np.abs(xs - x)))
        iy = int(np.argmin(np.abs(ys - y)))
        values = {r.x.name: float(xs[ix]), r.y.name: float(ys[iy])}
        self._report_point(r, values, bool(r.stable[iy, ix]))
        self._mark(values[r.x.name], values[r.y.name])
        assert self.picked is not None
        return self.picked

    def _report_point(self, r: StabilityMap, values: dict[str, float], grid_stable: bool) -> None:
        """The clicked point's verdict, modes and critical values on the map ``r``."""
        params = get_model(r.model).defaults(**{**r.fixed, **values})
        ps = point_stability(r.model, params)
        self.picked = PickedPoint(r.model, values, grid_stable, ps)
        where = ", ".join(f"{k} = {v:.6g} {spec(k, r.model).unit}".rstrip()
                          for k, v in values.items())
        verdict = "stable" if ps.stable else "unstable (shimmy)"
        freq = ps.describe_modes()
        text = (f"<b>{where}</b>: {verdict} — largest real part {ps.max_real:+.4g} 1/s, {freq}.")
        if ps.stable != grid_stable:
            text += " (On the boundary: the map's method classified it the other way.)"
        self.point_label.setText(text)
        self.critical = critical_lines(r, values)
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
        no_input = self.picked is not None and get_model(self.picked.model).input is None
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
            self.pointSent.emit(target, self.picked.model, dict(self.picked.values))

    # -- project file ---------------------------------------------------------
    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        """As every tab's, and the plane and the custom axes must be the model's."""
        checked = super().check_settings(doc, where, model)
        m = self.settings_model(checked, model)
        plane = checked.get("plane")
        if plane is not None and plane not in dict(self._plane_options(m)):
            raise ProjectFileError(
                f"{where}.plane: {plane!r}; allowed for the {m} model: "
                + ", ".join(repr(k) for k, _ in self._plane_options(m)))
        for axis in self.custom.values():
            axis.check_settings(checked, m, where)
        return checked

    def apply_settings(self, settings: dict[str, Any]) -> None:
        super().apply_settings(settings)
        self.live.forget()
        self._show_plane_rows()
