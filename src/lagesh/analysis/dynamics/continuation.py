"""Periodic orbits by continuation: stable and unstable limit cycles along a parameter.

Simulating until the motion settles finds only *stable* cycles. Here every
cycle born at a Hopf point is followed as the swept parameter p changes,
stable or not, the way AUTO-07p does — but by **shooting** on the flow
rather than by collocation, because the tyres' ``clip``/``where`` make the
right-hand side only piecewise smooth and an adaptive integrator steps over
the kinks without losing accuracy.

* **Hopf points** come from :func:`~lagesh.analysis.stability.critical.critical_values`
  (exact where A is polynomial in p). At each, the first Lyapunov
  coefficient l₁ (Kuznetsov's formula, with the multilinear forms B and C
  taken as central differences of the *exact* Jacobian) says whether it is
  *supercritical* (l₁ < 0: small stable cycles are born on the side where the
  equilibrium is unstable) or *subcritical* (l₁ > 0: unstable cycles on the
  stable side).
* **Cycles**: unknowns (x₀, T, p) with the equations φ(T; x₀, p) − x₀ = 0
  (periodicity), a phase condition (x₀ on the plane through the previous
  cycle's x₀ normal to the flow there) and the pseudo-arclength condition.
  Newton's method uses the monodromy matrix M = ∂φ/∂x₀ and the sensitivity
  ∂φ/∂p from the variational equations, integrated with the flow (DOP853,
  tight tolerances). The step length adapts to Newton's convergence.
* **Stability** from the Floquet multipliers, the eigenvalues of M: one is
  1 (the flow direction; how close it comes is reported as a check), and
  the cycle is stable when every other lies inside the unit circle by more
  than :data:`FLOQUET_BAND` (dst7's nearly undamped fore-aft mode keeps
  multipliers within 2·10⁻³ of the circle: the band must be much tighter).
* **Special points** where the number of multipliers outside the circle
  changes: a real one through +1 where p turns back (**fold** of cycles),
  through −1 (**period doubling**), a complex pair (**torus**,
  Neimark–Sacker); each located by interpolating the crossing multiplier's
  distance to the circle along the branch.
* **Bistable** stretches of p: a stable cycle coexists with the stable
  equilibrium — a large enough disturbance starts a shimmy that never stops.

The amplitude of a cycle is the largest value of ψ over it minus ψ at the
equilibrium (rad).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.integrate
from numpy.typing import NDArray

from lagesh.analysis.axes import check_sweep_range
from lagesh.analysis.dynamics.simulation import yaw_index
from lagesh.analysis.stability.critical import CriticalValues, critical_values
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters, fixed_values, get_model

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Integration tolerances of the shooting (relative, absolute).
RTOL, ATOL = 1e-10, 1e-12
#: A non-trivial multiplier counts as outside the unit circle when |μ| > 1 + this.
FLOQUET_BAND = 1e-6
#: Newton: converged when the scaled step is below this.
NEWTON_TOL = 1e-7
MAX_NEWTON = 8
#: Samples of ψ over a cycle, for its amplitude.
AMPLITUDE_SAMPLES = 129
#: Step of the central differences of the Jacobian that give B and C (state units).
LYAPUNOV_STEP = 1e-4
#: Relative step of the central difference of d Re λ / dp.
SLOPE_STEP = 1e-6
#: |l₁| below this (relative to ω) is too close to zero to call the Hopf point either way.
DEGENERATE = 1e-9
#: A fold: p turns back (a real multiplier through +1); period doubling: one through −1;
#: torus (Neimark–Sacker): a complex pair; branch point: a real one through +1 while p
#: goes on (a symmetry-breaking pitchfork of cycles).
KINDS = ("fold", "period-doubling", "torus", "branch-point")
#: Locating a special point: at most this many corrections, to this relative step.
LOCATE_ITERATIONS = 30
LOCATE_TOL = 1e-6


@dataclass(frozen=True)
class ContinuationSettings:
    """How a branch is followed (step lengths in scaled units: p over its range,
    T over the Hopf period, states in their own units)."""

    max_points: int = 400  #: per branch
    step: float = 0.01  #: first step
    step_min: float = 1e-6
    step_max: float = 0.1
    start_amplitude: float = 1e-3  #: ψ amplitude of the first cycle off the Hopf point (rad)
    max_amplitude: float = math.pi / 2  #: a branch ends beyond this ψ amplitude (rad)
    max_period_factor: float = 20.0  #: … or when T exceeds this × the Hopf period

    def __post_init__(self) -> None:
        checks = [(isinstance(self.max_points, int) and 2 <= self.max_points <= 5000,
                   f"max_points = {self.max_points!r}; allowed: an integer from 2 to 5000"),
                  (0 < self.step_min <= self.step <= self.step_max <= 1,
                   "steps must satisfy 0 < step_min ≤ step ≤ step_max ≤ 1"),
                  (0 < self.start_amplitude < self.max_amplitude <= math.pi,
                   "amplitudes must satisfy 0 < start_amplitude < max_amplitude ≤ π")]
        for ok, message in checks:
            if not ok:
                raise LageshInputError(message)


@dataclass(frozen=True)
class HopfPoint:
    """Where a complex pair of the equilibrium crosses the imaginary axis."""

    value: float  #: of the swept parameter
    frequency_hz: float
    lyapunov_coefficient: float  #: first Lyapunov coefficient l₁ (normalised eigenvectors)
    stabilising: bool | None  #: the equilibrium becomes stable as p rises (None: a further mode)
    slope: float  #: d Re λ / dp of the crossing pair
    yaw: int  #: index of ψ in the states
    equilibrium: Array = field(repr=False)  #: (n,)
    eigenvector: CArray = field(repr=False)  #: q with A q = iω q, |q| = 1

    @property
    def cycle_side(self) -> int:
        """+1 when the small cycles are born for p above the Hopf point, −1 below
        (from the normal form: r² = −(d Re λ/dp)(p − p_H) / (ω l₁)); 0 if degenerate."""
        if self.criticality == "degenerate" or self.slope == 0:
            return 0
        return 1 if -self.slope / self.lyapunov_coefficient > 0 else -1

    def predicted_amplitude(self, value: float) -> float:
        """The ψ amplitude of the small cycle at ``value`` by the normal form
        (2 r |q_ψ|); nan on the side without cycles. Exact as ``value`` → p_H."""
        omega = 2 * math.pi * self.frequency_hz
        r2 = -self.slope * (value - self.value) / (omega * self.lyapunov_coefficient)
        if not r2 >= 0:
            return math.nan
        return 2 * math.sqrt(r2) * abs(self.eigenvector[self.yaw])

    @property
    def criticality(self) -> str:
        """"supercritical" (l₁ < 0), "subcritical" (l₁ > 0) or "degenerate" (l₁ ≈ 0)."""
        scale = 2 * math.pi * self.frequency_hz
        if abs(self.lyapunov_coefficient) <= DEGENERATE * max(scale, 1.0):
            return "degenerate"
        return "supercritical" if self.lyapunov_coefficient < 0 else "subcritical"

    def as_dict(self) -> dict[str, Any]:
        side = {1: "above", -1: "below", 0: None}[self.cycle_side]
        return {"value": self.value, "frequency_hz": self.frequency_hz,
                "criticality": self.criticality,
                "lyapunov_coefficient": self.lyapunov_coefficient, "cycles_born": side}


@dataclass(frozen=True)
class CyclePoint:
    """One periodic orbit on a branch."""

    value: float  #: of the swept parameter
    period: float  #: s
    amplitude: float  #: max ψ over the cycle − ψ at the equilibrium (rad)
    stable: bool
    multipliers: CArray = field(repr=False)  #: Floquet multipliers, the trivial one first
    x0: Array = field(repr=False)  #: the state where the cycle crosses its phase plane
    trivial_error: float = 0.0  #: |trivial multiplier − 1| (a check of the computation)

    @property
    def unstable_multipliers(self) -> int:
        return int(np.count_nonzero(np.abs(self.multipliers[1:]) > 1 + FLOQUET_BAND))

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "amplitude": self.amplitude, "period": self.period,
                "stable": self.stable}


@dataclass(frozen=True)
class SpecialPoint:
    """A bifurcation of cycles on a branch."""

    kind: str  #: "fold", "period-doubling", "torus" or "branch-point" (see :data:`KINDS`)
    value: float
    amplitude: float
    period: float
    multipliers: CArray = field(repr=False)  #: at the located point, the trivial one first
    located: bool = True  #: False: the location search stopped short (the nearest cycle)
    after: int = 0  #: index on the branch of the cycle just before it
    x0: Array = field(default_factory=lambda: np.zeros(0), repr=False)  #: a state on it

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "value": self.value, "amplitude": self.amplitude,
                "period": self.period, "located": self.located}


@dataclass(frozen=True)
class Branch:
    """The cycles born at one Hopf point, in the order they were followed."""

    hopf: HopfPoint
    points: tuple[CyclePoint, ...]
    special: tuple[SpecialPoint, ...]
    end: str  #: why it ended (left the range, amplitude too large, …)
    repeats: float | None = None  #: the Hopf value of the branch this one is (reversed)
    ends_at: float | None = None  #: the Hopf value it shrank to at its end, if it did
    seconds: float = 0.0  #: wall time it took to follow

    def as_dict(self) -> dict[str, Any]:
        return {"from_hopf": self.hopf.value, "points": [p.as_dict() for p in self.points],
                "special": [s.as_dict() for s in self.special], "end": self.end}


@dataclass(frozen=True)
class Orbit:
    """One continued cycle over a period."""

    cycle: CyclePoint
    t: Array  #: s, from 0 to the period
    states: Array  #: (n, samples)
    state_names: tuple[str, ...]
    yaw: int  #: row of ψ


@dataclass(frozen=True)
class Continuation:
    """Every Hopf point along the sweep, the branch of cycles from each, and the bistable
    stretches (a stable cycle beside the stable equilibrium)."""

    model: str
    name: str
    lo: float
    hi: float
    fixed: dict[str, float]
    critical: CriticalValues
    hopf: tuple[HopfPoint, ...]
    branches: tuple[Branch, ...]
    bistable: tuple[tuple[float, float], ...]
    params: GearParameters = field(repr=False)  #: of the run (the swept one at its default)
    searched: tuple[float, float] = (math.nan, math.nan)  #: where Hopf points were looked for

    def in_range(self, value: float) -> bool:
        return self.lo <= value <= self.hi

    @property
    def relevant_branches(self) -> tuple[Branch, ...]:
        """Each branch once (not again from its other end), and only those with a cycle
        in the range."""
        return tuple(b for b in self.branches if b.repeats is None
                     and any(self.in_range(c.value) for c in b.points))

    def cycles_at(self, value: float) -> tuple[CyclePoint, ...]:
        """Every continued cycle at exactly ``value`` of the swept parameter — one where a
        branch crosses it — each corrected by Newton (p held) from the nearer continued
        cycle. Raises :class:`LageshInputError` if a correction does not converge."""
        if not math.isfinite(value):
            raise LageshInputError(f"{self.name} = {value!r}; allowed: a finite number")
        m = get_model(self.model)
        follower = _Follower(m, self.params, self.name, *self.searched,
                             ContinuationSettings())
        out = []
        for b in self.relevant_branches:
            for u, v in itertools.pairwise(b.points):
                if (u.value - value) * (v.value - value) > 0 or u.value == v.value:
                    continue
                start = u if abs(u.value - value) <= abs(v.value - value) else v
                w = follower.w = follower.scales(start.period)
                X = np.concatenate([start.x0, [start.period, start.value]])
                tangent = np.zeros(X.size)
                tangent[-1] = 1.0 / w[-1]  # along p, of unit weighted length
                ds = w[-1] * (value - start.value)
                f = follower.flow.rhs(start.x0, start.value)
                try:
                    Xn, Jm, psi = follower.correct(X + ds * tangent, f / np.linalg.norm(f),
                                                   start.x0, tangent, X, ds, w)
                except _NoConvergence as exc:
                    raise LageshInputError(
                        f"the cycle at {self.name} = {value:g} next to the continued one at "
                        f"{start.value:.6g} did not converge ({exc})") from None
                out.append(follower._cycle(follower.state(Xn, Jm, psi)))
        return tuple(out)

    def orbit(self, cycle: CyclePoint, samples: int = 401) -> Orbit:
        """The states over one period of ``cycle`` (a point of one of the branches)."""
        m = get_model(self.model)
        flow = _Flow(m, self.params, self.name)
        t = np.linspace(0.0, cycle.period, samples)
        sol = scipy.integrate.solve_ivp(
            lambda _t, x: flow.rhs(x, cycle.value), (0.0, cycle.period), cycle.x0,
            method="DOP853", rtol=RTOL, atol=ATOL, t_eval=t)
        if sol.status != 0:
            raise LageshInputError(f"the cycle could not be integrated: {sol.message}")
        return Orbit(cycle, t, sol.y, tuple(m.states), flow.yaw)

    def as_dict(self) -> dict[str, Any]:
        return {"model": self.model,
                "sweep": {"name": self.name, "min": self.lo, "max": self.hi},
                "hopf_searched": list(self.searched),
                "hopf": [h.as_dict() | {"in_range": self.in_range(h.value)} for h in self.hopf],
                "branches": [b.as_dict() for b in self.branches],
                "bistable": [list(iv) for iv in self.bistable],
                "equilibrium_unstable_intervals": [list(iv) for iv in
                                                   self.critical.unstable_intervals],
                "fixed": self.fixed}


# --- the flow and its derivatives ---------------------------------------------------


class _Flow:
    """φ(T; x₀, p) with its monodromy matrix and its sensitivity to the parameters
    ``names`` (one for a branch of cycles, two for a curve of folds)."""

    def __init__(self, model: GearModel, params: GearParameters, *names: str) -> None:
        self.model = model
        self.c = model.compiled
        self.n = model.n_states
        self.names = list(model.parameter_names)
        self.indices = [self.names.index(nm) for nm in names]
        self.values = [float(v) for v in params.as_dict(self.names).values()]
        self.f = self.c.rhs_scalar
        self.J = self.c.jacobian_scalar
        self.fps = [self.c.parameter_column(nm) for nm in names]
        self.parts = self.c.flow_parts(tuple(names))  #: f, J and the ∂f/∂p in one call
        self.yaw = yaw_index(model.name)

    def args(self, p: float | Sequence[float]) -> list[float]:
        v = list(self.values)
        for i, val in zip(self.indices, np.atleast_1d(np.asarray(p, dtype=float))):
            v[i] = float(val)
        return v

    def rhs(self, x: Array, p: float | Sequence[float]) -> Array:
        return np.array(self.f(*x, *self.args(p), 0.0))

    def jacobian(self, x: Array, p: float | Sequence[float]) -> Array:
        return np.array(self.J(*x, *self.args(p), 0.0)).reshape(self.n, self.n)

    def shoot(self, x0: Array, T: float, p: float | Sequence[float], variational: bool,
              samples: int = 0) -> tuple[Array, Array | None, Array | None, Array | None]:
        """(φ(T), M, ∂φ/∂p, ψ at ``samples`` evenly spaced times over [0, T]); ∂φ/∂p is
        (n,) for one parameter, (n, k) for k."""
        n, k = self.n, len(self.fps)
        a = self.args(p)
        f, parts = self.f, self.parts
        nn = n + n * n
        if variational:
            def rhs(_t: float, y: Array) -> Array:
                # Python floats: math's functions take them twice as fast as numpy scalars.
                out = np.array(parts(*y[:n].tolist(), *a, 0.0))
                Jx = out[n:nn].reshape(n, n)
                dW = Jx @ y[n:].reshape(n, n + k)
                dW[:, n:] += out[nn:].reshape(k, n).T
                return np.concatenate([out[:n], dW.ravel()])

            W0 = np.zeros((n, n + k))
            W0[:, :n] = np.eye(n)
            y0 = np.concatenate([x0, W0.ravel()])
        else:
            def rhs(_t: float, y: Array) -> Array:
                return np.array(f(*y.tolist(), *a, 0.0))

            y0 = np.asarray(x0, dtype=float)
        t_eval = np.linspace(0.0, T, samples) if samples else None
        sol = scipy.integrate.solve_ivp(rhs, (0.0, T), y0, method="DOP853", rtol=RTOL,
                                        atol=ATOL, t_eval=t_eval)
        if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
            raise _NoConvergence(f"integration failed: {sol.message}")
        yT = sol.y[:, -1]
        psi = sol.y[self.yaw] if samples else None
        if not variational:
            return yT, None, None, psi
        W = yT[n:].reshape(n, n + k)
        sens = W[:, n] if k == 1 else W[:, n:]
        return yT[:n], W[:, :n], sens, psi


class _NoConvergence(Exception):
    """A Newton correction or integration that did not converge (the step is retried)."""


# --- Hopf points and their criticality ---------------------------------------------


def _multilinear(flow: _Flow, x: Array, p: float) -> tuple[Any, Any]:
    """B(u, v) and C(u, v, w) at x as functions of real vectors, by central differences
    of the exact Jacobian (second and third derivatives of f)."""
    h = LYAPUNOV_STEP

    def B(u: Array, v: Array) -> Array:
        return (flow.jacobian(x + h * u, p) - flow.jacobian(x - h * u, p)) @ v / (2 * h)

    def C(u: Array, v: Array, w: Array) -> Array:
        J = flow.jacobian
        return ((J(x + h * u + h * v, p) - J(x + h * u - h * v, p)
                 - J(x - h * u + h * v, p) + J(x - h * u - h * v, p)) @ w) / (4 * h * h)

    return B, C


def _complex(form: Any, *args: CArray) -> CArray:
    """A real multilinear form applied to complex vectors (expanded by linearity)."""
    parts = [(a.real, a.imag) for a in args]
    out = np.zeros(len(args[0]), dtype=complex)
    for choice in range(2 ** len(args)):
        vecs, power = [], 0
        for k, (re, im) in enumerate(parts):
            if choice >> k & 1:
                vecs.append(im)
                power += 1
            else:
                vecs.append(re)
        out += (1j ** power) * form(*vecs)
    return out


def first_lyapunov(A: Array, B: Any, C: Any, omega: float) -> tuple[float, CArray]:
    """l₁ at a Hopf point (Kuznetsov, Elements of Applied Bifurcation Theory, (3.20))
    and the normalised eigenvector q (A q = iω q)."""
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    k = int(np.argmin(np.abs(lam - 1j * omega)))
    q = V[:, k] / np.linalg.norm(V[:, k])
    lamT, W = np.linalg.eig(A.T)
    j = int(np.argmin(np.abs(lamT + 1j * omega)))
    pvec = W[:, j]
    pvec = pvec / np.conj(np.conj(pvec) @ q)  # ⟨p, q⟩ = p̄ᵀ q = 1
    qb = np.conj(q)
    I = np.eye(n)
    h11 = np.linalg.solve(A, _complex(B, q, qb))
    h20 = np.linalg.solve(2j * omega * I - A, _complex(B, q, q))
    c1 = (np.conj(pvec) @ _complex(C, q, q, qb) - 2 * (np.conj(pvec) @ _complex(B, q, h11.astype(complex)))
          + np.conj(pvec) @ _complex(B, qb, h20))
    return float(np.real(c1) / (2 * omega)), q


def hopf_points(model: GearModel, params: GearParameters, critical: CriticalValues,
                flow: _Flow) -> tuple[HopfPoint, ...]:
    """Every Hopf crossing of the sweep, with its criticality."""
    out = []
    for c in (*critical.crossings, *critical.mode_crossings):
        if c.kind != "hopf":
            continue
        lin = model.linearise(params.replace(**{critical.name: c.value}))
        if not bool(lin.found):
            continue
        x = np.asarray(lin.x, dtype=float)
        A = lin.matrix()
        omega = 2 * math.pi * c.frequency_hz
        B, Cf = _multilinear(flow, x, c.value)
        l1, q = first_lyapunov(A, B, Cf, omega)
        stabilising = None if not c.changes_stability else c.direction == "stabilising"
        slope = _eigenvalue_slope(model, params, critical, c.value, omega)
        out.append(HopfPoint(c.value, c.frequency_hz, l1, stabilising, slope, flow.yaw, x, q))
    return tuple(sorted(out, key=lambda h: h.value))


def _eigenvalue_slope(model: GearModel, params: GearParameters, critical: CriticalValues,
                      value: float, omega: float) -> float:
    """d Re λ / dp of the pair crossing at iω, by a central difference."""
    h = SLOPE_STEP * max(abs(value), critical.hi - critical.lo)
    re = []
    for v in (value - h, value + h):
        lin = model.linearise(params.replace(**{critical.name: v}))
        lam = np.linalg.eigvals(lin.matrix())
        re.append(float(lam[int(np.argmin(np.abs(lam - 1j * omega)))].real))
    return (re[1] - re[0]) / (2 * h)


# --- following a branch ----------------------------------------------------------


def _peak(psi: Array) -> float:
    """The largest ψ of a sampled cycle, refined by a parabola through three samples."""
    k = int(np.argmax(psi))
    top = float(psi[k])
    if 0 < k < psi.size - 1:
        y0, y1, y2 = psi[k - 1], psi[k], psi[k + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            top = float(y1 - 0.125 * (y2 - y0) ** 2 / den)
    return top


@dataclass
class _State:
    """A converged cycle in the unknowns X = (x₀, T, p) and its derived quantities."""

    X: Array
    tangent: Array  #: unit tangent of the branch (weighted norm), along the continuation
    multipliers: CArray  #: the trivial one first
    amplitude: float
    offset: Array  #: x₀ minus the equilibrium at p: flips where the branch passes a Hopf point

    @property
    def x0(self) -> Array:
        return self.X[:-2]

    @property
    def T(self) -> float:
        return float(self.X[-2])

    @property
    def p(self) -> float:
        return float(self.X[-1])

    @property
    def p_slope(self) -> float:
        """dp/ds: changes sign at a fold."""
        return float(self.tangent[-1])


def _multipliers(M: Array) -> tuple[CArray, float]:
    """Floquet multipliers with the trivial one (closest to 1) first, and its distance to 1."""
    mu = np.linalg.eigvals(M)
    k = int(np.argmin(np.abs(mu - 1.0)))
    ordered = np.concatenate([mu[k:k + 1], np.delete(mu, k)])
    return ordered, float(abs(mu[k] - 1.0))


class _Follower:
    def __init__(self, model: GearModel, params: GearParameters, name: str, lo: float,
                 hi: float, settings: ContinuationSettings) -> None:
        self.model, self.params, self.name = model, params, name
        self.lo, self.hi, self.s = lo, hi, settings
        self.flow = _Flow(model, params, name)
        self.n = model.n_states
        self.yaw = self.flow.yaw
        self.hopf: tuple[HopfPoint, ...] = ()
        self.iterations = 0  #: Newton iterations of the last correction
        self.w = np.ones(self.n + 2)  #: arclength weights of the branch being followed

    def equilibrium(self, p: float) -> Array:
        lin = self.model.linearise(self.params.replace(**{self.name: p}))
        if not bool(lin.found):
            return np.full(self.n, math.nan)
        return np.asarray(lin.x, dtype=float)

    def scales(self, T_hopf: float) -> Array:
        """Weights of (x₀, T, p) in the arclength: states 1, T over the Hopf period,
        p over its range."""
        return np.concatenate([np.ones(self.n), [1.0 / T_hopf, 1.0 / (self.hi - self.lo)]])

    def residual(self, X: Array, normal: Array, anchor: Array, tangent: Array | None,
                 X_prev: Array | None, ds: float, w: Array,
                 amplitude_condition: tuple[Array, float] | None,
                 variational: bool, samples: bool = True,
                 ) -> tuple[Array, Array | None, Array, Array | None]:
        """(G, Newton matrix or None, φ(T), ψ samples if asked for): the equations at X."""
        n = self.n
        x0, T, p = X[:n], X[n], X[n + 1]
        if not (T > 0 and math.isfinite(p)):
            raise _NoConvergence("left the admissible region")
        xT, M, sp_, psi = self.flow.shoot(x0, T, p, variational,
                                          samples=AMPLITUDE_SAMPLES if samples else 0)
        G = np.concatenate([xT - x0, [normal @ (x0 - anchor)], [0.0]])
        if amplitude_condition is not None:
            direction, eps = amplitude_condition
            G[n + 1] = direction @ (x0 - anchor) - eps
        else:
            assert tangent is not None and X_prev is not None
            G[n + 1] = (w * tangent) @ (w * (X - X_prev)) - ds
        if not variational:
            return G, None, xT, psi
        assert M is not None and sp_ is not None
        Jm = np.zeros((n + 2, n + 2))
        Jm[:n, :n] = M - np.eye(n)
        Jm[:n, n] = self.flow.rhs(xT, p)
        Jm[:n, n + 1] = sp_
        Jm[n, :n] = normal
        if amplitude_condition is not None:
            Jm[n + 1, :n] = amplitude_condition[0]
        else:
            assert tangent is not None
            Jm[n + 1] = w * w * tangent
        return G, Jm, xT, psi

    def correct(self, X: Array, normal: Array, anchor: Array, tangent: Array | None,
                X_prev: Array | None, ds: float, w: Array,
                amplitude_condition: tuple[Array, float] | None = None,
                ) -> tuple[Array, Array, Array]:
        """Newton on (x₀, T, p): (solution, Newton matrix there, ψ samples over the cycle).

        Each iteration integrates the variational equations with the flow; the
        last step is below :data:`NEWTON_TOL`, so the monodromy matrix of the
        iteration before it is that of the solution to the same accuracy — no
        further integration is needed for the Floquet multipliers.
        """
        args = (normal, anchor, tangent, X_prev, ds, w, amplitude_condition)
        previous = math.inf
        for k in range(MAX_NEWTON):
            # ψ over the cycle (for the amplitude) only when this is likely the last iteration.
            G, Jm, _, psi = self.residual(X, *args, variational=True, samples=previous < 1e-3)
            assert Jm is not None
            try:
                dX = np.linalg.solve(Jm, -G)
            except np.linalg.LinAlgError:
                raise _NoConvergence("singular Newton matrix") from None
            size = float(np.max(np.abs(w * dX)))
            if k >= 1 and size > 0.5 * previous:
                raise _NoConvergence("Newton is not converging")  # a shorter step will
            X = X + dX
            if size < NEWTON_TOL:
                self.iterations = k + 1
                if psi is None:
                    psi = self.flow.shoot(X[:self.n], X[self.n], X[self.n + 1], False,
                                          samples=AMPLITUDE_SAMPLES)[3]
                assert psi is not None
                return X, Jm, psi
            previous = size
        raise _NoConvergence("Newton did not converge")

    def state(self, X: Array, Jm: Array, psi: Array) -> _State:
        """The cycle at a converged X; ``Jm`` is its Newton matrix, whose last row fixes
        the orientation of the tangent (the previous tangent, or the start direction)."""
        n = self.n
        mu, _ = _multipliers(Jm[:n, :n] + np.eye(n))
        rhs = np.zeros(n + 2)
        rhs[-1] = 1.0
        try:
            z = np.linalg.solve(Jm, rhs)
        except np.linalg.LinAlgError:
            raise _NoConvergence("singular Newton matrix") from None
        tangent = z / np.linalg.norm(self.w * z)
        x_eq = self.equilibrium(float(X[n + 1]))
        return _State(X.copy(), tangent, mu, _peak(psi) - x_eq[self.yaw], X[:n] - x_eq)

    def step(self, last: _State, ds: float) -> _State:
        """The cycle a pseudo-arclength step ``ds`` along the branch from ``last``."""
        f_last = self.flow.rhs(last.x0, last.p)
        normal = f_last / np.linalg.norm(f_last)
        X, Jm, psi = self.correct(last.X + ds * last.tangent, normal, last.x0, last.tangent,
                                  last.X, ds, self.w)
        return self.state(X, Jm, psi)

    def follow(self, hopf: HopfPoint) -> Generator[float, None, Branch]:
        s = self.s
        omega = 2 * math.pi * hopf.frequency_hz
        T_h = 2 * math.pi / omega
        w = self.w = self.scales(T_h)
        # q turned so that ψ's component is real: x_eq + ε·Re q is where ψ is largest, and
        # the flow there runs along −Im q (A·Re q = −ω·Im q): the first phase plane's normal.
        q = hopf.eigenvector * np.exp(-1j * np.angle(hopf.eigenvector[self.yaw]))
        a, b = np.real(q), np.imag(q)
        direction = a / np.linalg.norm(a)
        normal = b / np.linalg.norm(b)
        x_eq = hopf.equilibrium
        # Start: a small cycle around the equilibrium (Newton finds the side it is on).
        scale = abs(a[self.yaw]) / np.linalg.norm(a)
        eps = s.start_amplitude / max(scale, 1e-12)
        points: list[_State] = []
        ends = "reached the maximum number of points"
        try:
            X0 = np.concatenate([x_eq + eps * direction, [T_h, hopf.value]])
            X, Jm, psi = self.correct(X0, normal, x_eq, None, None, 0.0, w, (direction, eps))
            points.append(self.state(X, Jm, psi))
        except _NoConvergence as exc:
            return Branch(hopf, (), (), f"no cycle found next to the Hopf point ({exc})")
        ds = s.step
        special: list[SpecialPoint] = []
        ends_at: float | None = None
        while len(points) < s.max_points:
            yield len(points) / s.max_points
            last = points[-1]
            try:
                st = self.step(last, ds)
                if st.tangent @ (w * w * last.tangent) < 0:
                    raise _NoConvergence("the step turned back")  # too long: jumped a turn
            except _NoConvergence:
                ds *= 0.5
                if ds < s.step_min:
                    ends = "the continuation could not take a further step"
                    break
                continue
            if st.offset @ last.offset < 0:
                # The cycle shrank through the equilibrium: the branch passed a Hopf point
                # (beyond it are the same cycles again, half a period on).
                near = min(self.hopf, key=lambda h: abs(h.value - st.p))
                ends = f"shrank to the Hopf point at {self.name} = {near.value:.6g}"
                ends_at = near.value
                break
            points.append(st)
            for kind, mu in _crossings(last, st):
                special.append(self.locate(kind, mu, last, st, len(points) - 2))
            # Aim at three Newton iterations a step: longer when it converged quicker.
            ds = min(s.step_max, ds * {1: 2.0, 2: 1.5, 3: 1.1}.get(self.iterations, 0.7))
            if not self.lo <= st.p <= self.hi:
                ends = f"left the range searched at {self.name} = {st.p:.6g}"
                break
            if st.amplitude > s.max_amplitude or not math.isfinite(st.amplitude):
                ends = f"ψ amplitude above {s.max_amplitude:.3g} rad"
                break
            if st.T > s.max_period_factor * T_h:
                ends = f"period above {s.max_period_factor:g}× the Hopf period"
                break
            other = self._hopf_reached(st, hopf)
            if other is not None:
                ends = f"shrank to the Hopf point at {self.name} = {other.value:.6g}"
                ends_at = other.value
                break
        cycles = tuple(self._cycle(st) for st in points)
        return Branch(hopf, cycles, tuple(special), ends, ends_at=ends_at)

    def locate(self, kind: str, mu: complex, a: _State, b: _State, after: int) -> SpecialPoint:
        """A bifurcation between the neighbouring cycles a and b, located by the Illinois
        method on the step from a: at a fold dp/ds = 0, elsewhere the crossing
        multiplier's modulus is 1."""
        def g(st: _State) -> float:
            if kind == "fold":
                return st.p_slope
            others = st.multipliers[1:]
            return float(abs(others[int(np.argmin(np.abs(others - mu)))]) - 1.0)

        full = float((self.w * a.tangent) @ (self.w * (b.X - a.X)))
        (t0, g0), (t1, g1) = (0.0, g(a)), (full, g(b))
        best, located = (a if abs(g0) < abs(g1) else b), False
        for _ in range(LOCATE_ITERATIONS):
            if g0 * g1 > 0 or g0 == g1:
                break  # no sign change to close in on
            t = t1 - g1 * (t1 - t0) / (g1 - g0)
            try:
                st = self.step(a, t)
            except _NoConvergence:
                break
            gt = g(st)
            if gt * g1 < 0:
                t0, g0 = t1, g1
            else:
                g0 /= 2  # Illinois: the retained end's value halved
            t1, g1, best = t, gt, st
            if abs(t1 - t0) < LOCATE_TOL * abs(full) or gt == 0:
                located = True
                break
        return SpecialPoint(kind, best.p, best.amplitude, best.T, best.multipliers, located,
                            after, best.x0.copy())

    def _hopf_reached(self, st: _State, start: HopfPoint) -> HopfPoint | None:
        """Another Hopf point the branch has just shrunk to (where it ends)."""
        if st.amplitude > 3 * self.s.start_amplitude:
            return None
        near = [h for h in self.hopf if h is not start
                and abs(st.p - h.value) < 0.01 * (self.hi - self.lo)]
        return min(near, key=lambda h: abs(st.p - h.value)) if near else None

    def _cycle(self, st: _State) -> CyclePoint:
        mu = st.multipliers
        stable = not any(_outside(m) for m in mu[1:])
        return CyclePoint(st.p, st.T, st.amplitude, stable, mu, st.x0, float(abs(mu[0] - 1.0)))


def _pair(mu_a: CArray, mu_b: CArray) -> list[tuple[complex, complex]]:
    """The non-trivial multipliers of two neighbouring cycles, paired by nearness."""
    used: set[int] = set()
    pairs = []
    for m in mu_a:
        j = min((k for k in range(mu_b.size) if k not in used),
                key=lambda k: abs(mu_b[k] - m), default=None)
        if j is not None:
            used.add(j)
            pairs.append((complex(m), complex(mu_b[j])))
    return pairs


def _outside(mu: complex) -> bool:
    return abs(mu) > 1 + FLOQUET_BAND


def _crossings(a: _State, b: _State) -> list[tuple[str, complex]]:
    """The bifurcations between two neighbouring cycles: (kind, multiplier at a)."""
    out: list[tuple[str, complex]] = []
    turned = a.p_slope * b.p_slope < 0
    for ma, mb in _pair(a.multipliers[1:], b.multipliers[1:]):
        if _outside(ma) == _outside(mb) or ma.imag < -1e-9:
            continue  # no crossing, or the lower member of a pair (its partner reports it)
        if abs(ma.imag) > 1e-3 and abs(mb.imag) > 1e-3:
            out.append(("torus", ma))
        elif ma.real < 0:
            out.append(("period-doubling", ma))
        else:
            # Through +1: a fold where p turns back, else a branch point of cycles.
            out.append(("fold" if turned else "branch-point", ma))
    if turned and not any(kind == "fold" for kind, _ in out):
        out.append(("fold", complex(1.0)))  # p turned back with no multiplier seen crossing
    return out


def _stable_stretches(branch: Branch) -> list[tuple[float, float]]:
    """The stretches of p a branch's stable cycles cover (ends at its special points)."""
    pts = branch.points
    out = []
    for k, (u, v) in enumerate(itertools.pairwise(pts)):
        if u.stable and v.stable:
            out.append((u.value, v.value))
        elif u.stable or v.stable:
            ends = [sp.value for sp in branch.special if sp.after == k]
            end = (min(ends, key=lambda e: abs(e - (u.value if u.stable else v.value)))
                   if ends else None)
            if end is not None:
                out.append((u.value, end) if u.stable else (end, v.value))
    return [(min(a, b), max(a, b)) for a, b in out]


def _bistable(critical: CriticalValues, branches: Sequence[Branch]) -> tuple[tuple[float, float], ...]:
    """Stretches of p in the sweep where a stable cycle exists while the equilibrium is
    stable."""
    stable_cycles = [iv for b in branches for iv in _stable_stretches(b)]
    out: list[tuple[float, float]] = []
    for lo, hi in _union(stable_cycles):
        pieces = [(max(lo, critical.lo), min(hi, critical.hi))]
        for ulo, uhi in critical.unstable_intervals:  # minus where the equilibrium is unstable
            pieces = [seg for a, b in pieces for seg in ((a, min(b, ulo)), (max(a, uhi), b))
                      if seg[1] > seg[0]]
        out.extend(pieces)
    return tuple((a, b) for a, b in _union(out) if b > a)


def _union(intervals: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for a, b in sorted(intervals):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return [(a, b) for a, b in merged]


# --- the entry points ------------------------------------------------------------


#: Hopf points are searched beyond the range by this fraction of its width on either side
#: (within the parameter's bounds): a branch born just outside may reach into the range.
SEARCH_MARGIN = 0.5


def search_range(model: GearModel, name: str, lo: float, hi: float) -> tuple[float, float]:
    """Where Hopf points are looked for: [lo, hi] widened by :data:`SEARCH_MARGIN`, never
    past the parameter's bounds (at most halfway to a bound)."""
    sp = model.spec(name)
    width = SEARCH_MARGIN * (hi - lo)
    a, b = lo - width, hi + width
    if sp.minimum is not None:
        a = max(a, 0.5 * (sp.minimum + lo))
    if sp.maximum is not None:
        b = min(b, 0.5 * (sp.maximum + hi))
    return a, b


def iter_continuation(model: str | GearModel, params: GearParameters, name: str, lo: float,
                      hi: float, settings: ContinuationSettings | None = None,
                      ) -> Generator[float, None, Continuation]:
    """Hopf points along ``name`` and the branch of cycles from each, for [lo, hi].

    Hopf points are looked for over :func:`search_range` (the range and a margin on
    either side), and their branches followed over it too, so that cycles born just
    outside the range that reach into it are seen. Yields the fraction done (a cancel
    point between continuation steps) and returns a :class:`Continuation`.
    """
    s = settings or ContinuationSettings()
    m = get_model(model)
    check_sweep_range(name, lo, hi, m)
    params = m.bind(params)
    if params.shape != ():
        raise LageshInputError("the fixed parameters of a continuation must be scalars")
    critical = critical_values(m.name, params, name, lo, hi)
    wide_lo, wide_hi = search_range(m, name, lo, hi)
    wide = critical_values(m.name, params, name, wide_lo, wide_hi)
    yield 0.02
    follower = _Follower(m, params, name, wide_lo, wide_hi, s)
    hopf = hopf_points(m, params, wide, follower.flow)
    follower.hopf = hopf
    branches: list[Branch] = []
    for k, h in enumerate(hopf):
        # A branch that ended at this Hopf point is this point's branch too, from its end.
        same = next((b for b in branches if b.ends_at == h.value and b.repeats is None), None)
        if same is not None:
            last = len(same.points) - 2
            special = tuple(dataclasses.replace(sp, after=last - sp.after)
                            for sp in same.special[::-1])
            branches.append(Branch(h, same.points[::-1], special,
                                   f"the branch from {name} = {same.hopf.value:.6g}, "
                                   "followed from its other end", same.hopf.value,
                                   same.hopf.value))
            continue
        gen = follower.follow(h)
        started = time.perf_counter()
        while True:
            try:
                frac = next(gen)
            except StopIteration as stop:
                branches.append(dataclasses.replace(stop.value,
                                                    seconds=time.perf_counter() - started))
                break
            yield 0.02 + 0.98 * (k + frac) / len(hopf)
    return Continuation(m.name, name, float(lo), float(hi), fixed_values(m, params, (name,)),
                        critical, hopf, tuple(branches), _bistable(critical, branches), params,
                        (wide_lo, wide_hi))


def continuation(model: str | GearModel, params: GearParameters, name: str, lo: float, hi: float,
                 settings: ContinuationSettings | None = None) -> Continuation:
    """Run :func:`iter_continuation` to completion."""
    from lagesh.analysis.progress import run

    return run(iter_continuation(model, params, name, lo, hi, settings))
