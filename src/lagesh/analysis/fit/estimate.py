"""Estimate a model's parameters from measured data: the request, the result, the fit.

:func:`iter_fit` is weighted nonlinear least squares
(``scipy.optimize.least_squares``) over the free parameters, scaled to
their bounds, and the initial states of the records that do not give them:
residuals of each record's signals divided by that signal's noise σ, and of
the modal points' frequency and damping ratio divided by theirs. The noise
levels are estimated from the residuals: fit, estimate σ, re-weight, refit
from the solution, until they settle (:data:`NOISE_ITERATIONS`). The
Jacobian is exact — the sensitivity equations for the records
(:mod:`~lagesh.analysis.fit.sensitivity`), eigenvalue derivatives for the
modal points (:mod:`~lagesh.analysis.fit.modal`). The optimiser starts from
the given values and from :attr:`FitRequest.starts` scrambled-Sobol points
inside the bounds (seeded); the best solution is kept.

Uncertainty (:mod:`~lagesh.analysis.fit.identifiability`): covariance
(JᵀJ)⁻¹ of the weighted residuals (σ² included by the weights), in the
original units, with the records' initial states as nuisance parameters;
95 % intervals from Student's t with N − p degrees of freedom, or from the
profile likelihood where the linearised interval is unreliable. A parameter
the data cannot determine is reported not identifiable, with the
combination the data do determine, and its interval is its bound range.
"""

from __future__ import annotations

from lagesh.analysis.fit.request import LOSSES, NOISE_ITERATIONS, Estimate, FitRequest, FitResult
from lagesh.analysis.fit.solver import solve
from lagesh.analysis.progress import Work, run

__all__ = ["LOSSES", "NOISE_ITERATIONS", "Estimate", "FitRequest", "FitResult", "fit",
           "iter_fit"]


def iter_fit(req: FitRequest) -> Work[FitResult]:
    """The fit (see the module doc) as a progress generator: yields fractions 0…1 and
    returns the :class:`FitResult`. Raises :class:`~lagesh.errors.LageshInputError` for a
    request that cannot be fitted (unknown or fixed names, bounds outside the spec or
    lo ≥ hi, no data, fewer data than unknowns)."""
    return (yield from solve(req))


def fit(req: FitRequest) -> FitResult:
    """:func:`iter_fit` run to its end."""
    return run(iter_fit(req))
