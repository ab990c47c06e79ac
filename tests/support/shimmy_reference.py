"""An independent implementation of two shimmy models, to make synthetic test data.

Written from the equations (DESIGN: 1-DOF nonlinear variant; DST nose gear, 7th order) in
plain numpy, integrated with ``scipy.integrate.solve_ivp`` — no ``lagesh`` import, so data
made here and fitted by :mod:`lagesh.analysis.fit` check lagesh's model compiler, its
simulation and its fitting at once (the tests first compare this to lagesh's simulation).

* :func:`simulate_1dof` — the thesis's 1-DOF gear, x = [ψ, ψ', y1], saturating tyre:
  Fy = C_f_alpha·Fz·clip(α, ±5°), Mz = Fz·C_m_alpha·(α_g/π)·sin(π·α/α_g) (0 beyond α_g = 10°),
  α = atan(y1/σ); Iz·ψ'' = −k_psi·ψ − c_psi·ψ' + (K/V)·ψ' + Mz − e·Fy;
  y1' = −(V/σ)·y1 + V·sin ψ + (e − a)·ψ'·cos ψ.
* :func:`simulate_dst7` — the DST gear with rake and fore-aft bending,
  x = [ψ, ψ', δ, δ', β, β', y1] (absolute states: its rest state has β = β* ≈ 0.01 rad).
* :func:`modes_dst7` — (damped frequency Hz, damping ratio) of its oscillatory modes at a
  speed: eigenvalues of the Jacobian at the equilibrium, by complex-step differentiation
  (exact to rounding: no finite-difference error on the almost undamped β mode).

Every right-hand side is written so that it also takes complex states (comparisons on the
real part), for the complex-step Jacobian.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

DEG = np.pi / 180.0
STATES_1DOF = ("psi", "dpsi", "y1")
STATES_DST7 = ("psi", "dpsi", "delta", "ddelta", "beta", "dbeta", "y1")

DEFAULTS_1DOF = {
    "k_psi": 100000.0, "c_psi": 50.0, "Iz": 1.0, "K": -270.0, "Fz": 9000.0,
    "C_m_alpha": -2.0, "C_f_alpha": 20.0, "a": 0.1, "e": 0.05, "V": 100.0, "sigma": 0.3,
}
DEFAULTS_DST7 = {
    "e": 0.16, "V": 30.0, "c_psi": 110.0, "Fz": 60000.0, "a": 0.1, "k_psi": 300000.0,
    "K": -570.0, "phi": 0.2571, "k_delta": 3240000.0, "c_delta": 1.0, "Iz": 100.0,
    "Ix": 600.0, "Iy": 300.0, "k_beta": 3000000.0, "c_beta": 10.0, "C_m_alpha": -1.0,
    "sigma": 0.3, "lg": 2.5, "R": 0.362, "D_y": 0.01, "B_y": 7.0, "C_y": 0.95,
}

#: Tight enough that the reference's own error is far below any test tolerance (1e-6).
RTOL, ATOL = 1e-11, 1e-13


def _p(defaults: Mapping[str, float], params: Mapping[str, float]) -> dict[str, float]:
    unknown = set(params) - set(defaults)
    if unknown:
        raise KeyError(f"unknown parameters {sorted(unknown)}")
    return {**defaults, **{k: float(v) for k, v in params.items()}}


def _aligning(alpha, Fz, C_m_alpha, alpha_g=10 * DEG):
    """Mz = Fz·C_m·(α_g/π)·sin(π·α/α_g) inside |α| ≤ α_g, else 0."""
    inside = np.abs(np.real(alpha)) <= alpha_g
    return np.where(inside, Fz * C_m_alpha * (alpha_g / np.pi) * np.sin(np.pi * alpha / alpha_g), 0.0)


# --- 1-DOF -------------------------------------------------------------------------------------
def rhs_1dof(p: Mapping[str, float], x, moment: float = 0.0):
    psi, dpsi, y1 = x
    alpha = np.arctan(y1 / p["sigma"])
    lim = 5 * DEG
    a_r = np.real(alpha)
    alpha_sat = alpha if abs(a_r) <= lim else lim * np.sign(a_r)
    Fy = p["C_f_alpha"] * p["Fz"] * alpha_sat
    Mz = _aligning(alpha, p["Fz"], p["C_m_alpha"])
    ddpsi = (-p["k_psi"] * psi - p["c_psi"] * dpsi + p["K"] / p["V"] * dpsi + Mz
             - p["e"] * Fy + moment) / p["Iz"]
    dy1 = -p["V"] / p["sigma"] * y1 + p["V"] * np.sin(psi) + (p["e"] - p["a"]) * dpsi * np.cos(psi)
    return np.array([dpsi, ddpsi, dy1])


def _integrate(f, t: np.ndarray, x0: np.ndarray, max_step: float) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    sol = solve_ivp(lambda _t, x: f(x), (t[0], t[-1]), x0, method="DOP853", t_eval=t,
                    rtol=RTOL, atol=ATOL, max_step=max_step)
    if not sol.success or sol.y.shape[1] != t.size:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.y.T


def _state_vector(x0, names: Sequence[str], rest: np.ndarray | None = None) -> np.ndarray:
    if isinstance(x0, Mapping):
        base = np.zeros(len(names)) if rest is None else rest.copy()
        for k, v in x0.items():
            base[names.index(k)] = float(v)
        return base
    x = np.asarray(x0, dtype=float)
    if x.shape != (len(names),):
        raise ValueError(f"x0 needs {len(names)} values")
    return x


def simulate_1dof(params: Mapping[str, float], t, x0) -> dict[str, np.ndarray]:
    """The nonlinear 1-DOF gear from ``x0`` (3 values, or {state: value} with the rest 0),
    sampled at ``t`` (s, increasing, t[0] the start): ``{state: (m,)}``."""
    p = _p(DEFAULTS_1DOF, params)
    x = _integrate(lambda xx: rhs_1dof(p, xx), t, _state_vector(x0, STATES_1DOF), 2e-4)
    return dict(zip(STATES_1DOF, x.T, strict=True))


def matrix_1dof(params: Mapping[str, float]) -> np.ndarray:
    """The thesis's linear 1-DOF state matrix, written out (a check of the right-hand side)."""
    p = _p(DEFAULTS_1DOF, params)
    Iz, s, V = p["Iz"], p["sigma"], p["V"]
    return np.array([
        [0.0, 1.0, 0.0],
        [-p["k_psi"] / Iz, -p["c_psi"] / Iz + p["K"] / (V * Iz),
         p["Fz"] * (p["C_m_alpha"] - p["e"] * p["C_f_alpha"]) / (Iz * s)],
        [V, p["e"] - p["a"], -V / s],
    ])


# --- DST 7th order -----------------------------------------------------------------------------
def rhs_dst7(p: Mapping[str, float], x, moment: float = 0.0):
    psi, dpsi, delta, ddelta, beta, dbeta, y1 = x
    phit = p["phi"] + beta
    e, R, lg, Fz, V, s = p["e"], p["R"], p["lg"], p["Fz"], p["V"], p["sigma"]
    e_eff = e * np.cos(phit) + (R + e * np.sin(phit)) * np.tan(phit)
    theta = psi * np.cos(phit)
    alpha = np.arctan(y1 / s)
    u = np.arctan(p["B_y"] * np.tan(alpha))
    Fy = p["D_y"] * Fz * u * np.cos(p["C_y"] * u)
    Mz = _aligning(alpha, Fz, p["C_m_alpha"])
    ddpsi = (-p["k_psi"] * psi - p["c_psi"] * dpsi + p["K"] * np.cos(phit) / V * dpsi
             - e_eff * Fy + Mz + Fz * np.sin(phit) * e_eff * np.sin(theta) + moment) / p["Iz"]
    dddelta = (-p["k_delta"] * delta - p["c_delta"] * ddelta
               - Fy * np.cos(theta) * lg * np.cos(phit) * np.cos(delta)
               + Fz * e_eff * np.sin(theta)) / p["Ix"]
    ddbeta = (-p["k_beta"] * beta - p["c_beta"] * dbeta - Fy * np.sin(theta) * lg * np.cos(phit)
              + Fz * lg * np.sin(phit)) / p["Iy"]
    dy1 = (V * np.sin(theta) + (e_eff - p["a"]) * dpsi * np.cos(theta) * np.cos(phit)
           - V / s * y1 * np.cos(theta) + lg * np.cos(delta) * ddelta)
    return np.array([dpsi, ddpsi, ddelta, dddelta, dbeta, ddbeta, dy1])


def beta_rest(params: Mapping[str, float]) -> float:
    """β* with k_beta·β = Fz·lg·sin(φ + β) (the fore-aft sag; ψ = δ = y1 = 0 there)."""
    p = _p(DEFAULTS_DST7, params)
    g = lambda b: p["k_beta"] * b - p["Fz"] * p["lg"] * np.sin(p["phi"] + b)
    return float(brentq(g, 0.0, 0.5, xtol=1e-16, rtol=1e-15))


def rest_dst7(params: Mapping[str, float]) -> np.ndarray:
    x = np.zeros(7)
    x[4] = beta_rest(params)
    return x


def simulate_dst7(params: Mapping[str, float], t, x0) -> dict[str, np.ndarray]:
    """The DST 7th-order gear from ``x0`` — 7 absolute values, or {state: value} with the
    others at the rest state (β = β*) — sampled at ``t``: ``{state: (m,)}`` (absolute)."""
    p = _p(DEFAULTS_DST7, params)
    x = _integrate(lambda xx: rhs_dst7(p, xx), t,
                   _state_vector(x0, STATES_DST7, rest_dst7(p)), 5e-4)
    return dict(zip(STATES_DST7, x.T, strict=True))


def jacobian(f, x: np.ndarray, h: float = 1e-30) -> np.ndarray:
    """∂f/∂x by complex steps (exact to rounding for analytic f)."""
    n = x.size
    J = np.empty((n, n))
    for j in range(n):
        xc = x.astype(complex)
        xc[j] += 1j * h
        J[:, j] = np.imag(f(xc)) / h
    return J


def matrix_dst7(params: Mapping[str, float]) -> np.ndarray:
    p = _p(DEFAULTS_DST7, params)
    return jacobian(lambda xx: rhs_dst7(p, xx), rest_dst7(p))


def modes_dst7(params: Mapping[str, float], V: float) -> list[tuple[float, float]]:
    """The oscillatory modes at speed ``V``: (damped frequency |Im λ|/2π in Hz,
    damping ratio −Re λ/|λ|), one per conjugate pair, by increasing frequency."""
    lam = np.linalg.eigvals(matrix_dst7({**params, "V": V}))
    pairs = sorted((abs(z.imag) / (2 * np.pi), -z.real / abs(z)) for z in lam if z.imag > 1e-9)
    return [(float(f), float(zeta)) for f, zeta in pairs]


# --- records -----------------------------------------------------------------------------------
def write_record(path, t: np.ndarray, columns: Mapping[str, np.ndarray]) -> None:
    """A record CSV: header ``t,<state>,...``, one row per sample, full precision."""
    names = list(columns)
    data = np.column_stack([t] + [np.asarray(columns[n]) for n in names])
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(["t", *names]) + "\n")
        fh.writelines(",".join(repr(float(v)) for v in row) + "\n" for row in data)


def write_modal(path, rows: Sequence[tuple[float, float, float]]) -> None:
    """A modal CSV: ``V,frequency_hz,damping_ratio``."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("V,frequency_hz,damping_ratio\n")
        fh.writelines(f"{float(V)!r},{float(f)!r},{float(z)!r}\n" for V, f, z in rows)
