"""What a controller is asked to be: its type, its inputs and their defaults.

Light on purpose (no scipy, no python-control): the CLI's option parser and
the GUI's selectors read the defaults from here without paying for the
design machinery of :mod:`lagesh.analysis.control.designs`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from lagesh.errors import LageshInputError

ControllerKind = Literal["lqr", "place", "pid"]

CONTROLLER_KINDS: tuple[ControllerKind, ...] = ("lqr", "place", "pid")

CONTROLLER_LABELS: dict[str, str] = {"lqr": "LQR", "place": "pole placement", "pid": "PID"}

#: The thesis's weights: 300 on the yaw rate ψ', 100 on every other state.
#: The same rule gives every model its default Q.
DEFAULT_Q_RATE = 300.0
DEFAULT_Q_OTHER = 100.0


def default_q(states: tuple[str, ...]) -> tuple[float, ...]:
    """The thesis's Q diagonal for a model with these states (1dof: 100, 300, 100)."""
    return tuple(DEFAULT_Q_RATE if s == "dpsi" else DEFAULT_Q_OTHER for s in states)


#: The thesis's two Q matrices, as the thesis states them.
DEFAULT_Q: dict[str, tuple[float, ...]] = {
    "1dof": default_q(("psi", "dpsi", "y1")),
    "2dof": default_q(("psi", "dpsi", "delta", "ddelta", "y1")),
}

DEFAULT_R = 0.025
#: The LQR weights accepted: 0 ≤ Q entries ≤ MAX_LQR_Q and MIN_LQR_R ≤ R ≤ MAX_LQR_R. The
#: gain grows like sqrt(Q/R); past a ratio of ≈ 10²⁴ the Riccati solution (and the closed
#: loop judged from it) is lost to rounding, and 1e300 overflows the solver.
MAX_LQR_Q = 1e12
MIN_LQR_R, MAX_LQR_R = 1e-12, 1e12

#: The actuator moment the thesis judges available on the market (Nm).
MARKET_MOMENT = 3500.0

#: PID defaults: kp (Nm/rad), ki (Nm/(rad s)), kd (Nm s/rad), tf (s). The
#: derivative term is what damps shimmy (kd ≈ 50 Nm s/rad adds roughly
#: kd/(2·Iz) = 25 1/s of decay to the ≈ 56 Hz mode); kp stiffens the gear a
#: little and ki removes a steady yaw offset slowly. They stabilise the
#: thesis's unstable point (1-DOF, e = 0.1325 m, V = 120 m/s) and its 2-DOF
#: counterpart with a peak moment well under 3500 Nm for ψ0 = 0.1 rad.
DEFAULT_PID: dict[str, float] = {"kp": 2000.0, "ki": 1000.0, "kd": 50.0, "tf": 1e-3}

#: Default pole placement: every open-loop mode damped less than this is
#: moved to this damping ratio at its own natural frequency.
DEFAULT_PLACE_DAMPING = 0.15


PID_STATE_NAMES = ("int_psi", "psi_f")

#: Largest |kp| (Nm/rad), |ki| (Nm/(rad s)), |kd| (Nm s/rad) and filtered-derivative gain
#: |kd/tf| (Nm/rad) of a PID: 10⁵ times the default gains and ≈ 3·10⁵ times the market's
#: 3500 Nm per rad. Beyond it the controller's entries of the closed-loop matrix dwarf the
#: gear's, and rounding (ε·‖A‖) swamps its slow poles; larger numbers overflow outright.
MAX_PID_GAIN = 1e9


@dataclass(frozen=True)
class ControllerSettings:
    """Which controller to design and its inputs (``None``: the defaults).

    One object for the GUI's selector, the CLI and the envelope map.
    """

    kind: str = "lqr"
    q: tuple[float, ...] | None = None  #: LQR Q diagonal
    r: float | None = None  #: LQR input weight
    poles: tuple[complex, ...] | None = None  #: pole placement (default: damp weak modes)
    kp: float = DEFAULT_PID["kp"]  #: Nm/rad
    ki: float = DEFAULT_PID["ki"]  #: Nm/(rad s)
    kd: float = DEFAULT_PID["kd"]  #: Nm s/rad
    tf: float = DEFAULT_PID["tf"]  #: s, derivative filter time constant

    def __post_init__(self) -> None:
        check_kind(self.kind)


def check_kind(kind: str) -> str:
    """Return ``kind`` if it is a controller type, else raise with the allowed list."""
    if kind not in CONTROLLER_KINDS:
        raise LageshInputError(f"unknown controller {kind!r}; allowed: {', '.join(CONTROLLER_KINDS)}")
    return kind

#: Largest gain-scheduled grid: one Riccati solution (≈ 1 ms) per point.
MAX_SCHEDULED_POINTS = 40_000


ENVELOPE_KINDS = ("lqr", "place", "pid", "scheduled-lqr")
