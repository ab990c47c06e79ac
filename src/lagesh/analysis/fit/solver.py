"""The fit itself (:func:`~lagesh.analysis.fit.estimate.iter_fit`): starts, least squares,
noise levels, intervals.

1. Starts: the given values and ``starts`` scrambled-Sobol points (seeded) in the bounds;
   all of them (with each record's initial state read off its data) are integrated in one
   batch and the least-squares fit starts from the best.
2. ``scipy.optimize.least_squares`` (trf, bounds) with the exact Jacobian; one integration
   gives residuals and Jacobian, cached for the point.
3. Noise: σ of each record's signal (and of the modal frequencies and damping ratios) from
   the residuals, σ² = SSR/(m·(N − P)/N); re-weight and refit from the solution until the
   σ change by less than :data:`NOISE_RTOL` (at most NOISE_ITERATIONS rounds).
4. Intervals (:mod:`~lagesh.analysis.fit.identifiability`): linearised (Student's t, N − P
   degrees of freedom), checked at ±2 standard errors along the linearised profile: where
   Δχ² there differs from the quadratic prediction (4) by more than
   :data:`NONLINEAR_RTOL`, the profile-likelihood interval is computed and used.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.optimize
import scipy.stats
from numpy.typing import NDArray

from lagesh.analysis.fit.estimate import NOISE_ITERATIONS, Estimate, FitRequest, FitResult
from lagesh.analysis.fit.identifiability import analyse
from lagesh.analysis.fit.modal import modal_residuals
from lagesh.analysis.fit.problem import Problem
from lagesh.analysis.fit.sensitivity import Sensitivities, SensitivityParts
from lagesh.analysis.progress import Work
from lagesh.errors import IntegrationError

Array = NDArray[np.float64]

NOISE_RTOL = 0.02
NONLINEAR_RTOL = 0.25
#: σ never below this fraction of a signal's rms (noise-free data: the integration error).
NOISE_FLOOR = 1e-7


class Model:
    """Residuals and Jacobian of the weighted problem in the unknowns z (see Problem)."""

    def __init__(self, prob: Problem) -> None:
        self.prob = prob
        req = prob.req
        self.parts = SensitivityParts(req.model, req.free)
        self.sens = Sensitivities(self.parts, prob.runs)
        self.data = [np.vstack([rec.columns[s] for s in rec.columns]) for rec in req.records]
        self.sigma = [np.array([max(float(np.std(d)), 1e-300) for d in data])
                      for data in self.data]
        # (first weights: 1 % of the frequencies, 0.01 of damping; then from the residuals)
        self.modal_sigma = np.array([
            max(0.01 * float(np.mean([m.frequency_hz for m in req.modal] or [1.0])), 1e-3),
            0.01])
        self.base = {k: float(v) for k, v in req.model.bind(req.params).as_dict().items()}
        self._cache: tuple[bytes, Array, Array, list[Array], tuple[Array, Array]] | None = None
        self.evaluations = 0

    def evaluate(self, z: Array) -> tuple[Array, Array, list[Array], tuple[Array, Array]]:
        """Weighted residuals (N,), Jacobian (N, P), the raw model signals per record and
        the raw modal residuals."""
        key = np.asarray(z, dtype=float).tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1:]  # type: ignore[return-value]
        prob = self.prob
        p, n = prob.p, prob.req.model.n_states
        theta = prob.theta(z[:p])
        x0 = prob.x0_of(z)
        res, jac, ys = [], [], []
        P = prob.n_unknowns
        out = self.sens.evaluate(theta, x0) if prob.runs else []
        self.evaluations += 1
        k = p
        for r, (y, S) in enumerate(out):
            w = 1.0 / self.sigma[r][:, None]
            res.append(((y - self.data[r]) * w).ravel())
            Jr = np.zeros((y.size, P))
            Jr[:, :p] = (S[:, :, n:] * prob.width * w[:, :, None]).reshape(y.size, p)
            if prob.x0_free[r]:
                Jr[:, k:k + n] = (S[:, :, :n] * w[:, :, None]).reshape(y.size, n)
                k += n
            jac.append(Jr)
            ys.append(y)
        raw = (np.zeros(0), np.zeros(0))
        if prob.req.modal:
            rf, rz, df, dz = modal_residuals(prob.req.model, self.parts, self.base, theta,
                                             prob.req.modal)
            raw = (rf, rz)
            for rr, dd, sg in ((rf, df, self.modal_sigma[0]), (rz, dz, self.modal_sigma[1])):
                res.append(rr / sg)
                Jm = np.zeros((rr.size, P))
                Jm[:, :p] = dd * prob.width / sg
                jac.append(Jm)
        r_all, J_all = np.concatenate(res), np.vstack(jac)
        self._cache = (key, r_all, J_all, ys, raw)
        return r_all, J_all, ys, raw

    def fun(self, z: Array) -> Array:
        try:
            r = self.evaluate(z)[0]
        except IntegrationError:
            return np.full(self._size(), 1e10)
        return np.where(np.isfinite(r), r, 1e10)

    def jac(self, z: Array) -> Array:
        try:
            J = self.evaluate(z)[1]
        except IntegrationError:
            return np.zeros((self._size(), self.prob.n_unknowns))
        return np.where(np.isfinite(J), J, 0.0)

    def _size(self) -> int:
        return sum(d.size for d in self.data) + 2 * len(self.prob.req.modal)

    def update_noise(self, z: Array) -> float:
        """Re-estimate every σ from the residuals at z; the largest relative change."""
        _, _, ys, (rf, rz) = self.evaluate(z)
        N = self._size()
        dof = max(N - self.prob.n_unknowns, 1) / N
        change = 0.0
        for r, y in enumerate(ys):
            d = self.data[r]
            floor = NOISE_FLOOR * np.sqrt(np.mean(d ** 2, axis=1)) + 1e-300
            new = np.maximum(np.sqrt(np.mean((y - d) ** 2, axis=1) / dof), floor)
            change = max(change, float(np.max(np.abs(new / self.sigma[r] - 1))))
            self.sigma[r] = new
        if rf.size:
            new = np.array([max(math.sqrt(np.mean(rf ** 2) / dof), 1e-9),
                            max(math.sqrt(np.mean(rz ** 2) / dof), 1e-12)])
            change = max(change, float(np.max(np.abs(new / self.modal_sigma - 1))))
            self.modal_sigma = new
        self._cache = None
        return change


def _starts(prob: Problem) -> Array:
    req = prob.req
    given = prob.u_of(np.array([float(req.model.bind(req.params).as_dict()[k])
                                for k in req.free]))
    points = [np.clip(given, 0.0, 1.0)]
    if req.starts:
        sob = scipy.stats.qmc.Sobol(prob.p, scramble=True, seed=req.seed)
        points.extend(sob.random(req.starts))
    return np.array(points)


def _screen(model: Model, starts: Array) -> Array:
    """The start with the least cost (records integrated in one batch for all starts)."""
    prob = model.prob
    if len(starts) == 1 or not prob.runs:
        return starts[0]
    runs = [r for _ in starts for r in prob.runs]
    sens = Sensitivities(model.parts, runs)
    R = len(prob.runs)
    theta = np.repeat(prob.theta(starts), R, axis=0)
    x0 = np.tile(prob.x0_start, (len(starts), 1))
    try:
        out = sens.evaluate(theta, x0, sensitivities=False)
    except IntegrationError:
        return starts[0]
    model.evaluations += 1
    costs = []
    for s in range(len(starts)):
        c = 0.0
        for r in range(R):
            y = out[s * R + r][0]
            c += float(np.sum(((y - model.data[r]) / model.sigma[r][:, None]) ** 2))
        costs.append(c if math.isfinite(c) else math.inf)
    return starts[int(np.argmin(costs))]


def _least_squares(model: Model, z0: Array, loss: str) -> Any:
    prob = model.prob
    P = prob.n_unknowns
    lower = np.full(P, -np.inf)
    upper = np.full(P, np.inf)
    lower[:prob.p], upper[:prob.p] = 0.0, 1.0
    return scipy.optimize.least_squares(
        model.fun, np.clip(z0, lower, upper), jac=model.jac, bounds=(lower, upper),
        method="trf", loss=loss, x_scale="jac", xtol=1e-10, ftol=1e-12, gtol=1e-10,
        max_nfev=60)


def solve(req: FitRequest) -> Work[FitResult]:
    prob = Problem.of(req)
    yield 0.02
    model = Model(prob)
    yield 0.1
    u0 = _screen(model, _starts(prob))
    z = np.concatenate([u0] + [prob.x0_start[r] for r, f in enumerate(prob.x0_free) if f])
    yield 0.2
    sol = _least_squares(model, z, req.loss)
    z = sol.x
    yield 0.5
    noise_settled = False
    for _ in range(NOISE_ITERATIONS):
        change = model.update_noise(z)
        if change < NOISE_RTOL:
            noise_settled = True
            break
        sol = _least_squares(model, z, req.loss)
        z = sol.x
        yield 0.5 + 0.3 * (_ + 1) / NOISE_ITERATIONS
    r, J, ys, raw = model.evaluate(z)
    converged = bool(sol.status > 0) and noise_settled and bool(np.all(np.isfinite(r)))
    message = sol.message if converged else (
        f"not converged: {sol.message}" if sol.status <= 0 else
        "not converged: the noise levels did not settle" if not noise_settled else
        "not converged: the model cannot be evaluated at the solution")
    N = r.size
    dof = max(N - prob.n_unknowns, 1)
    tq = float(scipy.stats.t.ppf(0.975, dof))
    theta = prob.theta(z[:prob.p])
    ident = analyse(J, prob.p, theta, prob.width, prob.lo, prob.hi, req.free, tq)
    yield 0.85
    estimates = _intervals(model, z, r, ident, tq, theta)
    yield 0.98
    se = np.sqrt(np.clip(np.diag(ident.cov_theta), 0, None))
    with np.errstate(all="ignore"):
        corr = ident.cov_theta / np.outer(se, se)
    for a, ok in enumerate(ident.ok):
        if not ok:
            corr[a, :] = corr[:, a] = np.nan
    rms, noise, fitted, x0s = {}, {}, {}, {}
    x0 = prob.x0_of(z)
    for k, rec in enumerate(req.records):
        cols = list(rec.columns)
        resid = ys[k] - model.data[k]
        for c, col in enumerate(cols):
            key = rec.name if len(cols) == 1 else f"{rec.name}:{col}"
            rms[key] = float(np.sqrt(np.mean(resid[c] ** 2)))
            noise[key] = float(model.sigma[k][c])
        fitted[rec.name] = ys[k][0] if len(cols) == 1 else ys[k]
        x0s[rec.name] = {s: float(v) for s, v in zip(req.model.states, x0[k])}
    if req.modal:
        rms["modal:frequency_hz"] = float(np.sqrt(np.mean(raw[0] ** 2)))
        rms["modal:damping_ratio"] = float(np.sqrt(np.mean(raw[1] ** 2)))
        noise["modal:frequency_hz"] = float(model.modal_sigma[0])
        noise["modal:damping_ratio"] = float(model.modal_sigma[1])
    if not all(ident.ok):
        message += "; not identifiable: " + "; ".join(ident.combinations)
    yield 1.0
    return FitResult(req, estimates, corr,
                     {nm: (ok, why) for nm, ok, why in zip(req.free, ident.ok, ident.reasons)},
                     tuple(ident.combinations), rms, noise, converged, message, fitted,
                     x0=x0s, cost=0.5 * float(r @ r), evaluations=model.evaluations)


def _cost(model: Model, z: Array) -> float:
    try:
        r = model.evaluate(z)[0]
    except IntegrationError:
        return math.inf
    return float(r @ r) if np.all(np.isfinite(r)) else math.inf


def _intervals(model: Model, z: Array, r: Array, ident: Any, tq: float,
               theta: Array) -> dict[str, Estimate]:
    prob = model.prob
    chi0 = float(r @ r)
    out: dict[str, Estimate] = {}
    for a, name in enumerate(prob.req.free):
        lo, hi = float(prob.lo[a]), float(prob.hi[a])
        if not ident.ok[a]:
            out[name] = Estimate(float(theta[a]), math.nan, (lo, hi), "bounds")
            continue
        var_u = float(ident.cov_z[a, a])
        se = math.sqrt(max(var_u, 0.0)) * float(prob.width[a])
        lin = (float(theta[a]) - tq * se, float(theta[a]) + tq * se)
        d = ident.cov_z[:, a] / var_u if var_u > 0 else np.zeros_like(z)
        su = math.sqrt(max(var_u, 0.0))
        nonlinear = False
        for sign in (-1.0, 1.0):
            zt = z + sign * 2 * su * d
            zt[:prob.p] = np.clip(zt[:prob.p], 0.0, 1.0)
            dchi = _cost(model, zt) - chi0
            if not abs(dchi / 4.0 - 1.0) <= NONLINEAR_RTOL:
                nonlinear = True
        if nonlinear:
            prof = _profile(model, z, a, su, d, chi0, tq * tq)
            if prof is not None:
                out[name] = Estimate(float(theta[a]), se, prof, "profile")
                continue
        out[name] = Estimate(float(theta[a]), se, lin, "linearised")
    model._cache = None
    return out


def _profile(model: Model, z: Array, a: int, su: float, d: Array, chi0: float,
             target: float) -> tuple[float, float] | None:
    """The profile-likelihood 95 % interval of parameter a: where min over the others of
    χ² exceeds the minimum by t² (secant on the step along the parameter)."""
    prob = model.prob
    P = prob.n_unknowns
    others = [k for k in range(P) if k != a]
    lower = np.full(P, -np.inf)
    upper = np.full(P, np.inf)
    lower[:prob.p], upper[:prob.p] = 0.0, 1.0

    def profile(delta: float) -> float:
        ua = float(np.clip(z[a] + delta, 0.0, 1.0))
        start = z + (ua - z[a]) * d

        def f(w: Array) -> Array:
            full = start.copy()
            full[others] = w
            full[a] = ua
            return model.fun(full)

        def j(w: Array) -> Array:
            full = start.copy()
            full[others] = w
            full[a] = ua
            return model.jac(full)[:, others]

        w0 = np.clip(start[others], lower[others], upper[others])
        sol = scipy.optimize.least_squares(f, w0, jac=j, bounds=(lower[others], upper[others]),
                                           method="trf", x_scale="jac", max_nfev=15)
        return float(sol.fun @ sol.fun) - chi0

    ends = []
    for sign in (-1.0, 1.0):
        x1, g1 = 0.0, -target
        x2 = sign * math.sqrt(target) * su
        g2 = profile(x2) - target
        for _ in range(6):
            if abs(g2) < 0.02 * target or g2 == g1:
                break
            x1, x2, g1 = x2, x2 - g2 * (x2 - x1) / (g2 - g1), g2
            if abs(x2) > 1.0:
                x2 = math.copysign(1.0, x2)
            g2 = profile(x2) - target
        if not math.isfinite(g2):
            return None
        ends.append(float(prob.lo[a] + np.clip(z[a] + x2, 0, 1) * prob.width[a]))
    return (min(ends), max(ends))


__all__ = ["solve"]
