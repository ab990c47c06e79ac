"""Following one branch of periodic orbits by pseudo-arclength: from a Hopf point
(:meth:`BranchFollower.follow`), or both ways from a cycle found by simulation and corrected
at its parameter value (:meth:`BranchFollower.correct_at`, :meth:`BranchFollower.follow_from`;
once round if the family closes on itself: an isola).

Unknowns (x₀, T, p) with the equations φ(T; x₀, p) − x₀ = 0 (periodicity),
a phase condition (x₀ on the plane through the previous cycle's x₀ normal to
the flow there) and the pseudo-arclength condition. Newton's method uses the
monodromy matrix and the sensitivity to p from the variational equations
(:class:`~lagesh.analysis.dynamics.shooting.Flow`). The step length adapts
to Newton's convergence. Stability comes from the Floquet multipliers (the
eigenvalues of M), and special points — fold, period doubling, torus, branch
point — where the number of multipliers outside the unit circle changes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Generator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics import shooting
from lagesh.analysis.dynamics.branch_dense import densify
from lagesh.analysis.dynamics.branch_state import (
    _crossings,
    _multipliers,
    _outside,
    _returns,
    _Run,
    _State,
    half_gap,
)
from lagesh.analysis.dynamics.branch_types import (
    FLOQUET_BAND,
    KINDS,
    LOCATE_ITERATIONS,
    LOCATE_TOL,
    Branch,
    ContinuationSettings,
    CyclePoint,
    SpecialPoint,
)
from lagesh.analysis.dynamics.hopf import HopfPoint
from lagesh.analysis.integration import SHOOTING, integrate
from lagesh.analysis.integration.amplitude import peak_amplitude
from lagesh.errors import IntegrationError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]

#: A step that crosses a seed's p with a cycle within this of the seed's (amplitude and period,
#: interpolated over the step) may have come back round to it (then checked by Newton) …
RETURN_NEAR_RTOL = 0.2
#: … and has, if the cycle corrected there is the seed's to this (both converged to ~1e-7).
RETURN_SAME_RTOL = 1e-4
#: The equilibrium at a cycle's p: Newton from the last one, to this relative step.
EQ_TOL = 1e-13
EQ_ITERATIONS = 20

__all__ = ["FLOQUET_BAND", "KINDS", "Branch", "BranchFollower", "ContinuationSettings",
           "CyclePoint", "SpecialPoint"]


class BranchFollower:
    """Follows the branch of cycles from each Hopf point of a sweep (:meth:`follow`)."""

    def __init__(self, model: GearModel, params: GearParameters, name: str, lo: float,
                 hi: float, settings: ContinuationSettings) -> None:
        self.model, self.params, self.name = model, params, name
        self.lo, self.hi, self.s = lo, hi, settings
        self.flow = shooting.Flow(model, params, name)
        self.n = model.n_states
        self.yaw = self.flow.yaw
        self.hopf: tuple[HopfPoint, ...] = ()
        self.iterations = 0  #: Newton iterations of the last correction
        self.w = np.ones(self.n + 2)  #: arclength weights of the branch being followed
        self._x_eq: Array | None = None  #: the last equilibrium from the linearisation

    def equilibrium(self, p: float) -> Array:
        """The equilibrium at p: by scalar Newton on the compiled f from the last one found
        (one call costs microseconds; the model's vectorised linearisation, milliseconds), by
        the model's linearisation where that does not converge."""
        x = self._x_eq
        if x is not None:
            with np.errstate(all="ignore"):
                for _ in range(EQ_ITERATIONS):
                    try:
                        dx = np.linalg.solve(self.flow.jacobian(x, p), -self.flow.rhs(x, p))
                    except np.linalg.LinAlgError:
                        break
                    x = x + dx
                    if not np.all(np.isfinite(x)):
                        break
                    if np.max(np.abs(dx)) <= EQ_TOL * (1.0 + np.max(np.abs(x))):
                        return x
        lin = self.model.linearise(self.params.replace(**{self.name: p}))
        if not bool(lin.found):
            return np.full(self.n, math.nan)
        self._x_eq = np.asarray(lin.x, dtype=float).reshape(self.n)
        return self._x_eq.copy()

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
            raise shooting.NoConvergence("left the admissible region")
        xT, M, sp_, psi = self.flow.shoot(x0, T, p, variational,
                                          samples=shooting.AMPLITUDE_SAMPLES if samples else 0)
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
        for k in range(shooting.MAX_NEWTON):
            # ψ over the cycle (for the amplitude) only when this is likely the last iteration.
            G, Jm, _, psi = self.residual(X, *args, variational=True, samples=previous < 1e-3)
            assert Jm is not None
            dX, size = shooting.newton_update(Jm, G, w, k, previous)
            X = X + dX
            if size < shooting.NEWTON_TOL:
                self.iterations = k + 1
                if psi is None:
                    psi = self.flow.shoot(X[:self.n], X[self.n], X[self.n + 1], False,
                                          samples=shooting.AMPLITUDE_SAMPLES)[3]
                assert psi is not None
                return X, Jm, psi
            previous = size
        raise shooting.NoConvergence("Newton did not converge")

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
            raise shooting.NoConvergence("singular Newton matrix") from None
        tangent = z / np.linalg.norm(self.w * z)
        x_eq = self.equilibrium(float(X[n + 1]))
        # Without an equilibrium to circle, the amplitude is nan (and the branch ends).
        amplitude = peak_amplitude(psi) if np.all(np.isfinite(x_eq)) else math.nan
        return _State(X.copy(), tangent, mu, amplitude, X[:n] - x_eq, Jm,
                      half_gap=half_gap(psi))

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
        try:
            X0 = np.concatenate([x_eq + eps * direction, [T_h, hopf.value]])
            X, Jm, psi = self.correct(X0, normal, x_eq, None, None, 0.0, w, (direction, eps))
            points.append(self.state(X, Jm, psi))
        except shooting.NoConvergence as exc:
            return Branch(hopf, (), (), f"no cycle found next to the Hopf point ({exc})")
        run = yield from self._extend(points, s.step, T_h, hopf)
        states, special = self.densify(run.points, run.special)
        cycles = tuple(self._cycle(st) for st in states)
        return Branch(hopf, cycles, tuple(special), run.ends, ends_at=run.ends_at)

    def _extend(self, points: list[_State], ds: float, T_ref: float, start: HopfPoint | None,
                closure: _State | None = None, share: tuple[float, float] = (0.0, 1.0),
                collapse: float | None = None) -> Generator[float, None, _Run]:
        """Continue from ``points[-1]`` along its tangent until an end; with ``closure`` (the
        seed), stop when the branch comes back to it past a fold (an isola). With
        ``collapse`` (a period-doubled branch: the :attr:`_State.half_gap` of its first
        cycle), stop where the cycle has collapsed onto one of half its period (its half
        gap, once above twice that, falls below a quarter of it): back at a period doubling
        of the branch it came from; and the first step's special points are not looked for
        (the doubled branch starts with the multiplier −1, squared, at +1)."""
        s, w = self.s, self.w
        special: list[SpecialPoint] = []
        ends, ends_at, closed = "reached the maximum number of points", None, False
        widest = points[-1].half_gap if collapse is not None else math.nan
        while len(points) < s.max_points:
            yield share[0] + (share[1] - share[0]) * len(points) / s.max_points
            last = points[-1]
            try:
                st = self.step(last, ds)
                if st.tangent @ (w * w * last.tangent) < 0:
                    raise shooting.NoConvergence("the step turned back")  # too long: jumped a turn
            except shooting.NoConvergence:
                ds *= 0.5
                if ds < s.step_min:
                    ends = "the continuation could not take a further step"
                    break
                continue
            if st.offset @ last.offset < 0:
                # The cycle shrank through the equilibrium: the branch passed a Hopf point
                # (beyond it are the same cycles again, half a period on).
                near = min(self.hopf, key=lambda h: abs(h.value - st.p), default=None)
                ends = ("shrank to the Hopf point at " + (f"{self.name} = {near.value:.6g}"
                        if near is not None else "the equilibrium"))
                ends_at = near.value if near is not None else None
                break
            points.append(st)
            if collapse is None or len(points) > 2:
                for kind, mu, mu_b in _crossings(last, st):
                    special.append(self.locate(kind, mu, last, st, len(points) - 2, mu_b))
            if collapse is not None:
                widest = max(widest, st.half_gap)
                if widest > 2 * collapse and st.half_gap < 0.25 * collapse:
                    ends = ("shrank back onto the cycle of half its period near "
                            f"{self.name} = {st.p:.6g} (a period doubling of that branch)")
                    break
            # Aim at three Newton iterations a step: longer when it converged quicker.
            ds = min(s.step_max, ds * {1: 2.0, 2: 1.5, 3: 1.1}.get(self.iterations, 0.7))
            if closure is not None and any(sp.kind == "fold" for sp in special) \
                    and self.returns_to(closure, last, st):
                ends, closed = "closed on itself (an isola)", True
                break
            if not self.lo <= st.p <= self.hi:
                ends = f"left the range searched at {self.name} = {st.p:.6g}"
                break
            if st.amplitude > s.max_amplitude or not math.isfinite(st.amplitude):
                ends = f"ψ amplitude above {s.max_amplitude:.3g} rad"
                break
            if st.T > s.max_period_factor * T_ref:
                what = "Hopf" if start is not None else "seed's"
                ends = f"period above {s.max_period_factor:g}× the {what} period"
                break
            other = self._hopf_reached(st, start)
            if other is not None:
                ends = f"shrank to the Hopf point at {self.name} = {other.value:.6g}"
                ends_at = other.value
                break
        return _Run(points, special, ends, ends_at, closed)

    def returns_to(self, seed: _State, a: _State, b: _State) -> bool:
        """Whether the step a → b has come back round to the ``seed``'s cycle: it crosses the
        seed's p the way the branch left the seed, with a cycle near the seed's (amplitude and
        period within
        :data:`RETURN_NEAR_RTOL`, interpolated over the step — near a fold, where the
        amplitude changes fastest, a straight line between two cycles can be a few % off),
        and the cycle corrected at the seed's p from the nearer of a and b is the seed's
        (within :data:`RETURN_SAME_RTOL`; the other cycle of a fold pair is not)."""
        if not _returns(seed, a, b, RETURN_NEAR_RTOL):
            return False
        if (b.p - a.p) * seed.tangent[-1] <= 0:
            # Crossing the seed's p the other way is the other half of the family (a closed
            # curve comes back to its start going the way it left it).
            return False
        near = a if abs(a.p - seed.p) <= abs(b.p - seed.p) else b
        w = self.w
        try:
            st = self.correct_at(near.x0, near.T, seed.p)
        except shooting.NoConvergence:
            return _returns(seed, a, b)  # the interpolated test alone
        finally:
            self.w = w  # (correct_at sets the weights of its own cycle)
        return (abs(st.amplitude - seed.amplitude) <= RETURN_SAME_RTOL * seed.amplitude
                and abs(st.T - seed.T) <= RETURN_SAME_RTOL * seed.T)

    def correct_at(self, x0: Array, T: float, p: float) -> _State:
        """The cycle at p (held) nearest the guess (x₀, T), by Newton with the phase plane
        through x₀ normal to the flow; its tangent points to rising p. Raises
        :class:`~lagesh.analysis.dynamics.shooting.NoConvergence`."""
        x0 = self.at_peak(x0, T, p)
        w = self.w = self.scales(T)
        X = np.concatenate([x0, [T, p]])
        tangent = np.zeros(X.size)
        tangent[-1] = 1.0 / w[-1]  # p held: (w·t)·(w·(X − X₀)) = w_p (p − p₀) = 0
        f = self.flow.rhs(x0, p)
        Xn, Jm, psi = self.correct(X, f / np.linalg.norm(f), x0, tangent, X, 0.0, w)
        return self.state(Xn, Jm, psi)

    def at_peak(self, x0: Array, T: float, p: float, samples: int = 256) -> Array:
        """The state where ψ is largest over one period from x₀ (as the Hopf start's): the
        phase planes of neighbouring cycles, normal to the flow there, cut every cycle of
        the family around the equilibrium (a plane through another point may miss the
        smaller ones)."""
        t = np.linspace(0.0, T, samples + 1)
        try:
            sol = integrate(lambda _t, x: self.flow.rhs(x, p), (0.0, T), x0, SHOOTING, t_eval=t)
        except IntegrationError as exc:
            raise shooting.NoConvergence(str(exc)) from None
        return np.asarray(sol.y[:, int(np.argmax(sol.y[self.yaw]))], dtype=float)

    def follow_from(self, start: _State, origin: Any) -> Generator[float, None, Branch]:
        """The family through the corrected cycle ``start`` (from :meth:`correct_at`), followed
        both ways to its ends — or once round, if it closes on itself (an isola)."""
        T_ref = start.T
        w = self.w = self.scales(T_ref)
        start = dataclasses.replace(start, tangent=start.tangent / np.linalg.norm(w * start.tangent))
        fwd = yield from self._extend([start], self.s.step, T_ref, None, start, (0.0, 0.5))
        if fwd.closed:
            states, special = self.densify(fwd.points, fwd.special)
            return Branch(None, tuple(self._cycle(st) for st in states), tuple(special),
                          fwd.ends, ends_at=fwd.ends_at, origin=origin, closed=True)
        back = dataclasses.replace(start, tangent=-start.tangent)
        bwd = yield from self._extend([back], self.s.step, T_ref, None, None, (0.5, 1.0))
        L = len(bwd.points)
        states = bwd.points[::-1] + fwd.points[1:]
        special = ([dataclasses.replace(sp, after=L - 2 - sp.after) for sp in bwd.special[::-1]]
                   + [dataclasses.replace(sp, after=L - 1 + sp.after) for sp in fwd.special])
        ends = f"one way: {bwd.ends}; the other: {fwd.ends}"
        states, special = self.densify(states, special)
        return Branch(None, tuple(self._cycle(st) for st in states), tuple(special), ends,
                      ends_at=fwd.ends_at, origin=origin)

    def locate(self, kind: str, mu: complex, a: _State, b: _State, after: int,
               mu_b: complex | None = None) -> SpecialPoint:
        """A bifurcation between the neighbouring cycles a and b, located by the Illinois
        method on the step from a: at a fold dp/ds = 0, elsewhere the crossing
        multiplier's modulus is 1 — the crossing one being, at each trial cycle, the one
        nearest the straight line from ``mu`` (at a) to ``mu_b`` (at b; ``mu`` if None)."""
        end = mu if mu_b is None else mu_b

        def g(st: _State, frac: float) -> float:
            if kind == "fold":
                return st.p_slope
            others = st.multipliers[1:]
            target = mu + min(max(frac, 0.0), 1.0) * (end - mu)
            return float(abs(others[int(np.argmin(np.abs(others - target)))]) - 1.0)

        full = float((self.w * a.tangent) @ (self.w * (b.X - a.X)))
        (t0, g0), (t1, g1) = (0.0, g(a, 0.0)), (full, g(b, 1.0))
        best, located = (a if abs(g0) < abs(g1) else b), False
        for _ in range(LOCATE_ITERATIONS):
            if g0 * g1 > 0 or g0 == g1:
                break  # no sign change to close in on
            t = t1 - g1 * (t1 - t0) / (g1 - g0)
            try:
                st = self.step(a, t)
            except shooting.NoConvergence:
                break
            gt = g(st, t / full if full else 0.0)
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

    def _hopf_reached(self, st: _State, start: HopfPoint | None) -> HopfPoint | None:
        """Another Hopf point the branch has just shrunk to (where it ends)."""
        if st.amplitude > 3 * self.s.start_amplitude:
            return None
        near = [h for h in self.hopf if h is not start
                and abs(st.p - h.value) < 0.01 * (self.hi - self.lo)]
        return min(near, key=lambda h: abs(st.p - h.value)) if near else None

    def _cycle(self, st: _State) -> CyclePoint:
        mu = st.multipliers
        stable = not any(_outside(m) for m in mu[1:])
        return CyclePoint(st.p, st.T, st.amplitude, stable, mu, st.x0, float(abs(mu[0] - 1.0)),
                          dense=st.dense)

    def densify(self, states: list[_State], special: list[SpecialPoint],
                ) -> tuple[list[_State], list[SpecialPoint]]:
        """Dense output (:func:`~lagesh.analysis.dynamics.branch_dense.densify`)."""
        return densify(self, states, special)




