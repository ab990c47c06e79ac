"""Critical values of one swept parameter: every stability change, located exactly.

A root of det(sI − A) can reach the imaginary axis in two ways, each with
an exact polynomial criterion (A's characteristic polynomial is monic):

* **divergence** — a real root passes through s = 0: the constant
  coefficient c_n changes sign;
* **Hopf** (flutter, shimmy onset) — a complex pair ±jω crosses the axis:
  the Hurwitz determinant Δ_{n−1} changes sign with ω² > 0. At such a point
  the Routh array's s¹ row vanishes and its s² row α·s² + c_n gives
  ω² = c_n·Δ_{n−3}/Δ_{n−2}.

(Δ_{n−1} also vanishes where two real roots sit at ±r, ω² < 0: that is no
crossing and is ignored.)

:func:`critical_values` samples both criteria densely over the range,
brackets every sign change (and every dip of a criterion towards zero, so a
close pair of crossings or a tangency is not missed), refines all brackets
at once with a vectorised Illinois/bisection iteration (:func:`refine_brackets`,
shared with :mod:`lagesh.analysis.stability.boundary`), and then checks with Routh–
Hurwitz on either side that each crossing really changes stability.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.axes import check_sweep_range
from lagesh.analysis.stability.pencil import crossing_candidates, fit_laurent
from lagesh.analysis.stability.routh import routh_hurwitz
from lagesh.errors import LageshInputError
from lagesh.models import (
    GearParameters,
    characteristic_coefficients,
    fixed_values,
    get_model,
    spec,
    state_matrices,
)

Array = NDArray[np.float64]
KINDS = ("hopf", "divergence")
#: Bracket width at which refinement stops, relative to the swept range.
XTOL = 1e-13
#: Samples of each criterion over the range (uniform; plus a geometric set
#: near the low end of wide positive ranges such as V = 1…200 m/s).
SAMPLES = 4001
#: Where, relative to the range, stability is probed on either side of a crossing.
PROBE = 1e-7
#: How many times a probe moves out (×10) while Routh–Hurwitz cannot tell the side.
PROBE_STEPS = 5
#: Half-width of the bracket around an exact-method candidate (relative to its size).
CANDIDATE_BRACKET = 1e-7
#: A sampled search resolves stretches of this fraction of the parameter's scale ...
SAMPLED_RESOLUTION = 1e-3
#: ... with at most this many samples per criterion.
MAX_SAMPLES = 200_001


# --- the exact criteria -----------------------------------------------------


def _scaled(coeffs: Array) -> tuple[Array, Array]:
    """Monic coefficients with s rescaled by ω₀ (as :func:`routh.normalise`), and ω₀."""
    c = coeffs / coeffs[..., :1]
    n = c.shape[-1] - 1
    k = np.arange(1, n + 1)
    w0 = np.max(np.abs(c[..., 1:]) ** (1.0 / k), axis=-1)
    w0 = np.where(w0 > 0, w0, 1.0)
    return c / w0[..., None] ** np.arange(n + 1), w0


def _hurwitz_minor(a: Array, k: int) -> Array:
    """Δ_k of monic coefficients ``a`` (…, n+1): closed forms up to 5th order."""
    n = a.shape[-1] - 1
    if k <= 0:
        return np.ones(a.shape[:-1])
    if n <= 5:
        c = [a[..., i] if i <= n else np.zeros(a.shape[:-1]) for i in range(6)]
        d2 = c[1] * c[2] - c[3]
        if k == 1:
            return c[1]
        if k == 2:
            return d2
        if k == 3:
            return c[3] * d2 - c[1] * (c[1] * c[4] - c[5])
        if k == 4:
            return d2 * (c[3] * c[4] - c[2] * c[5]) - (c[1] * c[4] - c[5]) ** 2
    H = np.zeros(a.shape[:-1] + (k, k))
    for i in range(k):
        for j in range(k):
            idx = 2 * j - i + 1
            if 0 <= idx <= n:
                H[..., i, j] = a[..., idx]
    return np.linalg.det(H)


@dataclass(frozen=True)
class Criteria:
    """The exact crossing criteria at an array of operating points.

    ``divergence`` and ``hopf`` are c_n and Δ_{n−1} of the polynomial after
    the scaling s → ω₀·s (same signs and zeros as unscaled, but O(1)).
    """

    divergence: Array  #: c_n (scaled): changes sign where a real root crosses 0
    hopf: Array  #: Δ_{n−1} (scaled): changes sign where a complex pair crosses the axis
    omega2: Array  #: ω² (rad²/s²) of the pair on the axis where hopf = 0 (< 0: no crossing)

    def of(self, kind: str) -> Array:
        return self.divergence if kind == "divergence" else self.hopf

    @property
    def frequency_hz(self) -> Array:
        """ω/2π (Hz) where ω² > 0, else nan (meaningful where hopf = 0)."""
        with np.errstate(invalid="ignore"):
            return np.where(self.omega2 > 0, np.sqrt(np.abs(self.omega2)) / (2 * np.pi), np.nan)


def crossing_criteria(model: str, params: GearParameters) -> Criteria:
    """Divergence and Hopf criteria of ``model`` at every point held in ``params``."""
    a, w0 = _scaled(characteristic_coefficients(model, params))
    n = a.shape[-1] - 1
    d_n1 = _hurwitz_minor(a, n - 1)
    d_n2 = _hurwitz_minor(a, n - 2)
    d_n3 = _hurwitz_minor(a, n - 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        omega2 = a[..., n] * d_n3 / d_n2 * w0**2
    return Criteria(a[..., n], d_n1, np.where(np.isfinite(omega2), omega2, -1.0))


def unstable_count(model: str, params: GearParameters) -> NDArray[np.int16]:
    """Routh–Hurwitz count of roots in the closed right half-plane (marginal ones count)."""
    return _counts(model, params)[0]


def _counts(model: str, params: GearParameters) -> tuple[NDArray[np.int16], NDArray[np.bool_]]:
    """(closed-RHP root count, whether a root was too close to the axis to tell)."""
    with np.errstate(all="ignore"):
        r = routh_hurwitz(characteristic_coefficients(model, params))
    marginal = r.zero_row | r.zero_pivot
    return (r.rhp_roots + marginal).astype(np.int16), marginal


def probe_either_side(model: str, at: Callable[[Array, NDArray[np.intp]], GearParameters],
                      values: Array, delta: Array,
                      limit: Array) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
    """Unstable-root counts just below and just above each of ``values``.

    The probes start ``delta`` away and move out (×10 at a time, up to
    ``limit``, a fraction of the distance to the next crossing) while a root is
    still too close to the axis for Routh–Hurwitz to tell its side: next to a
    crossing of a model with a nearly undamped mode (dst7's fore-aft mode,
    ζ ≈ 2·10⁻⁴) the Routh array's entries are tiny for a while.
    """
    d = np.minimum(np.asarray(delta, dtype=float), limit)
    every = np.arange(values.size)
    before, mb = _counts(model, at(values - d, every))
    after, ma = _counts(model, at(values + d, every))
    for _ in range(PROBE_STEPS):
        unsure = (mb | ma) & (d < limit)
        if not np.any(unsure):
            break
        d = np.where(unsure, np.minimum(10 * d, limit), d)
        idx = np.flatnonzero(unsure)
        b, mb_i = _counts(model, at(values[idx] - d[idx], idx))
        a, ma_i = _counts(model, at(values[idx] + d[idx], idx))
        before[idx], after[idx], mb[idx], ma[idx] = b, a, mb_i, ma_i
    return before, after


# --- vectorised bracketed root refinement ----------------------------------


def refine_brackets(
    func: Callable[[Array, NDArray[np.intp]], Array],
    a: Array,
    b: Array,
    fa: Array,
    fb: Array,
    xtol: Array | float,
    maxiter: int = 200,
) -> Array:
    """Roots of many scalar functions at once, each bracketed by a sign change.

    Illinois (modified regula falsi) steps, with a bisection step whenever
    the previous step failed to halve the bracket, so the bracket shrinks
    at least by half every two evaluations and usually much faster.

    Parameters
    ----------
    func
        ``func(x, index)`` evaluates function number ``index[i]`` at
        ``x[i]`` for all i at once.
    a, b
        Bracket ends, shape (m,); ``fa``, ``fb`` the function values there,
        with ``fa·fb ≤ 0``.
    xtol
        Stop when ``|b − a| ≤ xtol`` (scalar or per bracket).

    Returns
    -------
    The roots, shape (m,): the bracket end with the smaller |f| once the
    bracket is below ``xtol`` (or an exact zero).
    """
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    fa, fb = np.array(fa, dtype=float), np.array(fb, dtype=float)
    tol = np.broadcast_to(np.asarray(xtol, dtype=float), a.shape).copy()
    done = (np.abs(b - a) <= tol) | (fa == 0) | (fb == 0)
    bisect = np.zeros(a.shape, dtype=bool)
    width = np.abs(b - a)
    for _ in range(maxiter):
        idx = np.nonzero(~done)[0]
        if idx.size == 0:
            break
        A, B, FA, FB = a[idx], b[idx], fa[idx], fb[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = B - FB * (B - A) / (FB - FA)
        lo, hi = np.minimum(A, B), np.maximum(A, B)
        use_mid = bisect[idx] | ~np.isfinite(x) | (x <= lo) | (x >= hi)
        x = np.where(use_mid, 0.5 * (A + B), x)
        fx = np.asarray(func(x, idx), dtype=float)
        flip = np.sign(fx) != np.sign(FB)  # root between B and x: B becomes the far end
        # Illinois: when the far end is kept, halve its value so it moves next time.
        newA = np.where(flip, B, A)
        newFA = np.where(flip, FB, np.where(use_mid, FA, 0.5 * FA))
        a[idx], fa[idx], b[idx], fb[idx] = newA, newFA, x, fx
        new_width = np.abs(x - newA)
        bisect[idx] = new_width > 0.5 * width[idx]
        width[idx] = new_width
        done[idx] = (new_width <= tol[idx]) | (fx == 0)
    return np.where(np.abs(fb) <= np.abs(fa), b, a)


# --- one swept parameter -----------------------------------------------------


@dataclass(frozen=True)
class Crossing:
    """One place where a root crosses the imaginary axis as the parameter rises."""

    value: float  #: parameter value (its unit)
    kind: str  #: "hopf" or "divergence"
    frequency_hz: float  #: ω/2π of the crossing pair (Hopf), nan for divergence
    unstable_before: int  #: closed-RHP roots just below ``value`` (Routh–Hurwitz)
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

    model: str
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

    @property
    def unit(self) -> str:
        return spec(self.name, self.model).unit

    @property
    def always_stable(self) -> bool:
        return not self.unstable_intervals

    def as_dict(self) -> dict[str, object]:
        return {
            "model": self.model,
            "sweep": {"name": self.name, "min": self.lo, "max": self.hi, "unit": self.unit},
            "crossings": [c.as_dict() for c in self.crossings],
            "other_crossings": [c.as_dict() for c in self.mode_crossings],
            "tangencies": list(self.tangencies),
            "stable_at_min": self.stable_at_lo,
            "stable_at_max": self.stable_at_hi,
            "unstable_intervals": [list(iv) for iv in self.unstable_intervals],
            "search": {"method": self.method,
                       "resolution": self.resolution if self.method == "sampled" else None},
            "fixed": self.fixed,
        }


def sample_points(lo: float, hi: float, n: int = SAMPLES) -> Array:
    """Uniform samples, plus geometric ones near ``lo`` for wide positive ranges."""
    t = np.linspace(lo, hi, n)
    if lo > 0 and hi / lo > 20:
        t = np.union1d(t, np.geomspace(lo, hi, n // 4))
    return t


def _dips(f: Array) -> NDArray[np.intp]:
    """Interior samples where |f| has a strict local minimum without a sign change."""
    s = np.sign(f)
    af = np.abs(f)
    i = np.arange(1, f.size - 1)
    same = (s[i - 1] == s[i]) & (s[i] == s[i + 1]) & (s[i] != 0)
    return i[same & (af[i] < af[i - 1]) & (af[i] < af[i + 1])]


def _golden_min(
    g: Callable[[Array], Array], a: Array, b: Array, iters: int = 60
) -> tuple[Array, Array]:
    """Vectorised golden-section minimisation of g on each [a, b]."""
    r = (math.sqrt(5) - 1) / 2
    c, d = b - r * (b - a), a + r * (b - a)
    gc, gd = g(c), g(d)
    for _ in range(iters):
        left = gc < gd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        c_new = np.where(left, b - r * (b - a), d)
        d_new = np.where(left, c, a + r * (b - a))
        g_new = g(np.where(left, c_new, d_new))
        gc, gd = np.where(left, g_new, gd), np.where(left, gc, g_new)
        c, d = c_new, d_new
    x = np.where(gc < gd, c, d)
    return x, np.minimum(gc, gd)


def axis_roots(
    evaluate: Callable[[Array], Array], t: Array, xtol: float
) -> tuple[Array, Array]:
    """Every sign change of a sampled scalar function, refined; plus tangency candidates.

    ``evaluate(t)`` is vectorised. Dips of |f| towards zero between samples
    are minimised; a dip that crosses zero yields two roots, one that only
    touches zero (to 1e-12) is returned as a tangency.
    """
    f = evaluate(t)
    s = np.where(f >= 0, 1.0, -1.0)
    i = np.nonzero(s[:-1] != s[1:])[0]
    lo, hi, flo, fhi = t[i], t[i + 1], f[i], f[i + 1]
    tangent = np.empty(0)
    d = _dips(f)
    if d.size:
        sign = s[d]
        x, gmin = _golden_min(lambda u: sign * evaluate(u), t[d - 1], t[d + 1])
        cross = gmin < 0
        touch = ~cross & (gmin <= 1e-12)
        tangent = x[touch]
        fx = evaluate(x[cross])
        lo = np.concatenate([lo, t[d - 1][cross], x[cross]])
        hi = np.concatenate([hi, x[cross], t[d + 1][cross]])
        flo = np.concatenate([flo, f[d - 1][cross], fx])
        fhi = np.concatenate([fhi, fx, f[d + 1][cross]])
    roots = refine_brackets(lambda x, _idx: evaluate(x), lo, hi, flo, fhi, xtol)
    return np.sort(roots), tangent


def refine_candidates(evaluate: Callable[[Array], Array], candidates: Array, lo: float,
                      hi: float) -> tuple[Array, Array]:
    """Exact-method candidates refined on their criterion: (roots, tangencies).

    A candidate whose criterion changes sign within a hair's breadth is a
    crossing and is refined to :data:`XTOL`; one where it does not (a double
    root: the axis is touched) is returned as a tangency.
    """
    if candidates.size == 0:
        return np.zeros(0), np.zeros(0)
    span = hi - lo
    half = np.maximum(CANDIDATE_BRACKET * np.maximum(np.abs(candidates), span), 1e-300)
    a = np.clip(candidates - half, lo, hi)
    b = np.clip(candidates + half, lo, hi)
    fa, fb = evaluate(a), evaluate(b)
    change = np.sign(fa) != np.sign(fb)
    roots = refine_brackets(lambda x, _i: evaluate(x), a[change], b[change], fa[change],
                            fb[change], XTOL * span) if np.any(change) else np.zeros(0)
    return np.unique(roots), candidates[~change]


def sampled_search_points(name: str, lo: float, hi: float, samples: int = SAMPLES,
                          model: str = "2dof") -> Array:
    """Samples for a criterion that is not polynomial in ``name``, fine enough to be trusted.

    The spacing must resolve stretches of :data:`SAMPLED_RESOLUTION` × the
    parameter's scale (its default value, or the range's own size for a
    default of 0); more samples are taken as needed, up to
    :data:`MAX_SAMPLES`. A range that would need more is refused, naming the
    widest range that can be searched — never searched coarsely.
    """
    s = spec(name, model)
    scale = abs(s.default) if s.default else max(abs(lo), abs(hi))
    step = SAMPLED_RESOLUTION * scale
    need = math.ceil((hi - lo) / step) + 1 if step > 0 else samples
    if need > MAX_SAMPLES:
        widest = step * (MAX_SAMPLES - 1)
        raise LageshInputError(
            f"range {name} = {lo:g}…{hi:g} {s.unit} is too wide to search: this model's stability "
            f"criteria are not polynomial in {name}, so they are sampled, and resolving "
            f"{step:.3g} {s.unit} needs at most {widest:.4g} {s.unit} per search; split the range")
    return sample_points(lo, hi, max(samples, need))


def critical_values(
    model: str,
    params: GearParameters,
    name: str,
    lo: float,
    hi: float,
    *,
    samples: int = SAMPLES,
) -> CriticalValues:
    """Every stability change of ``model`` as parameter ``name`` runs over [lo, hi].

    Parameters
    ----------
    model
        "1dof" or "2dof".
    params
        The other parameters (scalars); ``name``'s own value is ignored.
    name, lo, hi
        The swept parameter and its range (in its unit, e.g. V in m/s).
    samples
        Criterion samples over the range used to bracket crossings.

    Returns
    -------
    CriticalValues
        Crossings located to ~1e-13 of the range on the exact criterion
        (c_n = 0 or Δ_{n−1} = 0), each checked by Routh–Hurwitz just below
        and above, with the Hopf frequency in Hz, and the unstable intervals.
    """
    m = get_model(model)
    model = m.name
    check_sweep_range(name, lo, hi, m)
    params = m.bind(params)
    if params.shape != ():
        raise LageshInputError("the fixed parameters of a sweep must be scalars")
    if samples < 3:
        raise LageshInputError(f"samples = {samples}; allowed: at least 3")
    span = hi - lo

    def at(values: Array) -> GearParameters:
        return params.replace(**{name: np.clip(values, lo, hi)})

    def criterion(kind: str) -> Callable[[Array], Array]:
        return lambda v: crossing_criteria(model, at(v)).of(kind)

    with np.errstate(all="ignore"):
        laurent = fit_laurent(lambda v: state_matrices(model, at(v))[0], lo, hi)
    if laurent is not None and bool(laurent.fits):
        method, resolution = "exact", 0.0
        candidates = crossing_candidates(laurent, lo, hi)[0]
        found, tangencies = [], []
        for kind in KINDS:
            roots, touch = refine_candidates(criterion(kind), candidates[kind], lo, hi)
            found.extend((float(r), kind) for r in roots)
            tangencies.extend(float(x) for x in touch)
    else:
        method = "sampled"
        t = sampled_search_points(name, lo, hi, samples, model)
        resolution = float(np.max(np.diff(t)))
        found, tangencies = [], []
        for kind in KINDS:
            roots, touch = axis_roots(criterion(kind), t, XTOL * span)
            found.extend((float(r), kind) for r in roots)
            tangencies.extend(float(x) for x in touch)
    hopf_found = np.array([v for v, k in found if k == "hopf"])
    if hopf_found.size:  # Δ_{n−1} also vanishes at real pairs ±r: no crossing there
        real_pair = set(hopf_found[crossing_criteria(model, at(hopf_found)).omega2 <= 0])
        found = [(v, k) for v, k in found if not (k == "hopf" and v in real_pair)]
    touch_hopf = [x for x in tangencies]
    if touch_hopf:
        keep = crossing_criteria(model, at(np.array(touch_hopf))).omega2 > 0
        tangencies = [x for x, ok in zip(touch_hopf, keep) if ok]
    found.sort()
    values = np.array([v for v, _ in found])
    # Probe stability on either side, closer than any neighbouring crossing.
    gaps = np.diff(np.concatenate([[lo - span], values, [hi + span]]))
    limit = 0.25 * np.minimum(gaps[:-1], gaps[1:])
    if values.size:
        before, after = probe_either_side(model, lambda v, _i: at(v), values,
                                          np.full(values.size, PROBE * max(span, abs(lo), abs(hi))),
                                          limit)
    else:
        before = after = np.zeros(0, np.int16)
    freq = crossing_criteria(model, at(values)).frequency_hz if values.size else np.zeros(0)
    crossings: list[Crossing] = []
    others: list[Crossing] = []
    for k, (v, kind) in enumerate(found):
        if before[k] == after[k]:
            tangencies.append(v)  # touched the axis and went back: no change at all
            continue
        c = Crossing(v, kind, float(freq[k]) if kind == "hopf" else math.nan,
                     int(before[k]), int(after[k]))
        (crossings if c.changes_stability else others).append(c)
    ends = unstable_count(model, at(np.array([lo, hi])))
    stable_lo, stable_hi = bool(ends[0] == 0), bool(ends[1] == 0)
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
    fixed = fixed_values(m, params, (name,))
    return CriticalValues(
        model, name, float(lo), float(hi), fixed, tuple(crossings), tuple(others),
        tuple(sorted(tangencies)), stable_lo, stable_hi, tuple(intervals), method, resolution,
    )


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
    for lo, hi in result.unstable_intervals:
        ends = [c for c in result.crossings if c.value in (lo, hi)]
        hopf = [c.frequency_hz for c in ends if c.kind == "hopf"]
        verb = "shimmies" if hopf or not ends else "diverges"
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
