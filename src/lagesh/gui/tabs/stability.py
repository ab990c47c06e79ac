"""Stability tab: one operating point — its poles, verdict and time history."""

from __future__ import annotations

import math
from collections.abc import Generator, Mapping
from dataclasses import dataclass

from PySide6.QtWidgets import QLabel, QPushButton, QWidget

from lagesh.analysis.simulation import Simulation, check_run, simulate
from lagesh.analysis.stability import PointStability, point_stability
from lagesh.export import write_simulation_csv
from lagesh.gui.fields import NumberSpec
from lagesh.gui.tabs.base import AnalysisTab, OperatingPoint, TabContext
from lagesh.models import MODEL_TITLES, GearParameters
from lagesh.plotting import draw_time_history

PSI0_SPEC = NumberSpec("psi0", "initial yaw angle ψ0 (all other states start at 0)", "rad",
                       "a finite angle with |psi0| ≤ π/2", check=lambda v: check_run(v, 1.0))
T_END_SPEC = NumberSpec("run time", "simulated time span", "s", "0 < run time ≤ 600 s",
                        check=lambda v: check_run(0.1, v))
SIMULATION_KINDS = [("linear", "Linear model"), ("nonlinear", "Nonlinear model (saturating tyre)")]


@dataclass(frozen=True)
class StabilityRun:
    """The result of Run: the point's eigen-analysis and its time history."""

    stability: PointStability
    simulation: Simulation

    @property
    def verdict(self) -> str:
        """The figure caption, worded as the CLI's ``simulate --png``."""
        ps = self.stability
        shimmy = ("no oscillatory mode" if math.isnan(ps.shimmy_frequency)
                  else f"shimmy {ps.shimmy_frequency:.2f} Hz")
        return f"linear model {ps.verdict}, largest real part {ps.max_real:+.3g} 1/s, {shimmy}"


def stability_run(model: str, params: GearParameters, psi0: float, t_end: float,
                  nonlinear: bool) -> Generator[float, None, StabilityRun]:
    """Worker task: eigen-analysis, then the simulation (pure core calls)."""
    yield 0.0
    ps = point_stability(model, params)
    yield 0.05
    sim = simulate(model, params, psi0=psi0, t_end=t_end, nonlinear=nonlinear)
    return StabilityRun(ps, sim)


class StabilityTab(AnalysisTab):
    """Model, operating point, initial yaw angle, run time, linear or nonlinear; Run."""

    key = "stability"
    title = "Stability"
    placeholder = "Press “Run” to simulate the gear from its initial yaw angle."

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.last_run: StabilityRun | None = None
        setup = self.group("Model")
        self.model_field = self.add_model_field(setup)

        point = self.group("Operating point", OperatingPoint.TOOLTIP)
        self.point = OperatingPoint(self.form, self.session, point)

        run = self.group("Simulation")
        self.psi0_field = self.form.number("psi0", PSI0_SPEC, 0.1)
        run.addRow(self._label("ψ0 (rad)", PSI0_SPEC), self.psi0_field)
        self.t_end_field = self.form.number("t_end", T_END_SPEC, 1.0)
        run.addRow(self._label("run time (s)", T_END_SPEC), self.t_end_field)
        self.kind_field = self.form.choice(
            "simulation", SIMULATION_KINDS, default="linear",
            tooltip="Linear: the state matrices of DESIGN.md §2 (grows without bound when "
                    "unstable). Nonlinear: sin/cos kept and a saturating tyre (settles on a "
                    "limit cycle). No unit.")
        run.addRow(self._label("Equations", None, self.kind_field.toolTip()), self.kind_field)
        self.run_button = QPushButton("Run")
        self.run_button.setToolTip("Compute the poles and simulate ψ(t) from ψ0 (Ctrl+R)")
        self.run_button.setShortcut("Ctrl+R")
        self.run_button.clicked.connect(self.run)
        run.addRow(self.run_button)
        self.finish_inputs()

    @staticmethod
    def _label(text: str, spec: NumberSpec | None, tooltip: str = "") -> QLabel:
        label = QLabel(text)
        label.setToolTip(spec.tooltip if spec else tooltip)
        return label

    def set_point(self, model: str, values: Mapping[str, float]) -> None:
        """Take an operating point from elsewhere (e.g. a click on a stability map)."""
        self.model_field.set_value(model)
        self.point.set_values(values)
        self.form.changed.emit()
        where = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
        self.message.clear()
        self.summary.setText(f"Point taken from the map: {where}. Press Run.")

    def run(self) -> None:
        def inputs() -> tuple[str, GearParameters, float, float, bool]:
            model = self.model_field.value()
            v = self.form.values(["psi0", "t_end"])
            params = self.point.parameters(model)
            return model, params, v["psi0"], v["t_end"], self.kind_field.value() == "nonlinear"

        args = self.collect(inputs)
        if args is None:
            return
        kind = "nonlinear" if args[4] else "linear"
        self.start(stability_run, *args, label=f"{kind} simulation", on_done=self.show_run)

    def show_run(self, run: StabilityRun) -> None:
        self.last_run = run
        sim, ps = run.simulation, run.stability
        self.plot.draw(lambda fig: draw_time_history(fig, sim, run.verdict),
                       lambda path: write_simulation_csv(path, sim))
        colour = "#1b5e20" if ps.stable else "#b71c1c"
        verdict = "STABLE" if ps.stable else "UNSTABLE — shimmy"
        freq = ("no oscillatory mode" if math.isnan(ps.shimmy_frequency)
                else f"{ps.shimmy_frequency:.2f} Hz (damping ratio {100 * ps.damping_ratio:.2f} %)")
        extra = ""
        if sim.diverged:
            extra = f" The run stopped at t = {sim.t[-1]:.3g} s where the state exceeded 10⁶."
        self.summary.setText(
            f"<b>{MODEL_TITLES[ps.model]}:</b> <span style='color:{colour}'><b>{verdict}</b></span>"
            f" (linearised). Largest real part <b>{ps.max_real:+.4g} 1/s</b>; "
            f"shimmy frequency <b>{freq}</b>.{extra}"
        )
        self.feedback.note(f"simulation done: {ps.verdict}")
        self.resultShown.emit(run)
