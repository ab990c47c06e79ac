"""Bifurcation tab: nonlinear limit-cycle amplitude of ψ along a swept parameter.

Two ways, drawn together when they are of the same gear and range:

* **Run sweep** simulates the nonlinear (saturating-tyre) model at each sweep
  value until its ψ amplitude settles — a limit cycle — or decays, or the
  run gives up ("not settled", never reported as a cycle), in worker
  processes (:func:`lagesh.analysis.dynamics.limit_cycle.iter_bifurcation`;
  cancelling closes it, which cancels the points not yet started). It sees
  only stable cycles.
* **Continue branches** follows every cycle born at a Hopf point, stable or
  not (:func:`lagesh.analysis.dynamics.continuation.iter_continuation`):
  criticality, folds, period doublings, tori, and where a large disturbance
  starts a shimmy the linear model calls stable. A click on a continued
  cycle shows it over one period with its Floquet multipliers.

Drawn with :func:`lagesh.plotting.dynamics.draw_bifurcation` and
:func:`lagesh.plotting.continuation.draw_continuation`.
"""

from __future__ import annotations

import html
import math
from typing import Any

import numpy as np
from matplotlib.backend_bases import MouseEvent
from PySide6.QtWidgets import QWidget

from lagesh.analysis.dynamics.amplitude_map import (
    MAX_AMPLITUDE_MAP_POINTS,
    AmplitudeMap,
    check_amplitude_map_request,
)
from lagesh.analysis.dynamics.amplitude_track import iter_map
from lagesh.analysis.dynamics.continuation import (
    DEFAULT_SEARCH,
    Continuation,
    CyclePoint,
    iter_continuation,
)
from lagesh.analysis.dynamics.limit_cycle import MAX_SWEEP_POINTS, Bifurcation, iter_bifurcation
from lagesh.analysis.dynamics.map_seeds import MapLine, map_line
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.stability.boundary import map_boundary
from lagesh.analysis.stability.maps import stability_map
from lagesh.errors import LageshError, LageshInputError
from lagesh.export import write_amplitude_map_csv, write_bifurcation_csv, write_continuation_csv
from lagesh.gui.fields import FieldError, NumberSpec
from lagesh.gui.tabs.base import AnalysisTab, TabContext
from lagesh.gui.tabs.bifurcation_describing import DescribingOverlay
from lagesh.gui.tabs.bifurcation_results import (
    CycleDialog,
    bifurcation_summary,
    continuation_summary,
    same_gear,
)
from lagesh.gui.tabs.labels import add_row
from lagesh.gui.tabs.operating_point import SHIMMY_POINT, OperatingPoint
from lagesh.gui.tabs.rollout import RolloutView
from lagesh.gui.tabs.sweep_fields import ChosenAxis, RangeGrid
from lagesh.plotting.amplitude import draw_amplitude_map
from lagesh.plotting.continuation import draw_continuation, drawn_branches
from lagesh.plotting.dynamics import draw_bifurcation

DEFAULTS = SettleRule()
#: The CLI's default sweep (``lagesh bifurcation``): V = 1…200 m/s at 50 points.
DEFAULT_SWEEP: tuple[str, float, float, int] = ("V", 1.0, 200.0, 50)
MAX_WORKERS = 64
#: A click picks the continued cycle nearest to it within this many pixels.
PICK_PIXELS = 12


def _rule_check(field: str) -> Any:
    def check(value: float) -> None:
        SettleRule(**{field: value})  # raises LageshInputError with the allowed range

    return check


def _check_points(n: float) -> None:
    if not 2 <= n <= MAX_SWEEP_POINTS:
        raise LageshInputError(f"{int(n)} points; allowed: a whole number from 2 to "
                               f"{MAX_SWEEP_POINTS}")


#: The amplitude map's plane: the issue's 1dof e × V map (100 × 100 points).
DEFAULT_AMPLITUDE_X = (0.0, 0.3, 100)
DEFAULT_AMPLITUDE_Y = (1.0, 200.0, 100)
#: Points per axis of an amplitude map (the core caps the whole grid).
MAX_AMPLITUDE_AXIS = 500


def _check_amplitude_points(n: float) -> None:
    if not 2 <= n <= MAX_AMPLITUDE_AXIS:
        raise LageshInputError(f"{int(n)} points; allowed: a whole number from 2 to "
                               f"{MAX_AMPLITUDE_AXIS} (at most {MAX_AMPLITUDE_MAP_POINTS:,} "
                               "points in all)")


AMPLITUDE_POINTS_SPEC = NumberSpec(
    "amplitude map points", "grid points along this axis of the amplitude map", "",
    f"a whole number from 2 to {MAX_AMPLITUDE_AXIS}", check=_check_amplitude_points, integer=True)


def _check_workers(n: float) -> None:
    if not 1 <= n <= MAX_WORKERS:
        raise LageshInputError(f"{int(n)} processes; allowed: a whole number from 1 to "
                               f"{MAX_WORKERS}")


PSI0_SPEC = NumberSpec("psi0", "initial yaw angle of every run (all other states start at 0)",
                       "rad", "0 < |psi0| ≤ π/4", check=_rule_check("psi0"))
T_MAX_SPEC = NumberSpec("t_max", "longest simulated time per point before it counts as "
                        "not settled", "s", f"from 3 windows ({3 * DEFAULTS.window:g} s) and more "
                        f"than t_min ({DEFAULTS.t_min:g} s) up to 600 s",
                        check=_rule_check("t_max"))
TOLERANCE_SPEC = NumberSpec("tolerance", "relative change of the ψ amplitude per window (and "
                            "still to come) below which the motion counts as settled", "",
                            "0 < tolerance < 0.5", check=_rule_check("tolerance"))
WORKERS_SPEC = NumberSpec("processes", "worker processes that simulate points in parallel "
                          "(1: in the application's own process)", "",
                          f"a whole number from 1 to {MAX_WORKERS}", check=_check_workers,
                          integer=True)


class BifurcationTab(AnalysisTab):
    """Model, operating point, sweep parameter and range, settle options; Run → the diagram."""

    key = "bifurcation"
    title = "Bifurcation"
    placeholder = ("Press “Run sweep” to simulate the nonlinear gear at every sweep value and "
                   "plot its limit-cycle amplitude.")
    recompute_hint = "press Run sweep"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.result: Bifurcation | None = None
        self.continued: Continuation | None = None
        self.continued_note = ""  #: said of the continuation shown (an amplitude map not used)
        self.cycle_dialog: CycleDialog | None = None
        self.model_group()

        point = self.group("Operating point", OperatingPoint.TOOLTIP
                           + " The swept parameter's own value is not used.")
        # Opens on a gear that shimmies between about 88 and 121 m/s, so the default sweep
        # shows limit cycles, not only decays.
        self.point = OperatingPoint(self.form, self.session, point, self.current_model,
                                    defaults={"e": SHIMMY_POINT["e"]})

        sweep = self.group("Sweep")
        self.sweep = ChosenAxis(
            self.form, "sweep", "swept", DEFAULT_SWEEP[0], "of the sweep",
            model=self.current_model,
            tooltip="The swept parameter (speed V by default): any parameter of the model. "
                    "No unit.",
            start=DEFAULT_SWEEP[1:],
            n_spec=NumberSpec("sweep points", "number of simulated operating points", "",
                              f"a whole number from 2 to {MAX_SWEEP_POINTS}",
                              check=_check_points, integer=True))
        add_row(sweep, "Parameter", self.sweep.choice)
        self.ranges = RangeGrid("Sweep range", "The swept parameter runs from min to max over "
                                "the given number of evenly spaced points.", [self.sweep])
        self.inputs.addWidget(self.ranges)
        self.sweep.choice.currentIndexChanged.connect(lambda _i: self._mark_swept())

        plane = self.group("Amplitude map (a plane)",
                           "Amplitude map runs the nonlinear model at every point of this plane "
                           "until its motion settles (the same rule as the sweep), or tracks the "
                           "cycles along its rows by shooting and runs only the rest (Method), "
                           "and maps the limit-cycle amplitude; the operating point's values of "
                           "the two axes are not used.")
        model = self.current_model
        self.amp_x = ChosenAxis(self.form, "amp_x", "x", "e", "of the amplitude map",
                                model=model, start=DEFAULT_AMPLITUDE_X,
                                n_spec=AMPLITUDE_POINTS_SPEC, taken=lambda: ["V"])
        self.amp_y = ChosenAxis(self.form, "amp_y", "y", "V", "of the amplitude map",
                                model=model, start=DEFAULT_AMPLITUDE_Y,
                                n_spec=AMPLITUDE_POINTS_SPEC, taken=lambda: [self.amp_x.name])
        for axis in (self.amp_x, self.amp_y):
            add_row(plane, f"{axis.which} axis", axis.choice)
        self.amp_method = self.form.choice(
            "amp_method", [("simulate", "simulate every point"),
                           ("track", "track cycles, simulate the rest")], default="simulate",
            tooltip="simulate: every point is run from ψ0 until it settles. track: a cycle is "
            "found once a row and tracked along it by shooting (its Floquet multipliers decide); "
            "only the points tracking cannot decide (decay, folds, Hopf points, bistable points) "
            "are simulated — several times faster, the same verdicts but where a run would not "
            "settle by t_max. No unit.")
        add_row(plane, "Method", self.amp_method)
        self.amp_ranges = RangeGrid("Amplitude map ranges", "Each axis runs from min to max over "
                                    "the given number of evenly spaced points.",
                                    [self.amp_x, self.amp_y])
        self.inputs.addWidget(self.amp_ranges)

        settle = self.group("Settling", "When a run counts as settled, and how it starts. A run "
                            "that has not settled by t_max is reported as such, never as a cycle.")
        self.psi0_field = self.form.number("psi0", PSI0_SPEC, DEFAULTS.psi0)
        add_row(settle, "ψ0 (rad)", self.psi0_field, PSI0_SPEC.tooltip)
        self.t_max_field = self.form.number("t_max", T_MAX_SPEC, DEFAULTS.t_max)
        add_row(settle, "t_max (s)", self.t_max_field, T_MAX_SPEC.tooltip)
        self.tolerance_field = self.form.number("tolerance", TOLERANCE_SPEC, DEFAULTS.tolerance)
        add_row(settle, "tolerance", self.tolerance_field, TOLERANCE_SPEC.tooltip)
        self.workers_field = self.form.number("workers", WORKERS_SPEC, 2)
        add_row(settle, "processes", self.workers_field, WORKERS_SPEC.tooltip)

        run = self.pinned_group("Run")
        self.run_button = self.action_button(
            run, "Run sweep", "Simulate the nonlinear model at every sweep value until it "
            "settles, and plot the limit-cycle amplitude of ψ", self.run)
        self.continue_button = self.action_button(
            run, "Continue branches",
            "Follow every limit cycle born at a Hopf point over the sweep range, stable or "
            "not (shooting and pseudo-arclength continuation; the number of points and the "
            "settling options do not apply): criticality, folds, period doublings, tori, and "
            "where a large disturbance starts a shimmy that the linear model calls stable. "
            "Cycles not born at a Hopf point (an isola) are searched for by simulation, and "
            "seeded from the amplitude map shown when it is of this gear with the swept "
            "parameter as an axis",
            self.run_continuation)
        self.describing = DescribingOverlay(self, run)
        self.amplitude_button = self.action_button(
            run, "Amplitude map",
            "Run the nonlinear model at every point of the plane above until it settles — all "
            "points at once, on the processes (or the cluster, File ▸ Cluster…) — and map the "
            "limit-cycle amplitude of ψ; points that decay, do not settle or diverge are marked, "
            "never given an amplitude", self.run_amplitude_map)
        #: The landing roll (issue 20): its inputs, its "Roll out" button, its result.
        self.rollout = RolloutView(self, run)
        #: What the plot shows: "sweep" (Run sweep / Continue branches), "amplitude" or
        #: "rollout".
        self.view = "sweep"
        self.amplitude: AmplitudeMap | None = None
        self.finish_inputs()
        self.plot.canvas.mpl_connect("button_press_event", self._on_click)
        self.model_changed(self.model_field.value())

    def model_changed(self, model: str) -> None:
        m = self.session.model_named(model)
        self.point.set_model(m)
        self.sweep.set_model(m)
        if hasattr(self, "amp_x"):
            for axis in (self.amp_x, self.amp_y):
                axis.set_model(m)
            self.amp_ranges.refresh()
        self._mark_swept()

    def _mark_swept(self) -> None:
        """The swept parameter's operating-point field has no say: grey it out."""
        swept = self.sweep.name
        for name, f in self.point.fields.items():
            f.setEnabled(name != swept)

    # -- computing --------------------------------------------------------------
    def request(self) -> tuple[Any, ...]:
        """(model, params, sweep, rule, workers), checked; raises :class:`LageshInputError`."""
        model = self.current_model()
        sweep = self.sweep.axis(model)
        local = self.form.values([n for n in self.point.active_names(model) if n != sweep.name])
        params = self.session.parameters(model, exclude={sweep.name, *local}).replace(**local)
        v = self.form.values(["psi0", "t_max", "tolerance", "workers"])
        try:
            rule = SettleRule(psi0=v["psi0"], t_max=v["t_max"], tolerance=v["tolerance"])
        except LageshInputError as exc:  # each field is checked alone; this is their combination
            raise FieldError(str(exc), [self.t_max_field]) from None
        return model, params, sweep, rule, int(v["workers"])

    def swept_parameters(self) -> set[str]:
        if self.view == RolloutView.VIEW:
            return {"V"}
        if self.view == "amplitude":
            return {self.amp_x.name, self.amp_y.name}
        return {self.sweep.name}

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """As every tab's, with only the inputs of the view shown (the sweep's, or the
        amplitude map's plane)."""
        inputs = super().result_inputs()
        if self.view == RolloutView.VIEW:
            return self.rollout.result_inputs(inputs)
        drop = ("sweep_" if self.view == "amplitude" else "amp_", "roll_")
        return {k: v for k, v in inputs.items() if not k.startswith(drop)}

    # -- the amplitude map ---------------------------------------------------------------
    def amplitude_request(self) -> tuple[Any, ...]:
        """(model, params, x, y, rule, workers), checked; raises :class:`LageshInputError`."""
        model = self.current_model()
        x, y = self.amp_x.axis(model), self.amp_y.axis(model)
        try:
            if x.name == y.name:
                raise LageshInputError(f"x and y must be different parameters, both are {x.name}")
            check_amplitude_map_request(x, y)
        except LageshInputError as exc:
            raise FieldError(str(exc), [self.amp_y.choice, self.amp_x.n, self.amp_y.n]) from None
        names = {x.name, y.name}
        local = self.form.values([n for n in self.point.active_names(model) if n not in names])
        params = self.session.parameters(model, exclude={*names, *local}).replace(**local)
        _, _, _, rule, workers = self.request()
        return model, params, x, y, rule, workers

    def run_amplitude_map(self) -> None:
        args = self.collect(self.amplitude_request)
        if args is None:
            return
        x, y, workers = args[2], args[3], args[5]
        method = self.amp_method.value()
        self.view = "amplitude"
        self.start(iter_map, method, *args, self.session.scheduler,
                   label=f"amplitude map ({method}), {x.n} × {y.n} points on "
                         f"{self._where(workers)}",
                   on_done=self.show_amplitude_map)

    def show_amplitude_map(self, result: AmplitudeMap) -> None:
        self.amplitude = result
        self.view = "amplitude"
        linear = stability_map(result.model, result.model.defaults(**result.fixed),
                               result.x, result.y)
        boundary = map_boundary(linear)
        self.plot.draw(lambda fig: draw_amplitude_map(fig.add_subplot(), result, boundary),
                       lambda path: write_amplitude_map_csv(path, result))
        counts = ", ".join(f"{n:,} {k}" for k, n in result.counts().items() if n)
        rng = result.amplitude_range()
        amp = ("no limit cycle" if rng is None else
               f"limit-cycle amplitude {rng[0]:.4g}–{rng[1]:.4g} rad "
               f"({math.degrees(rng[0]):.2f}–{math.degrees(rng[1]):.2f}°)")
        self.summary.setText(
            f"<b>{result.model.title}, nonlinear tyre</b>, {result.x.text()} × "
            f"{result.y.text()} from ψ0 = {result.rule.psi0:g} rad: {counts}; <b>{amp}</b>. "
            f"Computed in {result.seconds:.1f} s{_method_words(result)}. Points that did not "
            "settle by t_max are "
            "marked, never given an amplitude; the line is the linear model's exact "
            "stability boundary.")
        self.feedback.note(f"amplitude map done: {counts}")
        self.resultShown.emit(result)

    def _where(self, workers: int) -> str:
        """Where the points of a run go, for its label: the Dask cluster of File ▸ Cluster…,
        else ``workers`` local processes."""
        scheduler = self.session.scheduler
        return (f"the Dask cluster {scheduler}" if scheduler else
                f"{workers} process{'es' if workers > 1 else ''}")

    def run(self) -> None:
        args = self.collect(self.request)
        if args is None:
            return
        self.view = "sweep"
        sweep, workers = args[2], args[4]
        self.start(iter_bifurcation, *args, self.session.scheduler,
                   label=f"bifurcation sweep, {sweep.n} points on {self._where(workers)}",
                   on_done=self.show_bifurcation)

    def show_bifurcation(self, result: Bifurcation) -> None:
        self.result = result
        self.view = "sweep"
        if self.continued is not None and not same_gear(result, self.continued):
            self.continued = None  # of another gear or range: no longer shown
        self._redraw()
        counts = ", ".join(f"{n} {k}" for k, n in result.counts().items() if n)
        self.feedback.note(f"bifurcation done: {counts}")
        self.resultShown.emit(result)

    def run_continuation(self) -> None:
        args = self.collect(self.continuation_request)
        if args is None:
            return
        model, params, name, lo, hi = args
        line, note = self.map_seeds(model, params, name, lo, hi)
        self.view = "sweep"
        self.start(iter_continuation, model, params, name, lo, hi, None, DEFAULT_SEARCH, line,
                   label=f"continuation of the cycles along {name} {lo:g}…{hi:g}",
                   on_done=lambda result: self.show_continuation(result, note))

    def continuation_request(self) -> tuple[Any, ...]:
        """(model, params, name, lo, hi), checked; raises :class:`LageshInputError`."""
        model, params, sweep, _rule, _workers = self.request()
        return model, params, sweep.name, sweep.lo, sweep.hi

    def map_seeds(self, model: Any, params: Any, name: str, lo: float, hi: float,
                  ) -> tuple[MapLine | None, str]:
        """The amplitude map's line to seed the continuation from, if the tab has a map that
        fits (same gear and fixed values, the swept parameter one of its axes); else None and,
        if there is a map, why it does not fit."""
        if self.amplitude is None:
            return None, ""
        try:
            return map_line(self.amplitude.as_dict(), model, params, name, lo, hi), ""
        except LageshInputError as exc:
            return None, f"the amplitude map was not used to seed it ({exc})"

    def show_continuation(self, result: Continuation, note: str = "") -> None:
        self.continued = result
        self.continued_note = note
        self.view = "sweep"
        if self.result is not None and not same_gear(self.result, result):
            self.result = None
        self._redraw()
        n = sum(len(b.points) for b in drawn_branches(result))
        self.feedback.note(f"continuation done: {len(result.hopf)} Hopf point(s), {n} cycles")
        self.resultShown.emit(result)

    def _redraw(self) -> None:
        sweep, cont = self.result, self.continued

        def paint(fig: Any) -> None:
            ax = fig.add_subplot()
            if sweep is not None:
                draw_bifurcation(ax, sweep)
            if cont is not None:
                draw_continuation(ax, cont, over_simulation=sweep is not None)
            self.describing.draw(ax)

        def data(path: str) -> None:
            if cont is not None:
                write_continuation_csv(path, cont)
            elif sweep is not None:
                write_bifurcation_csv(path, sweep)

        self.plot.draw(paint, data)
        text = []
        if sweep is not None:
            text.append(bifurcation_summary(sweep))
        if cont is not None:
            text.append(continuation_summary(cont))
            if self.continued_note:
                text.append(html.escape(self.continued_note))
        if self.describing.summary():
            text.append(self.describing.summary())
        self.summary.setText("<br>".join(text))

    # -- a click on a continued cycle ---------------------------------------------------
    def pick_cycle(self, x_pixels: float, y_pixels: float) -> CyclePoint | None:
        """The continued cycle drawn nearest to the point (in pixels), within
        :data:`PICK_PIXELS`, or None."""
        cont = self.continued
        axes = [a for a in self.plot.figure.axes if a.get_xlabel()]
        if cont is None or not axes:
            return None
        ax = axes[0]
        best, best_d = None, float(PICK_PIXELS)
        for b in drawn_branches(cont):
            xy = ax.transData.transform([(c.value, c.amplitude) for c in b.points])
            d = np.hypot(xy[:, 0] - x_pixels, xy[:, 1] - y_pixels)
            k = int(np.argmin(d))
            if d[k] <= best_d:
                best, best_d = b.points[k], float(d[k])
        return best

    def _on_click(self, event: MouseEvent) -> None:
        if event.inaxes is None or event.button != 1 or self.plot.toolbar.mode or \
                self.view != "sweep":  # (an amplitude map has no cycles to pick)
            return
        cycle = self.pick_cycle(event.x, event.y)
        if cycle is not None:
            self.show_cycle(cycle)

    def show_cycle(self, cycle: CyclePoint) -> None:
        """Open (or update) the window showing ``cycle`` over one period."""
        cont = self.continued
        assert cont is not None
        try:
            orbit = cont.orbit(cycle)  # one period: milliseconds
        except LageshError as exc:
            self.report(exc)
            return
        if self.cycle_dialog is None:
            self.cycle_dialog = CycleDialog(self)
        self.cycle_dialog.show_orbit(orbit, cont.name, cont.model.spec(cont.name).unit)

    def shutdown(self, msecs: int = 10000) -> bool:
        done = [super().shutdown(msecs)]
        if self.cycle_dialog is not None:
            done.append(self.cycle_dialog.plot.shutdown(msecs))
        return all(done)

    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        checked = super().check_settings(doc, where, model)
        self.sweep.check_settings(
            checked, self.session.model_named(self.settings_model(checked, model)), where)
        return checked

    def apply_settings(self, settings: Any) -> None:
        super().apply_settings(settings)
        self._mark_swept()


def _method_words(result: AmplitudeMap) -> str:
    """", by tracking: N points tracked, M simulated" for a tracked map ("" for a simulated)."""
    if result.method != "track":
        return ""
    notes = result.notes or {}
    return (f", by tracking cycles: {notes.get('tracked', 0):,} points tracked, "
            f"{notes.get('simulated', 0):,} simulated")
