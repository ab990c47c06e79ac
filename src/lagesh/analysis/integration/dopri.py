"""A batched Dormand–Prince 8(5,3) integrator: every operating point of a batch at once.

One explicit Runge–Kutta scheme advances every point on numpy arrays — the
coefficients and the step-size control of scipy's DOP853 (Hairer's 8(5,3)
pair, the method :func:`~lagesh.analysis.integration.solve.integrate` uses),
but each point with its own step size, error estimate and accept/reject
decision. Within a window, points that have reached its end leave the work
arrays: they shrink as the work does. ψ at the sample times comes from the
quintic Hermite interpolant through ψ, ψ' and ψ'' at both ends of a step
(its error is ≈ 3·10⁻⁶ of the amplitude at the ≈ 1.7 ms steps taken here;
it is free, since ψ' is a state and ψ'' is in the stages).

Every operation on the batch is element-wise — no BLAS product, no sum
across points — so a point's result does not depend on which other points
share its batch (:func:`_combine`, :func:`_rows_sum`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.integrate
from numpy.typing import NDArray

from lagesh.analysis.integration.amplitude import yaw_index
from lagesh.analysis.integration.batch_rhs import batch_parts
from lagesh.analysis.integration.settings import IntegrationSettings
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.models import GearModel


def rhs_kernel_of(m: GearModel) -> Any:
    """The model's f as a numba kernel (:func:`lagesh.models.kernels.rhs_kernel`), or None."""
    from lagesh.models.kernels import rhs_kernel

    return rhs_kernel(m.compiled)


if TYPE_CHECKING:
    from lagesh.analysis.integration.points import PointSet

Array = NDArray[np.float64]


# scipy's DOP853 (Hairer's DOP853: 12 stages, 8th order, 5th- and 3rd-order error estimators).
_DOP = scipy.integrate.DOP853
_N_STAGES: int = _DOP.n_stages
_ORDER: int = _DOP.error_estimator_order
_EXPONENT = -1.0 / (_ORDER + 1)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0


def _terms(row: Any) -> list[tuple[int, float]]:
    return [(j, float(a)) for j, a in enumerate(np.asarray(row, dtype=float)) if a != 0]


#: The non-zero coefficients of each stage, of the solution and of both error estimators
#: (the tableau is sparse: fewer array operations).
_STAGES = [_terms(np.asarray(_DOP.A)[s, :s]) for s in range(_N_STAGES)]
_WEIGHTS = _terms(_DOP.B)
_E5 = _terms(_DOP.E5)
_E3 = _terms(_DOP.E3)


def _combine(K: list[Array], terms: list[tuple[int, float]], h: Array | None = None,
             y: Array | None = None) -> Array:
    """Σ c_j·K_j (then y + h·Σ …), term by term in a fixed order: element-wise, so each point's
    value is the same whatever else is in the batch (a BLAS product would not promise it)."""
    (j, c), *rest = terms
    acc = K[j] * c
    tmp = np.empty_like(acc)
    for j, c in rest:
        np.multiply(K[j], c, out=tmp)
        acc += tmp
    if h is not None:
        acc *= h
    if y is not None:
        acc += y
    return acc


def _rows_sum(rows: Array) -> Array:
    """Σ over the first axis, added in a fixed order (per point, whatever the batch)."""
    s = rows[0]
    for r in rows[1:]:
        s = s + r
    return s


class BatchIntegrator:
    """The batched DOP853 of one model under one rule (see the module doc)."""

    def __init__(self, m: GearModel, rule: SettleRule, settings: IntegrationSettings,
                 threads: int = 1) -> None:
        self.hoist, self.fn = batch_parts(m)
        self.n = m.n_states
        self.yaw = yaw_index(m)
        rate = m.coordinates.get(m.states[self.yaw])
        self.rate = m.states.index(rate) if rate is not None else None
        self.rule, self.settings = rule, settings
        self.n_win = rule.window_samples
        #: f as a numba kernel: every window then runs in compiled code, point by point, the
        #: same steps (None: the numpy path). Always the one path for a model, so a point's
        #: result never depends on how many others share its batch.
        self.kernel = rhs_kernel_of(m)
        #: threads sharing a compiled window's points (it runs without the GIL; each point's
        #: steps are its own, so the result is the same for any number)
        self.threads = threads

    def arguments(self, args: list[Any]) -> list[Any]:
        """The arguments of f after the states, from the model's parameters ``args`` (M = 0,
        then the subexpressions free of the states, if any): what the other methods take as
        ``args`` (a float, or one value a point, like the parameters)."""
        work = [*args, 0.0]
        if self.hoist is not None:
            work.extend(self.hoist(*work))
        return work

    def rhs(self, y: Array, args: list[Any]) -> Array:
        """f at states ``y`` (n, points); ``args`` from :meth:`arguments`."""
        vals = self.fn(*y, *args)
        out = np.empty_like(y)
        for i, v in enumerate(vals):
            out[i] = v
        return out

    def initial_step(self, y: Array, f: Array, args: list[Any]) -> Array:
        """scipy's ``select_initial_step`` (Hairer, Nørsett & Wanner II.4), point by point."""
        s = self.settings
        scale = s.atol + np.abs(y) * s.rtol
        d0 = np.sqrt(_rows_sum((y / scale) ** 2) / self.n)
        d1 = np.sqrt(_rows_sum((f / scale) ** 2) / self.n)
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
        h0 = np.minimum(h0, self.rule.window)
        f1 = self.rhs(y + h0 * f, args)
        d2 = np.sqrt(_rows_sum(((f1 - f) / scale) ** 2) / self.n) / h0
        dmax = np.maximum(d1, d2)
        h1 = np.where(dmax <= 1e-15, np.maximum(1e-6, h0 * 1e-3),
                      (0.01 / np.maximum(dmax, 1e-300)) ** (1.0 / (_ORDER + 1)))
        return np.minimum(np.minimum(100 * h0, h1), s.max_step)

    def step(self, y: Array, f: Array, h: Array, args: list[Any]) -> tuple[Array, Array, Array]:
        """One DOP853 step of every point (the equations are autonomous): y, f(y) and the
        error norm, as scipy's DOP853 computes them."""
        K = [f]
        for s in range(1, _N_STAGES):
            K.append(self.rhs(_combine(K, _STAGES[s], h, y), args))
        y_new = _combine(K, _WEIGHTS, h, y)
        f_new = self.rhs(y_new, args)
        K.append(f_new)
        scale = np.maximum(np.abs(y), np.abs(y_new))
        scale *= self.settings.rtol
        scale += self.settings.atol
        n5 = _rows_sum(np.square(_combine(K, _E5) / scale))
        n3 = _rows_sum(np.square(_combine(K, _E3) / scale))
        err = np.where((n5 == 0) & (n3 == 0), 0.0,
                       h * n5 / np.sqrt((n5 + 0.01 * n3) * self.n))
        return y_new, f_new, err

    def yaw_rates(self, y: Array, f: Array, args: list[Any]) -> tuple[Array, Array]:
        """ψ' and ψ'' at states ``y`` (f = f(y))."""
        if self.rate is not None:
            return y[self.rate], f[self.rate]
        # ψ is not a coordinate with a rate state: ψ'' = ∇f_ψ · f, by a directional difference.
        eps = 1e-7 * (1.0 + np.abs(y).max(axis=0)) / np.maximum(1.0, np.abs(f).max(axis=0))
        g = self.rhs(y + eps * f, args)
        return f[self.yaw], (g[self.yaw] - f[self.yaw]) / eps

    def window(self, pts: PointSet, active: NDArray[np.intp], t0: float) -> tuple[Array, Array]:
        """Integrate the ``active`` points of ``pts`` over one window from t0, in place.

        Returns ψ − ψ* at the window's sample times (active × samples) and, for
        each point, whether it failed: passed |ψ − ψ*| > π/2 or blew up (1, a
        divergence), or could not keep the error within tolerance with the
        smallest step (2); 0 if neither.
        """
        yaw, last = self.yaw, self.n_win
        dt = self.rule.window / last
        t_end = t0 + self.rule.window
        # The sample times, and beyond them a margin that one step's samples may overrun.
        pad = math.ceil(self.settings.max_step / dt) + 2
        times = t0 + dt * np.arange(last + 1 + pad, dtype=float)
        times[:last + 1] = t0 + np.linspace(0.0, self.rule.window, last + 1)  # as limit_cycle
        times[last] = t_end
        max_step = self.settings.max_step
        min_step = 10 * float(np.spacing(max(t_end, 1.0)))
        m = active.size
        samples = np.full((m, last + 1 + pad), np.nan)
        samples[:, 0] = pts.y[yaw, active] - pts.psi_eq[active]
        if self.kernel is not None:
            return self._window_compiled(pts, active, t0, t_end, times, samples, min_step)
        stuck_at = np.zeros(m, dtype=bool)  # could not keep the error within tolerance ...
        blew_up = np.zeros(m, dtype=bool)  # ... because the state stopped being finite
        # The work set: positions into ``active``, shrinking as points reach t_end.
        pos = np.arange(m)
        y, f, h = pts.y[:, active], pts.f[:, active], pts.h[active]
        args = self.arguments([a[active] if np.ndim(a) else a for a in pts.args])
        eq = pts.psi_eq[active]
        nxt = np.ones(m, dtype=np.intp)  # next sample
        rejected = np.zeros(m, dtype=bool)
        t = np.full(m, t0)
        steps = np.zeros(m, dtype=np.int64)
        while pos.size:
            h_want = np.minimum(h, max_step)
            room = t_end - t
            clipped = h_want >= room
            h_try = np.where(clipped, room, h_want)
            y_new, f_new, err = self.step(y, f, h_try, args)
            ok = err < 1.0  # nan (a blow-up) is not
            factor = _SAFETY * err ** _EXPONENT
            grow = np.minimum(factor, np.where(rejected, 1.0, _MAX_FACTOR))
            h_next = h_try * np.where(ok, grow, np.fmax(factor, _MIN_FACTOR))
            # A step cut short by the window's end says nothing about the next one.
            h_next = np.where(ok & clipped, np.maximum(h_next, h_want), h_next)
            t_new = np.where(clipped, t_end, t + h_try)
            self._sample(samples, pos, ok, t, t_new, h_try, y, f, y_new, f_new, args, eq, nxt,
                         times)
            y = np.where(ok, y_new, y)
            f = np.where(ok, f_new, f)
            t = np.where(ok, t_new, t)
            steps[pos] += ok
            rejected = ~ok
            h = h_next
            stuck = ~ok & (h_next < min_step)
            # Past |ψ − ψ*| > π/2 the verdict is in, and going on could take forever (sin ψ
            # of a runaway ψ oscillates ever faster): stop there.
            away = ok & (np.abs(y[yaw] - eq) > math.pi / 2)
            done = (t >= t_end) | stuck | away
            if np.any(done):
                stuck_at[pos[stuck]] = True
                blew_up[pos[stuck]] = ~np.all(np.isfinite(y_new[:, stuck]), axis=0)
                blew_up[pos[away]] = True
                at = active[pos[done]]
                pts.y[:, at], pts.f[:, at], pts.h[at] = y[:, done], f[:, done], h[done]
                keep = ~done
                pos, y, f, h, t = pos[keep], y[:, keep], f[:, keep], h[keep], t[keep]
                nxt, rejected, eq = nxt[keep], rejected[keep], eq[keep]
                args = [a[keep] if np.ndim(a) else a for a in args]
        pts.steps[active] += steps
        samples = samples[:, :last + 1]  # (nan where a point that failed took none)
        failure = np.where(stuck_at, 2, 0).astype(np.int8)
        with np.errstate(invalid="ignore"):
            blown = np.any(np.abs(samples) > math.pi / 2, axis=1) | blew_up
        failure[blown] = 1
        return samples, failure

    def _window_compiled(self, pts: PointSet, active: NDArray[np.intp], t0: float, t_end: float,
                         times: Array, samples: Array, min_step: float) -> tuple[Array, Array]:
        """:meth:`window` by :func:`lagesh.analysis.integration.compiled.window_batch`."""
        from lagesh.analysis.integration import compiled

        m = active.size
        Y = np.ascontiguousarray(pts.y[:, active].T)
        FY = np.ascontiguousarray(pts.f[:, active].T)
        H = np.ascontiguousarray(pts.h[active], dtype=float)
        P = np.zeros((m, len(pts.args) + 1))  # the parameters, then the input (0)
        for k, a in enumerate(pts.args):
            P[:, k] = a[active] if np.ndim(a) else a
        stuck = np.zeros(m, dtype=np.int64)
        blew = np.zeros(m, dtype=np.int64)
        steps = np.zeros(m, dtype=np.int64)
        eq = np.ascontiguousarray(pts.psi_eq[active], dtype=float)
        s = self.settings

        def run(lo: int, hi: int) -> None:
            compiled.window_batch(self.kernel, Y[lo:hi], FY[lo:hi], H[lo:hi], P[lo:hi],
                                  float(t0), float(t_end), times, self.yaw,
                                  -1 if self.rate is None else self.rate, eq[lo:hi], s.rtol,
                                  s.atol, s.max_step, min_step, samples[lo:hi], stuck[lo:hi],
                                  blew[lo:hi], steps[lo:hi])

        compiled.in_threads(run, m, self.threads)
        pts.y[:, active], pts.f[:, active], pts.h[active] = Y.T, FY.T, H
        pts.steps[active] += steps
        samples = samples[:, :self.n_win + 1]
        failure = np.where(stuck > 0, 2, 0).astype(np.int8)
        with np.errstate(invalid="ignore"):
            blown = np.any(np.abs(samples) > math.pi / 2, axis=1) | (blew > 0)
        failure[blown] = 1
        return samples, failure

    def _sample(self, samples: Array, pos: NDArray[np.intp], ok: NDArray[np.bool_], t: Array,
                t_new: Array, h: Array, y: Array, f: Array, y_new: Array, f_new: Array,
                args: list[Any], eq: Array, nxt: NDArray[np.intp], times: Array) -> None:
        """ψ − ψ* at the sample times inside each accepted step (quintic Hermite through ψ,
        ψ', ψ'' at both ends) into ``samples``; advances ``nxt``.

        Every point writes the same number of values, starting at its next
        sample: those past its step land on samples still to come (or in the
        margin beyond the last), which a later step overwrites — so no value
        is ever left there that its own step did not compute.
        """
        count = np.where(ok, np.searchsorted(times[:samples.shape[1] - 1], t_new,
                                             side="right") - nxt, 0)
        k_max = int(count.max(initial=0))
        if k_max <= 0:
            return
        v0, a0 = self.yaw_rates(y, f, args)
        v1, a1 = self.yaw_rates(y_new, f_new, args)
        p0 = y[self.yaw]
        dp = y_new[self.yaw] - p0
        hv0, hv1 = h * v0, h * v1
        h2 = h * h
        ha0, ha1 = h2 * a0, h2 * a1
        c2 = 0.5 * ha0
        c3 = 10 * dp - 6 * hv0 - 4 * hv1 - 1.5 * ha0 + 0.5 * ha1
        c4 = -15 * dp + 8 * hv0 + 7 * hv1 + 1.5 * ha0 - ha1
        c5 = 6 * dp - 3 * hv0 - 3 * hv1 - 0.5 * ha0 + 0.5 * ha1
        j = nxt + np.arange(k_max)[:, None]  # (k_max, work)
        th = (times[j] - t) / h
        val = th * c5
        for c in (c4, c3, c2, hv0):
            val += c
            val *= th
        val += p0 - eq
        samples[pos, j] = val
        nxt += count
