"""Controller types offered by the controller tabs.

Each :class:`ControllerType` names a core controller kind and its editor:
the input fields (on a sub-form of the tab, so they are validated and saved
like every other input) that produce the core's
:class:`~lagesh.analysis.control.ControllerSettings`. The design itself is
:func:`lagesh.analysis.control.design_controller`, run in the worker thread.
Only types with an editor here are offered; adding one (pole placement, PID)
is an editor class and an entry in :data:`CONTROLLER_TYPES`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from PySide6.QtWidgets import QFormLayout, QLabel, QWidget

from lagesh.analysis.control import DEFAULT_Q, DEFAULT_R, ControllerSettings, check_weights
from lagesh.gui.fields import Form, NumberSpec
from lagesh.models import STATE_NAMES

#: On-screen symbol, meaning and unit of each state.
STATE_INFO: dict[str, tuple[str, str, str]] = {
    "psi": ("ψ", "yaw angle", "rad"),
    "dpsi": ("ψ'", "yaw rate", "rad/s"),
    "delta": ("δ", "lateral angle", "rad"),
    "ddelta": ("δ'", "lateral rate", "rad/s"),
    "y1": ("y₁", "tyre lateral deflection", "m"),
}


def gain_text(state: str, gain: float) -> str:
    """``"ψ: 3410 Nm/rad"`` — a feedback gain with the unit of moment per state unit."""
    if state not in STATE_INFO:  # a controller's own state
        return f"{state}: {gain:.5g}"
    symbol, _, unit = STATE_INFO[state]
    per = {"rad": "Nm/rad", "rad/s": "Nm s/rad", "m": "Nm/m"}[unit]
    return f"{symbol}: {gain:.5g} {per}"


class ControllerEditor(QWidget):
    """Input fields of one controller type, on its own sub-form."""

    def __init__(self, form: Form, model: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.form = form
        self.model = model
        self.rows = QFormLayout(self)
        self.rows.setContentsMargins(0, 0, 0, 0)

    def controller_settings(self) -> ControllerSettings:
        """The design inputs, checked (raises :class:`~lagesh.gui.fields.FieldError`)."""
        raise NotImplementedError


class LqrEditor(ControllerEditor):
    """Q diagonal (one weight per state) and R, with the thesis's defaults."""

    def __init__(self, form: Form, model: str, parent: QWidget | None = None) -> None:
        super().__init__(form, model, parent)
        names = STATE_NAMES[model]
        defaults = DEFAULT_Q[model]
        self.q_keys: list[str] = []
        head = QLabel("Weights of J = ∫ xᵀQx + R·M² dt")
        head.setToolTip("LQR minimises J; larger Q penalises the state, larger R the actuator moment M.")
        self.rows.addRow(head)
        for i, state in enumerate(names):
            symbol, meaning, unit = STATE_INFO[state]
            spec = NumberSpec(
                f"Q[{state}]", f"LQR weight on the {meaning} {symbol} (diagonal of Q)",
                f"1/({unit})²", "a finite number ≥ 0",
                check=lambda v, i=i: check_weights(
                    model, [v if j == i else d for j, d in enumerate(defaults)], None),
            )
            key = f"Q_{state}"
            field = form.number(key, spec, defaults[i])
            label = QLabel(f"Q {symbol}")
            label.setToolTip(spec.tooltip)
            self.rows.addRow(label, field)
            self.q_keys.append(key)
        r_spec = NumberSpec("R", "LQR weight on the actuator moment M", "1/(Nm)²",
                            "a finite number > 0", check=lambda v: check_weights(model, None, v))
        form.number("R", r_spec, DEFAULT_R)
        r_label = QLabel("R")
        r_label.setToolTip(r_spec.tooltip)
        self.rows.addRow(r_label, form["R"])

    def controller_settings(self) -> ControllerSettings:
        v = self.form.values(self.q_keys + ["R"])
        return ControllerSettings("lqr", q=tuple(v[k] for k in self.q_keys), r=v["R"])


@dataclass(frozen=True)
class ControllerType:
    """A controller a tab can design: the core's kind and the editor of its inputs."""

    key: str  #: the core's ``ControllerSettings.kind``
    label: str
    description: str
    editor: Callable[[Form, str], ControllerEditor]


CONTROLLER_TYPES: tuple[ControllerType, ...] = (
    ControllerType(
        "lqr", "LQR",
        "Linear-quadratic regulator: state feedback M = −K·x with K = R⁻¹BᵀP from the "
        "continuous algebraic Riccati equation (the thesis's controller).",
        LqrEditor,
    ),
)
CONTROLLER_BY_KEY = {c.key: c for c in CONTROLLER_TYPES}
