"""Time simulation of the linear and nonlinear shimmy models, open or closed loop.

A closed loop is a plant (linear or nonlinear) with a linear feedback law
(:class:`LinearFeedback`): controller states z' = a·z + b·x and a commanded
moment M = −gain·[x; z]. State feedback (LQR, pole placement) has no
controller states; a PID has an integrator and a derivative-filter state.
An optional :class:`Actuator` limits what reaches the gear:

* ``moment_limit`` saturates the commanded moment at ±M_max (static);
* ``rate_limit`` adds an honest actuator state m (the delivered moment):
  m' = clip((sat(M) − m)/τ, −Ṁ_max, +Ṁ_max), a first-order actuator of time
  constant τ whose slew rate is clipped. It starts at rest (m(0) = 0).

Linear runs without actuator limits are propagated exactly with the matrix
exponential (x_{k+1} = e^{AΔt}·x_k). Nonlinear or limited runs are
integrated by :func:`lagesh.analysis.integration.integrate` under the
:data:`~lagesh.analysis.integration.settings.TIME_HISTORY` settings (fit for
lightly damped ~50 Hz modes).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.dynamics.point import scalar_point
from lagesh.analysis.integration import TIME_HISTORY, integrate
from lagesh.analysis.integration.amplitude import yaw_index
from lagesh.analysis.integration.settings import SAMPLE_DT
from lagesh.analysis.progress import Work, run
from lagesh.analysis.stability.verdict import no_equilibrium_message
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

#: An integrated run is done in this many stretches, each a progress step (and a cancel
#: point); each continues from the last state with the same tolerances.
SEGMENTS = 20
MAX_T_END = 600.0  # s
MAX_SAMPLES = 200_001
#: A state this large means the linear run has diverged beyond meaning.
DIVERGED = 1e6
#: Time constant of the actuator model used with a rate limit (s): a
#: bandwidth of ≈ 800 Hz, far above the ≈ 56 Hz shimmy mode, so the
#: actuator itself barely changes the designed loop.
ACTUATOR_TIME_CONSTANT = 2e-4


@dataclass(frozen=True)
class LinearFeedback:
    """A linear feedback law on the plant state x (n) and controller state z (m).

    z' = a·z + b·x and the commanded moment is M = −gain·[x; z] (Nm).
    The controller starts at z(0) = init·x(0).
    """

    gain: NDArray[np.float64]  #: (n + m,)
    a: NDArray[np.float64]  #: (m, m)
    b: NDArray[np.float64]  #: (m, n)
    init: NDArray[np.float64]  #: (m, n)
    state_names: tuple[str, ...] = ()  #: names of z

    @classmethod
    def state_feedback(cls, gain: ArrayLike) -> LinearFeedback:
        """Static state feedback M = −gain·x (no controller states)."""
        k = np.asarray(gain, dtype=float).reshape(-1)
        n = k.size
        return cls(k, np.zeros((0, 0)), np.zeros((0, n)), np.zeros((0, n)), ())

    @property
    def n_plant(self) -> int:
        return int(self.b.shape[1])

    @property
    def n_controller(self) -> int:
        return int(self.a.shape[0])

    def closed_loop_matrix(self, A: NDArray[np.float64], B: NDArray[np.float64]) -> NDArray[np.float64]:
        """[[A − B·Kx, −B·Kz], [b, a]] for plant matrices A (…, n, n), B (…, n, 1).

        Broadcasts over the leading axes of A and B (a whole grid at once);
        the controller itself is fixed.
        """
        n, m = self.n_plant, self.n_controller
        if A.shape[-1] != n:
            raise LageshInputError(f"feedback is for {n} plant states, the plant has {A.shape[-1]}")
        lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2])
        out = np.zeros(lead + (n + m, n + m))
        out[..., :n, :n] = A - B * self.gain[:n]
        if m:
            out[..., :n, n:] = -B * self.gain[n:]
            out[..., n:, :n] = self.b
            out[..., n:, n:] = self.a
        return out


@dataclass(frozen=True)
class Actuator:
    """What the actuator can deliver: moment saturation and (optionally) slew rate.

    ``None`` means no limit. ``time_constant`` (s) is used only with a
    ``rate_limit``: that needs an actuator state (see the module docstring).
    """

    moment_limit: float | None = None  #: Nm
    rate_limit: float | None = None  #: Nm/s
    time_constant: float = ACTUATOR_TIME_CONSTANT  #: s

    def __post_init__(self) -> None:
        for name, value, unit in (("moment limit", self.moment_limit, "Nm"),
                                  ("rate limit", self.rate_limit, "Nm/s")):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise LageshInputError(f"{name} {value:g} {unit}; allowed: a finite value > 0")
        if not (np.isfinite(self.time_constant) and 0 < self.time_constant <= 1.0):
            raise LageshInputError(
                f"actuator time constant {self.time_constant:g} s; allowed: 0 < τ ≤ 1 s"
            )

    @property
    def limited(self) -> bool:
        return self.moment_limit is not None or self.rate_limit is not None

    @property
    def has_state(self) -> bool:
        """True when the actuator is dynamic (a rate limit is set)."""
        return self.rate_limit is not None


@dataclass(frozen=True)
class Simulation:
    """A time history: ``states[k, i]`` is state ``state_names[i]`` at ``t[k]``."""

    model: GearModel
    nonlinear: bool
    t: NDArray[np.float64]  #: s
    states: NDArray[np.float64]  #: (nt, n) plant states
    state_names: tuple[str, ...]
    moment: NDArray[np.float64] | None = None  #: delivered actuator moment, Nm (controlled runs)
    diverged: bool = False  #: the run was cut where the state exceeded DIVERGED
    commanded_moment: NDArray[np.float64] | None = None  #: −gain·[x; z] before the actuator, Nm
    controller_states: NDArray[np.float64] | None = None  #: (nt, m) controller states z
    controller_state_names: tuple[str, ...] = ()
    actuator: Actuator | None = None  #: the actuator limits of the run (controlled runs)

    @property
    def yaw_name(self) -> str:
        """The state that is the yaw angle ψ (the one called psi, else the first)."""
        return "psi" if "psi" in self.state_names else self.state_names[0]

    @property
    def yaw(self) -> NDArray[np.float64]:
        """The yaw angle ψ over time (see :attr:`yaw_name`)."""
        return self.state(self.yaw_name)

    def state(self, name: str) -> NDArray[np.float64]:
        """One plant or controller state's history by name."""
        if name in self.state_names:
            return self.states[:, self.state_names.index(name)]
        if self.controller_states is not None and name in self.controller_state_names:
            return self.controller_states[:, self.controller_state_names.index(name)]
        raise LageshInputError(
            f"no state {name!r}; allowed: {', '.join(self.state_names + self.controller_state_names)}"
        )


def check_run(psi0: float, t_end: float) -> None:
    """Validate an initial yaw angle (rad) and a run time (s)."""
    if not np.isfinite(psi0) or abs(psi0) > np.pi / 2:
        raise LageshInputError(f"psi0 = {psi0:g} rad; allowed: a finite angle with |psi0| ≤ π/2")
    if not np.isfinite(t_end) or not 0 < t_end <= MAX_T_END:
        raise LageshInputError(f"t_end = {t_end:g} s; allowed: 0 < t_end ≤ {MAX_T_END:g} s")


def initial_state(model: GearModel, psi0: float = 0.1, x0: ArrayLike | None = None,
                  equilibrium: ArrayLike | None = None) -> NDArray[np.float64]:
    """The start as a deviation from the equilibrium: ψ deviated by psi0 and all else at
    equilibrium, or the full (absolute) state ``x0`` checked for length."""
    states = model.states
    n = len(states)
    eq = np.zeros(n) if equilibrium is None else np.asarray(equilibrium, dtype=float)
    if x0 is None:
        x = np.zeros(n)
        x[yaw_index(model)] = psi0
        return x
    x = np.asarray(x0, dtype=float)
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise LageshInputError(f"initial state needs {n} finite values ({', '.join(states)})")
    return x - eq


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


def actuator_rate(commanded: NDArray[np.float64] | float, delivered: NDArray[np.float64] | float,
                  actuator: Actuator) -> NDArray[np.float64]:
    """dm/dt of the rate-limited actuator (Nm/s), before and after clipping.

    Returns the clipped rate; the unclipped one is (sat(M) − m)/τ.
    """
    free = (saturate(commanded, actuator.moment_limit) - np.asarray(delivered)) / actuator.time_constant
    r = actuator.rate_limit
    return free if r is None else np.clip(free, -r, r)


def simulate(model: GearModel, params: GearParameters, **options: Any) -> Simulation:
    """Run :func:`iter_simulate` to completion (same arguments)."""
    return run(iter_simulate(model, params, **options))


def iter_simulate(
    model: GearModel,
    params: GearParameters,
    *,
    psi0: float = 0.1,
    t_end: float = 1.0,
    nonlinear: bool = False,
    x0: ArrayLike | None = None,
    gain: ArrayLike | None = None,
    moment_limit: float | None = None,
    feedback: LinearFeedback | None = None,
    actuator: Actuator | None = None,
) -> Work[Simulation]:
    """Simulate ``model`` from ψ0 (or ``x0``) for ``t_end`` seconds, yielding the fraction done.

    Integrated runs yield after each of :data:`SEGMENTS` stretches of the run
    (a cancel point); exact linear runs are one step.

    Parameters
    ----------
    model, params
        The plant at one operating point (scalar parameters).
    psi0, x0
        Initial yaw angle (rad) with all else 0, or the full initial plant state.
    t_end
        Run time (s).
    nonlinear
        Simulate the nonlinear plant (saturating tyre, sin/cos kept).
    gain
        Shorthand for state feedback M = −gain·x (``feedback`` generalises it).
    feedback
        A linear feedback law (state feedback or a dynamic controller such as a PID).
    moment_limit, actuator
        Actuator limits: ``moment_limit`` (Nm) is shorthand for
        ``Actuator(moment_limit=...)``; pass one or the other.

    Returns
    -------
    Simulation
        Plant states; for a controlled run also the controller states, the
        commanded and the delivered moment (Nm).
    """
    gm = model
    check_run(psi0, t_end)
    params = scalar_point(gm, params, "a simulation needs scalar parameters")
    if gain is not None and feedback is not None:
        raise LageshInputError("give either gain or feedback, not both")
    if moment_limit is not None and actuator is not None:
        raise LageshInputError("give either moment_limit or actuator, not both")
    if actuator is None:
        actuator = Actuator(moment_limit=moment_limit)
    # Everything below runs in deviations ξ = x − x_eq from the equilibrium (the origin for
    # the thesis's models); the states reported are x_eq + ξ.
    lin = gm.linearise(params)
    if not bool(lin.found):
        raise LageshInputError(no_equilibrium_message(gm))
    x_eq = lin.x
    x_init = initial_state(model, psi0, x0, x_eq)
    n = x_init.size
    if gain is not None:
        feedback = LinearFeedback.state_feedback(gain)
    if feedback is not None and feedback.n_plant != n:
        raise LageshInputError(
            f"gain needs {n} plant entries for the {gm.name} model, got {feedback.n_plant}"
        )
    t = time_grid(t_end)
    A, B = lin.matrix(), lin.input_matrix()
    if feedback is None:
        return (yield from _iter_open_loop(gm, params, A, t, x_init, x_eq, nonlinear))

    m = feedback.n_controller
    z_init = feedback.init @ x_init
    w_init = np.concatenate([x_init, z_init] + ([np.zeros(1)] if actuator.has_state else []))
    k = feedback.gain
    if not nonlinear and not actuator.limited:
        w = propagate_linear(feedback.closed_loop_matrix(A, B), w_init, t)
    else:
        f_open = gm.scalar_rhs(params) if nonlinear else None
        b_col = B[:, 0]

        def rhs(tt: float, ww: NDArray[np.float64]) -> NDArray[np.float64]:
            x, z = ww[:n], ww[n : n + m]  # x: the deviation ξ
            cmd = -float(k @ ww[: n + m])
            if actuator.has_state:
                delivered = float(ww[n + m])
                extra = [np.atleast_1d(actuator_rate(cmd, delivered, actuator))]
            else:
                delivered = float(saturate(cmd, actuator.moment_limit))
                extra = []
            dx = (f_open(tt, x_eq + x, delivered) if f_open is not None
                  else A @ x + b_col * delivered)
            dz = feedback.a @ z + feedback.b @ x
            return np.concatenate([dx, dz, *extra])

        w = yield from _iter_integrate(rhs, w_init, t)
    t, w, diverged = _cut_divergence(t, w)
    commanded = -(w[:, : n + m] @ k)
    delivered = w[:, n + m] if actuator.has_state else saturate(commanded, actuator.moment_limit)
    return Simulation(
        gm, nonlinear, t, x_eq + w[:, :n], gm.states, delivered, diverged,
        commanded_moment=commanded,
        controller_states=w[:, n : n + m],
        controller_state_names=feedback.state_names,
        actuator=actuator,
    )


def _iter_integrate(rhs: object, w0: NDArray[np.float64],
                    t: NDArray[np.float64]) -> Work[NDArray[np.float64]]:
    """The run over the sample grid ``t`` in :data:`SEGMENTS` stretches, yielding after each.

    Each stretch continues from the last state; the run stops where the state
    exceeds :data:`DIVERGED` (the remaining samples stay NaN).
    """
    def blow_up(tt: float, ww: NDArray[np.float64]) -> float:
        return DIVERGED - float(np.max(np.abs(ww)))

    blow_up.terminal = True  # type: ignore[attr-defined]
    w = np.full((t.size, w0.size), np.nan)
    w[0] = w0
    bounds = np.unique(np.linspace(0, t.size - 1, SEGMENTS + 1).round().astype(int))
    state = w0
    for a, b in pairwise(bounds):
        sol = integrate(rhs, (t[a], t[b]), state, TIME_HISTORY,  # type: ignore[arg-type]
                        t_eval=t[a : b + 1], events=blow_up)
        w[a : a + sol.y.shape[1]] = sol.y.T
        if sol.status == 1 or sol.y.shape[1] < b - a + 1:
            break  # diverged: the rest stays NaN
        state = sol.y[:, -1]
        yield b / (t.size - 1)
    return w


def _iter_open_loop(gm: GearModel, params: GearParameters, A: NDArray[np.float64],
                    t: NDArray[np.float64], x_init: NDArray[np.float64], x_eq: NDArray[np.float64],
                    nonlinear: bool) -> Work[Simulation]:
    if nonlinear:
        f_open = gm.scalar_rhs(params)
        x = yield from _iter_integrate(lambda tt, xx: f_open(tt, x_eq + xx, 0.0), x_init, t)
    else:
        x = propagate_linear(A, x_init, t)
    t, x, diverged = _cut_divergence(t, x)
    return Simulation(gm, nonlinear, t, x_eq + x, gm.states, None, diverged)
