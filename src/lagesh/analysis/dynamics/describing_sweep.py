"""Describing-function predictions along a sweep: the zero crossings of Re λ(a) of
:mod:`lagesh.analysis.dynamics.describing` (the method and its limits are described there),
refined; the Hopf points of the linearisation and the folds of the predicted branch."""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.describing import (
    DEFAULT_SETTINGS,
    Array,
    CArray,
    DescribingSettings,
    linear_critical,
    model_arguments,
    quasi_linear_eigen,
    solve_at,
)
from lagesh.models import GearModel, GearParameters

__all__ = [
    "DescribingResult", "DescribingSettings", "PredictedCycle", "SweepPrediction", "describing",
    "iter_describing",
]

@dataclass(frozen=True)
class PredictedCycle:
    """One limit cycle predicted by the describing function."""

    value: float  #: of the swept parameter
    amplitude: float  #: first harmonic of ψ (rad)
    frequency_hz: float
    stable: bool  #: d Re λ/da < 0
    slope: float  #: d Re λ/da (1/s per rad)

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "amplitude": self.amplitude,
                "frequency_hz": self.frequency_hz, "stable": self.stable, "slope": self.slope}


@dataclass(frozen=True)
class SweepPrediction:
    """What the describing function says at one sweep value."""

    value: float
    cycles: tuple[PredictedCycle, ...]
    linear_real: float  #: Re λ of the linearisation's critical mode (1/s)
    none_reason: str = ""  #: why no cycle is predicted ("" when some are)

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "linear_real": self.linear_real,
                "cycles": [c.as_dict() for c in self.cycles], "none_reason": self.none_reason}


@dataclass(frozen=True)
class DescribingResult:
    """Quasi-linear eigenvalues over sweep × amplitude and the predicted cycles."""

    model: GearModel
    name: str  #: swept parameter
    values: Array  #: (S,)
    amplitudes: Array  #: (A,)
    eigenvalues: CArray = field(repr=False)  #: (S, A) critical λ(a); NaN where not converged
    points: tuple[SweepPrediction, ...] = ()
    settings: DescribingSettings = DEFAULT_SETTINGS
    unconverged: int = 0  #: grid points where Newton did not converge (NaN there)
    seconds: float = 0.0
    hopf: tuple[float, ...] = ()  #: where the linear critical Re λ crosses zero
    fold_points: tuple[tuple[float, float], ...] = ()  #: (value, amplitude) of each fold

    @property
    def cycles(self) -> list[PredictedCycle]:
        return [c for p in self.points for c in p.cycles]

    def folds(self) -> list[tuple[float, float]]:
        """Folds of the predicted branch (value, amplitude): see :func:`_folds`."""
        return list(self.fold_points)

    def hopf_values(self) -> list[float]:
        """Sweep values where the linearisation's critical Re λ changes sign (refined on
        the model's state matrices to 1e-10 relative)."""
        return list(self.hopf)

    def as_dict(self) -> dict[str, Any]:
        s = self.settings
        return {
            "model": self.model.name, "parameter": self.name,
            "method": "describing function (harmonic balance, one harmonic)",
            "amplitude_range": [s.amplitude_lo, s.amplitude_hi], "amplitudes": s.amplitudes,
            "samples": s.samples, "residual_tolerance": s.residual_tolerance,
            "unconverged_points": self.unconverged, "seconds": self.seconds,
            "hopf": self.hopf_values(),
            "folds": [{"value": v, "amplitude": a} for v, a in self.folds()],
            "points": [p.as_dict() for p in self.points],
        }



# -- predicted cycles: zero crossings of Re λ(a) ----------------------------------------------
def _take(args: list[Any], idx: NDArray[np.intp], size: int) -> list[Any]:
    return [x[idx] if np.ndim(x) and x.shape[0] == size and size > 1 else x for x in args]


def _refine(model: GearModel, args: list[Any], x_eq: Array, amplitudes: Array, lam: CArray,
            vs: CArray, i: NDArray[np.intp], j: NDArray[np.intp], settings: DescribingSettings,
            k: int) -> tuple[Array, CArray]:
    """Re λ(a) = 0 in [a_j, a_j+1] at sweep index i, every crossing at once (Illinois
    regula falsi, each trial warm-started from the bracket's end): amplitude, λ there."""
    S = x_eq.shape[0]
    a0, a1 = amplitudes[j].copy(), amplitudes[j + 1].copy()
    r0, r1 = lam[i, j].real.copy(), lam[i, j + 1].real.copy()
    v_start, l_start = vs[i, j].copy(), lam[i, j].copy()
    a_c = a0 - r0 * (a1 - a0) / (r1 - r0)
    lam_c = l_start
    args_c, xe = _take(args, i, S), x_eq[i]
    side = np.zeros(i.size)
    for _ in range(40):
        a_c = a0 - r0 * (a1 - a0) / (r1 - r0)
        v_c, lam_c, ok = solve_at(model, args_c, xe, a_c, v_start, l_start, settings, k)
        r = np.where(ok, lam_c.real, np.nan)
        if not np.isfinite(r).all():
            break
        left = np.sign(r) == np.sign(r0)
        # Illinois: halve the retained end's value when the same end is kept twice
        r1 = np.where(left & (side == 1), r1 / 2, r1)
        r0 = np.where(~left & (side == -1), r0 / 2, r0)
        a0, r0 = np.where(left, a_c, a0), np.where(left, r, r0)
        a1, r1 = np.where(left, a1, a_c), np.where(left, r1, r)
        side = np.where(left, 1, -1)
        v_start, l_start = v_c, lam_c
        if np.all(abs(a1 - a0) <= settings.amplitude_tolerance * abs(a_c)) or np.all(r == 0):
            break
    return a_c, lam_c


def _hopf(model: GearModel, params: GearParameters, name: str, values: Array,
          r: Array) -> tuple[float, ...]:
    """Sign changes of the linear critical Re λ along the sweep, each refined by the
    Illinois method on the model's state matrices (all at once)."""
    i = np.flatnonzero(np.sign(r[:-1]) * np.sign(r[1:]) < 0)
    if not i.size:
        return ()
    k = model.states.index("psi") if "psi" in model.states else 0
    v0, v1, r0, r1 = values[i], values[i + 1], r[i], r[i + 1]
    side = np.zeros(i.size)
    vc = v0
    for _ in range(60):
        vc = v0 - r0 * (v1 - v0) / (r1 - r0)
        lam, _ = linear_critical(model.state_matrices(params.replace(**{name: vc}))[0], k)
        rc = lam.real
        v0, v1, r0, r1, side = _illinois(v0, v1, r0, r1, vc, rc, side)
        if np.all(abs(v1 - v0) <= 1e-10 * abs(vc)) or np.all(rc == 0):
            break
    return tuple(float(v) for v in vc)


def _illinois(v0: Array, v1: Array, r0: Array, r1: Array, vc: Array, rc: Array,
              side: Array) -> tuple[Array, Array, Array, Array, Array]:
    """One step of the Illinois method on many brackets [v0, v1] at once (residuals r0, r1)
    with the new point vc (residual rc): the bracket kept, the stale end's residual halved
    when the same side moves twice; returns (v0, v1, r0, r1, side)."""
    left = np.sign(rc) == np.sign(r0)
    r1 = np.where(left & (side == 1), r1 / 2, r1)
    r0 = np.where(~left & (side == -1), r0 / 2, r0)
    v0, r0 = np.where(left, vc, v0), np.where(left, rc, r0)
    v1, r1 = np.where(left, v1, vc), np.where(left, r1, rc)
    return v0, v1, r0, r1, np.where(left, 1, -1)


def _peak(re: Array, amplitudes: Array) -> tuple[Array, Array]:
    """The largest Re λ over the amplitudes (A,) or (F, A) of each row of ``re`` (F, A), by a
    parabola in log a through the largest sample and its neighbours; and the amplitude there."""
    row = np.where(np.isfinite(re), re, -np.inf)
    j = np.clip(np.argmax(row, axis=-1), 1, amplitudes.size - 2)
    r = np.arange(re.shape[0])
    y0, y1, y2 = row[r, j - 1], row[r, j], row[r, j + 1]
    den = y0 - 2 * y1 + y2
    with np.errstate(all="ignore"):
        t = np.where(np.isfinite(den) & (den < 0), 0.5 * (y0 - y2) / den, 0.0)
    t = np.clip(t, -1, 1)
    la = np.log(np.broadcast_to(amplitudes, re.shape))
    peak = y1 - 0.25 * (y0 - y2) * t
    at = la[r, j] + t * np.where(t > 0, la[r, j + 1] - la[r, j], la[r, j] - la[r, j - 1])
    return np.where(np.isfinite(peak), peak, np.max(row, -1)), np.exp(at)


FOLD_WINDOW = 6  #: amplitude grid points each side of the hump's peak solved at a fold trial


def _folds(model: GearModel, params: GearParameters, name: str, values: Array, grid: Array,
           lam: CArray, vs: CArray, lam0: CArray, counts: list[int],
           settings: DescribingSettings) -> tuple[tuple[float, float], ...]:
    """Where the hump of Re λ(a) (its peak over the amplitude grid) crosses zero between
    neighbouring sweep values, the linearisation stable at both and the number of predicted
    cycles different: two cycles are born or meet there (a fold of the predicted branch).
    Each is refined by the Illinois method on the peak, all at once, to 1e-7 relative in the
    parameter (at most 30 steps); a trial solves only the ``FOLD_WINDOW`` grid amplitudes each
    side of the bracket's peak, warm-started from the bracket's solution there."""
    m, _ = _peak(lam.real, grid)
    r0 = lam0.real
    osc = lam0.imag > 1e-9  # (no fold beside a point with no oscillatory mode)
    i = np.array([k for k in range(values.size - 1) if r0[k] < 0 and r0[k + 1] < 0
                  and counts[k] != counts[k + 1] and m[k] * m[k + 1] < 0
                  and osc[k] and osc[k + 1]], dtype=int)
    if not i.size:
        return ()
    k_psi = model.states.index("psi") if "psi" in model.states else 0
    # the window: around the peak of the bracket's end that has the cycles (m > 0)
    end = np.where(m[i] > 0, i, i + 1)
    jpk = np.argmax(np.where(np.isfinite(lam.real[end]), lam.real[end], -np.inf), axis=-1)
    j0 = np.clip(jpk - FOLD_WINDOW, 0, grid.size - 2 * FOLD_WINDOW - 1)
    window = j0[:, None] + np.arange(2 * FOLD_WINDOW + 1)  # (F, W)
    v_start, l_start = vs[end, j0], lam[end, j0]
    v0, v1, m0, m1 = values[i], values[i + 1], m[i], m[i + 1]
    side = np.zeros(i.size)
    vc, ac = v0, np.full(i.size, np.nan)
    for _ in range(30):
        vc = v0 - m0 * (v1 - v0) / (m1 - m0)
        p = params.replace(**{name: vc})
        x_eq = np.broadcast_to(model.equilibrium(p).x, (i.size, model.n_states))
        args = model_arguments(model, p, 1)
        re = np.full(window.shape, np.nan)
        v, lm = v_start, l_start
        for w in range(window.shape[1]):
            v, lm, ok = solve_at(model, args, x_eq, grid[window[:, w]], v, lm, settings, k_psi)
            re[:, w] = np.where(ok, lm.real, np.nan)
        mc, ac = _peak(re, grid[window])
        v0, v1, m0, m1, side = _illinois(v0, v1, m0, m1, vc, mc, side)
        if np.all(abs(v1 - v0) <= 1e-7 * abs(vc)) or np.all(mc == 0):
            break
    return tuple((float(v), float(a)) for v, a in zip(vc, ac))


def _predictions(name: str, values: Array, amplitudes: Array, lam: CArray, lam0: CArray,
                 crossings: dict[int, list[tuple[float, complex, float]]],
                 settings: DescribingSettings) -> tuple[SweepPrediction, ...]:
    out = []
    rng = f"{settings.amplitude_lo:g}–{settings.amplitude_hi:g} rad"
    for i, value in enumerate(values):
        found = sorted(crossings.get(i, []))
        cycles = tuple(PredictedCycle(float(value), float(a), float(lm.imag / (2 * np.pi)),
                                      bool(slope < 0), float(slope)) for a, lm, slope in found)
        reason = ""
        if not cycles:
            re = lam[i].real
            good = np.isfinite(re)
            if not lam0[i].imag > 1e-9:
                reason = ("none: the linearisation has no oscillatory mode (real eigenvalues "
                          "only), nothing to follow")
            elif not good.any():
                reason = "not converged at any amplitude"
            elif np.all(re[good] < 0):
                reason = f"none: every oscillation of amplitude {rng} decays"
            else:
                reason = (f"none in {rng}: oscillations grow at every amplitude there (a cycle, "
                          "if any, is larger)")
            if good.any() and not good.all() and lam0[i].imag > 1e-9:
                reason += f" ({int(np.count_nonzero(~good))} amplitudes not converged)"
        out.append(SweepPrediction(float(value), cycles, float(lam0[i].real), reason))
    return tuple(out)


def iter_describing(model: GearModel, params: GearParameters, name: str, values: Array,
                    settings: DescribingSettings = DEFAULT_SETTINGS
                    ) -> Generator[float, None, DescribingResult]:
    """The describing-function prediction along ``name`` = ``values`` (see the module doc):
    yields the fraction done, returns a :class:`DescribingResult`."""
    t0 = time.perf_counter()
    model.check_uses(name)
    values = np.asarray(values, dtype=float)
    grid = settings.grid
    p = params.replace(**{name: values})
    k = model.states.index("psi") if "psi" in model.states else 0
    inner = quasi_linear_eigen(model, p, grid, settings)
    try:
        while True:
            yield 0.9 * next(inner)
    except StopIteration as stop:
        lam, vs, lam0, x_eq, ok = stop.value
    re = lam.real
    s0, s1 = np.sign(re[:, :-1]), np.sign(re[:, 1:])
    i, j = np.nonzero((s0 * s1 < 0) & np.isfinite(s0) & np.isfinite(s1))
    crossings: dict[int, list[tuple[float, complex, float]]] = {}
    if i.size:
        args = model_arguments(model, p, 1)
        a_c, lam_c = _refine(model, args, x_eq, grid, lam, vs, i, j, settings, k)
        slope = (re[i, j + 1] - re[i, j]) / (grid[j + 1] - grid[j])
        for ii, a, lm, sl in zip(i, a_c, lam_c, slope):
            if np.isfinite(a) and np.isfinite(lm) and lam0[ii].imag > 1e-9:
                crossings.setdefault(int(ii), []).append((float(a), complex(lm), float(sl)))
    hopf = _hopf(model, params, name, values, lam0.real)
    points = _predictions(name, values, grid, lam, lam0, crossings, settings)
    folds = _folds(model, params, name, values, grid, lam, vs, lam0,
                   [len(p.cycles) for p in points], settings)
    yield 1.0
    return DescribingResult(model, name, values, grid, lam, points, settings,
                            int(np.count_nonzero(~ok)), time.perf_counter() - t0, hopf, folds)


def describing(model: GearModel, params: GearParameters, name: str, values: Array,
               settings: DescribingSettings = DEFAULT_SETTINGS) -> DescribingResult:
    """:func:`iter_describing` run to the end."""
    gen = iter_describing(model, params, name, values, settings)
    try:
        while True:
            next(gen)
    except StopIteration as stop:
        return stop.value
