"""Time simulation of the linear and nonlinear shimmy models.

Linear runs without actuator limits are propagated exactly with the matrix
exponential (x_{k+1} = e^{AΔt}·x_k). Nonlinear or saturated runs use
solve_ivp (DOP853) with tolerances fit for lightly damped ~50 Hz modes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from lagesh.errors import LageshInputError
from lagesh.models import STATE_NAMES, GearParameters, check_model, state_matrices
from lagesh.models.nonlinear import nonlinear_rhs

#: solve_ivp settings: the shimmy mode is ~50 Hz and lightly damped, so the
#: step is capped at 1/20 of its period and the tolerances are tight.
RTOL = 1e-8
ATOL = 1e-10
MAX_STEP = 1e-3  # s
#: Output sample spacing: ≥ 40 samples per 50 Hz period.
SAMPLE_DT = 5e-4  # s
MAX_T_END = 600.0  # s
MAX_SAMPLES = 200_001
#: A state this large means the linear run has diverged beyond meaning.
DIVERGED = 1e6


@dataclass(frozen=True)
class Simulation:
    """A time history: ``states[k, i]`` is state ``state_names[i]`` at ``t[k]``."""

    model: str
    nonlinear: bool
    t: NDArray[np.float64]  #: s
    states: NDArray[np.float64]  #: (nt, n)
    state_names: tuple[str, ...]
    moment: NDArray[np.float64] | None = None  #: actuator moment, Nm (controlled runs)
    diverged: bool = False  #: the run was cut where the state exceeded DIVERGED

    def state(self, name: str) -> NDArray[np.float64]:
        return self.states[:, self.state_names.index(name)]


def check_run(psi0: float, t_end: float) -> None:
    """Validate an initial yaw angle (rad) and a run time (s)."""
    if not np.isfinite(psi0) or abs(psi0) > np.pi / 2:
        raise LageshInputError(f"psi0 = {psi0:g} rad; allowed: a finite angle with |psi0| ≤ π/2")
    if not np.isfinite(t_end) or not 0 < t_end <= MAX_T_END:
        raise LageshInputError(f"t_end = {t_end:g} s; allowed: 0 < t_end ≤ {MAX_T_END:g} s")


def initial_state(model: str, psi0: float = 0.1, x0: ArrayLike | None = None) -> NDArray[np.float64]:
    """x0 with ψ = psi0 and all else 0, or ``x0`` checked for length."""
    n = len(STATE_NAMES[check_model(model)])
    if x0 is None:
        x = np.zeros(n)
        x[0] = psi0
        return x
    x = np.asarray(x0, dtype=float)
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise LageshInputError(
            f"initial state needs {n} finite values ({', '.join(STATE_NAMES[model])})"
        )
    return x


def time_grid(t_end: float) -> NDArray[np.float64]:
    n = int(min(MAX_SAMPLES, max(201, np.ceil(t_end / SAMPLE_DT) + 1)))
    return np.linspace(0.0, t_end, n)


def _cut_divergence(t: NDArray[np.float64], x: NDArray[np.float64]) -> tuple[NDArray, NDArray, bool]:
    bad = ~np.all(np.isfinite(x) & (np.abs(x) < DIVERGED), axis=1)
    if not np.any(bad):
        return t, x, False
    k = max(2, int(np.argmax(bad)))
    return t[:k], x[:k], True


def propagate_linear(A: NDArray[np.float64], x0: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact samples of x' = A·x on the evenly spaced grid ``t``."""
    phi = scipy.linalg.expm(A * (t[1] - t[0]))
    x = np.full((t.size, x0.size), np.nan)
    x[0] = x0
    for k in range(1, t.size):
        x[k] = phi @ x[k - 1]
        if not np.all(np.abs(x[k]) < DIVERGED):
            break  # the rest stays NaN; _cut_divergence trims it
    return x


def saturate(moment: NDArray[np.float64] | float, limit: float | None) -> NDArray[np.float64]:
    """Clip a commanded moment to ±limit (no clipping for ``None``)."""
    m = np.asarray(moment, dtype=float)
    return m if limit is None else np.clip(m, -limit, limit)


def simulate(
    model: str,
    params: GearParameters,
    *,
    psi0: float = 0.1,
    t_end: float = 1.0,
    nonlinear: bool = False,
    x0: ArrayLike | None = None,
    gain: ArrayLike | None = None,
    moment_limit: float | None = None,
) -> Simulation:
    """Simulate ``model`` from ψ0 (or ``x0``) for ``t_end`` seconds.

    With ``gain`` the loop is closed by state feedback M = −gain·x (saturated
    at ±``moment_limit`` Nm if given) and the moment history is returned.
    """
    check_model(model)
    check_run(psi0, t_end)
    if params.shape != ():
        raise LageshInputError("a simulation needs scalar parameters")
    if moment_limit is not None and not (np.isfinite(moment_limit) and moment_limit > 0):
        raise LageshInputError(f"moment limit {moment_limit:g} Nm; allowed: a finite value > 0")
    x_init = initial_state(model, psi0, x0)
    n = x_init.size
    k = None if gain is None else np.asarray(gain, dtype=float).reshape(-1)
    if k is not None and k.size != n:
        raise LageshInputError(f"gain needs {n} entries for the {model} model, got {k.size}")
    t = time_grid(t_end)
    A, B = state_matrices(model, params)
    if not nonlinear and moment_limit is None:
        Acl = A if k is None else A - B @ k[None, :]
        x = propagate_linear(Acl, x_init, t)
    else:
        f_open = nonlinear_rhs(model, params) if nonlinear else None

        def rhs(tt: float, xx: NDArray[np.float64]) -> NDArray[np.float64]:
            m = 0.0 if k is None else saturate(-(k @ xx), moment_limit)
            if f_open is not None:
                return f_open(tt, xx, m)
            return A @ xx + B[:, 0] * m

        def blow_up(tt: float, xx: NDArray[np.float64]) -> float:
            return DIVERGED - float(np.max(np.abs(xx)))

        blow_up.terminal = True  # type: ignore[attr-defined]
        sol = scipy.integrate.solve_ivp(
            rhs, (0.0, t_end), x_init, method="DOP853", t_eval=t,
            rtol=RTOL, atol=ATOL, max_step=MAX_STEP, events=blow_up,
        )
        if sol.status == -1:
            raise LageshInputError(f"integration failed: {sol.message}")
        x = np.full((t.size, n), np.nan)
        x[: sol.y.shape[1]] = sol.y.T
    t, x, diverged = _cut_divergence(t, x)
    moment = None if k is None else saturate(-(x @ k), moment_limit)
    return Simulation(model, nonlinear, t, x, STATE_NAMES[model], moment, diverged)
