"""A fit request checked and laid out: bounds, the unknowns, the runs to integrate.

The unknowns z of the optimiser are the free parameters scaled to their bounds,
u = (θ − lo)/(hi − lo) ∈ [0, 1], followed by the initial state of every
record that does not give one (n states each, in the model's units). The
starting initial state of a record is read off its data (:func:`x0_guess`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.fit.data import Record, record_params
from lagesh.analysis.fit.request import LOSSES, FitRequest
from lagesh.analysis.fit.sensitivity import Run
from lagesh.errors import LageshInputError
from lagesh.models import GearModel
from lagesh.models.spec import ParameterSpec

__all__ = ["Problem", "default_bounds", "x0_guess"]

Array = NDArray[np.float64]


def default_bounds(spec: ParameterSpec, value: float) -> tuple[float, float]:
    """A free parameter's default bounds: a factor 10 either side of ``value`` (its sign
    kept), inside the spec's bounds; for a value 0, the spec's bounds or ±1."""
    lo_s = -math.inf if spec.minimum is None else spec.minimum
    hi_s = math.inf if spec.maximum is None else spec.maximum
    if value > 0:
        lo, hi = value / 10, value * 10
    elif value < 0:
        lo, hi = value * 10, value / 10
    else:
        lo, hi = -1.0, 1.0
    pad_lo = 1e-9 * max(1.0, abs(lo_s)) if math.isfinite(lo_s) else 0.0
    pad_hi = 1e-9 * max(1.0, abs(hi_s)) if math.isfinite(hi_s) else 0.0
    return max(lo, lo_s + pad_lo), min(hi, hi_s - pad_hi)


def x0_guess(model: GearModel, record: Record, equilibrium: Array) -> Array:
    """A record's initial state read off its data: the measured states' first samples; the
    rate of a measured coordinate from a quadratic through its first samples; the others at
    the equilibrium."""
    x = np.array(equilibrium, dtype=float)
    t = record.t - record.t[0]
    for i, s in enumerate(model.states):
        if s in record.columns:
            x[i] = record.columns[s][0]
    k = min(7, t.size)
    for q, rate in model.coordinates.items():
        if q in record.columns and rate not in record.columns:
            c = np.polyfit(t[:k], record.columns[q][:k], 2)
            x[model.states.index(rate)] = c[1]
    return x


@dataclass
class Problem:
    """A checked request (see the module doc)."""

    req: FitRequest
    lo: Array
    hi: Array
    runs: tuple[Run, ...]
    x0_free: tuple[bool, ...]  #: per record: its initial state is estimated
    x0_start: Array  #: (records, n)

    @property
    def p(self) -> int:
        return len(self.req.free)

    @property
    def width(self) -> Array:
        return self.hi - self.lo

    @property
    def n_unknowns(self) -> int:
        return self.p + self.req.model.n_states * sum(self.x0_free)

    def theta(self, u: Array) -> Array:
        return self.lo + np.asarray(u) * self.width

    def u_of(self, theta: Array) -> Array:
        return (np.asarray(theta) - self.lo) / self.width

    def x0_of(self, z: Array) -> Array:
        """Every record's initial state (records, n) from the unknowns z."""
        n = self.req.model.n_states
        x0 = self.x0_start.copy()
        k = self.p
        for r, estimated in enumerate(self.x0_free):
            if estimated:
                x0[r] = z[k:k + n]
                k += n
        return x0

    @classmethod
    def of(cls, req: FitRequest) -> Problem:
        model = req.model
        if not req.free:
            raise LageshInputError("no free parameters; allowed: --free NAME[,NAME…], "
                                   f"parameters of the {model.name} model")
        if len(set(req.free)) != len(req.free):
            raise LageshInputError(f"--free {','.join(req.free)}: a name given twice")
        for name in req.free:
            if not model.uses(name):
                raise LageshInputError(
                    f"--free {name}: not a parameter of the {model.name} model; allowed: "
                    f"{', '.join(model.parameter_names)}")
        for name in req.bounds:
            if name not in req.free:
                raise LageshInputError(f"--bounds {name}: not a free parameter; allowed: "
                                       f"{', '.join(req.free)}")
        if req.loss not in LOSSES:
            raise LageshInputError(f"loss {req.loss!r}; allowed: {', '.join(LOSSES)}")
        if req.starts < 0:
            raise LageshInputError(f"starts = {req.starts}; allowed: ≥ 0")
        if not req.records and not req.modal:
            raise LageshInputError("no data; allowed: at least one record (--record) or a "
                                   "modal file (--modal)")
        params = model.bind(req.params)
        values = params.as_dict()
        lo, hi = [], []
        for name in req.free:
            spec = model.spec(name)
            b = req.bounds.get(name) or default_bounds(spec, float(values[name]))
            a, c = float(b[0]), float(b[1])
            if not (math.isfinite(a) and math.isfinite(c) and a < c):
                raise LageshInputError(f"--bounds {name}={a:g}:{c:g}; allowed: finite LO < HI")
            if not (spec.allows(a) and spec.allows(c)):
                raise LageshInputError(f"--bounds {name}={a:g}:{c:g} outside the model's "
                                       f"bounds; allowed: {spec.allowed} ({spec.unit})")
            lo.append(a)
            hi.append(c)
        names = model.parameter_names
        runs, free_x0, starts = [], [], []
        for rec in req.records:
            for name in req.free:
                if name in rec.at:
                    raise LageshInputError(f"record {rec.name}: {name} is free and also fixed "
                                           f"by its operating point (--at {name}=…); allowed: "
                                           "one or the other")
            unknown = [s for s in rec.columns if s not in model.states]
            if unknown:
                raise LageshInputError(f"record {rec.name}: column {unknown[0]!r} is not a "
                                       f"state of the {model.name} model; allowed: "
                                       f"{', '.join(model.states)}")
            rp = record_params(model, params, rec.at)
            vals = tuple(float(v) for v in rp.as_dict(names).values())
            runs.append(Run(np.asarray(rec.t, dtype=float), vals,
                            tuple(model.states.index(s) for s in rec.columns)))
            if rec.x0 is not None:
                missing = [s for s in model.states if s not in rec.x0]
                if missing:
                    raise LageshInputError(f"record {rec.name}: the given initial state lacks "
                                           f"{', '.join(missing)}; allowed: every state of "
                                           f"the {model.name} model")
                starts.append([float(rec.x0[s]) for s in model.states])
                free_x0.append(False)
            else:
                eq = np.asarray(model.equilibrium(rp).x, dtype=float).reshape(-1)
                eq = np.where(np.isfinite(eq), eq, 0.0)
                starts.append(x0_guess(model, rec, eq))
                free_x0.append(True)
        prob = cls(req, np.array(lo), np.array(hi), tuple(runs), tuple(free_x0),
                   np.array(starts, dtype=float).reshape(len(runs), model.n_states))
        data = sum(r.t.size * len(r.measured) for r in runs) + 2 * len(req.modal)
        if data <= prob.n_unknowns:
            raise LageshInputError(
                f"{data} data for {prob.n_unknowns} unknowns ({prob.p} parameters and the "
                "records' initial states); allowed: more data than unknowns")
        return prob
