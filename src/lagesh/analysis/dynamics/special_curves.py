"""Bifurcations of cycles continued in two parameters: folds, period doublings and tori.

A :class:`CurveTracer` follows one kind of special point of a branch of cycles
— located along a line by
:meth:`~lagesh.analysis.dynamics.branch.BranchFollower.locate` — across the plane
of two parameters (x, y) by pseudo-arclength continuation and shooting, the
defining condition being pluggable (:class:`Condition`):

* unknowns Y = (x₀, T, y, x[, κ]) and the equations periodicity
  φ(T; x₀, y, x) − x₀ = 0, a phase condition (x₀ on the plane through the
  previous point's x₀ normal to the flow there), the condition(s) below, and
  pseudo-arclength; Newton with the exact monodromy matrix M and parameter
  sensitivities from the variational equations, the condition's rows by
  forward differences (each needs M at a shifted Y; κ's column none).
* **fold** of cycles: the (n+1)² matrix A = [[M − I, f], [normal, 0]] of the
  periodic problem in (x₀, T) is singular — one scalar g, the last entry of
  the bordered solve [[A, b], [cᵀ, 0]]·(v, g) = (0, 1) (b, c: A's singular
  vectors at the previous point).
* **period doubling**: M + I is singular (a multiplier at −1); one scalar g,
  bordered the same way on M + I.
* **torus** (Neimark–Sacker): M has the pair e^{±iθ} on the unit circle, i.e.
  M² − 2κM + I (κ = cos θ, an extra unknown, |κ| < 1) has a two-dimensional
  null space: bordered by two pairs of vectors, the 2×2 block G of the solve
  vanishes; two of its entries (those whose rows make the Newton matrix best
  conditioned, chosen afresh at each point) are the two equations. Where |κ|
  reaches 1 the pair has met on the real axis (a strong resonance 1:1 or 1:2):
  beyond it the same condition describes a neutral saddle, not a torus, so the
  curve ends there.

A curve ends where it leaves the plane, closes on itself, cannot take a
further step, its cycle shrinks onto the equilibrium (its amplitude vanishes:
at a Hopf curve), or — a torus curve — |κ| reaches 1.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics import shooting
from lagesh.analysis.integration.amplitude import peak_amplitude
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]

#: Curves: points per curve, steps (scaled: parameters over their ranges).
MAX_CURVE_POINTS = 400
CURVE_STEP, CURVE_STEP_MIN, CURVE_STEP_MAX = 0.02, 1e-4, 0.05
#: Relative step of the forward differences of the defining condition.
FD_STEP = 1e-6
#: A torus curve ends where |κ| comes this close to 1 (the pair meets on the real axis).
KAPPA_EDGE = 1e-6


@dataclass(frozen=True)
class SpecialCurve:
    """A curve of one kind of bifurcation of cycles in the map plane, in the order traced."""

    x: Array
    y: Array
    amplitude: Array  #: rad, ψ amplitude of the cycle on the curve
    period: Array  #: s
    closed: bool
    ends: tuple[str, ...]  #: why each end stopped (empty for a closed curve)
    kind: str = "fold"  #: "fold", "period-doubling" or "torus"
    #: torus curves: κ = cos θ, the multipliers e^{±iθ} on the curve (else empty)
    kappa: Array = field(default_factory=lambda: np.zeros(0))
    #: (points, n): the state x₀ of each point's cycle (on its phase plane)
    states: Array = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"kind": self.kind, "points": int(self.x.size),
                                  "closed": self.closed, "ends": list(self.ends),
                                  "x": self.x.tolist(), "y": self.y.tolist(),
                                  "amplitude": self.amplitude.tolist(),
                                  "period": self.period.tolist()}
        if self.kappa.size:
            out["kappa"] = self.kappa.tolist()
        return out


#: The fold curves of a bistable region (the first kind of curve continued).
FoldCurve = SpecialCurve


class Condition:
    """The defining condition of one kind of special point: ``extra`` unknowns appended to
    Y, ``size`` equations, from the monodromy matrix M and the periodic problem's matrix A."""

    kind = "fold"
    extra = 0
    size = 1

    def __init__(self) -> None:
        self.b = self.c = np.zeros((0, 0))

    def matrix(self, M: Array, A: Array, extra: Array) -> Array:
        """The matrix that is singular on the curve."""
        return A

    def border(self, K: Array) -> None:
        """Border vectors from K's singular vectors (at the last point)."""
        U, _s, Vt = np.linalg.svd(K)
        self.b, self.c = U[:, -self.size:], Vt[-self.size:].T

    def block(self, K: Array) -> Array:
        """The size × size block G of the bordered solve (zero on the curve)."""
        N, k = K.shape[0], self.size
        B = np.zeros((N + k, N + k))
        B[:N, :N] = K
        B[:N, N:] = self.b
        B[N:, :N] = self.c.T
        rhs = np.zeros((N + k, k))
        rhs[N:] = np.eye(k)
        try:
            return np.linalg.solve(B, rhs)[N:]
        except np.linalg.LinAlgError:
            raise shooting.NoConvergence("singular bordered matrix") from None

    def entries(self, K: Array) -> Array:
        """All candidate equations (the block's entries, flattened)."""
        return self.block(K).ravel()


class PeriodDoublingCondition(Condition):
    kind = "period-doubling"

    def matrix(self, M: Array, A: Array, extra: Array) -> Array:
        return M + np.eye(M.shape[0])


class TorusCondition(Condition):
    kind = "torus"
    extra = 1
    size = 2

    def matrix(self, M: Array, A: Array, extra: Array) -> Array:
        return M @ M - 2.0 * float(extra[0]) * M + np.eye(M.shape[0])


CONDITIONS: dict[str, type[Condition]] = {"fold": Condition,
                                          "period-doubling": PeriodDoublingCondition,
                                          "torus": TorusCondition}


class CurveTracer:
    """Pseudo-arclength continuation of one kind of special point of cycles in two
    parameters (see the module doc)."""

    def __init__(self, model: GearModel, params: GearParameters, x_name: str, y_name: str,
                 x_range: tuple[float, float], y_range: tuple[float, float],
                 kind: str = "fold") -> None:
        self.flow = shooting.Flow(model, params, y_name, x_name)
        self.model, self.params = model, params
        self.x_name, self.y_name = x_name, y_name
        self.xr, self.yr = x_range, y_range
        self.n = model.n_states
        self.yaw = self.flow.yaw
        self.cond = CONDITIONS[kind]()
        self.m = self.n + 3 + self.cond.extra  #: unknowns
        self.w = np.ones(self.m)
        self.iterations = 0

    # Y = (x₀, T, y, x[, κ])
    def _split(self, Y: Array) -> tuple[Array, float, tuple[float, float]]:
        n = self.n
        return Y[:n], float(Y[n]), (float(Y[n + 1]), float(Y[n + 2]))

    def _core(self, Y: Array, normal: Array) -> tuple[Array, Array, Array, Array]:
        """(φ(T), M, the (n+1)² matrix A of (x₀, T), parameter sensitivities (n, 2))."""
        x0, T, pq = self._split(Y)
        if not T > 0:
            raise shooting.NoConvergence("the period left the admissible region")
        xT, M, S, _ = self.flow.shoot(x0, T, pq, True)
        assert M is not None and S is not None
        f = self.flow.rhs(xT, pq)
        n = self.n
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = M - np.eye(n)
        A[:n, n] = f
        A[n, :n] = normal
        return xT, M, A, S

    def _K(self, M: Array, A: Array, Y: Array) -> Array:
        return self.cond.matrix(M, A, Y[self.n + 3:])

    def newton(self, Y: Array, normal: Array, anchor: Array, tangent: Array, Y_prev: Array,
               ds: float) -> tuple[Array, Array, Array]:
        """(Y, the Jacobian of the defining equations (without arclength), K there)."""
        n, w, m, k = self.n, self.w, self.m, self.cond.size
        previous = math.inf
        pick: list[int] | None = None
        for it in range(shooting.MAX_NEWTON):
            xT, M, A, S = self._core(Y, normal)
            K = self._K(M, A, Y)
            g_all = self.cond.entries(K)
            rows = np.zeros((g_all.size, m))  # every candidate equation's gradient
            for j in range(m):
                h = FD_STEP / w[j]
                Yj = Y.copy()
                Yj[j] += h
                if j < n + 3:
                    _, Mj, Aj, _ = self._core(Yj, normal)
                else:
                    Mj, Aj = M, A
                rows[:, j] = (self.cond.entries(self._K(Mj, Aj, Yj)) - g_all) / h
            Jd = np.zeros((n + 1 + k, m))
            Jd[:n + 1, :n + 1] = A
            Jd[:n, n + 1:n + 3] = S
            if pick is None:
                pick = self._pick(Jd, rows, tangent)
            Jd[n + 1:] = rows[pick]
            x0 = Y[:n]
            F = np.concatenate([xT - x0, [normal @ (x0 - anchor)], g_all[pick],
                                [(w * tangent) @ (w * (Y - Y_prev)) - ds]])
            Jm = np.vstack([Jd, w * w * tangent])
            dY, size = shooting.newton_update(Jm, F, w, it, previous)
            Y = Y + dY
            if size < shooting.NEWTON_TOL:
                self.iterations = it + 1
                return Y, Jd, K
            previous = size
        raise shooting.NoConvergence("Newton did not converge")

    def _pick(self, Jd: Array, rows: Array, tangent: Array) -> list[int]:
        """The candidate equations that make the Newton matrix best conditioned (all of one
        for a scalar condition)."""
        n, k = self.n, self.cond.size
        if rows.shape[0] == k:
            return list(range(k))
        best, chosen = -1.0, [0, 3]
        for i in range(rows.shape[0]):
            for j in range(i + 1, rows.shape[0]):
                J = np.vstack([Jd[:n + 1], rows[[i, j]], self.w * self.w * tangent])
                s = float(np.linalg.svd(J / self.w, compute_uv=False)[-1])  # scaled unknowns
                if s > best:
                    best, chosen = s, [i, j]
        return chosen

    def tangent_of(self, Jd: Array, previous: Array) -> Array:
        rhs = np.zeros(self.m)
        rhs[-1] = 1.0
        z = np.linalg.solve(np.vstack([Jd, self.w * self.w * previous]), rhs)
        return z / np.linalg.norm(self.w * z)

    def amplitude(self, Y: Array) -> float:
        return self._amplitude_offset(Y)[0]

    def _amplitude_offset(self, Y: Array) -> tuple[float, Array]:
        """The cycle's ψ amplitude and x₀ minus the equilibrium (nan without one)."""
        x0, T, pq = self._split(Y)
        psi = self.flow.shoot(x0, T, pq, False, samples=shooting.AMPLITUDE_SAMPLES)[3]
        assert psi is not None
        lin = self.model.linearise(self.params.replace(
            **{self.y_name: pq[0], self.x_name: pq[1]}))
        # Without an equilibrium to circle, the amplitude is nan (as on a branch).
        if not bool(lin.found):
            return math.nan, np.full(self.n, math.nan)
        return peak_amplitude(psi), x0 - np.asarray(lin.x, dtype=float).reshape(self.n)

    def inside(self, Y: Array) -> bool:
        y, x = float(Y[self.n + 1]), float(Y[self.n + 2])
        return self.xr[0] <= x <= self.xr[1] and self.yr[0] <= y <= self.yr[1]

    def trace(self, x0: Array, T: float, y: float, x: float, start_amplitude: float,
              kappa: float | None = None) -> Generator[None, None, SpecialCurve | None]:
        """The curve through a located special point (its state, period and (y, x); a torus
        also κ = cos θ of its pair); yields after every point (a cancel point). None if the
        point does not converge as one of this kind."""
        n, extra = self.n, self.cond.extra
        self.w = np.concatenate([np.ones(n), [1.0 / T, 1.0 / (self.yr[1] - self.yr[0]),
                                              1.0 / (self.xr[1] - self.xr[0])],
                                 np.ones(extra)])
        Y0 = np.concatenate([x0, [T, y, x], [kappa if kappa is not None else 0.0][:extra]])
        f0 = self.flow.rhs(x0, (y, x))
        normal0 = f0 / np.linalg.norm(f0)
        try:
            _, M, A, _ = self._core(Y0, normal0)
            self.cond.border(self._K(M, A, Y0))
            # The tangent at the seed: the null vector of the defining equations' Jacobian.
            t_guess = np.zeros(self.m)
            t_guess[n + 2] = 1.0  # along x first; the null vector fixes it
            Y0, Jd, K = self.newton(Y0, normal0, x0, t_guess, Y0, 0.0)
            _u, _s, Vt = np.linalg.svd(Jd)
            t0 = Vt[-1] / np.linalg.norm(self.w * Vt[-1])
        except shooting.NoConvergence:
            return None
        if extra and not abs(float(Y0[-1])) < 1 - KAPPA_EDGE:
            return None  # not a torus: the pair is real (a neutral saddle)
        halves: list[list[tuple[Array, float]]] = []
        ends: list[str] = []
        closed = False
        for sign in (1.0, -1.0):
            pts: list[tuple[Array, float]] = []
            Y, t, ds = Y0.copy(), sign * t0, CURVE_STEP
            self.cond.border(K)
            end = f"reached {MAX_CURVE_POINTS} points"
            travelled = far = 0.0
            last_offset = self._amplitude_offset(Y0)[1]
            while len(pts) < MAX_CURVE_POINTS:
                yield None
                f = self.flow.rhs(Y[:n], (float(Y[n + 1]), float(Y[n + 2])))
                normal = f / np.linalg.norm(f)
                try:
                    Yn, Jd, Kn = self.newton(Y + ds * t, normal, Y[:n], t, Y, ds)
                    tn = self.tangent_of(Jd, t)
                    if tn @ (self.w * self.w * t) < 0:
                        raise shooting.NoConvergence("the step turned back")
                except shooting.NoConvergence:
                    ds *= 0.5
                    if ds < CURVE_STEP_MIN:
                        end = "the continuation could not take a further step"
                        break
                    continue
                amp, offset = self._amplitude_offset(Yn)
                hopf = ("met the Hopf curve (a Bautin point: the folding cycle vanishes)"
                        if self.cond.kind == "fold" else
                        "met the Hopf curve (the cycle shrinks onto the equilibrium)")
                if last_offset is not None and float(offset @ last_offset) < 0:
                    # The cycle passed through the equilibrium (a Hopf point: beyond it are the
                    # same cycles half a period on, the curve traced back).
                    end = hopf
                    break
                last_offset = offset
                pts.append((Yn, amp))
                travelled += ds
                Y, t = Yn, tn
                self.cond.border(Kn)
                ds = min(CURVE_STEP_MAX, ds * {1: 2.0, 2: 1.5, 3: 1.1}.get(self.iterations, 0.7))
                if not self.inside(Y):
                    end = "left the plane"
                    break
                if not amp > start_amplitude:
                    end = hopf
                    break
                if extra and not abs(float(Y[-1])) < 1 - KAPPA_EDGE:
                    end = (f"kappa = cos(theta) reached {float(Y[-1]):+.6f}: the multipliers "
                           "meet on the real axis (a strong resonance), no torus beyond")
                    break
                # Closed: back at the seed in the plane and in the cycle's state, after having
                # been well away from it in the plane (near a Hopf curve the states move fast
                # while the parameters hardly do: the arclength alone would count as travel).
                gap = float(np.linalg.norm((self.w * (Y - Y0))[n + 1:n + 3]))
                far = max(far, gap)
                if travelled > 4 * CURVE_STEP_MAX and far > 3 * CURVE_STEP_MAX \
                        and gap < 1.5 * ds \
                        and float(np.linalg.norm((self.w * (Y - Y0))[:n + 3])) < 3 * ds:
                    closed = True
                    break
            halves.append(pts)
            ends.append(end)
            if closed:
                break
        first = [(Y0, self.amplitude(Y0))]
        order = (first + halves[0] + first[:1]) if closed else \
            (halves[1][::-1] + first + halves[0])
        Ys = np.array([p for p, _ in order])
        return SpecialCurve(Ys[:, n + 2].copy(), Ys[:, n + 1].copy(),
                            np.array([a for _, a in order]), Ys[:, n].copy(), closed,
                            () if closed else tuple(ends), self.cond.kind,
                            Ys[:, -1].copy() if extra else np.zeros(0), Ys[:, :n].copy())

    def at_x(self, curve: SpecialCurve, x: float) -> tuple[float, float]:
        """(y, period) of the curve's point at ``x``, corrected by Newton (x held) from the
        curve's nearest point. Raises
        :class:`~lagesh.analysis.dynamics.shooting.NoConvergence`."""
        n = self.n
        k = int(np.argmin(np.abs(curve.x - x)))
        extra = [float(curve.kappa[k])] if curve.kappa.size else []
        Y = np.concatenate([curve.states[k], [curve.period[k], curve.y[k], x], extra])
        f = self.flow.rhs(Y[:n], (float(Y[n + 1]), x))
        tangent = np.zeros(self.m)
        tangent[n + 2] = 1.0 / self.w[n + 2]  # x held: (w·t)·(w·(Y − Y₀)) = 0
        _, M, A, _ = self._core(Y, f / np.linalg.norm(f))
        self.cond.border(self._K(M, A, Y))
        Yn, _, _ = self.newton(Y, f / np.linalg.norm(f), Y[:n], tangent, Y, 0.0)
        return float(Yn[n + 1]), float(Yn[n])


def traced(work: Generator[None, None, SpecialCurve | None], at: float = 0.0,
           width: float = 1.0) -> Generator[float, None, SpecialCurve | None]:
    """Drive one curve's :meth:`CurveTracer.trace` as work, yielding ``at`` … ``at + width``
    as it goes (a cancel point); returns the curve (``progress.run(traced(…))`` to finish
    it)."""
    k = 0
    while True:
        try:
            next(work)
        except StopIteration as stop:
            return stop.value
        k += 1
        yield at + width * (1.0 - 1.0 / (1.0 + 0.02 * k))
