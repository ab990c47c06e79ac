"""Stable Region tab: stability maps over the V–e or V–Fz plane, or any two parameters.

A view over :mod:`lagesh.app.maps`: a press of Eigenvalue or Routh-Hurwitz
runs :func:`lagesh.app.maps.map_with_boundary` (the map chunk by chunk,
cancellable between chunks, then its exact boundary) in a worker thread, and
the result is drawn with :func:`lagesh.plotting.maps.draw_stability_map` and
:func:`lagesh.plotting.maps.draw_boundaries`. Bistable region: the same
:func:`lagesh.app.maps.bistable_region` as ``lagesh map --bistable``.
Clicking the map reports the nearest grid point
(:class:`~lagesh.gui.tabs.map_point.MapPointReport`, over
:mod:`lagesh.app.points`) and can send it to the Stability or controller tab.
"""

from __future__ import annotations

import html
import time
from dataclasses import dataclass
from typing import Any

from PySide6.QtWidgets import (
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QWidget,
)

from lagesh.analysis.dynamics.bistable import BISTABLE_LINES, BistableRegion
from lagesh.analysis.stability.boundary import StabilityBoundary
from lagesh.analysis.stability.maps import StabilityMap, check_map_request, quick_stability_map
from lagesh.analysis.stability.trust import RouthUntrusted
from lagesh.analysis.sweep import GridAxis, every_nth
from lagesh.app.maps import (
    MAP_SHARE,
    PLANE_BY_KEY,
    PLANES,
    CriticalLine,
    MapResult,
    Plane,
    bistable_region,
    boundary_text,
    critical_lines,
    map_with_boundary,
    planes_of,
    preview_method_text,
)
from lagesh.app.points import PointReport
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.export import iter_write_map_csv
from lagesh.gui.fields import FieldError, NumberField
from lagesh.gui.live import FrameBudget, LiveLoop, LiveParameter, coarse_text
from lagesh.gui.tabs.base import TabContext
from lagesh.gui.tabs.labels import add_row, unit_text
from lagesh.gui.tabs.map_point import MapPointReport
from lagesh.gui.tabs.map_ranges import add_range_rows, set_range_model
from lagesh.gui.tabs.sweep_fields import (
    THESIS_RANGES,
    ChosenAxis,
    choice_label,
    grid_axis,
)
from lagesh.models import GearModel, GearParameters
from lagesh.plotting.maps import draw_boundaries, draw_stability_map, show_preview
from lagesh.plotting.plot import Plot

#: Named here too for the tabs and tests that import them from this module.
__all__ = ["BISTABLE_ALONG", "CUSTOM", "CUSTOM_LABEL", "DEFAULT_RANGES", "MAP_SHARE",
           "METHOD_LABELS", "PLANES", "PLANE_BY_KEY", "CriticalLine", "MapRequest", "MapResult",
           "Plane", "PointReport", "StableRegionTab", "boundary_text", "critical_lines",
           "map_with_boundary", "planes_of", "preview_method_text"]

#: The axis the bistable region's continuations run along: the map's vertical one.
BISTABLE_ALONG = "the vertical axis"
#: The plane choice that lets the user pick both axes.
CUSTOM = "custom"
CUSTOM_LABEL = "Custom (any two parameters)"
#: The custom plane's starting axes.
CUSTOM_DEFAULTS = ("k_psi", "V")
#: The thesis's standard ranges; resolutions match the CLI reference map (501 × 400).
DEFAULT_RANGES = THESIS_RANGES
METHOD_LABELS = {"eigen": "Eigenvalue", "routh": "Routh-Hurwitz"}
#: What a refused Routh–Hurwitz request advises in the window (the CLI's: "use --method eigen").
EIGEN_ADVICE = "choose the Eigenvalue method (eigenvalues of A)"


def gui_advice(exc: BaseException) -> BaseException:
    """A refused Routh–Hurwitz request with the window's advice instead of the CLI's option."""
    if isinstance(exc, RouthUntrusted):
        text = str(exc)
        for cli in ("use --method eigen",):
            text = text.replace(cli, EIGEN_ADVICE)
        return RouthUntrusted(text)
    return exc


@dataclass(frozen=True)
class MapRequest:
    model: GearModel
    params: GearParameters
    x: GridAxis
    y: GridAxis
    method: str


class StableRegionTab(MapPointReport):
    """Model, plane and ranges; Eigenvalue and Routh-Hurwitz draw the map and its boundary."""

    key = "stable_region"
    title = "Stable Region"
    placeholder = "Press “Eigenvalue” or “Routh-Hurwitz” to draw the stable region."
    recompute_hint = "press Eigenvalue or Routh-Hurwitz"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.result: StabilityMap | None = None
        self.boundary: StabilityBoundary | None = None
        self.region: BistableRegion | None = None

        setup = self.group("Model and plane")
        self.model_field = self.add_model_field(setup)
        self.plane_field = self.form.choice(
            "plane", self._plane_options(self.current_model()),
            default=lambda: self.default_plane(self.current_model()),
            tooltip="Map plane: speed V on the vertical axis against caster length e or "
                    "tyre load Fz on the horizontal axis (where the model has them), or any "
                    "two parameters of the model (custom). No unit.")
        add_row(setup, "Plane", self.plane_field)
        self.plane_field.currentIndexChanged.connect(lambda _i: self._show_plane_rows())
        # The custom plane's axes: any two parameters of the model, each with its own range.
        self.custom: dict[str, ChosenAxis] = {}
        for which, default, other in zip(("x", "y"), CUSTOM_DEFAULTS, ("y", "x")):
            axis = ChosenAxis(self.form, which, which, default, "of the custom map plane",
                              model=self.current_model,
                              taken=lambda o=other: ([self.custom[o].name] if o in self.custom
                                                     else [CUSTOM_DEFAULTS[1]]))
            add_row(setup, f"{which} axis", axis.choice)
            axis.picked.append(lambda _name: self._show_plane_rows())
            self.custom[which] = axis
        self._setup = setup

        box = QGroupBox("Ranges and resolution")
        box.setToolTip("Each swept parameter runs from min to max over the given number of "
                       "evenly spaced points; every other parameter comes from the Parameters tab.")
        grid = QGridLayout(box)
        # (ranges of a preset plane: the thesis's; the model's own bounds apply)
        self._range_rows = add_range_rows(grid, self.form,
                                          {name: r[2] for name, r in DEFAULT_RANGES.items()})
        self._custom_labels: dict[str, QLabel] = {}
        for row, (which, axis) in enumerate(self.custom.items(), start=4):
            label = QLabel()
            self._custom_labels[which] = label
            widgets = [label, axis.min, axis.max, axis.n]
            for col, w in enumerate(widgets):
                grid.addWidget(w, row, col)
            self._range_rows[which] = widgets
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
        self.live = LiveParameter("Move a parameter", self.current_model,
                                  self._live_candidates, self._live_base)
        self.live.moved.connect(self._on_live_move)
        self.session.parameterChanged.connect(lambda name, _v: self.live.follow(name))
        self.session.modelChanged.connect(lambda _m: self.live.refresh())
        self.inputs.addWidget(self.live)
        self.loop = LiveLoop(self._live_frame, self._live_rest, self)
        self.budget = FrameBudget()
        self._map_plot: Plot | None = None  #: the map drawn (a preview updates it in place)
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

        self.add_point_report()
        self.model_changed(self.model_field.value())

    @property
    def _image(self) -> Any:
        """The map's image (its pixels change, the artist stays, while a parameter moves)."""
        return None if self._map_plot is None else self._map_plot.image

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

    @property
    def model(self) -> GearModel:
        """The model the tab maps (its selector's)."""
        return self.current_model()

    @staticmethod
    def _plane_options(model: GearModel) -> list[tuple[str, str]]:
        presets = planes_of(model)
        return [(p.key, p.label) for p in presets] + [(CUSTOM, CUSTOM_LABEL)]

    @staticmethod
    def default_plane(model: GearModel) -> str:
        """V–e where the model has e and V, else the first preset it has, else custom."""
        presets = planes_of(model)
        return presets[0].key if presets else CUSTOM

    def model_changed(self, model: str) -> None:
        """Offer the planes and parameters ``model`` has; its bounds hold the ranges."""
        m = self.session.model_named(model)
        self.plane_field.set_options(self._plane_options(m), fallback=CUSTOM)
        for axis in self.custom.values():
            axis.set_model(m)
        if hasattr(self, "live"):
            self.live.refresh()
        set_range_model(self._range_rows, m)
        self._show_plane_rows()

    def _show_plane_rows(self) -> None:
        if hasattr(self, "live"):
            self.live.refresh()  # the axes are not offered to move
        shown = self._prefixes()
        for prefix, widgets in self._range_rows.items():
            for w in widgets:
                w.setVisible(prefix in shown)
        model = self.model
        for which, axis in self.custom.items():
            self._setup.setRowVisible(axis.choice, self.is_custom)
            if not model.uses(axis.name):
                continue  # mid-way through a change of model: set_model shows it again
            label = self._custom_labels[which]
            label.setText(f"{which}: {choice_label(axis.name, model)}")
            s = model.spec(axis.name)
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
        return grid_axis(name, tuple(fields), self.model)  # type: ignore[arg-type]

    def request(self, method: str) -> MapRequest:
        """Everything a map needs, checked; raises :class:`LageshInputError`."""
        model = self.model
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
        m = self.model
        axes = {self.plane.x, self.plane.y} if hasattr(self, "custom") else set()
        return [s.name for s in m.parameters if s.name not in axes]

    def _live_base(self, name: str) -> float:
        return self.session.values_for(self.model)[name]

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
        drawn, shown = self._map_plot, self.result
        same = (drawn is not None and shown is not None and drawn.ax in self.plot.figure.axes
                and (shown.x.name, shown.y.name) == (preview.x.name, preview.y.name)
                and shown.model.name == preview.model.name)
        first = not same or not (shown is not None and shown.extras.get("preview"))
        self.result, self.boundary, self.region = preview, None, None
        writer = (lambda path: iter_write_map_csv(path, preview, None))
        if not same:
            self._marker = None
            self._map_plot = self.plot.draw(
                lambda fig: draw_stability_map(fig.add_subplot(), preview, edges=True))
            if self.picked is not None and self.picked.model.name == preview.model.name and \
                    set(self.picked.values) == {preview.x.name, preview.y.name}:
                self._mark(self.picked.values[preview.x.name], self.picked.values[preview.y.name])
        # Over the exact map the first frame drops its curves; after that only the pixels
        # and the headline change (no new artist).
        artists = show_preview(self._map_plot, preview, self.live.name, first=first)
        if self._marker is not None:
            artists.append(self._marker)
        self.plot.redraw_live(artists, writer, relayout=first)
        self.summary.setText(
            f"<b>Preview while {self.live.moved_text() or 'a parameter'} moves:</b> stable "
            f"<b>{preview.stable_percent:.2f} %</b> of {preview.n_points:,} points"
            f"{coarse_text(stride)} "
            f"({preview_method_text(preview)}; the boundary as the grid sees it). The exact "
            "map and boundary follow when the slider comes to rest.")
        self.follow_point(preview)  # the point's verdict and critical values follow too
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

    def report(self, exc: BaseException) -> None:
        """As every tab, with the window's advice for a refused Routh–Hurwitz request."""
        super().report(gui_advice(exc))

    def compute_bistable(self) -> None:
        """Start the bistable region of the map shown (its model, plane and parameters)."""
        result, boundary = self.result, self.boundary
        if result is None:
            self.show_problem("draw a map first")
            return
        self.start(bistable_region, result, BISTABLE_LINES,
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
        self.forget_point(result)

        def paint(fig: Any) -> None:
            ax = fig.add_subplot()
            self._map_plot = draw_stability_map(ax, result, region)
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
            others = [f"{len(region.curves_of(kind))} {what} curve(s)"
                      for kind, what in (("period-doubling", "period-doubling"),
                                         ("torus", "torus (Neimark–Sacker)"))
                      if region.curves_of(kind)]
            if others:
                edge += (f" Continued from the lines' special points: {', '.join(others)} "
                         "of cycles (dashed, dotted).")
            if region.undetermined.any():
                edge += (f" {region.undetermined_percent:.2f} % of the points not determined "
                         "(no continuation crossed them).")
        self.summary.setText(
            f"<b>{result.model.title}, {METHOD_LABELS[result.method]} method:</b> "
            f"stable share <b>{result.stable_percent:.2f} %</b> of {result.n_points:,} grid points "
            f"({result.x.text()} × {result.y.text()}).{edge}"
        )
        self.feedback.note(f"map done: stable {result.stable_percent:.2f} %")
        self.resultShown.emit(result)

    # -- project file ---------------------------------------------------------
    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        """As every tab's, and the plane and the custom axes must be the model's."""
        checked = super().check_settings(doc, where, model)
        m = self.session.model_named(self.settings_model(checked, model))
        plane = checked.get("plane")
        if plane is not None and plane not in dict(self._plane_options(m)):
            raise ProjectFileError(
                f"{where}.plane: {plane!r}; allowed for the {m.name} model: "
                + ", ".join(repr(k) for k, _ in self._plane_options(m)))
        for axis in self.custom.values():
            axis.check_settings(checked, m, where)
        return checked

    def apply_settings(self, settings: dict[str, Any]) -> None:
        super().apply_settings(settings)
        self.live.forget()
        self._show_plane_rows()
