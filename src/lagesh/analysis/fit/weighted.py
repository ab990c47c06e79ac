"""The weighted least-squares problem of a fit: residuals and Jacobian in the unknowns.

:class:`Model` evaluates a :class:`~lagesh.analysis.fit.problem.Problem` at a point z
(the free parameters scaled to their bounds, then the estimated initial states): one
integration of every record with its sensitivities (cached for the point, so
re-weighting reuses it), the modal residuals, each divided by its noise σ, and the σ
re-estimated from the residuals. The integration tolerances of the fit's loose phase
(:func:`loose_settings`) and the noise of a signal estimated from its samples alone
(:func:`data_noise`) are here too; :mod:`~lagesh.analysis.fit.solver` drives it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.fit.modal import modal_residuals
from lagesh.analysis.fit.problem import Problem
from lagesh.analysis.fit.sensitivity import Sensitivities, SensitivityParts
from lagesh.analysis.integration import TIME_HISTORY, IntegrationSettings
from lagesh.errors import IntegrationError

Array = NDArray[np.float64]

#: σ never below this fraction of a signal's rms (noise-free data: the integration error).
NOISE_FLOOR = 1e-7
#: The first (loose) phase of the tolerance continuation: DOP853's relative tolerance and
#: the absolute one as a fraction of the smallest noise estimated from the data.
LOOSE_RTOL = 1e-7
LOOSE_ATOL_NOISE = 1e-3


def data_noise(d: Array) -> float:
    """The noise of one signal estimated from its samples alone: the rms of its 6th
    differences / √C(12, 6) (free of any smooth signal at these sample rates)."""
    if d.size < 20:
        return 0.0
    diff = np.diff(d, 6)
    return math.sqrt(float(np.mean(diff ** 2)) / 924.0)  # C(12, 6) = 924


def loose_settings(data: list[Array]) -> IntegrationSettings:
    """The loose phase's tolerances (see the module doc) for the records' signals ``data``
    (each (k, m))."""
    noise = [data_noise(row) for d in data for row in d]
    smallest = min((v for v in noise if v > 0), default=0.0)
    atol = max(LOOSE_ATOL_NOISE * smallest, TIME_HISTORY.atol)
    return IntegrationSettings(rtol=LOOSE_RTOL, atol=atol, max_step=math.inf)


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
        self._cache: tuple[bytes, Any, bool] | None = None
        self.evaluations = 0

    def use(self, settings: IntegrationSettings) -> None:
        """Integrate under ``settings`` from now on (the cached point forgotten)."""
        if settings != self.sens.settings:
            self.sens = Sensitivities(self.parts, self.prob.runs, settings)
            self._cache = None

    def raw(self, z: Array, sensitivities: bool = True) -> tuple[Any, ...]:
        """The unweighted model at z: per record the signals (k, m) and sensitivities
        (k, m, n + p) or None, and the modal residuals with their derivatives; cached for
        the last point (re-weighting needs no integration)."""
        key = np.asarray(z, dtype=float).tobytes()
        c = self._cache
        if c is not None and c[0] == key and (c[2] or not sensitivities):
            return c[1]
        prob = self.prob
        theta = prob.theta(z[:prob.p])
        out = self.sens.evaluate(theta, prob.x0_of(z), sensitivities) if prob.runs else []
        if prob.runs:
            self.evaluations += 1
        modal = None
        if prob.req.modal:
            modal = modal_residuals(prob.req.model, self.parts, self.base, theta,
                                    prob.req.modal)
        value = (out, modal)
        self._cache = (key, value, sensitivities)
        return value

    def cost(self, z: Array) -> float:
        """Σ (residual/σ)² at z (an integration without sensitivities unless cached)."""
        try:
            out, modal = self.raw(z, sensitivities=False)
        except IntegrationError:
            return math.inf
        c = sum(float(np.sum(((y - self.data[r]) / self.sigma[r][:, None]) ** 2))
                for r, (y, _) in enumerate(out))
        if modal is not None:
            c += float(np.sum((modal[0] / self.modal_sigma[0]) ** 2)
                       + np.sum((modal[1] / self.modal_sigma[1]) ** 2))
        return c if math.isfinite(c) else math.inf

    def evaluate(self, z: Array) -> tuple[Array, Array, list[Array], tuple[Array, Array]]:
        """Weighted residuals (N,), Jacobian (N, P), the raw model signals per record and
        the raw modal residuals."""
        prob = self.prob
        p, n = prob.p, prob.req.model.n_states
        out, modal = self.raw(z)
        res, jac, ys = [], [], []
        P = prob.n_unknowns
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
        if modal is not None:
            rf, rz, df, dz = modal
            raw = (rf, rz)
            for rr, dd, sg in ((rf, df, self.modal_sigma[0]), (rz, dz, self.modal_sigma[1])):
                res.append(rr / sg)
                Jm = np.zeros((rr.size, P))
                Jm[:, :p] = dd * prob.width / sg
                jac.append(Jm)
        return np.concatenate(res), np.vstack(jac), ys, raw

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
        return change
