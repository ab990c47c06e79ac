"""1-DOF and 2-DOF Controller tabs: design a shimmy controller and look at it.

A tab designs the selected controller type (see :mod:`controller_types`) at
its operating point and simulates the same start without and with it, on
the linear or nonlinear plant, through an actuator with an optional moment
and rate limit. The views — Start, Roots, Moment — are entries of
:data:`~lagesh.gui.tabs.controller_views.CONTROLLER_VIEWS`, each a button
drawing the shared result. Beside them, **Compare** runs the three types at
the same point (:func:`lagesh.app.compare.compare`, as ``lagesh compare``
does) and tabulates their figures of merit, and **Envelope**
(:mod:`controller_envelope`) maps where the gain designed here keeps the gear
stable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QStackedWidget,
    QTableWidget,
    QWidget,
)

from lagesh.analysis.control.controller_design import DesignRefused
from lagesh.analysis.control.designs import design_controller
from lagesh.analysis.control.envelope import EnvelopeMap
from lagesh.analysis.control.merit import ControllerComparison, FiguresOfMerit, figures_of_merit
from lagesh.analysis.control.response import ControlledResponse, controlled_response
from lagesh.analysis.control.settings import MARKET_MOMENT, ControllerSettings
from lagesh.analysis.dynamics.simulation import Actuator
from lagesh.analysis.progress import one_step
from lagesh.app import compare as app_compare
from lagesh.app.compare import RunSettings
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.export import iter_write_table
from lagesh.gui.fields import CheckField, FieldError, NumberField, NumberSpec
from lagesh.gui.live import FrameBudget, LiveLoop, LiveParameter, PointBinding
from lagesh.gui.tabs.base import TabContext
from lagesh.gui.tabs.controller_envelope import EnvelopeInputs, EnvelopeView
from lagesh.gui.tabs.controller_types import (
    CONTROLLER_BY_KEY,
    CONTROLLER_TYPES,
    ControllerEditor,
    design_gains_text,
    require_yaw,
)
from lagesh.gui.tabs.controller_views import (
    CONTROLLER_VIEWS,
    VIEW_BY_KEY,
    ControllerView,
    compare_columns,
    comparison_summary,
    design_gain_text,
    design_summary,
    draw_comparison,
    fill_merit_table,
)
from lagesh.gui.tabs.labels import add_row
from lagesh.gui.tabs.operating_point import SHIMMY_POINT, OperatingPoint
from lagesh.gui.tabs.stability import PSI0_SPEC, SIMULATION_KINDS, T_END_SPEC
from lagesh.gui.tabs.stable_region import gui_advice
from lagesh.gui.tabs.tables import keep_columns_fitted
from lagesh.models import GearModel, GearParameters

MOMENT_LIMIT_SPEC = NumberSpec(
    "moment limit", "largest actuator moment |M| the simulation delivers (saturation)", "Nm",
    "a finite value > 0", check=lambda v: Actuator(moment_limit=v))
RATE_LIMIT_SPEC = NumberSpec(
    "rate limit", "largest actuator slew rate |dM/dt| (adds a first-order actuator, "
    "τ = 0.2 ms)", "Nm/s", "a finite value > 0", check=lambda v: Actuator(rate_limit=v))
DEFAULT_RATE_LIMIT = 5e5  # Nm/s: binds on the ≈ 56 Hz shimmy mode at a few kNm


@dataclass(frozen=True)
class ControllerRequest:
    """Everything one design-and-simulate needs (equal requests share one result)."""

    controller: ControllerSettings
    model: GearModel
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
    resp = controlled_response(design_controller(req.model, req.params, req.controller),
                               **r.options())
    return DesignRun(resp, figures_of_merit(resp))


@dataclass(frozen=True)
class CompareRequest:
    model: GearModel
    params: GearParameters
    controllers: tuple[ControllerSettings, ...]  #: one per type, from its editor
    run: RunSettings


CONTROLLER_MODEL_NOTE = "Designs for the model chosen here — the tab's name is the thesis's."
CONTROLLER_MODEL_TOOLTIP = (
    "The plant the controller is designed for: any model with an actuator input (its model "
    "file's [model] input), bundled or opened with File ▸ Open Model…. The tab's name is the "
    "thesis's, whose model it starts on. No unit.")


class ControllerTab(EnvelopeView):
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
        add_row(box, "Type", self.type_field)
        self.editors: dict[str, ControllerEditor] = {}
        self.editor_stack = QStackedWidget()
        for c in CONTROLLER_TYPES:
            editor = c.editor(self.form.subform(c.key), self.session.model_named(self.default_model))
            editor.attach(self.parameters, self.collect)
            self.editors[c.key] = editor
            self.editor_stack.addWidget(editor)
        box.addRow(self.editor_stack)
        self.type_field.currentIndexChanged.connect(self._show_editor)
        self._show_editor()

        point = self.group("Operating point", OperatingPoint.TOOLTIP)
        # Opens where the thesis's controller has work to do: a gear that shimmies.
        self.point = OperatingPoint(self.form, self.session, point, self.current_model,
                                    defaults=SHIMMY_POINT)

        run = self.group("Initial state and run time")
        self.psi0_field = self.form.number("psi0", PSI0_SPEC, 0.1)
        add_row(run, "ψ0 (rad)", self.psi0_field, PSI0_SPEC.tooltip)
        self.t_end_field = self.form.number("t_end", T_END_SPEC, 1.0)
        add_row(run, "run time (s)", self.t_end_field, T_END_SPEC.tooltip)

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
        add_row(act, "Plant", self.plant_field)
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
        self.binding = PointBinding(self.point, self.session, self.current_model)
        self.live = LiveParameter("Move a parameter (Envelope)", self.current_model,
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

    @property
    def plant(self) -> GearModel:
        """The model the tab designs for, as a value."""
        return self.current_model()

    def controllable_models(self) -> list[str]:
        """The session's models with an actuator input."""
        return [m for m in self.session.models() if self.session.model_named(m).input is not None]

    def model_changed(self, model: str) -> None:
        m = self.session.model_named(model)
        for editor in self.editors.values():
            editor.set_model(m)
        self.point.set_model(m)
        self.envelope_inputs.set_model(m)
        if hasattr(self, "live"):
            self.live.refresh()
        self._cached = None
        self._show_editor()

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
        require_yaw(self.plant)
        controller = self._settings_of(self.type_field.value())
        params = self.parameters()
        return ControllerRequest(controller, self.plant, params, self.run_settings())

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
        self.gain_label.setText(design_gain_text(resp))
        self.summary.setText(design_summary(resp, run.merit))
        self.feedback.note(f"{self.title}: {view.button} drawn")
        self.resultShown.emit(resp)

    # -- Compare ---------------------------------------------------------------------
    def compare_request(self) -> CompareRequest:
        require_yaw(self.plant)  # (which PID needs too)
        controllers = tuple(self._settings_of(c.key) for c in CONTROLLER_TYPES)
        return CompareRequest(self.plant, self.parameters(), controllers,
                              self.run_settings())

    def compare(self) -> None:
        """Design every type at this point and compare them (responses, moments, table) —
        :func:`lagesh.app.compare.compare`, as ``lagesh compare`` does."""
        req = self.collect(self.compare_request)
        if req is None:
            return
        self.start(app_compare.compare, req.model, req.params, req.controllers, req.run,
                   label="controller comparison", on_done=self.show_comparison)

    def show_comparison(self, cmp: ControllerComparison) -> None:
        """Draw the comparison ``cmp``, tabulate it, and name the types left out of it."""
        self.comparison = cmp
        header, columns = compare_columns(cmp)
        self.plot.draw(lambda fig: draw_comparison(fig, cmp),
                       lambda path: iter_write_table(path, header, columns))
        fill_merit_table(self.merit_table, cmp)
        self.gain_label.setText(
            "<b>Gains</b> — " + "; ".join(
                f"{r.design.label}: {design_gains_text(r.design)}" for r in cmp.responses))
        self.summary.setText(comparison_summary(cmp))
        self.feedback.note(f"{self.title}: comparison drawn")
        self.resultShown.emit(cmp)

    def parameters(self) -> GearParameters:
        """The plant at this tab's operating point: the Parameters tab's values, this tab's
        fields, and a value moved on the slider."""
        moved = self.binding.others() if hasattr(self, "live") else {}
        return self.point.parameters().replace(**moved)

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """As every tab's, with a value moved here instead of the Parameters tab's."""
        return {**super().result_inputs(), **self.binding.described()}

    # -- reporting and settings -------------------------------------------------------
    def report(self, exc: BaseException) -> None:
        """As every tab, and a refused design marks the inputs it came from."""
        exc = gui_advice(exc)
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
        m = self.session.model_named(self.settings_model(checked, model))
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
