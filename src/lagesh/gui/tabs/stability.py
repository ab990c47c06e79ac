"""Stability tab: one operating point — its poles, verdict, critical speeds and time history.

Run computes, off the GUI thread: the linearised verdict, the critical
speeds of the gear at this point (every stability change as V runs over a
user-set range, located exactly: :func:`lagesh.analysis.stability.critical.critical_values`),
the time history, and — for the nonlinear equations — what the motion
settles to (:func:`lagesh.analysis.dynamics.limit_cycle.iter_limit_cycle`: a limit
cycle with its amplitude and frequency, decay to rest, or "not settled").
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from PySide6.QtWidgets import QHBoxLayout, QPushButton, QWidget

from lagesh.analysis.dynamics.limit_cycle import LimitCycle, iter_limit_cycle
from lagesh.analysis.dynamics.simulation import Simulation, check_run, simulate
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import Work, forward, one_step
from lagesh.analysis.progress import run as run_to_end
from lagesh.analysis.stability.critical import (
    CriticalValues,
    critical_values,
    describe_unstable_intervals,
)
from lagesh.analysis.stability.mode_tracks import ModeSweep, describe_structure, mode_tracks
from lagesh.analysis.stability.verdict import PointStability, point_stability
from lagesh.analysis.sweep import check_sweep_range
from lagesh.errors import LageshError, LageshInputError
from lagesh.export import write_modes_csv, write_simulation_csv
from lagesh.gui.fields import FieldError, NumberField, NumberSpec
from lagesh.gui.live import LiveLoop, LiveParameter, PointBinding
from lagesh.gui.tabs.base import AnalysisTab, TabContext
from lagesh.gui.tabs.labels import add_row
from lagesh.gui.tabs.operating_point import OperatingPoint
from lagesh.gui.tabs.sweep_fields import ChosenAxis, RangeGrid
from lagesh.models import SPECS, GearModel, GearParameters
from lagesh.plotting.dynamics import draw_time_history, update_time_history
from lagesh.plotting.modes import draw_mode_sweep, redraw_mode_sweep
from lagesh.plotting.plot import Plot

PSI0_SPEC = NumberSpec("psi0", "initial yaw angle ψ0 (all other states start at 0)", "rad",
                       "a finite angle with |psi0| ≤ π/2", check=lambda v: check_run(v, 1.0))
T_END_SPEC = NumberSpec("run time", "simulated time span", "s", "0 < run time ≤ 600 s",
                        check=lambda v: check_run(0.1, v))
SIMULATION_KINDS = [("linear", "Linear model"), ("nonlinear", "Nonlinear model (saturating tyre)")]
#: Speeds searched for stability changes (DESIGN.md §3's standard range).
CRITICAL_SPEEDS = (1.0, 200.0)
#: The Modes view's sweep: V over DESIGN.md §3's standard range, finely enough to follow
#: every mode.
MODES_SWEEP = (1.0, 200.0, 400)
MAX_MODES_POINTS = 20000
MODES_POINTS_SPEC = NumberSpec(
    "modes points", "number of swept values the modes are computed at", "",
    f"a whole number from 2 to {MAX_MODES_POINTS}",
    check=lambda v: _check_points(v, MAX_MODES_POINTS), integer=True)
#: Inputs of the time history that the Modes view does not use.
RUN_ONLY_KEYS = ("psi0", "t_end", "simulation", "critical_V_min", "critical_V_max")


#: Where the motion of a nonlinear run is judged; its start ψ0 must be in this range.
LIMIT_CYCLE_PSI0 = math.pi / 4


def _check_points(value: float, most: int) -> None:
    if not (value == int(value) and 2 <= value <= most):
        raise LageshInputError(f"points must be a whole number from 2 to {most}, got {value:g}")


def _speed_spec(end: str) -> NumberSpec:
    word = "lowest" if end == "min" else "highest"
    return NumberSpec(f"V {end} (critical speeds)",
                      f"{word} speed searched for stability changes at this point",
                      SPECS["V"].unit, "a finite speed > 0",
                      check=lambda v: SPECS["V"].check(v))


@dataclass(frozen=True)
class StabilityRun:
    """The result of Run: the point's eigen-analysis, critical speeds and time history."""

    stability: PointStability
    simulation: Simulation
    critical: CriticalValues | None = None  #: stability changes as V sweeps the set range
    limit_cycle: LimitCycle | None = None  #: nonlinear runs: what the motion settles to
    limit_cycle_note: str = ""  #: why no limit-cycle check was made, if none was

    @property
    def verdict(self) -> str:
        """The figure caption, worded as the CLI's ``simulate --png``."""
        ps = self.stability
        shimmy = ("no oscillating yaw mode" if ps.shimmy is None
                  else f"yaw mode {ps.shimmy.frequency_hz:.2f} Hz")
        return f"linearised {ps.verdict}, largest real part {ps.max_real:+.3g} 1/s, {shimmy}"


#: How the summary words what a nonlinear run settles to (rich text; filled by
#: :meth:`LimitCycle.describe`).
LIMIT_CYCLE_WORDING = {
    "limit cycle": "settles on a <b>limit cycle</b>: ψ amplitude <b>{amplitude} rad "
                   "({degrees}°)</b> at <b>{frequency} Hz</b> (settled after {t_run} s)",
    "decayed": "<b>decayed</b> to rest (checked over {t_run} s)",
    "diverged": "<b>diverged</b>: |ψ| passed π/2 at about {t_run} s",
    "not settled": "<b>not settled</b> after {t_run} s — the ψ amplitude is still changing "
                   "(last {last} rad, {last_degrees}°); no limit cycle is claimed",
}


def limit_cycle_text(cycle: LimitCycle) -> str:
    """What a nonlinear run settles to, with the amplitude in rad and degrees."""
    return cycle.describe(LIMIT_CYCLE_WORDING)


def stability_run(model: GearModel, params: GearParameters, psi0: float, t_end: float,
                  nonlinear: bool, v_lo: float = CRITICAL_SPEEDS[0],
                  v_hi: float = CRITICAL_SPEEDS[1]) -> Work[StabilityRun]:
    """Worker task: eigen-analysis and critical speeds, the simulation, and (nonlinear) the
    limit cycle — pure core calls, yielding progress between them."""
    yield 0.0
    ps = point_stability(model, params)
    critical = (critical_values(model, params, "V", v_lo, v_hi) if model.uses("V")
                else None)  # (a model without a speed has no critical speeds)
    yield 0.05
    sim = simulate(model, params, psi0=psi0, t_end=t_end, nonlinear=nonlinear)
    if not nonlinear:
        return StabilityRun(ps, sim, critical)
    if not 0 < abs(psi0) <= LIMIT_CYCLE_PSI0:
        return StabilityRun(ps, sim, critical, None,
                            "no limit-cycle check: it needs a start 0 < |ψ0| ≤ π/4 rad")
    yield 0.3
    # What the motion settles to is judged on a check run of its own from the same start
    # (up to SettleRule.t_max), usually longer than the run shown: the text says so.
    cycle = yield from forward(iter_limit_cycle(model, params, SettleRule(psi0=psi0)), 0.3, 1.0)
    return StabilityRun(ps, sim, critical, cycle)


def _ylabel_places(panels: Sequence[Axes]) -> list[tuple[bool, tuple[float, float]]]:
    """Where each panel's y label is: (pinned in axes coordinates, position). Unpinned, its
    x is in display pixels, where the last draw put it."""
    return [(ax.yaxis.label.get_transform() is ax.transAxes,
             tuple(ax.yaxis.label.get_position())) for ax in panels]


def _restore_ylabel_places(panels: Sequence[Axes],
                           places: list[tuple[bool, tuple[float, float]]]) -> None:
    """Put each y label back where :func:`_ylabel_places` found it: clearing a panel for a
    live frame moves its label to x = 0 pixels, off the figure, where a frozen layout
    would keep it."""
    for ax, (pinned, (x, y)) in zip(panels, places):
        if pinned:
            ax.yaxis.set_label_coords(x, y)
        else:
            ax.yaxis.label.set_x(x)


class StabilityTab(AnalysisTab):
    """Model, operating point, initial yaw angle, run time, linear or nonlinear; Run."""

    key = "stability"
    title = "Stability"
    placeholder = "Press “Run” to simulate the gear from its initial yaw angle."
    recompute_hint = "press Run"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.last_run: StabilityRun | None = None
        self.model_group()

        point = self.group("Operating point", OperatingPoint.TOOLTIP)
        self.point = OperatingPoint(self.form, self.session, point, self.current_model)

        run = self.group("Simulation")
        self.psi0_field = self.form.number("psi0", PSI0_SPEC, 0.1)
        add_row(run, "ψ0 (rad)", self.psi0_field, PSI0_SPEC.tooltip)
        self.t_end_field = self.form.number("t_end", T_END_SPEC, 1.0)
        add_row(run, "run time (s)", self.t_end_field, T_END_SPEC.tooltip)
        self.kind_field = self.form.choice(
            "simulation", SIMULATION_KINDS, default="linear",
            tooltip="Linear: the state matrices of DESIGN.md §2 (grows without bound when "
                    "unstable). Nonlinear: sin/cos kept and a saturating tyre (settles on a "
                    "limit cycle). No unit.")
        add_row(run, "Equations", self.kind_field)
        self.run_button = QPushButton("Run")
        self.run_button.setToolTip("Compute the poles and simulate ψ(t) from ψ0 (Ctrl+R)")
        self.run_button.setShortcut("Ctrl+R")
        self.run_button.clicked.connect(self.run)
        self.modes_button = QPushButton("Modes")
        self.modes_button.setToolTip(
            "Every mode's damping ratio and frequency against the parameter chosen under "
            "“Modes against a parameter”, and the root locus coloured by it (Ctrl+Shift+M)")
        self.modes_button.setShortcut("Ctrl+Shift+M")
        self.modes_button.clicked.connect(self.map_modes)
        buttons = QHBoxLayout()
        buttons.addWidget(self.run_button)
        buttons.addWidget(self.modes_button)
        self.pinned_group("Run").addRow(buttons)

        crit = self.group("Critical speeds",
                          "Run also finds every speed in this range where the gear at this point "
                          "starts or stops shimmying (exact, from the characteristic polynomial).")
        self.v_lo_field = self.form.number("critical_V_min", _speed_spec("min"), CRITICAL_SPEEDS[0])
        add_row(crit, "V from (m/s)", self.v_lo_field, self.v_lo_field.spec.tooltip)
        self.v_hi_field = self.form.number("critical_V_max", _speed_spec("max"), CRITICAL_SPEEDS[1])
        add_row(crit, "V to (m/s)", self.v_hi_field, self.v_hi_field.spec.tooltip)
        self._critical_box = crit.parentWidget()

        modes = self.group("Modes against a parameter",
                           "Modes shows every mode of the gear at this point as the chosen "
                           "parameter sweeps its range: damping ratio and frequency, tracked "
                           "from value to value, and the root locus. The operating point's own "
                           "value of the swept parameter is not used.")
        self.modes_axis = ChosenAxis(
            self.form, "modes", "swept", "V", "of the Modes view", model=self.current_model,
            start=MODES_SWEEP, n_spec=MODES_POINTS_SPEC)
        add_row(modes, "Parameter", self.modes_axis.choice)
        self.modes_ranges = RangeGrid("Modes range", "The swept parameter runs from min to max "
                                      "over the given number of evenly spaced values.",
                                      [self.modes_axis])
        modes.addRow(self.modes_ranges)
        self.modes_axis.choice.currentIndexChanged.connect(lambda _i: self._view_changed())

        # A parameter moved continuously: a linear run follows it (exact, each frame); a
        # nonlinear run is recomputed when the slider comes to rest.
        self.binding = PointBinding(self.point, self.session, self.current_model)
        self.live = LiveParameter("Move a parameter", self.current_model,
                                  self._live_candidates, self.binding.base)
        self.live.setToolTip(self.live.toolTip() + " A linear run and the Modes view follow "
                             "while you drag; a nonlinear run is recomputed when you let go.")
        self.live.moved.connect(self._on_live_move)
        self.session.parameterChanged.connect(lambda name, _v: self.live.follow(name))
        self.session.modelChanged.connect(lambda _m: self.live.refresh())
        self.form.changed.connect(self.binding.follow_fields)
        self.inputs.addWidget(self.live)
        self.loop = LiveLoop(self._live_frame, self._live_rest, self)
        self.binding.live, self.binding.loop = self.live, self.loop
        self._history: Plot | None = None  #: the time history, while shown
        self.modes: ModeSweep | None = None
        self._mode_panels: Plot | None = None  #: the Modes view's panels, while shown
        #: What the plot shows: "history" (Run) or "modes" (Modes).
        self.view = "history"
        #: Seconds each live frame took (newest last).
        self.frame_times: list[float] = []
        self.finish_inputs()
        self.model_changed(self.model_field.value())

    def model_changed(self, model: str) -> None:
        m = self.session.model_named(model)
        self.point.set_model(m)
        self._critical_box.setVisible(m.uses("V"))
        if hasattr(self, "modes_axis"):
            self.modes_axis.set_model(m)
            self.modes_ranges.refresh()
        if hasattr(self, "live"):
            self.live.refresh()

    def _view_changed(self) -> None:
        if hasattr(self, "live"):
            self.live.refresh()  # the Modes view's swept parameter is not offered to move

    def _live_candidates(self) -> list[str]:
        names = [s.name for s in self.current_model().parameters]
        if getattr(self, "view", "history") == "modes" and hasattr(self, "modes_axis"):
            names = [n for n in names if n != self.modes_axis.name]
        return names

    def swept_parameters(self) -> set[str]:
        return {self.modes_axis.name} if self.view == "modes" else set()

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """As every tab's, with a value moved here instead of the Parameters tab's, and only
        the inputs of the view shown (the run's for a time history, the sweep's for Modes)."""
        inputs = {**super().result_inputs(), **self.binding.described()}
        if self.view == "modes":
            unused = {*RUN_ONLY_KEYS, f"parameter {self.modes_axis.name}",
                      self.modes_axis.name}
        else:
            unused = {k for k in inputs if k.startswith("modes_")}
        return {k: v for k, v in inputs.items() if k not in unused}

    # -- moving a parameter ---------------------------------------------------------
    def parameters(self, model: GearModel) -> GearParameters:
        """This tab's operating point: the Parameters tab's values, this tab's fields, and a
        value moved on the slider."""
        return self.point.parameters(model).replace(**self.binding.others())

    def _on_live_move(self, _name: str, value: float, phase: str) -> None:
        if self.runner.busy:
            self.runner.cancel()  # a run of an older value must not land after this
        self.loop.move(value, phase)

    def _live_frame(self, _value: float) -> None:
        """A linear run of the moved value, drawn in place; a nonlinear one waits for rest."""
        t0 = time.perf_counter()
        self.binding.write_fields()  # the operating point's own fields hold its moved values
        if self.view == "modes":
            req = self.collect(self.modes_request)
            if req is not None:
                try:
                    self.show_modes(mode_tracks(*req), live=True)
                except LageshError as exc:
                    self.report(exc)
                    return
                self.frame_times.append(time.perf_counter() - t0)
            return
        args = self.collect(self.run_inputs)
        if args is None:
            return
        if args[4]:  # nonlinear: integrating takes longer than a frame
            self.summary.setText(f"<b>{self.live.moved_text()}:</b> the nonlinear run is "
                                 "recomputed when the slider comes to rest.")
            return
        try:
            result = run_to_end(stability_run(*args))
        except LageshError as exc:
            self.report(exc)
            return
        self.show_run(result, live=True)
        self.frame_times.append(time.perf_counter() - t0)

    def _live_rest(self, _value: float) -> None:
        """At rest: a nonlinear run is computed now (a linear frame is already exact); the
        modes are drawn again as a result of their own, laid out afresh and no longer
        "moving"."""
        if self.view == "modes":
            self.map_modes()
        elif self.kind_field.value() == "nonlinear":
            self.run()

    # -- Modes -------------------------------------------------------------------------
    def modes_request(self) -> tuple[GearModel, GearParameters, str, Any]:
        """(model, parameters, swept name, values) of the Modes view, checked."""
        model = self.current_model()
        axis = self.modes_axis.axis(model)
        local = {k: v for k, v in self.point.values().items() if k != axis.name}
        moved = {k: v for k, v in self.live.overrides().items()
                 if k not in self.point.active_names(model) and k != axis.name}
        params = self.session.parameters(model, exclude={axis.name, *local, *moved})
        return model, params.replace(**local, **moved), axis.name, axis.values

    def map_modes(self) -> None:
        """Every mode against the chosen parameter (off the GUI thread: the exact crossing
        search can take a second on a large model)."""
        req = self.collect(self.modes_request)
        if req is None:
            return
        self.view = "modes"
        self.live.refresh()
        self.start(one_step, mode_tracks, *req, label=f"modes against {req[2]}",
                   on_done=self.show_modes)

    def show_modes(self, result: ModeSweep, live: bool = False) -> None:
        """Draw ``result``; ``live``: a frame while a parameter moves (the panels are drawn
        again in place, the layout kept, when they show the same sweep)."""
        shown, panels = self.modes, self._mode_panels
        self.modes = result
        self.view = "modes"
        self._history = None
        writer = (lambda path: write_modes_csv(path, result))
        if live and shown is not None and panels is not None and \
                all(ax in self.plot.figure.axes for ax in panels.axes) and \
                (shown.model.name, shown.name) == (result.model.name, result.name) and \
                np.array_equal(shown.values, result.values):
            labels = _ylabel_places(panels.axes)
            # (clearing the panels resets their y labels)
            self._mode_panels = redraw_mode_sweep(panels, result)
            _restore_ylabel_places(panels.axes, labels)
            self.plot.redraw_now(writer)
        else:
            self._mode_panels = self.plot.draw(lambda fig: draw_mode_sweep(fig, result), writer)
        sentence = describe_unstable_intervals(result.critical)
        ambiguous = ""
        if len(result.ambiguous):
            ambiguous = (f" <b>{len(result.ambiguous)} step(s) where two modes come too close "
                         "to tell apart</b> (listed in the CSV/CLI output).")
        moved = self.live.moved_text()
        self.summary.setText(
            (f"<b>{moved}</b> (moving): " if live and moved else "")
            + f"<b>{result.model.title}</b>, {result.name} from {result.values[0]:g} to "
            f"{result.values[-1]:g} {result.unit}: {describe_structure(result)}. "
            f"<b>Stability:</b> {sentence}{ambiguous}")
        if live:
            self.result_drawn()
        else:
            self.feedback.note(f"modes drawn: {len(result.tracks)} modes")
        self.resultShown.emit(result)

    def set_point(self, model: str, values: Mapping[str, float]) -> None:
        """Take an operating point of the model named ``model`` from elsewhere (e.g. a click
        on a stability map)."""
        self.model_field.set_value(model)
        self.point.set_values(values, digits=6)  # a grid point: six significant digits
        self.form.changed.emit()
        where = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
        self._set_message("")
        self.summary.setText(f"Point taken from the map: {where}. Press Run.")

    def speed_range(self) -> tuple[float, float]:
        """The critical-speed search range; marks both fields if it is not a range."""
        v = self.form.values(["critical_V_min", "critical_V_max"])
        lo, hi = v["critical_V_min"], v["critical_V_max"]
        model = self.current_model()
        if not model.uses("V"):
            return lo, hi  # not searched
        try:
            check_sweep_range("V", lo, hi, model)
        except LageshInputError as exc:
            for f in (self.v_lo_field, self.v_hi_field):
                f.set_error(str(exc))
            fields: list[NumberField] = [self.v_lo_field, self.v_hi_field]
            raise FieldError(str(exc), fields) from None
        return lo, hi

    def run_inputs(self) -> tuple[GearModel, GearParameters, float, float, bool, float, float]:
        """The arguments of :func:`stability_run`, checked (marks the fields on a problem)."""
        model = self.current_model()
        v = self.form.values(["psi0", "t_end"])
        params = self.parameters(model)
        lo, hi = self.speed_range()
        return (model, params, v["psi0"], v["t_end"], self.kind_field.value() == "nonlinear",
                lo, hi)

    def run(self) -> None:
        args = self.collect(self.run_inputs)
        if args is None:
            return
        self.view = "history"
        self.live.refresh()
        kind = "nonlinear" if args[4] else "linear"
        self.start(stability_run, *args, label=f"{kind} simulation", on_done=self.show_run)

    def show_run(self, run: StabilityRun, live: bool = False) -> None:
        """Draw ``run``; ``live``: a frame while a parameter moves (the curves are updated in
        place when the figure already holds a time history of the same states)."""
        self.last_run = run
        self.view = "history"
        self._mode_panels = None
        sim, ps = run.simulation, run.stability
        moved = ", ".join(f"{k} = {v:.6g} {sim.model.spec(k).unit}".rstrip()
                          for k, v in self.live.overrides().items())
        writer = (lambda path: write_simulation_csv(path, sim))
        history = self._history
        if live and history is not None and \
                all(ax in self.plot.figure.axes for ax in history.axes) \
                and update_time_history(history, sim, run.verdict, moved):
            self.plot.redraw_now(writer)
        else:
            self._history = self.plot.draw(
                lambda fig: draw_time_history(fig, sim, run.verdict, moved), writer)
        if live:
            self.result_drawn()
        colour = "#1b5e20" if ps.stable else "#b71c1c"
        verdict = "STABLE" if ps.stable else "UNSTABLE — shimmy"
        freq = ps.describe_modes()
        extra = ""
        if sim.diverged:
            extra = f" The run stopped at t = {sim.t[-1]:.3g} s where the state exceeded 10⁶."
        lines = [(
            f"<b>{ps.model.title}:</b> <span style='color:{colour}'><b>{verdict}</b></span>"
            f" (linearised). Largest real part <b>{ps.max_real:+.4g} 1/s</b>; "
            f"<b>{freq}</b>.{extra}"
        )]
        if run.critical is not None:
            lines.append(f"<b>Critical speeds at this point:</b> "
                         f"{describe_unstable_intervals(run.critical)}")
        if run.limit_cycle is not None:
            rule = run.limit_cycle.rule
            lines.append(f"<b>Nonlinear tyre</b> — a check run from the same ψ0 = {rule.psi0:g} "
                         f"rad, up to {rule.t_max:g} s long (beyond the {sim.t[-1]:g} s shown): "
                         f"the motion {limit_cycle_text(run.limit_cycle)}.")
        elif run.limit_cycle_note:
            lines.append(f"<b>Nonlinear tyre:</b> {run.limit_cycle_note}.")
        self.summary.setText("<br>".join(lines))
        self.feedback.note(f"simulation done: {ps.verdict}")
        self.resultShown.emit(run)
