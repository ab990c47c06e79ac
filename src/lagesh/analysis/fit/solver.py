"""The fit itself (:func:`~lagesh.analysis.fit.estimate.iter_fit`): starts, least squares,
noise levels, intervals.

1. Starts: least squares from the given values first (the initial states read off the
   records). Only when that fit is doubtful — not converged, or a record's residuals well
   above its noise estimated from the data alone (:func:`_suspect_start`) — the ``starts``
   scrambled-Sobol points (seeded) in the bounds are integrated in one batch and the fit is
   repeated from the best of them, the better solution kept. Without records (modal points
   only: no integrations) the fit starts from the best of all starts.
2. ``scipy.optimize.least_squares`` (trf, bounds) with the exact Jacobian; one integration
   gives the model and its sensitivities, cached for the point (re-weighting reuses it).
   With the linear loss it stops when the Gauss–Newton step is below :data:`STEP_TOL` of
   the standard errors.
   Tolerance continuation: while far from the optimum the integration error need only be
   ≪ the data's noise, so least squares and the re-weighting (3.) run first under
   :func:`loose_settings` (``rtol`` :data:`LOOSE_RTOL`, ``atol`` :data:`LOOSE_ATOL_NOISE`
   of the smallest noise estimated from the data alone, never below TIME_HISTORY's; no step
   cap: the quintic Hermite sampling needs none), and then again from that solution under
   :data:`~lagesh.analysis.integration.settings.TIME_HISTORY`: the final iterations, the
   noise levels, the covariance and the intervals are all at TIME_HISTORY's tolerances
   (usually one or two integrations there).
3. Noise: σ of each record's signal (and of the modal frequencies and damping ratios) from
   the residuals, σ² = SSR/(m·(N − P)/N); re-weight and refit from the solution until the
   σ change by less than :data:`NOISE_RTOL` (at most NOISE_ITERATIONS rounds).
4. Intervals (:mod:`~lagesh.analysis.fit.identifiability`): linearised (Student's t, N − P
   degrees of freedom). Where that interval is suspect (wider than ±:data:`SUSPECT_REL` of
   the value, or reaching a bound) it is checked at ±2 standard errors along the linearised
   profile: where Δχ² there differs from the quadratic prediction (4) by more than
   :data:`NONLINEAR_RTOL`, the profile-likelihood interval is computed and used.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.optimize
import scipy.stats
from numpy.typing import NDArray

from lagesh.analysis.fit.identifiability import analyse
from lagesh.analysis.fit.problem import Problem
from lagesh.analysis.fit.request import NOISE_ITERATIONS, Estimate, FitRequest, FitResult
from lagesh.analysis.fit.sensitivity import Sensitivities
from lagesh.analysis.fit.weighted import Model, data_noise, loose_settings
from lagesh.analysis.integration import TIME_HISTORY
from lagesh.analysis.progress import Work
from lagesh.errors import IntegrationError

Array = NDArray[np.float64]

NOISE_RTOL = 0.02
NONLINEAR_RTOL = 0.25
#: Least squares stops when its Gauss–Newton step is below this fraction of the standard
#: errors (linear loss).
STEP_TOL = 0.01
#: Directions of the (column-normalised) Jacobian with a singular value below this fraction
#: of the largest are left out of the stopping test's Gauss–Newton step (the data do not
#: determine them; the identifiability test names them).
STEP_RCOND = 1e-6
#: The linearised interval is checked along the profile only when its half-width exceeds
#: this fraction of the value, or it reaches a bound (else the model is linear enough
#: over it: a smooth response over a few per cent of a parameter).
SUSPECT_REL = 0.05
def _starts(prob: Problem) -> Array:
    req = prob.req
    given = prob.u_of(np.array([float(req.model.bind(req.params).as_dict()[k])
                                for k in req.free]))
    points = [np.clip(given, 0.0, 1.0)]
    if req.starts:
        sob = scipy.stats.qmc.Sobol(prob.p, scramble=True, seed=req.seed)
        points.extend(sob.random(req.starts))
    return np.array(points)


def _screen(model: Model, starts: Array) -> tuple[Array, float]:
    """The start with the least cost (records integrated in one batch for all starts)."""
    prob = model.prob
    if len(starts) == 1:
        return starts[0], math.nan
    if not prob.runs:
        return starts[0], math.nan
    runs = [r for _ in starts for r in prob.runs]
    sens = Sensitivities(model.parts, runs)
    R = len(prob.runs)
    theta = np.repeat(prob.theta(starts), R, axis=0)
    x0 = np.tile(prob.x0_start, (len(starts), 1))
    try:
        out = sens.evaluate(theta, x0, sensitivities=False)
    except IntegrationError:
        return starts[0], math.nan
    model.evaluations += 1
    costs = []
    for s in range(len(starts)):
        c = 0.0
        for r in range(R):
            y = out[s * R + r][0]
            c += float(np.sum(((y - model.data[r]) / model.sigma[r][:, None]) ** 2))
        costs.append(c if math.isfinite(c) else math.inf)
    return starts[int(np.argmin(costs))], float(min(costs))


class _Converged(Exception):
    """Raised from the Jacobian callback when the Gauss–Newton step is ≪ the standard
    errors: least squares stops there (see :func:`_least_squares`)."""

    def __init__(self, z: Array) -> None:
        super().__init__()
        self.z = z


class _Solution:
    def __init__(self, x: Array, status: int, message: str) -> None:
        self.x, self.status, self.message = x, status, message


def _small_step(model: Model, z: Array, r: Array, J: Array, tol: float = STEP_TOL) -> bool:
    """The Gauss–Newton step at z (projected on the bounds) moves the unknowns by less than
    :data:`STEP_TOL` of their standard errors: the χ² it predicts to gain is below
    STEP_TOL² · s², s² = χ²/(N − P) (the residual variance in the current weights)."""
    prob = model.prob
    N, P = J.shape
    if N <= P or not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
        return False
    chi2 = float(r @ r)
    # The step in the directions the data determine: columns normalised, singular values
    # below STEP_RCOND of the largest left out (a near-null direction — confounded
    # parameters — would otherwise get a huge component that the bounds then clip away,
    # and the clipped step would promise no gain although the rest is far from fitted).
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    try:
        step = np.linalg.lstsq(J / norms, -r, rcond=STEP_RCOND)[0] / norms
    except np.linalg.LinAlgError:
        return False
    zt = z + step
    zt[:prob.p] = np.clip(zt[:prob.p], 0.0, 1.0)
    d = zt - z
    Jd = J @ d
    gain = -(2 * float(r @ Jd) + float(Jd @ Jd))
    return gain <= tol ** 2 * chi2 / (N - P)


def _least_squares(model: Model, z0: Array, loss: str, step_tol: float = STEP_TOL) -> Any:
    """scipy's least squares (trf, bounds, exact Jacobian) from z0. With the linear loss it
    stops as soon as the Gauss–Newton step is ≪ the standard errors (:func:`_small_step`,
    checked at every Jacobian, the first included): further iterations would only chase
    digits far below the uncertainty."""
    prob = model.prob
    P = prob.n_unknowns
    lower = np.full(P, -np.inf)
    upper = np.full(P, np.inf)
    lower[:prob.p], upper[:prob.p] = 0.0, 1.0

    def jac(z: Array) -> Array:
        J = model.jac(z)
        if loss == "linear" and _small_step(model, z, model.fun(z), J, step_tol):
            raise _Converged(np.array(z, dtype=float))
        return J

    try:
        return scipy.optimize.least_squares(
            model.fun, np.clip(z0, lower, upper), jac=jac, bounds=(lower, upper),
            method="trf", loss=loss, x_scale="jac", xtol=1e-10, ftol=1e-12, gtol=1e-10,
            max_nfev=60)
    except _Converged as done:
        return _Solution(done.z, 1, f"the Gauss–Newton step is below {100 * step_tol:g} % of the "
                                    "standard errors")


def _suspect_start(model: Model, z: Array) -> bool:
    """The fit from the given values is doubtful: some record's residual rms exceeds twice
    its noise estimated from the data alone (6th differences, free of any smooth signal at
    these sample rates) plus 0.1 % of its rms — a wrong local minimum leaves the signal's
    shape in the residuals."""
    try:
        out, _ = model.raw(z, sensitivities=False)
    except IntegrationError:
        return True
    for r, (y, _) in enumerate(out):
        d = model.data[r]
        for c in range(d.shape[0]):
            if d.shape[1] < 20:
                return True
            noise = data_noise(d[c])
            scale = math.sqrt(float(np.mean(d[c] ** 2)))
            rms = math.sqrt(float(np.mean((y[c] - d[c]) ** 2)))
            if not rms <= 2.0 * noise + 1e-3 * scale:
                return True
    return False


def solve(req: FitRequest) -> Work[FitResult]:
    prob = Problem.of(req)
    yield 0.02
    model = Model(prob)
    yield 0.1
    starts = _starts(prob)
    x0_part = [prob.x0_start[r] for r, f in enumerate(prob.x0_free) if f]
    # From the given values first; the other starts only if that fit is doubtful (or there
    # are no records: modal points cost no integration).
    first = starts[0] if prob.runs else _screen(model, starts)[0]
    z = np.concatenate([first] + x0_part)
    if prob.runs:
        # Tolerance continuation (module doc): the fit and the re-weighting under loose
        # tolerances first, then from there under TIME_HISTORY's.
        model.use(loose_settings(model.data))
        loose = _least_squares(model, z, req.loss)
        if loose.status > 0 and math.isfinite(model.cost(loose.x)):
            z = loose.x
            for _ in range(NOISE_ITERATIONS):
                if model.update_noise(z) < NOISE_RTOL:
                    break
                loose = _least_squares(model, z, req.loss)
                if not (loose.status > 0 and math.isfinite(model.cost(loose.x))):
                    break
                z = loose.x
        model.use(TIME_HISTORY)
        yield 0.2
    sol = _least_squares(model, z, req.loss)
    z = sol.x
    yield 0.35
    if prob.runs and len(starts) > 1 and (sol.status <= 0 or _suspect_start(model, z)):
        current = model.cost(z)
        u0, best = _screen(model, starts[1:])
        if best < current:
            sol2 = _least_squares(model, np.concatenate([u0] + x0_part), req.loss)
            if model.cost(sol2.x) < current:
                sol, z = sol2, sol2.x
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
    finite = bool(np.all(np.isfinite(r)))
    # A fit whose residuals stay well above the records' own noise (estimated from the data
    # alone) has not found the data's optimum — a wrong minimum, or a stop before the
    # initial states were fitted — however small its last step: it says so.
    above_noise = finite and bool(prob.runs) and _suspect_start(model, z)
    converged = bool(sol.status > 0) and noise_settled and finite and not above_noise
    message = sol.message if converged else (
        f"not converged: {sol.message}" if sol.status <= 0 else
        "not converged: the noise levels did not settle" if not noise_settled else
        "not converged: the model cannot be evaluated at the solution" if not finite else
        "not converged: the residuals of a record stay well above its own noise (a wrong "
        "minimum, or a model that does not fit these data)")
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
        suspect = (tq * se > SUSPECT_REL * abs(float(theta[a]))
                   or lin[0] <= lo or lin[1] >= hi)
        for sign in ((-1.0, 1.0) if suspect else ()):
            zt = z + sign * 2 * su * d
            zt[:prob.p] = np.clip(zt[:prob.p], 0.0, 1.0)
            dchi = model.cost(zt) - chi0
            if not abs(dchi / 4.0 - 1.0) <= NONLINEAR_RTOL:
                nonlinear = True
        if nonlinear:
            prof = _profile(model, z, a, su, d, chi0, tq * tq)
            if prof is not None:
                out[name] = Estimate(float(theta[a]), se, prof, "profile")
                continue
        out[name] = Estimate(float(theta[a]), se, lin, "linearised")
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
