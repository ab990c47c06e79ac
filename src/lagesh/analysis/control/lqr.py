"""LQR: the state feedback minimising ∫ xᵀQx + R·M² dt (Q diagonal, scalar R).

Through python-control with the Riccati solver pinned to scipy
(``method="scipy"``), so results are the same with or without slycot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.controllability import check_stabilisable
from lagesh.analysis.control.controller_design import (
    ControllerDesign,
    plant_at,
    python_control,
    state_feedback_design,
)
from lagesh.analysis.control.settings import DEFAULT_R, MAX_LQR_Q, MAX_LQR_R, MIN_LQR_R, default_q
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters


def check_weights(model: GearModel, q: ArrayLike | None,
                  r: float | None) -> tuple[NDArray[np.float64], float]:
    """The Q diagonal and R to use (thesis defaults for ``None``), validated."""
    states = model.states
    n = len(states)
    qd = np.asarray(default_q(states) if q is None else q, dtype=float).reshape(-1)
    if qd.size != n:
        raise LageshInputError(
            f"Q needs {n} diagonal entries for the {model.name} model "
            f"({', '.join(states)}), got {qd.size}"
        )
    if not np.all(np.isfinite(qd)) or np.any(qd < 0):
        raise LageshInputError("Q entries must be finite and ≥ 0")
    if np.any(qd > MAX_LQR_Q):
        raise LageshInputError(f"Q entry {qd.max():g}; allowed: 0 ≤ each entry ≤ {MAX_LQR_Q:g}")
    rr = DEFAULT_R if r is None else float(r)
    if not np.isfinite(rr) or rr <= 0:
        raise LageshInputError(f"R = {rr:g}; allowed: a finite value > 0")
    if not MIN_LQR_R <= rr <= MAX_LQR_R:
        raise LageshInputError(f"R = {rr:g}; allowed: {MIN_LQR_R:g} ≤ R ≤ {MAX_LQR_R:g}")
    return qd, rr


def lqr_gain(A: ArrayLike, B: ArrayLike, q: ArrayLike, r: float) -> NDArray[np.float64]:
    """LQR gain K = R⁻¹BᵀP (n,) of x' = Ax + BM for diagonal Q = diag(q), scalar R.

    Raises :class:`LageshInputError` for an unstabilisable plant or a
    Riccati equation without a stabilising solution (e.g. an unstable mode
    that Q does not see on the imaginary axis).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    check_stabilisable(A, B)
    ct = python_control()
    try:
        K, _, _ = ct.lqr(A, B, np.diag(np.asarray(q, dtype=float)), np.array([[float(r)]]),
                         method="scipy")
    except (ValueError, np.linalg.LinAlgError, ct.ControlArgument) as exc:
        raise LageshInputError(f"LQR design failed at this point: {exc}") from None
    return np.asarray(K, dtype=float).reshape(-1)


def design_lqr(
    model: GearModel, params: GearParameters, q: ArrayLike | None = None, r: float | None = None
) -> ControllerDesign:
    """LQR gain K = R⁻¹BᵀP minimising ∫ xᵀQx + R·M² dt (Q diagonal).

    Parameters
    ----------
    model, params
        The plant at one operating point.
    q
        Q's diagonal, one weight per state (default: the thesis's, :func:`default_q`).
    r
        The input weight R > 0 (default 0.025).
    """
    qd, rr = check_weights(model, q, r)
    A, B = plant_at(model, params)
    gain = lqr_gain(A, B, qd, rr)
    return state_feedback_design(model, "lqr", params, A, B, gain, {"Q": qd.tolist(), "R": rr})
