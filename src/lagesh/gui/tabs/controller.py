"""1-DOF and 2-DOF Controller tabs: design a shimmy controller and look at it.

A tab designs the selected controller type (see :mod:`controller_types`) at
its operating point and simulates the same start without and with it, on
the linear or nonlinear plant, through an actuator with an optional moment
and rate limit. The views — Start, Roots, Moment — are entries of
:data:`CONTROLLER_VIEWS`, each a button drawing the shared result with a
:mod:`lagesh.plotting` function; a new view is a new entry. Beside them,
**Compare** runs the three types at the same point and tabulates their
figures of merit, and **Envelope** (:mod:`controller_envelope`) maps where
the gain designed here keeps the gear stable.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QStackedWidget,
    QTableWidget,
    QTableWidgetItem,
    QWidget,
)

from lagesh.analysis.axes import every_nth
from lagesh.analysis.control.designs import (
    ControlledResponse,
    controlled_response,
    uncontrollable_modes,
)
from lagesh.analysis.control.envelope import EnvelopeMap, iter_envelope_map
from lagesh.analysis.control.merit import (
    ControllerComparison,
    FiguresOfMerit,
    compare_controllers,
    figures_of_merit,
)
from lagesh.analysis.control.settings import MARKET_MOMENT, ControllerSettings
from lagesh.analysis.dynamics.simulation import Actuator
from lagesh.analysis.progress import run
from lagesh.analysis.stability.verdict import marginal_band
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.export import iter_write_envelope_csv, iter_write_table
from lagesh.gui.fields import CheckField, FieldError, NumberField, NumberSpec
from lagesh.gui.live import FrameBudget, LiveLoop, LiveParameter, PointBinding, coarse_text
from lagesh.gui.tabs.base import SHIMMY_POINT, AnalysisTab, OperatingPoint, TabContext
from lagesh.gui.tabs.controller_envelope import (
    SCHEDULED,
    EnvelopeInputs,
    envelope_summary,
    envelope_task,
)
from lagesh.gui.tabs.controller_types import (
    CONTROLLER_BY_KEY,
    CONTROLLER_TYPES,
    ControllerEditor,
    DesignRefused,
    design,
    design_gains_text,
    poles_text,
    require_yaw,
)
from lagesh.gui.tabs.stability import PSI0_SPEC, SIMULATION_KINDS, T_END_SPEC
from lagesh.gui.tabs.stable_region import planes_of
from lagesh.gui.tabs.tables import fit_columns, keep_columns_fitted
from lagesh.gui.worker import one_step
from lagesh.models import MODEL_TITLES, GearParameters, get_model, state_matrices
from lagesh.plotting.control import (
    draw_actuator_moment,
    draw_comparison_moments,
    draw_comparison_responses,
    draw_controlled_response,
    draw_envelope,
    draw_moment,
    draw_poles,
    merit_rows,
    show_envelope_preview,
)

Columns = tuple[list[str], list[NDArray[Any]]]

MOMENT_LIMIT_SPEC = NumberSpec(
    "moment limit", "largest actuator moment |M| the simulation delivers (saturation)", "Nm",
    "a finite value > 0", check=lambda v: Actuator(moment_limit=v))
RATE_LIMIT_SPEC = NumberSpec(
    "rate limit", "largest actuator slew rate |dM/dt| (adds a first-order actuator, "
    "τ = 0.2 ms)", "Nm/s", "a finite value > 0", check=lambda v: Actuator(rate_limit=v))
DEFAULT_RATE_LIMIT = 5e5  # Nm/s: binds on the ≈ 56 Hz shimmy mode at a few kNm


def _pad(values: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``values`` extended with NaN to length ``n`` (an open loop that diverged stops early)."""
    out = np.full(n, np.nan)
    out[: min(n, values.size)] = values[:n]
    return out


def _start_columns(resp: ControlledResponse) -> Columns:
    cl, ol = resp.closed_loop, resp.open_loop
    n = cl.t.size
    return (["t", "psi_without_controller", "psi_with_controller", "M"],
            [cl.t, _pad(ol.state("psi"), n), _pad(cl.state("psi"), n), _pad(resp.moment, n)])


def _roots_columns(resp: ControlledResponse) -> Columns:
    d = resp.design
    poles = np.concatenate([d.open_loop_poles, d.closed_loop_poles])
    closed = np.r_[np.zeros(d.open_loop_poles.size, int), np.ones(d.closed_loop_poles.size, int)]
    return ["closed_loop", "re", "im"], [closed, poles.real, poles.imag]


def _moment_columns(resp: ControlledResponse) -> Columns:
    return ["t", "M_commanded", "M"], [resp.closed_loop.t, resp.commanded_moment, resp.moment]


def _draw_moment(fig: Figure, resp: ControlledResponse) -> None:
    ax = fig.add_subplot()
    if resp.actuator.limited:
        draw_actuator_moment(ax, resp)  # commanded vs delivered, the limits, reached or not
    else:
        draw_moment(ax, resp, MARKET_MOMENT)  # the market's actuator for reference


@dataclass(frozen=True)
class ControllerView:
    """One button of a controller tab: how it draws the result and exports its data."""

    key: str
    button: str
    tooltip: str
    draw: Callable[[Figure, ControlledResponse], None]
    columns: Callable[[ControlledResponse], Columns]


CONTROLLER_VIEWS: tuple[ControllerView, ...] = (
    ControllerView("start", "Start", "ψ(t) from ψ0 without and with the controller, on one plot",
                   lambda fig, r: draw_controlled_response(fig.add_subplot(), r), _start_columns),
    ControllerView("roots", "Roots", "Open-loop (×) and closed-loop (○) poles on the complex plane",
                   lambda fig, r: draw_poles(fig.add_subplot(), r.design), _roots_columns),
    ControllerView("moment", "Moment",
                   "Actuator moment M(t) with its peak marked: delivered and commanded with the "
                   f"limits when the actuator is limited, else against the ±{MARKET_MOMENT:.0f} Nm "
                   "that actuators on the market deliver",
                   _draw_moment, _moment_columns),
)
VIEW_BY_KEY = {v.key: v for v in CONTROLLER_VIEWS}


@dataclass(frozen=True)
class RunSettings:
    """How every design of the tab is simulated: start, run time, plant and actuator."""

    psi0: float  #: rad
    t_end: float  #: s
    nonlinear: bool
    moment_limit: float | None  #: Nm, None: unlimited
    rate_limit: float | None  #: Nm/s, None: unlimited


@dataclass(frozen=True)
class ControllerRequest:
    """Everything one design-and-simulate needs (equal requests share one result)."""

    controller: ControllerSettings
    model: str
    params: GearParameters
    run: RunSettings


@dataclass(frozen=True)
class DesignRun:
    """A design's response and its figures of merit."""

    response: ControlledResponse
    merit: FiguresOfMerit


def design_and_respond(req: ControllerRequest) -> DesignRun:
    """Worker task body: design the controller, run the open and closed loop, rate it."""
    r = req.run
    resp = controlled_response(design(req.model, req.params, req.controller), psi0=r.psi0,
                               t_end=r.t_end, nonlinear=r.nonlinear, moment_limit=r.moment_limit,
                               rate_limit=r.rate_limit)
    return DesignRun(resp, figures_of_merit(resp))


@dataclass(frozen=True)
class CompareRequest:
    model: str
    params: GearParameters
    controllers: tuple[ControllerSettings, ...]  #: one per type, from its editor
    run: RunSettings


@dataclass(frozen=True)
class CompareRun:
    """A comparison, and the types left out of it (kind, why)."""

    comparison: ControllerComparison
    left_out: tuple[tuple[str, str], ...]


def placement_refusal(model: str, params: GearParameters) -> str | None:
    """Why pole placement cannot help on ``model`` at ``params`` (an unstable mode the
    actuator moment cannot move), or None if it can. A stable mode it cannot move (dst7's
    fore-aft bending) simply stays where it is."""
    A, B = state_matrices(model, get_model(model).bind(params))
    stuck = uncontrollable_modes(A, B)
    stuck = stuck[stuck.real >= -marginal_band(np.linalg.eigvals(A))]
    if not stuck.size:
        return None
    return ("the actuator moment cannot move the unstable mode(s) at " + poles_text(stuck)
            + " 1/s, so no pole set can stabilise this plant")


def compare_task(req: CompareRequest) -> Generator[float, None, CompareRun]:
    """Worker task: every type designed (a refusal names its editor), then compared.

    A type that cannot act on this plant whatever its inputs (pole placement with a mode
    the actuator cannot move) is left out, with the reason, instead of stopping the rest.
    """
    yield 0.0
    left_out: list[tuple[str, str]] = []
    controllers = []
    for i, s in enumerate(req.controllers):
        why = placement_refusal(req.model, req.params) if s.kind == "place" else None
        if why is not None:
            left_out.append((s.kind, why))
        else:
            design(req.model, req.params, s)
            controllers.append(s)
        yield 0.1 * (i + 1) / len(req.controllers)
    r = req.run
    cmp = compare_controllers(req.model, req.params, tuple(controllers), psi0=r.psi0,
                              t_end=r.t_end, nonlinear=r.nonlinear, moment_limit=r.moment_limit,
                              rate_limit=r.rate_limit)
    return CompareRun(cmp, tuple(left_out))


def _compare_columns(cmp: ControllerComparison) -> Columns:
    ol = cmp.open_loop
    n = cmp.responses[0].closed_loop.t.size
    header = ["t", "psi_without_controller"]
    cols: list[NDArray[Any]] = [cmp.responses[0].closed_loop.t, _pad(ol.state("psi"), n)]
    for resp in cmp.responses:
        header += [f"psi_{resp.design.kind}", f"M_{resp.design.kind}"]
        cols += [_pad(resp.closed_loop.state("psi"), n), _pad(resp.moment, n)]
    return header, cols


def _draw_comparison(fig: Figure, cmp: ControllerComparison) -> None:
    top, bottom = fig.subplots(2, 1, sharex=True)
    draw_comparison_responses(top, cmp)
    draw_comparison_moments(bottom, cmp)
    top.set_xlabel("")


def _seconds(v: float) -> str:
    return "not within the run" if not np.isfinite(v) else f"{v:.3f} s"


def merit_text(m: FiguresOfMerit) -> str:
    """Figures of merit of one design, for the summary."""
    zeta = ("no oscillating yaw mode" if not np.isfinite(m.damping_ratio) else
            f"yaw (shimmy) mode {m.shimmy_frequency:.1f} Hz with damping ratio {m.damping_ratio:.3f}")
    if m.least_damped_mode and m.least_damped_mode != "yaw":
        zeta += (f" (least damped: {m.least_damped_mode} mode, ζ = {m.least_damped_ratio:.3f} at "
                 f"{m.least_damped_frequency:.1f} Hz)")
    text = (f"settling time (2 % of ψ0) <b>{_seconds(m.settling_time)}</b>; {zeta}; peak moment "
            f"<b>{m.peak_moment:.0f} Nm</b> at {1000 * m.peak_time:.1f} ms")
    if m.moment_limit is not None:
        text += (f"; moment limit ±{m.moment_limit:.0f} Nm "
                 + ("<b>reached</b>" if m.limit_reached else "not reached"))
    if m.rate_limit is not None:
        text += (f"; rate limit {m.rate_limit:.3g} Nm/s "
                 + ("<b>reached</b>" if m.rate_limit_reached else "not reached"))
    colour = "#1b5e20" if m.converged else "#b71c1c"
    verdict = "converges" if m.converged else "does NOT converge"
    return text + f"; the response <span style='color:{colour}'><b>{verdict}</b></span>"


CONTROLLER_MODEL_NOTE = "Designs for the model chosen here — the tab's name is the thesis's."
CONTROLLER_MODEL_TOOLTIP = (
    "The plant the controller is designed for: any model with an actuator input (its model "
    "file's [model] input), bundled or opened with File ▸ Open Model…. The tab's name is the "
    "thesis's, whose model it starts on. No unit.")


class ControllerTab(AnalysisTab):
    """Model, controller type and inputs, operating point, run and actuator; the views,
    Compare, Envelope."""

    #: The model the tab starts on (the thesis's model of its name).
    default_model: ClassVar[str]
    placeholder = "Press “Start”, “Roots”, “Moment”, “Compare” or “Envelope”."
    recompute_hint = "press the view's button (Start, Roots, Moment, Compare or Envelope)"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.response: ControlledResponse | None = None
        self.merit: FiguresOfMerit | None = None
        self.comparison: ControllerComparison | None = None
        self.envelope: EnvelopeMap | None = None
        self.view: ControllerView | None = None
        self._cached: tuple[ControllerRequest, DesignRun] | None = None

        plant = self.group("Model")
        self.model_field = self.add_model_field(plant, offered=self.controllable_models,
                                                default=self.default_model,
                                                tooltip=CONTROLLER_MODEL_TOOLTIP)
        self.model_note = QLabel(CONTROLLER_MODEL_NOTE)
        self.model_note.setWordWrap(True)
        self.model_note.setToolTip(CONTROLLER_MODEL_TOOLTIP)
        plant.addRow(self.model_note)

        box = self.group("Controller")
        self.type_field = self.form.choice(
            "controller", [(c.key, c.label) for c in CONTROLLER_TYPES], default=CONTROLLER_TYPES[0].key,
            tooltip="Controller type. " + " ".join(f"{c.label}: {c.description}"
                                                   for c in CONTROLLER_TYPES) + " No unit.")
        type_label = QLabel("Type")
        type_label.setToolTip(self.type_field.toolTip())
        box.addRow(type_label, self.type_field)
        self.editors: dict[str, ControllerEditor] = {}
        self.editor_stack = QStackedWidget()
        for c in CONTROLLER_TYPES:
            editor = c.editor(self.form.subform(c.key), self.default_model)
            editor.bind(self.parameters, self.collect)
            self.editors[c.key] = editor
            self.editor_stack.addWidget(editor)
        box.addRow(self.editor_stack)
        self.type_field.currentIndexChanged.connect(self._show_editor)
        self._show_editor()

        point = self.group("Operating point", OperatingPoint.TOOLTIP)
        # Opens where the thesis's controller has work to do: a gear that shimmies.
        self.point = OperatingPoint(self.form, self.session, point, self.model_field.value,
                                    defaults=SHIMMY_POINT)

        run = self.group("Initial state and run time")
        self.psi0_field = self.form.number("psi0", PSI0_SPEC, 0.1)
        run.addRow(self._label("ψ0 (rad)", PSI0_SPEC.tooltip), self.psi0_field)
        self.t_end_field = self.form.number("t_end", T_END_SPEC, 1.0)
        run.addRow(self._label("run time (s)", T_END_SPEC.tooltip), self.t_end_field)

        act = self.group("Actuator and plant",
                         "What the simulation asks of the actuator and which equations it runs; "
                         "the design itself is always linear.")
        self.limit_moment_box = CheckField(
            "limit |M| to (Nm)", True,
            f"Saturate the delivered actuator moment at ±the value (default "
            f"{MARKET_MOMENT:.0f} Nm, what actuators on the market deliver). Unchecked: no limit.")
        self.form.add("limit_moment", self.limit_moment_box, True)
        self.moment_limit_field = self.form.number("moment_limit", MOMENT_LIMIT_SPEC, MARKET_MOMENT)
        act.addRow(self.limit_moment_box, self.moment_limit_field)
        self.limit_rate_box = CheckField(
            "limit dM/dt to (Nm/s)", False,
            "Limit the actuator's slew rate (a first-order actuator, τ = 0.2 ms, whose rate is "
            "clipped). Unchecked: no rate limit.")
        self.form.add("limit_rate", self.limit_rate_box, False)
        self.rate_limit_field = self.form.number("rate_limit", RATE_LIMIT_SPEC, DEFAULT_RATE_LIMIT)
        act.addRow(self.limit_rate_box, self.rate_limit_field)
        self.plant_field = self.form.choice(
            "plant", SIMULATION_KINDS, default="linear",
            tooltip="Plant the design is simulated against. Linear: the state matrices. Nonlinear: "
                    "sin/cos kept and a saturating tyre. The controller is designed on the "
                    "linear model either way. No unit.")
        act.addRow(self._label("Plant", self.plant_field.toolTip()), self.plant_field)
        for check_box, field in ((self.limit_moment_box, self.moment_limit_field),
                                 (self.limit_rate_box, self.rate_limit_field)):
            check_box.toggled.connect(field.setEnabled)
            field.setEnabled(check_box.value())

        views = self.pinned_group("Show")  # always in view, however long the inputs above
        self.view_buttons: dict[str, QPushButton] = {}
        row = QHBoxLayout()
        for v in CONTROLLER_VIEWS:
            b = QPushButton(v.button)
            b.setToolTip(v.tooltip)
            b.clicked.connect(lambda _checked=False, key=v.key: self.show_view(key))
            row.addWidget(b)
            self.view_buttons[v.key] = b
        views.addRow(row)
        self.compare_button = QPushButton("Compare")
        self.compare_button.setToolTip(
            "LQR, pole placement and PID (each with its inputs above) at this point, from the "
            "same start through the same actuator: responses, moments and figures of merit")
        self.compare_button.clicked.connect(self.compare)

        env = self.group("Envelope of the gain",
                         "Design at this tab's operating point, hold the gain fixed and map "
                         "closed-loop stability over a plane, overlaid on the open-loop region.")
        self.envelope_inputs = EnvelopeInputs(self.form.subform("envelope"), env)
        self.envelope_button = self.envelope_inputs.button
        self.envelope_button.clicked.connect(self.map_envelope)
        second = QHBoxLayout()
        second.addWidget(self.compare_button)
        second.addWidget(self.envelope_button)
        views.addRow(second)
        # A parameter moved continuously re-maps the envelope while it moves (a preview: the
        # gain re-designed at the moved point, held over the plane), exactly when it rests.
        self.binding = PointBinding(self.point, self.session, self.model_field.value)
        self.live = LiveParameter("Move a parameter (Envelope)", self.model_field.value,
                                  self._live_candidates, self.binding.base)
        self.live.setToolTip(self.live.toolTip() + " Moving it shows the Envelope view: the "
                             "gain is designed again at the moved operating point and held "
                             "fixed over the plane, as pressing Envelope would.")
        self.live.moved.connect(self._on_live_move)
        self.session.parameterChanged.connect(lambda name, _v: self.live.follow(name))
        self.session.modelChanged.connect(lambda _m: self.live.refresh())
        self.form.changed.connect(self.binding.follow_fields)
        env.addRow(self.live)
        self.envelope_inputs.plane_field.currentIndexChanged.connect(
            lambda _i: self.live.refresh())
        self.loop = LiveLoop(self._live_frame, lambda _v: self.map_envelope(), self)
        self.binding.live, self.binding.loop = self.live, self.loop
        self.budget = FrameBudget()
        self._env_image: Any = None
        self.finish_inputs()

        self.gain_label = QLabel("Gain K: press a button to design the controller.")
        self.gain_label.setWordWrap(True)
        self.below_plot.insertWidget(1, self.gain_label)
        self.merit_table = QTableWidget()
        self.merit_table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.merit_table.verticalHeader().setVisible(False)
        keep_columns_fitted(self.merit_table)  # (no column cut at the right edge)
        self.merit_table.setToolTip("Figures of merit of the compared controllers")
        # One line per controller, whatever the model's mode names: a long cell is elided
        # and shown in full in its tooltip (the plot keeps its room at 1024 × 640).
        self.merit_table.setWordWrap(False)
        self.merit_table.hide()
        self.below_plot.insertWidget(2, self.merit_table)
        self.model_changed(self.model)

    @property
    def model(self) -> str:
        """The model the tab designs for (its selector's)."""
        return self.model_field.value()

    def controllable_models(self) -> list[str]:
        """The session's models with an actuator input."""
        return [m for m in self.session.models() if get_model(m).input is not None]

    def model_changed(self, model: str) -> None:
        for editor in self.editors.values():
            editor.set_model(model)
        self.point.set_model(model)
        self.envelope_inputs.set_model(model)
        if hasattr(self, "live"):
            self.live.refresh()
        self._cached = None
        self._show_editor()

    @staticmethod
    def _label(text: str, tooltip: str) -> QLabel:
        label = QLabel(text)
        label.setToolTip(tooltip)
        return label

    def reveal(self, widget: QWidget) -> None:
        """Scroll the input column so ``widget`` is in view."""
        self._scroll.ensureWidgetVisible(widget)

    @property
    def editor(self) -> ControllerEditor:
        return self.editors[self.type_field.value()]

    def _show_editor(self) -> None:
        # Only the shown editor takes space: a short one leaves no gap below it.
        for editor in self.editors.values():
            policy = (QSizePolicy.Policy.Preferred if editor is self.editor
                      else QSizePolicy.Policy.Ignored)
            editor.setSizePolicy(policy, policy)
        self.editor_stack.setCurrentWidget(self.editor)
        self.editor_stack.updateGeometry()

    def set_point(self, model: str, values: Mapping[str, float]) -> None:
        """Take an operating point from elsewhere (a click on a stability map of ``model``)."""
        self.model_field.set_value(model)
        self.point.set_values(values, digits=6)  # a grid point: six significant digits
        self.form.changed.emit()
        where = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
        self.summary.setText(f"Point taken from the map: {where}. Press Start, Roots or Moment.")

    # -- inputs -----------------------------------------------------------------
    def run_settings(self) -> RunSettings:
        v = self.form.values(["psi0", "t_end"])
        moment = self.form.value("moment_limit") if self.limit_moment_box.value() else None
        rate = self.form.value("rate_limit") if self.limit_rate_box.value() else None
        return RunSettings(v["psi0"], v["t_end"], self.plant_field.value() == "nonlinear",
                           moment, rate)

    def _settings_of(self, kind: str) -> ControllerSettings:
        """One editor's settings; on a problem that editor is shown with its field marked."""
        try:
            return self.editors[kind].controller_settings()
        except LageshInputError:
            self.type_field.set_value(kind)
            raise

    def request(self) -> ControllerRequest:
        require_yaw(self.model)
        controller = self._settings_of(self.type_field.value())
        params = self.parameters()
        return ControllerRequest(controller, self.model, params, self.run_settings())

    # -- Start, Roots, Moment ------------------------------------------------------
    def show_view(self, key: str) -> None:
        """Design (if the inputs changed) and draw the view ``key`` ("start", "roots", "moment")."""
        view = VIEW_BY_KEY[key]
        req = self.collect(self.request)
        if req is None:
            return
        if self._cached is not None and self._cached[0] == req:
            self._draw(view, self._cached[1])
            self.result_drawn()  # the same inputs as the cached design's
            return
        ctype = CONTROLLER_BY_KEY[req.controller.kind]
        self.start(one_step, design_and_respond, req, label=f"{ctype.label} design and simulation",
                   on_done=lambda run: self._on_response(req, view, run))

    def _on_response(self, req: ControllerRequest, view: ControllerView, run: DesignRun) -> None:
        self._cached = (req, run)
        self._draw(view, run)

    def _draw(self, view: ControllerView, run: DesignRun) -> None:
        resp = run.response
        self.response, self.merit, self.view = resp, run.merit, view
        header, columns = view.columns(resp)
        self.plot.draw(lambda fig: view.draw(fig, resp),
                       lambda path: iter_write_table(path, header, columns))
        self.merit_table.hide()
        d = resp.design
        if d.kind == "pid":
            self.gain_label.setText(f"<b>PID gains</b> (M = −(kp·ψ + ki·∫ψ dt + kd·ψ̇_f)) — "
                                    f"{design_gains_text(d)}")
        else:
            self.gain_label.setText(f"<b>Gain K</b> (M = −K·x) — {design_gains_text(d)}")
        ol = "stable" if d.open_loop_stable else "unstable"
        cl_colour = "#1b5e20" if d.closed_loop_stable else "#b71c1c"
        cl = "stable" if d.closed_loop_stable else "UNSTABLE"
        within = "within" if resp.peak_moment <= MARKET_MOMENT else "ABOVE"
        plant = "nonlinear" if resp.closed_loop.nonlinear else "linear"
        self.summary.setText(
            f"<b>{MODEL_TITLES[d.model]}, {d.label}:</b> open loop {ol} "
            f"(largest real part {d.open_loop_poles.real.max():+.4g} 1/s), closed loop "
            f"<span style='color:{cl_colour}'><b>{cl}</b></span> "
            f"(largest real part {d.closed_loop_poles.real.max():+.4g} 1/s). "
            f"{plant.capitalize()} run: {merit_text(run.merit)}. The peak is {within} the "
            f"{MARKET_MOMENT:.0f} Nm that actuators on the market deliver."
            + (f" Poles placed at {poles_text(d.closed_loop_poles)} 1/s." if d.kind == "place" else "")
        )
        self.feedback.note(f"{self.title}: {view.button} drawn")
        self.resultShown.emit(resp)

    # -- Compare ---------------------------------------------------------------------
    def compare_request(self) -> CompareRequest:
        require_yaw(self.model)  # (which PID needs too)
        controllers = tuple(self._settings_of(c.key) for c in CONTROLLER_TYPES)
        return CompareRequest(self.model, self.parameters(), controllers,
                              self.run_settings())

    def compare(self) -> None:
        """Design every type at this point and compare them (responses, moments, table)."""
        req = self.collect(self.compare_request)
        if req is None:
            return
        self.start(compare_task, req, label="controller comparison",
                   on_done=lambda run: self.show_comparison(run.comparison, run.left_out))

    def show_comparison(self, cmp: ControllerComparison,
                        left_out: tuple[tuple[str, str], ...] = ()) -> None:
        self.comparison = cmp
        header, columns = _compare_columns(cmp)
        self.plot.draw(lambda fig: _draw_comparison(fig, cmp),
                       lambda path: iter_write_table(path, header, columns))
        heads, rows = merit_rows(cmp)
        t = self.merit_table
        t.clear()
        t.setColumnCount(len(heads))
        t.setRowCount(len(rows))
        t.setHorizontalHeaderLabels(heads)
        for i, row in enumerate(rows):
            for j, text in enumerate(row):
                item = QTableWidgetItem(text)
                item.setToolTip(f"{heads[j]}: {text}")
                t.setItem(i, j, item)
        t.show()
        t.resizeRowsToContents()
        fit_columns(t)
        height = t.horizontalHeader().sizeHint().height() + t.verticalHeader().length()
        t.setFixedHeight(height + 2 * t.frameWidth())
        self.gain_label.setText(
            "<b>Gains</b> — " + "; ".join(
                f"{r.design.label}: {design_gains_text(r.design)}" for r in cmp.responses))
        best = min(cmp.merits, key=lambda m: (not m.converged, m.peak_moment))
        self.summary.setText(
            f"<b>{MODEL_TITLES[cmp.model]}, controllers compared</b> at this point, same start and "
            f"actuator: " + "; ".join(
                f"{m.label} settles in {_seconds(m.settling_time)}, peak {m.peak_moment:.0f} Nm"
                + ("" if m.converged else " (does NOT converge)") for m in cmp.merits)
            + f". Smallest peak moment among those that converge: <b>{best.label}</b>."
            + "".join(f" <b>{CONTROLLER_BY_KEY[k].label} is left out:</b> {why}." for k, why in left_out)
        )
        self.feedback.note(f"{self.title}: comparison drawn")
        self.resultShown.emit(cmp)

    # -- Envelope ----------------------------------------------------------------------
    def envelope_request(self) -> Any:
        inputs = self.envelope_inputs
        kind = "lqr" if inputs.scheduled else self.type_field.value()
        settings = self._settings_of(kind)
        params = self.parameters()
        return inputs.request(self.model, params, settings)

    # -- moving a parameter (the Envelope view) ------------------------------------------
    def _live_candidates(self) -> list[str]:
        m = get_model(self.model)
        if not hasattr(self, "envelope_inputs") or not planes_of(m.name):
            return []
        p = self.envelope_inputs.plane
        return [s.name for s in m.parameters if s.name not in (p.x, p.y)]

    def parameters(self) -> GearParameters:
        """The plant at this tab's operating point: the Parameters tab's values, this tab's
        fields, and a value moved on the slider."""
        moved = self.binding.others() if hasattr(self, "live") else {}
        return self.point.parameters(self.model).replace(**moved)

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """As every tab's, with a value moved here instead of the Parameters tab's."""
        return {**super().result_inputs(), **self.binding.described()}

    def _on_live_move(self, _name: str, value: float, phase: str) -> None:
        if self.runner.busy:
            self.runner.cancel()  # an envelope of an older value must not land after this
        self.loop.move(value, phase)

    def _live_frame(self, _value: float) -> None:
        """Re-map the envelope for the moved value within a frame's budget."""
        self.binding.write_fields()  # the operating point's own fields hold its moved values
        req = self.collect(self.envelope_request)
        if req is None:
            return
        if req.kind == SCHEDULED:
            self.summary.setText("A gain-scheduled envelope solves a Riccati equation per "
                                 "point: it is mapped when the slider comes to rest.")
            return
        stride = self.budget.stride(req.x.n * req.y.n)
        x, y = every_nth(req.x, stride), every_nth(req.y, stride)
        try:
            result = self.budget.timed(x.n * y.n, lambda: run(iter_envelope_map(
                req.model, req.params, x, y, req.settings, "routh", preview=True)))
        except LageshInputError as exc:  # (a design refused at the moved point, too)
            self.report(exc)
            return
        assert isinstance(result, EnvelopeMap)
        image, shown = self._env_image, self.envelope
        same = (image is not None and shown is not None and image.axes in self.plot.figure.axes
                and (shown.x.name, shown.y.name, shown.model) ==
                (result.x.name, result.y.name, result.model) and shown.base == result.base)
        first = not same or not (shown is not None and shown.extras.get("preview"))
        self.envelope = result
        writer = (lambda path: iter_write_envelope_csv(path, result))
        if not same:
            self._env_image = self.plot.draw(lambda fig: draw_envelope(fig.add_subplot(), result))
            self.merit_table.hide()
        artists = show_envelope_preview(self._env_image, result, self.live.name, first=first)
        self.plot.redraw_live(artists, writer, relayout=first)
        d = result.design
        if d is not None:
            self.gain_label.setText(f"<b>Gains</b> ({d.label}, fixed; designed at the moved "
                                    f"point) — {design_gains_text(d)}")
        self.summary.setText(
            f"<b>Preview while {self.live.moved_text() or 'a parameter'} moves:</b> closed "
            f"loop stable <b>{result.stable_percent:.2f} %</b>, open loop "
            f"{result.open_loop_stable_percent:.2f} % of {result.n_points:,} points"
            f"{coarse_text(stride)}. "
            "The exact envelope follows when the slider comes to rest.")
        self.result_drawn()

    def map_envelope(self) -> None:
        """Map closed-loop stability over the plane with the gain designed here (off the GUI thread)."""
        req = self.collect(self.envelope_request)
        if req is None:
            return
        what = ("gain-scheduled LQR" if req.kind == SCHEDULED
                else f"fixed {CONTROLLER_BY_KEY[req.kind].label}")
        self.start(envelope_task, req, label=f"{what} envelope, {req.x.n * req.y.n:,} points",
                   on_done=self.show_envelope)

    def show_envelope(self, result: EnvelopeMap) -> None:
        self.envelope = result
        self._env_image = self.plot.draw(lambda fig: draw_envelope(fig.add_subplot(), result),
                                         lambda path: iter_write_envelope_csv(path, result))
        self.merit_table.hide()
        d = result.design
        if d is None:
            self.gain_label.setText("<b>Gain K</b>: re-designed at every grid point.")
        else:
            self.gain_label.setText(f"<b>Gains</b> ({d.label}, fixed) — {design_gains_text(d)}")
        self.summary.setText(envelope_summary(result))
        self.feedback.note(f"{self.title}: envelope drawn, closed loop stable "
                           f"{result.stable_percent:.2f} %")
        self.resultShown.emit(result)

    # -- reporting and settings -------------------------------------------------------
    def report(self, exc: BaseException) -> None:
        """As every tab, and a refused design marks the inputs it came from."""
        if isinstance(exc, DesignRefused):
            fields: list[NumberField] = self.editors[exc.kind].refused_fields()
            for f in fields:
                f.set_error(str(exc))
            if fields:
                self.type_field.set_value(exc.kind)
                exc = FieldError(str(exc), fields)
        super().report(exc)

    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        """As every tab's; the editors' and the envelope's inputs are checked for the model
        the settings choose (the tab's default model if they name none)."""
        if not isinstance(doc, Mapping):
            raise ProjectFileError(f"{where} must be an object, got {type(doc).__name__}")
        editors = {c.key for c in CONTROLLER_TYPES}
        checked = self.form.check_settings(
            {k: v for k, v in doc.items() if k not in editors | {"envelope"}}, where)
        m = self.settings_model(checked, model)
        for key in editors & set(doc):
            checked[key] = self.editors[key].check_settings(doc[key], f"{where}.{key}", m)
        if "envelope" in doc:
            checked["envelope"] = self.envelope_inputs.check_settings(
                doc["envelope"], f"{where}.envelope", m)
        return checked

    def apply_settings(self, settings: Mapping[str, Any]) -> None:
        super().apply_settings(settings)
        self._show_editor()
        self.envelope_inputs.refresh()
        self.live.forget()
        # CheckField.set_value emits toggled only on a change; enable from the value itself
        self.moment_limit_field.setEnabled(self.limit_moment_box.value())
        self.rate_limit_field.setEnabled(self.limit_rate_box.value())


class OneDofControllerTab(ControllerTab):
    key = "controller_1dof"
    title = "1-DOF Controller"
    default_model = "1dof"


class TwoDofControllerTab(ControllerTab):
    key = "controller_2dof"
    title = "2-DOF Controller"
    default_model = "2dof"
