"""Critical values of one swept parameter: every stability change, located exactly.

A root of det(sI − A) reaches the imaginary axis by **divergence** (a real
root through s = 0) or by a **Hopf** crossing (a complex pair ±jω: flutter,
shimmy onset); :mod:`.criteria` has the exact criteria of both.

:func:`critical_values` finds every crossing of a range (:mod:`.crossing_search`:
exactly, decade by decade, as real roots of polynomial eigenvalue problems where
A is a Laurent polynomial in the parameter; by sampling the spectral abscissa,
with its resolution stated, where it is not or where the pencils would be too
large). The sides of each crossing, the range's ends and every piece's ends and
middle are judged by the one verdict of :mod:`.spectra` (eigenvalues, each
against its own rounding error); a search whose crossings contradict those is
refused, and so is a range reaching state matrices double precision cannot
analyse (with the range that can be). :func:`describe_unstable_intervals` says
the answer in one sentence.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagesh.analysis.stability.criteria import probe_either_side
from lagesh.analysis.stability.crossing_search import (
    SAMPLES,
    Array,
    check_analysable,
    check_consistent,
    confirm_candidates,
    eigen_counts,
    exact_candidates,
    sampled_crossings,
    sampled_search_points,
    search_pieces,
    spectra_at,
)
from lagesh.analysis.sweep import check_sweep_range
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

#: Where, relative to the range, stability is probed on either side of a crossing.
PROBE = 1e-7
#: At most this many pieces (decades of |p|) per search.
MAX_PIECES = 400


@dataclass(frozen=True)
class Crossing:
    """One place where a root crosses the imaginary axis as the parameter rises."""

    value: float  #: parameter value (its unit)
    kind: str  #: "hopf" or "divergence"
    frequency_hz: float  #: ω/2π of the crossing pair (Hopf), nan for divergence
    unstable_before: int  #: roots not surely stable just below ``value`` (eigenvalues)
    unstable_after: int  #: … just above

    @property
    def changes_stability(self) -> bool:
        return (self.unstable_before == 0) != (self.unstable_after == 0)

    @property
    def direction(self) -> str:
        """"destabilising" (stable → unstable as the parameter rises), "stabilising",
        or "mode" (a further root crosses while the gear stays unstable)."""
        if not self.changes_stability:
            return "mode"
        return "destabilising" if self.unstable_before == 0 else "stabilising"

    def as_dict(self) -> dict[str, object]:
        return {
            "value": self.value,
            "kind": self.kind,
            "frequency_hz": None if math.isnan(self.frequency_hz) else self.frequency_hz,
            "direction": self.direction,
            "unstable_roots_before": self.unstable_before,
            "unstable_roots_after": self.unstable_after,
        }


@dataclass(frozen=True)
class CriticalValues:
    """Every stability change of ``model`` as parameter ``name`` runs from ``lo`` to ``hi``."""

    model: GearModel
    name: str
    lo: float
    hi: float
    fixed: dict[str, float]  #: every other parameter's value
    crossings: tuple[Crossing, ...]  #: stability changes, ascending
    mode_crossings: tuple[Crossing, ...]  #: further crossings inside unstable stretches
    tangencies: tuple[float, ...]  #: values where a criterion touches zero without a change
    stable_at_lo: bool
    stable_at_hi: bool
    unstable_intervals: tuple[tuple[float, float], ...]  #: [lo, hi] stretches that shimmy
    #: "exact": every crossing from a polynomial eigenvalue problem (:mod:`.pencil`);
    #: "sampled": the criteria sampled, stretches shorter than ``resolution`` may be missed.
    method: str = "exact"
    resolution: float = 0.0  #: largest sample spacing of a sampled search (parameter's unit)
    pieces: int = 1  #: pieces (decades of |p|) the range was searched in
    note: str = ""  #: why a search is sampled rather than exact
    #: per unstable interval: "shimmies" (a complex pair in the right half-plane in its
    #: middle) or "diverges" (only real roots there); empty: judged from the crossings
    interval_kinds: tuple[str, ...] = ()

    @property
    def unit(self) -> str:
        return self.model.spec(self.name).unit

    @property
    def always_stable(self) -> bool:
        return not self.unstable_intervals

    def as_dict(self) -> dict[str, object]:
        return {
            "model": self.model.name,
            "sweep": {"name": self.name, "min": self.lo, "max": self.hi, "unit": self.unit},
            "crossings": [c.as_dict() for c in self.crossings],
            "other_crossings": [c.as_dict() for c in self.mode_crossings],
            "tangencies": list(self.tangencies),
            "stable_at_min": self.stable_at_lo,
            "stable_at_max": self.stable_at_hi,
            "unstable_intervals": [list(iv) for iv in self.unstable_intervals],
            "search": {"method": self.method,
                       "resolution": self.resolution if self.method == "sampled" else None,
                       "pieces": self.pieces, "decided_by": "eigenvalues",
                       "why_sampled": self.note or None},
            "fixed": self.fixed,
        }



def critical_values(model: GearModel, params: GearParameters, name: str, lo: float, hi: float,
                    *, samples: int = SAMPLES) -> CriticalValues:
    """Every stability change of ``model`` as parameter ``name`` runs over [lo, hi].

    ``params`` are the other parameters (scalars; ``name``'s own value is ignored),
    ``lo`` and ``hi`` the range in the parameter's unit (e.g. V in m/s), ``samples``
    the fewest samples of a sampled search.

    Returns
    -------
    CriticalValues
        The range is cut into pieces no wider than a decade of |p| (:func:`search_pieces`).
        Where A is a Laurent polynomial in the parameter on every piece, the crossings
        are the real roots of polynomial eigenvalue problems on the piece's scaled
        variable (:mod:`.pencil`), each confirmed and refined on the eigenvalues (the
        crossing root's real part changes sign), located to ~1e-13 of its piece's scale
        (method "exact"). Otherwise (or where that would be too costly: many states)
        the spectral abscissa is sampled with a stated resolution (method "sampled").
        Either side of every crossing and at both ends the verdict is that of the
        eigenvalues, each against its own rounding error (:func:`.spectra.eigen_bounds`).
        A range whose state matrices double precision cannot analyse is refused.
    """
    check_sweep_range(name, lo, hi, model)
    params = model.bind(params)
    if params.shape != ():
        raise LageshInputError("the fixed parameters of a sweep must be scalars")
    if samples < 3:
        raise LageshInputError(f"samples = {samples}; allowed: at least 3")
    span = hi - lo
    s = model.spec(name)

    def at(values: Array) -> GearParameters:
        return params.replace(**{name: np.clip(values, lo, hi)})

    def matrices(v: Array) -> Array:
        return model.state_matrices(at(v))[0]

    pieces = search_pieces(lo, hi, s.default)
    if len(pieces) > MAX_PIECES:
        raise LageshInputError(
            f"range {name} = {lo:g}…{hi:g} {s.unit} spans {len(pieces)} decades of {name}; "
            f"allowed: at most {MAX_PIECES} (e.g. {name} = {lo:g}…{pieces[MAX_PIECES - 1][1]:.3g} "
            f"{s.unit}): narrow the range")
    checked, checked_counts = check_analysable(matrices, name, lo, hi, pieces, s.unit)
    cands, why = exact_candidates(matrices, pieces, model.n_states)
    if cands is not None:
        method, resolution, note = "exact", 0.0, ""
        found, tangencies = confirm_candidates(model, at, lo, hi, cands)
    else:
        method, note = "sampled", why
        t = sampled_search_points(name, lo, hi, model, samples)
        resolution = float(np.max(np.diff(t)))
        found, tangencies = sampled_crossings(model, at, t, lo, hi)
    values = np.array([v for v, *_ in found])
    # Probe stability on either side, closer than any neighbouring crossing.
    gaps = np.diff(np.concatenate([[lo - span], values, [hi + span]]))
    limit = 0.25 * np.minimum(gaps[:-1], gaps[1:])
    if values.size:
        delta = np.array([PROBE * max(sc, abs(v)) for v, _k, sc, _l in found])
        before, after = probe_either_side(model, lambda v, _i: at(v), values, delta, limit,
                                          counts=eigen_counts)
    else:
        before = after = np.zeros(0, np.int16)
    crossings: list[Crossing] = []
    others: list[Crossing] = []
    for k, (v, kind, _sc, lam) in enumerate(found):
        if before[k] == after[k]:
            tangencies.append(v)  # touched the axis and went back: no change at all
            continue
        freq = abs(lam.imag) / (2 * np.pi) if kind == "hopf" else math.nan
        c = Crossing(v, kind, freq, int(before[k]), int(after[k]))
        (crossings if c.changes_stability else others).append(c)
    stable_lo, stable_hi = _stable_ends(model, at, lo, hi)
    intervals = _intervals(crossings, stable_lo, lo, hi)
    check_consistent(name, s.unit, checked, checked_counts, intervals, values, delta_used=
                      limit if values.size else np.zeros(0))
    fixed = fixed_values(model, params, (name,))
    return CriticalValues(
        model, name, float(lo), float(hi), fixed, tuple(crossings), tuple(others),
        tuple(sorted(tangencies)), stable_lo, stable_hi, tuple(intervals), method, resolution,
        len(pieces), note, _interval_kinds(model, at, intervals),
    )


def _stable_ends(model: GearModel, at: Any, lo: float, hi: float) -> tuple[bool, bool]:
    """The eigenvalues' verdicts at both ends (stable: no root in the right half-plane)."""
    ends = eigen_counts(model, at(np.array([lo, hi])))[0]
    return bool(ends[0] == 0), bool(ends[1] == 0)


def _intervals(crossings: Sequence[Crossing], stable_lo: bool, lo: float,
               hi: float) -> list[tuple[float, float]]:
    """The unstable stretches of [lo, hi] from its stability changes and the verdict at lo."""
    intervals: list[tuple[float, float]] = []
    start = None if stable_lo else lo
    for c in crossings:
        if c.direction == "destabilising" and start is None:
            start = c.value
        elif c.direction == "stabilising" and start is not None:
            intervals.append((start, c.value))
            start = None
    if start is not None:
        intervals.append((start, hi))
    return intervals


def _interval_kinds(model: GearModel, at: Any,
                    intervals: Sequence[tuple[float, float]]) -> tuple[str, ...]:
    """Per unstable stretch: "shimmies" (a complex pair in the right half-plane in its
    middle) or "diverges" (only real roots there)."""
    kinds: list[str] = []
    if intervals:
        w = spectra_at(model, at, np.array([0.5 * (a + b) for a, b in intervals]))
        for wi in w:
            rhp = wi[wi.real > 0]
            kinds.append("shimmies" if np.any(np.abs(rhp.imag) > 1e-9 * np.abs(rhp))
                         else "diverges")
    return tuple(kinds)


def within(result: CriticalValues, params: GearParameters, lo: float,
           hi: float) -> CriticalValues | None:
    """The stability changes of ``result`` in [lo, hi] ⊆ its range, as :func:`critical_values`
    over [lo, hi] would give them (the same crossings — located on the wider range's pieces,
    so within their tolerance ~1e-13 of their scale —, the verdicts at lo and hi from the
    eigenvalues there, the unstable stretches and their kinds judged as there); None where that
    would not be the same search: a sampled one (its resolution is the wider range's) or a
    range not inside ``result``'s."""
    if result.method != "exact" or not result.lo <= lo < hi <= result.hi:
        return None
    model, name = result.model, result.name
    params = model.bind(params)

    def at(values: Array) -> GearParameters:
        return params.replace(**{name: np.clip(values, lo, hi)})

    def inside(v: float) -> bool:
        return lo <= v <= hi

    crossings = tuple(c for c in result.crossings if inside(c.value))
    stable_lo, stable_hi = _stable_ends(model, at, lo, hi)
    intervals = _intervals(crossings, stable_lo, lo, hi)
    return CriticalValues(
        model, name, float(lo), float(hi), dict(result.fixed), crossings,
        tuple(c for c in result.mode_crossings if inside(c.value)),
        tuple(v for v in result.tangencies if inside(v)), stable_lo, stable_hi,
        tuple(intervals), result.method, result.resolution, result.pieces, result.note,
        _interval_kinds(model, at, intervals))


def _fmt(x: float) -> str:
    """Four significant digits, without an exponent for everyday magnitudes."""
    if x == 0 or not 1e-4 <= abs(x) < 1e7:
        return f"{x:.4g}"
    return f"{x:.{max(0, 3 - math.floor(math.log10(abs(x))))}f}"


def describe_unstable_intervals(result: CriticalValues) -> str:
    """One sentence an engineer reads at a glance, e.g.

    "Shimmies between V = 87.67 and 120.7 m/s (55.1–56.4 Hz); stable elsewhere in 1–200 m/s."

    Each unstable stretch is called "shimmies" when a Hopf crossing bounds
    it and "diverges" when only divergence crossings do.
    """
    n, u = result.name, result.unit
    if not result.unstable_intervals:
        return f"Stable for all {n} from {result.lo:g} to {result.hi:g} {u}."
    parts = []
    for k, (lo, hi) in enumerate(result.unstable_intervals):
        ends = [c for c in result.crossings if c.value in (lo, hi)]
        hopf = [c.frequency_hz for c in ends if c.kind == "hopf"]
        verb = "shimmies" if hopf or not ends else "diverges"
        if not ends and k < len(result.interval_kinds):
            verb = result.interval_kinds[k]
        if lo == result.lo and hi == result.hi:
            where = f"for all {n} from {lo:g} to {hi:g} {u}"
        elif lo == result.lo:
            where = f"up to {n} = {_fmt(hi)} {u}"
        elif hi == result.hi:
            where = f"from {n} = {_fmt(lo)} {u} upwards"
        else:
            where = f"between {n} = {_fmt(lo)} and {_fmt(hi)} {u}"
        if hopf:
            f0, f1 = min(hopf), max(hopf)
            where += f" ({f0:.1f} Hz)" if f1 - f0 < 0.05 else f" ({f0:.1f}–{f1:.1f} Hz)"
        parts.append(f"{verb} {where}")
    text = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
    if result.unstable_intervals == ((result.lo, result.hi),):
        return text[0].upper() + text[1:] + "."
    return text[0].upper() + text[1:] + f"; stable elsewhere in {result.lo:g}–{result.hi:g} {u}."
