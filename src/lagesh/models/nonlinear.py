"""Nonlinear shimmy models: sin/cos of the angles kept, saturating tyre (DESIGN.md §2).

The equations are written once and evaluated two ways: :func:`nonlinear_rhs`
with numpy (states of shape (n,) or (n, k), broadcasting parameters) and
:func:`scalar_rhs` on floats for solve_ivp. Their Jacobian at the origin is
exactly the matrix A of :mod:`lagesh.models.linear`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.models.parameters import GearParameters, check_model

#: Side-force saturation slip angle δ_lim (rad).
SIDE_FORCE_LIMIT = math.radians(5.0)
#: Aligning-moment slip angle α_g beyond which Mz vanishes (rad).
ALIGNING_LIMIT = math.radians(10.0)

Array = NDArray[np.float64]
Rhs = Callable[[float, Array, float | Array], Array]


@dataclass(frozen=True)
class _Ops:
    """The elementary functions the equations use: numpy's for arrays, math's for floats.

    The equations are written once (:func:`_tyre`, :func:`_derivatives`); the
    float path exists because solve_ivp calls the right-hand side on one
    state at a time, where math on floats costs a quarter of numpy on 0-d arrays.
    """

    atan: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    clip: Callable[[Any, float, float], Any]
    where: Callable[[Any, Any, Any], Any]
    pack: Callable[[list[Any]], Array]


_NUMPY = _Ops(np.arctan, np.sin, np.cos, np.clip, np.where, np.stack)
_FLOAT = _Ops(
    math.atan, math.sin, math.cos,
    lambda v, lo, hi: min(max(v, lo), hi),
    lambda cond, a, b: a if cond else b,
    np.array,
)


def _tyre(y1: Any, v: dict[str, Any], ops: _Ops) -> tuple[Any, Any]:
    """(Fy, Mz) of the saturating tyre at lateral deflection y1."""
    alpha = ops.atan(y1 / v["sigma"])
    fy = v["C_f_alpha"] * v["Fz"] * ops.clip(alpha, -SIDE_FORCE_LIMIT, SIDE_FORCE_LIMIT)
    mz = v["Fz"] * v["C_m_alpha"] * (ALIGNING_LIMIT / math.pi) * ops.sin(
        math.pi * alpha / ALIGNING_LIMIT
    )
    return fy, ops.where(abs(alpha) <= ALIGNING_LIMIT, mz, 0.0)


def _derivatives(model: str, x: Any, moment: Any, v: dict[str, Any], ops: _Ops) -> Array:
    """dx/dt of the nonlinear model (DESIGN.md §2)."""
    psi, dpsi, y1 = x[0], x[1], x[-1]
    fy, mz = _tyre(y1, v, ops)
    ddpsi = (
        -v["k_psi"] * psi - v["c_psi"] * dpsi + (v["K"] / v["V"]) * dpsi + mz - v["e"] * fy + moment
    ) / v["Iz"]
    dy1 = -(v["V"] / v["sigma"]) * y1 + v["V"] * ops.sin(psi) + (v["e"] - v["a"]) * dpsi * ops.cos(psi)
    if model == "1dof":
        return ops.pack([dpsi, ddpsi, dy1])
    delta, ddelta = x[2], x[3]
    dddelta = (
        -v["k_delta"] * delta - v["c_delta"] * ddelta - v["lg"] * fy * ops.cos(psi)
        + v["Fz"] * v["e"] * ops.sin(psi)
    ) / v["Ix"]
    dy1 = dy1 + v["lg"] * ddelta * ops.cos(delta)
    return ops.pack([dpsi, ddpsi, ddelta, dddelta, dy1])


def slip_angle(y1: Array | float, sigma: float) -> Array:
    """α = arctan(y1/σ) (rad)."""
    return np.arctan(np.asarray(y1) / sigma)


def side_force(alpha: Array | float, p: GearParameters) -> Array:
    """Fy = C_f_alpha·Fz·α, saturated at |α| = δ_lim (N)."""
    return p.C_f_alpha * p.Fz * np.clip(alpha, -SIDE_FORCE_LIMIT, SIDE_FORCE_LIMIT)


def aligning_moment(alpha: Array | float, p: GearParameters) -> Array:
    """Mz = Fz·C_m_alpha·(α_g/π)·sin(π·α/α_g) for |α| ≤ α_g, else 0 (Nm)."""
    alpha = np.asarray(alpha)
    mz = p.Fz * p.C_m_alpha * (ALIGNING_LIMIT / np.pi) * np.sin(np.pi * alpha / ALIGNING_LIMIT)
    return np.where(np.abs(alpha) <= ALIGNING_LIMIT, mz, 0.0)


def nonlinear_rhs(model: str, p: GearParameters) -> Rhs:
    """The nonlinear right-hand side f(t, x, M) of ``model``.

    ``x`` may be (n,) or (n, k) and the parameters arrays that broadcast
    with it (numpy throughout). For solve_ivp on one scalar operating point,
    :func:`scalar_rhs` evaluates the same equations faster.
    """
    model = check_model(model)
    v = p.as_dict()

    def f(t: float, x: Array, moment: float | Array = 0.0) -> Array:
        return _derivatives(model, x, moment, v, _NUMPY)

    return f


def scalar_rhs(model: str, p: GearParameters) -> Rhs:
    """f(t, x, M) for one operating point and one state x of shape (n,), on floats.

    The same equations as :func:`nonlinear_rhs` (written once), evaluated with
    :mod:`math`: about four times cheaper per call, which is what solve_ivp needs.
    """
    model = check_model(model)
    v = {k: float(val) for k, val in p.scalar_dict().items()}

    def f(t: float, x: Array, moment: float | Array = 0.0) -> Array:
        return _derivatives(model, np.asarray(x, dtype=float).tolist(), float(moment), v, _FLOAT)

    return f
