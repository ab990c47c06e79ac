"""Nonlinear shimmy models: sin/cos of the angles kept, saturating tyre (DESIGN.md §2).

The right-hand sides accept a state of shape (n,) or (n, k) (solve_ivp's
``vectorized=True``), and their Jacobian at the origin is exactly the
matrix A of :mod:`lagesh.models.linear`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from lagesh.models.parameters import GearParameters, check_model

#: Side-force saturation slip angle δ_lim (rad).
SIDE_FORCE_LIMIT = np.deg2rad(5.0)
#: Aligning-moment slip angle α_g beyond which Mz vanishes (rad).
ALIGNING_LIMIT = np.deg2rad(10.0)

Array = NDArray[np.float64]
Rhs = Callable[[float, Array, float | Array], Array]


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


def one_dof_rhs(p: GearParameters) -> Rhs:
    """f(t, x, M) of the nonlinear 1-DOF model, x = [ψ, ψ', y1], M = actuator moment."""

    def f(t: float, x: Array, moment: float | Array = 0.0) -> Array:
        psi, dpsi, y1 = x[0], x[1], x[2]
        alpha = slip_angle(y1, p.sigma)
        ddpsi = (
            -p.k_psi * psi
            - p.c_psi * dpsi
            + (p.K / p.V) * dpsi
            + aligning_moment(alpha, p)
            - p.e * side_force(alpha, p)
            + moment
        ) / p.Iz
        dy1 = -(p.V / p.sigma) * y1 + p.V * np.sin(psi) + (p.e - p.a) * dpsi * np.cos(psi)
        return np.stack([dpsi, ddpsi, dy1])

    return f


def two_dof_rhs(p: GearParameters) -> Rhs:
    """f(t, x, M) of the nonlinear 2-DOF model, x = [ψ, ψ', δ, δ', y1]."""

    def f(t: float, x: Array, moment: float | Array = 0.0) -> Array:
        psi, dpsi, delta, ddelta, y1 = x[0], x[1], x[2], x[3], x[4]
        alpha = slip_angle(y1, p.sigma)
        fy = side_force(alpha, p)
        ddpsi = (
            -p.k_psi * psi
            - p.c_psi * dpsi
            + (p.K / p.V) * dpsi
            + aligning_moment(alpha, p)
            - p.e * fy
            + moment
        ) / p.Iz
        dddelta = (
            -p.k_delta * delta
            - p.c_delta * ddelta
            - p.lg * fy * np.cos(psi)
            + p.Fz * p.e * np.sin(psi)
        ) / p.Ix
        dy1 = (
            -(p.V / p.sigma) * y1
            + p.V * np.sin(psi)
            + (p.e - p.a) * dpsi * np.cos(psi)
            + p.lg * ddelta * np.cos(delta)
        )
        return np.stack([dpsi, ddpsi, ddelta, dddelta, dy1])

    return f


def nonlinear_rhs(model: str, p: GearParameters) -> Rhs:
    """The nonlinear right-hand side f(t, x, M) of ``model``."""
    if check_model(model) == "1dof":
        return one_dof_rhs(p)
    return two_dof_rhs(p)
