"""PID on the yaw angle: M = −(kp·ψ + ki·∫ψ dt + kd·ψ̇_f), ψ̇_f = s/(tf·s + 1)·ψ.

Its two states are the integral ∫ψ dt and the filtered angle ψ_f
(ψ̇_f = (ψ − ψ_f)/tf); the closed loop is the augmented (n + 2)-state
linear system, and poles, simulations and moments all come from it.
"""

from __future__ import annotations

import numpy as np

from lagesh.analysis.control.controller_design import ControllerDesign, plant_at, sort_poles
from lagesh.analysis.control.settings import DEFAULT_PID, MAX_PID_GAIN, PID_STATE_NAMES
from lagesh.analysis.dynamics.simulation import LinearFeedback, yaw_index
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

MAX_PID_TF = 1.0  # s


def _check_pid(kp: float, ki: float, kd: float, tf: float) -> None:
    for name, v, unit in (("kp", kp, "Nm/rad"), ("ki", ki, "Nm/(rad s)"), ("kd", kd, "Nm s/rad")):
        if not np.isfinite(v):
            raise LageshInputError(f"PID gain {name} = {v:g}; allowed: a finite number")
        if abs(v) > MAX_PID_GAIN:
            raise LageshInputError(f"PID gain {name} = {v:g} {unit}; allowed: |{name}| ≤ "
                                   f"{MAX_PID_GAIN:g} {unit}")
    if not (np.isfinite(tf) and 0 < tf <= MAX_PID_TF):
        raise LageshInputError(
            f"derivative filter time constant tf = {tf:g} s; allowed: 0 < tf ≤ {MAX_PID_TF:g} s"
        )
    if abs(kd) > MAX_PID_GAIN * tf:
        raise LageshInputError(
            f"kd/tf = {kd / tf:g} Nm/rad (the filtered derivative's gain at high frequency, "
            f"kd = {kd:g} Nm s/rad, tf = {tf:g} s); allowed: |kd/tf| ≤ {MAX_PID_GAIN:g} Nm/rad")


def pid_feedback(model: GearModel, kp: float, ki: float, kd: float, tf: float) -> LinearFeedback:
    """The PID M = −(kp·ψ + ki·∫ψ + kd·ψ̇_f) as an augmented linear feedback law.

    Controller state z = [∫ψ dt, ψ_f] with ψ_f' = (ψ − ψ_f)/tf, so
    ψ̇_f = (ψ − ψ_f)/tf = s/(tf·s + 1)·ψ and
    M = −[(kp + kd/tf)·ψ + ki·∫ψ − (kd/tf)·ψ_f]. The filter starts at rest on
    the initial angle (ψ_f(0) = ψ(0)), the integral at 0, so the start
    carries no derivative kick. A state whose gain is zero is left out
    (ki = 0: no integrator, kd = 0: no filter): it would only add a pole
    the loop cannot move (at 0 for the integrator).
    """
    _check_pid(kp, ki, kd, tf)
    n = model.n_states
    yaw = yaw_index(model)
    kx = np.zeros(n)
    kx[yaw] = kp
    names: list[str] = []
    gains: list[float] = []
    a_diag: list[float] = []
    b_rows: list[float] = []
    init: list[float] = []
    if ki != 0:
        names.append(PID_STATE_NAMES[0])
        gains.append(ki)
        a_diag.append(0.0)
        b_rows.append(1.0)
        init.append(0.0)
    if kd != 0:
        kx[yaw] += kd / tf
        names.append(PID_STATE_NAMES[1])
        gains.append(-kd / tf)
        a_diag.append(-1.0 / tf)
        b_rows.append(1.0 / tf)
        init.append(1.0)
    m = len(names)
    b = np.zeros((m, n))
    b[:, yaw] = b_rows
    ini = np.zeros((m, n))
    ini[:, yaw] = init
    return LinearFeedback(np.concatenate([kx, gains]), np.diag(a_diag).reshape(m, m), b, ini,
                          tuple(names))


def design_pid(
    model: GearModel,
    params: GearParameters,
    *,
    kp: float = DEFAULT_PID["kp"],
    ki: float = DEFAULT_PID["ki"],
    kd: float = DEFAULT_PID["kd"],
    tf: float = DEFAULT_PID["tf"],
) -> ControllerDesign:
    """PID on the yaw angle with a filtered derivative (see :func:`pid_feedback`).

    Parameters
    ----------
    kp, ki, kd
        Proportional (Nm/rad), integral (Nm/(rad s)) and derivative
        (Nm s/rad) gains; defaults :data:`DEFAULT_PID`.
    tf
        Derivative filter time constant (s), default 1 ms.

    Nothing here guarantees stability: ``closed_loop_stable`` says whether
    these gains stabilise the gear at this point.
    """
    A, B = plant_at(model, params)
    fb = pid_feedback(model, kp, ki, kd, tf)
    Acl = fb.closed_loop_matrix(A, B)
    return ControllerDesign(
        model=model,
        kind="pid",
        params=params,
        gain=fb.gain,
        open_loop_poles=sort_poles(np.linalg.eigvals(A)),
        closed_loop_poles=sort_poles(np.linalg.eigvals(Acl)),
        settings={"kp": float(kp), "ki": float(ki), "kd": float(kd), "tf": float(tf)},
        controller_a=fb.a,
        controller_b=fb.b,
        controller_init=fb.init,
        controller_state_names=fb.state_names,
    )
