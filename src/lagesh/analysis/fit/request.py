"""The fit's request and result: :class:`FitRequest`, :class:`Estimate`, :class:`FitResult`.

Re-exported by :mod:`~lagesh.analysis.fit.estimate` (the fit itself), which, like the
fit's other modules, imports this one and none of them is imported back here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.fit.data import ModalPoint, Record
from lagesh.models import GearModel, GearParameters

__all__ = ["LOSSES", "NOISE_ITERATIONS", "Estimate", "FitRequest", "FitResult"]

Array = NDArray[np.float64]

#: The losses of scipy.optimize.least_squares offered (on residuals divided by their σ).
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
#: Fit, estimate the noise, re-weight: at most this many rounds.
NOISE_ITERATIONS = 4


@dataclass(frozen=True)
class FitRequest:
    """What to fit: the model, the fixed values, the free parameters and their bounds, the
    data. ``bounds`` per free parameter (lo < hi, inside the spec's bounds; a free
    parameter without an entry gets :func:`~lagesh.analysis.fit.problem.default_bounds`)."""

    model: GearModel
    params: GearParameters
    free: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    records: tuple[Record, ...] = ()
    modal: tuple[ModalPoint, ...] = ()
    starts: int = 4
    loss: str = "linear"
    seed: int = 0


@dataclass(frozen=True)
class Estimate:
    """One parameter's estimate: value, standard error and 95 % interval (original units).

    ``interval``: how ``ci95`` was obtained — "linearised" (value ± t·std_error),
    "profile" (the profile likelihood), or "bounds" (the parameter is not identifiable:
    ``ci95`` is its bound range and ``std_error`` nan).
    """

    value: float
    std_error: float
    ci95: tuple[float, float]
    interval: str


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class FitResult:
    """A fit's estimates, their uncertainty and identifiability, and the fitted curves.

    ``correlation`` (p, p) in the order of ``request.free``; ``identifiable``: name →
    (ok, reason); ``unidentified``: the combinations the data determine of parameters
    they cannot separate, written out (e.g. "C_m_alpha − 0.05·C_f_alpha");
    ``residual_rms`` and ``noise`` (σ) by record name (``"record:column"`` for a record
    of several columns) and ``"modal:frequency_hz"``, ``"modal:damping_ratio"``;
    ``fitted``: per record name, the fitted model's signals on the record's times (one
    array for a record of one column, else (columns, m) in the record's column order);
    ``x0``: the initial state used per record (estimated or given).
    """

    request: FitRequest
    parameters: dict[str, Estimate]
    correlation: Array
    identifiable: dict[str, tuple[bool, str]]
    unidentified: tuple[str, ...]
    residual_rms: dict[str, float]
    noise: dict[str, float]
    converged: bool
    message: str
    fitted: dict[str, Array]
    x0: dict[str, dict[str, float]] = field(default_factory=dict)
    cost: float = math.nan  #: ½ Σ (residual/σ)² at the solution
    evaluations: int = 0  #: model integrations (each with its sensitivities)

    def values(self) -> dict[str, float]:
        """The estimated values by name (for "use these values")."""
        return {k: e.value for k, e in self.parameters.items()}

    def document(self) -> dict[str, Any]:
        """The ``--json`` document (JSON-safe: nan written as null)."""
        req = self.request
        return {
            "model": req.model.name,
            "free": list(req.free),
            "bounds": {k: list(req.bounds[k]) for k in req.free if k in req.bounds},
            "parameters": {k: {"value": e.value, "std_error": _finite(e.std_error),
                               "ci95": [_finite(e.ci95[0]), _finite(e.ci95[1])],
                               "interval": e.interval}
                           for k, e in self.parameters.items()},
            "correlation": [[_finite(float(v)) for v in row]
                            for row in np.asarray(self.correlation, dtype=float)],
            "identifiable": {k: {"ok": ok, "reason": why}
                             for k, (ok, why) in self.identifiable.items()},
            "unidentified": list(self.unidentified),
            "residual_rms": {k: _finite(v) for k, v in self.residual_rms.items()},
            "noise": {k: _finite(v) for k, v in self.noise.items()},
            "records": [{"name": r.name, "samples": r.samples, "duration_s": r.duration,
                         "columns": list(r.columns), "at": dict(r.at),
                         "x0": {k: _finite(v) for k, v in self.x0.get(r.name, {}).items()},
                         "x0_given": r.x0 is not None}
                        for r in req.records],
            "modal_points": len(req.modal),
            "loss": req.loss,
            "starts": req.starts,
            "seed": req.seed,
            "converged": self.converged,
            "message": self.message,
        }
