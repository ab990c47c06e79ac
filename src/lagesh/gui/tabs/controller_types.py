"""Controller types offered by the controller tabs: LQR, pole placement, PID.

Each :class:`ControllerType` names a core controller kind and its editor:
the input fields (on a sub-form of the tab, so they are validated and saved
like every other input) that produce the core's
:class:`~lagesh.analysis.control.settings.ControllerSettings`. The design itself is
:func:`lagesh.analysis.control.designs.design_controller`, run in the worker thread.
Adding a type is an editor class and an entry in :data:`CONTROLLER_TYPES`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from PySide6.QtWidgets import QFormLayout, QLabel, QPushButton, QWidget

from lagesh.analysis.control.designs import (
    ControllerDesign,
    check_poles,
    check_weights,
    default_poles,
    parse_poles,
    pid_feedback,
)
from lagesh.analysis.control.settings import (
    DEFAULT_PID,
    DEFAULT_PLACE_DAMPING,
    DEFAULT_R,
    PID_STATE_NAMES,
    ControllerSettings,
    default_q,
)
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.fields import (
    FieldError,
    Form,
    NumberField,
    NumberSpec,
    TextField,
    check_number_setting,
)
from lagesh.models import GearModel, GearParameters

#: On-screen symbol, meaning and unit of each plant and controller state.
STATE_INFO: dict[str, tuple[str, str, str]] = {
    "psi": ("ψ", "yaw angle", "rad"),
    "dpsi": ("ψ'", "yaw rate", "rad/s"),
    "delta": ("δ", "lateral angle", "rad"),
    "ddelta": ("δ'", "lateral rate", "rad/s"),
    "beta": ("β", "fore-aft bending angle", "rad"),
    "dbeta": ("β'", "fore-aft bending rate", "rad/s"),
    "y1": ("y₁", "tyre lateral deflection", "m"),
    PID_STATE_NAMES[0]: ("∫ψ", "integral of the yaw angle (PID state)", "rad s"),
    PID_STATE_NAMES[1]: ("ψ_f", "filtered yaw angle (PID derivative-filter state)", "rad"),
}
GAIN_UNITS = {"rad": "Nm/rad", "rad/s": "Nm s/rad", "m": "Nm/m", "rad s": "Nm/(rad s)"}

#: Written in place of a pole list: let the core choose (see :func:`default_poles`).
DEFAULT_POLES_TEXT = "default"


#: The state PID acts on (its yaw angle).
YAW_STATE = "psi"


def state_info(state: str) -> tuple[str, str, str]:
    """(symbol, meaning, unit) of a state; a model file's own states by their name."""
    return STATE_INFO.get(state, (state, f"state {state}", ""))


def gain_text(state: str, gain: float) -> str:
    """``"ψ: 3410 Nm/rad"`` — a feedback gain with the unit of moment per state unit."""
    symbol, _, unit = state_info(state)
    if unit not in GAIN_UNITS:  # a state this table does not know the unit of
        return f"{symbol}: {gain:.5g}"
    return f"{symbol}: {gain:.5g} {GAIN_UNITS[unit]}"


def example_poles(n: int) -> str:
    """An example of ``n`` poles in conjugate pairs (and one real pole if ``n`` is odd)."""
    poles: list[str] = []
    for k in range(n // 2):
        re, im = -30 - 20 * k, 100 + 230 * k
        poles += [f"{re}+{im}j", f"{re}-{im}j"]
    if n % 2:
        poles.append("-380")
    return ", ".join(poles)


def design_gains_text(design: ControllerDesign) -> str:
    """The gains as the user set or got them: kp, ki, kd and tf for a PID (not the augmented
    state-feedback vector they become), K per state for LQR and pole placement."""
    if design.kind == "pid":
        s = design.settings
        return (f"kp = {s['kp']:.5g} Nm/rad, ki = {s['ki']:.5g} Nm/(rad s), "
                f"kd = {s['kd']:.5g} Nm s/rad, derivative filter tf = {1000 * s['tf']:.4g} ms")
    return ", ".join(gain_text(s, k) for s, k in zip(design.state_names, design.gain))


def pole_text(p: complex) -> str:
    """``"-50+300j"`` — a pole as the pole fields take it (6 significant digits)."""
    return f"{p.real:.6g}{p.imag:+.6g}j" if p.imag else f"{p.real:.6g}"


def poles_text(poles: Sequence[complex]) -> str:
    return ", ".join(pole_text(complex(p)) for p in poles)


def parse_pole_text(model: GearModel, text: str) -> tuple[complex, ...] | None:
    """The poles a pole field asks for (``None``: the default set), checked for ``model``.

    Raises :class:`LageshInputError` with the core's message for text that is
    not a+bj numbers, the wrong count, or complex poles without their conjugate.
    Whether a valid set can be placed at a point is only known when designing.
    """
    t = text.strip()
    if t.lower() == DEFAULT_POLES_TEXT:
        return None
    poles = parse_poles(t)
    check_poles(len(model.states), poles)
    return poles


class ControllerEditor(QWidget):
    """Input fields of one controller type, on its own sub-form, for the tab's model.

    The tab binds it (:meth:`bind`) to its operating point and to its way of
    running an input step that reports problems, for editors that suggest values,
    and tells it when its model changes (:meth:`set_model`).
    """

    def __init__(self, form: Form, model: GearModel, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.form = form
        self.model = model
        self.point: Callable[[], GearParameters] | None = None
        self.collect: Callable[[Callable[[], Any]], Any] = lambda step: step()
        self.rows = QFormLayout(self)
        self.rows.setContentsMargins(0, 0, 0, 0)

    def attach(self, point: Callable[[], GearParameters],
             collect: Callable[[Callable[[], Any]], Any]) -> None:
        """``point()``: the tab's parameters; ``collect(step)``: run ``step``, report problems."""
        self.point = point
        self.collect = collect

    def set_model(self, model: GearModel) -> None:
        """Design for ``model`` from now on (rebuild what depends on its states)."""
        self.model = model

    def check_settings(self, doc: object, where: str, model: GearModel) -> dict[str, Any]:
        """Validate this editor's settings from a file, for ``model``."""
        return self.form.check_settings(doc, where)

    def controller_settings(self) -> ControllerSettings:
        """The design inputs, checked (raises :class:`~lagesh.gui.fields.FieldError`)."""
        raise NotImplementedError

    def refused_fields(self) -> list[NumberField]:
        """The fields to mark when the core refuses a design from these inputs."""
        return []

    def _add(self, key: str, spec: NumberSpec, default: float, text: str) -> NumberField:
        field = self.form.number(key, spec, default)
        label = QLabel(text)
        label.setToolTip(spec.tooltip)
        self.rows.addRow(label, field)
        return field


def _mapping(doc: object, where: str) -> Mapping[str, Any]:
    if not isinstance(doc, Mapping):
        raise ProjectFileError(f"{where} must be an object, got {type(doc).__name__}")
    return doc


class LqrEditor(ControllerEditor):
    """Q diagonal (one weight per state of the model) and R, with the thesis's defaults."""

    def __init__(self, form: Form, model: GearModel, parent: QWidget | None = None) -> None:
        super().__init__(form, model, parent)
        self.q_keys: list[str] = []
        head = QLabel("Weights of J = ∫ xᵀQx + R·M² dt")
        head.setToolTip("LQR minimises J; larger Q penalises the state, larger R the actuator "
                        "moment M. One weight per state of the model (the thesis's: 300 on the "
                        "yaw rate ψ', 100 on every other state).")
        self.rows.addRow(head)
        r_spec = NumberSpec("R", "LQR weight on the actuator moment M", "1/(Nm)²",
                            "a finite number > 0",
                            check=lambda v: check_weights(self.model, None, v))
        self._add("R", r_spec, DEFAULT_R, "R")
        self._build_q(model)

    @staticmethod
    def q_specs(model: GearModel) -> list[tuple[str, NumberSpec, float, str]]:
        """(key, spec, default, label) of each Q weight of ``model``, in state order."""
        names = model.states
        defaults = default_q(names)
        out = []
        for i, state in enumerate(names):
            symbol, meaning, unit = state_info(state)
            spec = NumberSpec(
                f"Q[{state}]", f"LQR weight on the {meaning} {symbol} (diagonal of Q)",
                f"1/({unit})²" if unit else f"1/(unit of {state})²", "a finite number ≥ 0",
                check=lambda v, i=i, d=defaults: check_weights(
                    model, [v if j == i else x for j, x in enumerate(d)], None),
            )
            out.append((f"Q_{state}", spec, defaults[i], f"Q {symbol}"))
        return out

    def _build_q(self, model: GearModel) -> None:
        """One Q row per state of ``model``; a state the previous model had keeps its weight."""
        kept: dict[str, str] = {}
        for key in self.q_keys:
            field = self.form.remove(key)
            assert isinstance(field, NumberField)
            kept[key] = field.text()
            self.rows.removeRow(field)
        self.q_keys = []
        for row, (key, spec, default, text) in enumerate(self.q_specs(model), start=1):
            field = NumberField(spec, default)
            self.form.add(key, field, default)
            if key in kept:
                field.set_text(kept[key])
            label = QLabel(text)
            label.setToolTip(spec.tooltip)
            self.rows.insertRow(row, label, field)
            self.q_keys.append(key)

    def set_model(self, model: GearModel) -> None:
        # (the same name may be a model file read again, with other states: compare them)
        rebuild = model.name != self.model.name or \
            self.q_keys != [k for k, *_ in self.q_specs(model)]
        super().set_model(model)
        if rebuild:
            self._build_q(model)

    def check_settings(self, doc: object, where: str, model: GearModel) -> dict[str, Any]:
        d = _mapping(doc, where)
        out: dict[str, Any] = {}
        specs = [(key, spec) for key, spec, _, _ in self.q_specs(model)]
        specs.append(("R", NumberSpec("R", "", "1/(Nm)²", "a finite number > 0",
                                      check=lambda v: check_weights(model, None, v))))
        for key, spec in specs:  # (weights of states the model lacks are ignored)
            if key in d:
                out[key] = check_number_setting(spec, d[key], f"{where}.{key}")
        return out

    def controller_settings(self) -> ControllerSettings:
        v = self.form.values(self.q_keys + ["R"])
        return ControllerSettings("lqr", q=tuple(v[k] for k in self.q_keys), r=v["R"])


class PlaceEditor(ControllerEditor):
    """The closed-loop poles as text ``a+bj, ...`` or "default"."""

    def __init__(self, form: Form, model: GearModel, parent: QWidget | None = None) -> None:
        super().__init__(form, model, parent)
        self.spec = self.poles_spec(model)
        self.head = QLabel("State feedback M = −K·x with eig(A − BK) = the poles")
        self.head.setWordWrap(True)
        self.head.setToolTip(self.spec.tooltip)
        self.rows.addRow(self.head)
        self.poles_field = TextField(self.spec, DEFAULT_POLES_TEXT)
        self.form.add("poles", self.poles_field, DEFAULT_POLES_TEXT)
        self.poles_label = QLabel("poles (1/s)")
        self.poles_label.setToolTip(self.spec.tooltip)
        self.rows.addRow(self.poles_label, self.poles_field)
        self.fill_button = QPushButton("Fill in the default poles")
        self.fill_button.setToolTip(
            "Write the default pole set at this tab's operating point into the field, to edit it")
        self.fill_button.clicked.connect(lambda: self.collect(self.fill_default))
        self.rows.addRow(self.fill_button)

    @staticmethod
    def poles_spec(model: GearModel) -> NumberSpec:
        n = len(model.states)
        return NumberSpec(
            "poles",
            f"the {n} closed-loop poles of the {model.name} model, comma-separated, complex ones as "
            f"conjugate pairs a+bj; “{DEFAULT_POLES_TEXT}” moves every open-loop mode damped less "
            f"than ζ = {DEFAULT_PLACE_DAMPING:g} to ζ = {DEFAULT_PLACE_DAMPING:g} at its own "
            "natural frequency and keeps the others",
            "1/s",
            f"“{DEFAULT_POLES_TEXT}” or {n} poles a+bj in conjugate pairs, e.g. {example_poles(n)}",
            check=lambda text: parse_pole_text(model, text),  # type: ignore[arg-type, return-value]
        )

    def set_model(self, model: GearModel) -> None:
        super().set_model(model)
        self.spec = self.poles_spec(model)
        self.poles_field.set_spec(self.spec)
        for w in (self.head, self.poles_label):
            w.setToolTip(self.spec.tooltip)

    def check_settings(self, doc: object, where: str, model: GearModel) -> dict[str, Any]:
        d = _mapping(doc, where)
        out: dict[str, Any] = {}
        if "poles" in d:
            v = d["poles"]
            spec = self.poles_spec(model)
            try:
                if not isinstance(v, str):
                    raise LageshInputError(f"{spec.label} = {v!r} is not text; allowed: "
                                           f"{spec.allowed}")
                assert spec.check is not None
                spec.check(v.strip())  # type: ignore[arg-type]
            except LageshInputError as exc:
                raise ProjectFileError(f"{where}.poles: {exc}") from None
            out["poles"] = v
        return out

    def requested_poles(self) -> tuple[complex, ...] | None:
        """The poles asked for (``None``: the default set); raises ``FieldError``."""
        text = self.form.value("poles")
        return parse_pole_text(self.model, text)

    def controller_settings(self) -> ControllerSettings:
        return ControllerSettings("place", poles=self.requested_poles())

    def refused_fields(self) -> list[NumberField]:
        return [self.poles_field]

    def fill_default(self) -> None:
        """Replace the field's text by the default poles at the tab's operating point."""
        if self.point is None:
            return
        poles = default_poles(self.model, self.point())
        self.poles_field.set_value(poles_text(poles))
        self.form.changed.emit()


def _pid_check(model: Callable[[], GearModel], name: str) -> Callable[[float], object]:
    """The core's rule for one PID input (the others at their defaults)."""
    def check(v: float) -> object:
        return pid_feedback(model(), **{**DEFAULT_PID, name: v})
    return check


def pid_refusal(model: GearModel) -> str | None:
    """Why PID cannot act on ``model`` (it needs a yaw angle psi), or None if it can."""
    states = model.states
    if YAW_STATE in states:
        return None
    return (f"PID acts on the yaw angle ψ, the state {YAW_STATE}; the {model.name} model has no such "
            f"state (its states: {', '.join(states)}) — choose LQR or pole placement")


def require_yaw(model: GearModel) -> None:
    """Refuse a model without a yaw angle psi: the controller views show ψ(t)."""
    states = model.states
    if YAW_STATE not in states:
        raise LageshInputError(
            f"the controller views show the yaw angle ψ, the state {YAW_STATE}; the {model.name} "
            f"model has no such state (its states: {', '.join(states)}); its Envelope works")


class PidEditor(ControllerEditor):
    """kp, ki, kd on the yaw angle and the derivative filter time constant tf."""

    INPUTS: tuple[tuple[str, str, str, str], ...] = (
        ("kp", "proportional gain on the yaw angle ψ", "Nm/rad", "a finite number"),
        ("ki", "integral gain on ∫ψ dt (0: no integrator)", "Nm/(rad s)", "a finite number"),
        ("kd", "derivative gain on the filtered yaw rate ψ̇_f (0: no derivative)", "Nm s/rad",
         "a finite number"),
        ("tf", "time constant of the derivative filter ψ̇_f = s/(tf·s + 1)·ψ", "s",
         "0 < tf ≤ 1 s"),
    )

    def __init__(self, form: Form, model: GearModel, parent: QWidget | None = None) -> None:
        super().__init__(form, model, parent)
        head = QLabel("M = −(kp·ψ + ki·∫ψ dt + kd·ψ̇_f)")
        head.setToolTip("PID on the yaw angle with a filtered derivative; its two states ∫ψ and "
                        "ψ_f join the plant's in the closed loop.")
        self.rows.addRow(head)
        self.refusal = QLabel()
        self.refusal.setWordWrap(True)
        self.refusal.setStyleSheet("color: #b71c1c;")
        self.rows.addRow(self.refusal)
        self.fields: list[NumberField] = []
        for key, meaning, unit, allowed in self.INPUTS:
            spec = NumberSpec(key, f"PID {meaning}", unit, allowed,
                              check=_pid_check(lambda: self.model, key))
            self.fields.append(self._add(key, spec, DEFAULT_PID[key], f"{key} ({unit})"))
        self.set_model(model)

    def set_model(self, model: GearModel) -> None:
        super().set_model(model)
        why = pid_refusal(model)
        self.refusal.setText(f"⚠ {why}." if why else "")
        self.refusal.setVisible(why is not None)

    def controller_settings(self) -> ControllerSettings:
        why = pid_refusal(self.model)
        if why is not None:
            raise FieldError(why, self.fields[:1])
        v = self.form.values([k for k, *_ in self.INPUTS])
        return ControllerSettings("pid", kp=v["kp"], ki=v["ki"], kd=v["kd"], tf=v["tf"])


@dataclass(frozen=True)
class ControllerType:
    """A controller a tab can design: the core's kind and the editor of its inputs."""

    key: str  #: the core's ``ControllerSettings.kind``
    label: str
    description: str
    editor: Callable[[Form, GearModel], ControllerEditor]


CONTROLLER_TYPES: tuple[ControllerType, ...] = (
    ControllerType(
        "lqr", "LQR",
        "Linear-quadratic regulator: state feedback M = −K·x with K = R⁻¹BᵀP from the "
        "continuous algebraic Riccati equation (the thesis's controller).",
        LqrEditor,
    ),
    ControllerType(
        "place", "Pole placement",
        "State feedback M = −K·x placing the closed-loop poles where you ask.",
        PlaceEditor,
    ),
    ControllerType(
        "pid", "PID",
        "PID on the yaw angle with a filtered derivative: M = −(kp·ψ + ki·∫ψ + kd·ψ̇_f).",
        PidEditor,
    ),
)
CONTROLLER_BY_KEY = {c.key: c for c in CONTROLLER_TYPES}
