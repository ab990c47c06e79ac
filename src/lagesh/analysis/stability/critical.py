"""Critical values of one swept parameter: every stability change, located exactly.

A root of det(sI − A) reaches the imaginary axis in two ways:

* **divergence** — a real root passes through s = 0: det A = 0 (c_n changes sign);
* **Hopf** (flutter, shimmy onset) — a complex pair ±jω crosses the axis: two
  eigenvalues sum to 0, the bialternate product 2A⊙I is singular (the Hurwitz
  determinant Δ_{n−1} changes sign with ω² > 0).

:func:`critical_values` cuts the range into pieces no wider than a decade of |p|
(:func:`search_pieces`: V = 1e-6…200 m/s is nine pieces, e = −1e6…1e6 m fifteen)
and, where A is a Laurent polynomial in p on every piece, finds every candidate
as a real root of those two polynomial eigenvalue problems on the piece's scaled
variable (:mod:`.pencil`). Each candidate is confirmed on the eigenvalues — the
crossing root's real part must change sign across it — and refined there by
Illinois steps (:func:`refine_brackets`, shared with :mod:`.boundary`). The sides
of each crossing, the range's ends and every piece's ends and middle are judged by
the one verdict of :mod:`.verdict` (eigenvalues, each against its own rounding
error); a search whose crossings contradict those is refused, and so is a range
reaching state matrices double precision cannot analyse (with the range that can
be). Where A is not polynomial in p, or the pencils would be too large (the
bialternate product of ~30 states or more has 435+ rows), the spectral abscissa
is sampled on a grid tied to the parameter's scale instead, with its resolution
stated.

The coefficient criteria (:func:`crossing_criteria`: c_n and Δ_{n−1}, with
ω² = c_n·Δ_{n−3}/Δ_{n−2}) are kept for the maps' boundaries of small models.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.sweep import check_sweep_range
from lagesh.analysis.stability.pencil import crossing_candidates, fit_laurent
from lagesh.analysis.stability.routh import routh_hurwitz
from lagesh.analysis.stability.verdict import MAX_ENTRY, eigen_bounds, eigen_verdicts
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
#: Half-width of the bracket around an exact-method candidate (relative to its piece's
#: scale), widened ×10 up to CANDIDATE_WIDEN times while the root's side does not change.
CANDIDATE_BRACKET = 1e-7
CANDIDATE_WIDEN = 3
#: At most this many pieces (decades of |p|) per search.
MAX_PIECES = 400
#: Largest work (≈ Σ size³ of the pencils' eigenvalue problems) of an exact search;
#: beyond it (the bialternate product of ~30 states or more) the search is sampled.
EXACT_BUDGET = 4e8
#: Operating points per batched eigenvalue call.
EIGEN_CHUNK = 4096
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
                      values: Array, delta: Array, limit: Array,
                      counts: Callable[[str, GearParameters],
                                       tuple[NDArray[np.int16], NDArray[np.bool_]]] | None = None,
                      ) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
    """Unstable-root counts just below and just above each of ``values``.

    The probes start ``delta`` away and move out (×10 at a time, up to
    ``limit``, a fraction of the distance to the next crossing) while a root is
    still too close to the axis for Routh–Hurwitz to tell its side: next to a
    crossing of a model with a nearly undamped mode (dst7's fore-aft mode,
    ζ ≈ 2·10⁻⁴) the Routh array's entries are tiny for a while.
    """
    count = _counts if counts is None else counts
    d = np.minimum(np.asarray(delta, dtype=float), limit)
    every = np.arange(values.size)
    before, mb = count(model, at(values - d, every))
    after, ma = count(model, at(values + d, every))
    for _ in range(PROBE_STEPS):
        unsure = (mb | ma) & (d < limit)
        if not np.any(unsure):
            break
        d = np.where(unsure, np.minimum(10 * d, limit), d)
        idx = np.flatnonzero(unsure)
        b, mb_i = count(model, at(values[idx] - d[idx], idx))
        a, ma_i = count(model, at(values[idx] + d[idx], idx))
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
    pieces: int = 1  #: pieces (decades of |p|) the range was searched in
    note: str = ""  #: why a search is sampled rather than exact
    #: per unstable interval: "shimmies" (a complex pair in the right half-plane in its
    #: middle) or "diverges" (only real roots there); empty: judged from the crossings
    interval_kinds: tuple[str, ...] = ()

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
                       "resolution": self.resolution if self.method == "sampled" else None,
                       "pieces": self.pieces, "decided_by": "eigenvalues",
                       "why_sampled": self.note or None},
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
    evaluate: Callable[[Array], Array], t: Array, xtol: float, f: Array | None = None
) -> tuple[Array, Array]:
    """Every sign change of a sampled scalar function, refined; plus tangency candidates.

    ``evaluate(t)`` is vectorised. Dips of |f| towards zero between samples
    are minimised; a dip that crosses zero yields two roots, one that only
    touches zero (to 1e-12) is returned as a tangency. ``f``: the values at ``t``, if
    already known.
    """
    f = evaluate(t) if f is None else f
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


def search_pieces(lo: float, hi: float, scale: float) -> list[tuple[float, float]]:
    """[lo, hi] cut where |p| passes scale·10^k, so that no piece spans more than one
    decade of |p| — except the one around 0 (|p| ≤ 10·scale), where no term grows.

    V = 1e-6…200 m/s (scale 100): 1e-6…1e-5, …, 10…100, 100…200; e = −1e6…1e6 m
    (scale 0.05): −1e6…−5e5, …, −0.5…0.5, …, 5e5…1e6; V = 0…200 m/s (scale 50): one.
    """
    scale = abs(scale) if scale else max(abs(lo), abs(hi))

    def decades(a: float, b: float, below: bool) -> list[float]:
        """scale·10^k strictly inside (a, b), 0 ≤ a < b; only k ≥ 1 unless ``below``."""
        if b <= 0:
            return []
        k0 = math.floor(math.log10(a / scale)) if below and a > 0 else 1
        k1 = math.ceil(math.log10(b / scale))
        return [c for c in (float(f"{scale * 10.0**k:.15g}") for k in range(k0, k1 + 1))
                if a < c < b]

    cuts = {lo, hi}
    if hi > 0:
        cuts.update(decades(max(lo, 0.0), hi, lo > 0))
    if lo < 0:
        cuts.update(-c for c in decades(max(-hi, 0.0), -lo, hi < 0))
    return list(pairwise(sorted(cuts)))


def _trusted_check(matrices: Callable[[Array], Array], name: str, lo: float, hi: float,
                   pieces: list[tuple[float, float]], unit: str
                   ) -> tuple[Array, NDArray[np.int16]]:
    """Refuse a range reaching state matrices double precision cannot analyse, naming
    the range that can be: entries beyond :data:`~.verdict.MAX_ENTRY` or not finite,
    or eigenvalues whose sign no computation in double precision can tell (the 1-DOF
    gear at V = 1e50 m/s: roots of −25 1/s beside one of −3·10⁵⁰ 1/s are lost).

    Checked at every piece's ends and middle; returns those values and the number of
    roots not surely stable at each (for the search's own consistency check).
    """
    edges = np.array(sorted({a for a, _ in pieces} | {hi}))
    mids = np.array([0.5 * (a + b) for a, b in pieces])
    pts = np.sort(np.concatenate([edges, mids]))
    with np.errstate(all="ignore"):
        A = np.asarray(matrices(pts), dtype=float)
        A = np.broadcast_to(A, (pts.size, *A.shape[-2:]))
        size = np.max(np.abs(A), axis=(-2, -1))
    good = np.isfinite(size) & (size <= MAX_ENTRY)
    w, err = eigen_bounds(np.where(good[:, None, None], A, 0.0))
    unstable, marginal = eigen_verdicts(w, err)
    decidable = good & (marginal == 0)
    on_axis = np.flatnonzero(good & (marginal > 0))
    if on_axis.size:  # a crossing exactly there (e = 0 by symmetry)? then not nearby
        x = pts[on_axis]
        d = 1e-6 * np.maximum(np.abs(x), 1e-3 * (hi - lo))
        below = np.where(x - d < lo, x + d, x - d)  # an end: its inward side twice
        above = np.where(x + d > hi, x - d, x + d)
        near = np.concatenate([below, above])
        with np.errstate(all="ignore"):
            An = np.asarray(matrices(near), dtype=float)
        An = np.broadcast_to(An, (near.size, *An.shape[-2:]))
        ok = np.all(np.isfinite(An), axis=(-2, -1))
        _, mn = eigen_verdicts(*eigen_bounds(np.where(ok[:, None, None], An, 0.0)))
        clear = (ok & (mn == 0)).reshape(2, -1).all(axis=0)
        decidable[on_axis[clear]] = True
        keep = np.ones(pts.size, dtype=bool)
        keep[on_axis[clear]] = False  # no verdict to check the search against there
        if np.all(decidable):
            return pts[keep], (unstable + marginal)[keep].astype(np.int16)
    if np.all(decidable):
        return pts, (unstable + marginal).astype(np.int16)
    k = int(np.flatnonzero(~decidable)[0])
    if good[k]:  # the eigenvalues are lost, not the entries
        problem = (f"at {name} = {pts[k]:.3g} {unit} roots from {np.nanmin(np.abs(w[k])):.3g} "
                   f"to {np.nanmax(np.abs(w[k])):.3g} 1/s, whose signs it cannot tell")
    else:
        problem = f"entries above {MAX_ENTRY:.0e} at {name} = {pts[k]:.3g} {unit}"
    good = decidable
    best, run, start = (0, -1), 0, 0
    for i, ok in enumerate(good):
        if ok:
            if run == 0:
                start = i
            run += 1
            if run > best[1] - best[0] + 1:
                best = (start, i)
        else:
            run = 0
    trusted = (f"{name} = {pts[best[0]]:.3g}…{pts[best[1]]:.3g} {unit}" if best[1] >= best[0]
               else "no part of it")
    raise LageshInputError(
        f"range {name} = {lo:g}…{hi:g} {unit} reaches state matrices beyond what double "
        f"precision can analyse ({problem}); the search can be trusted over {trusted}: "
        "narrow the range")


def _check_consistent(name: str, unit: str, pts: Array, counts: NDArray[np.int16],
                      intervals: list[tuple[float, float]], values: Array,
                      delta_used: Array) -> None:
    """The search's answer against the eigenvalues at every piece's ends and middle:
    unstable exactly inside the unstable stretches (points next to a crossing aside).
    A contradiction — a crossing missed — is refused, never printed."""
    near = np.zeros(pts.size, dtype=bool)
    for v, d in zip(values, delta_used):
        near |= np.abs(pts - v) <= max(d, 1e-12 * max(abs(v), 1e-300))
    inside = np.zeros(pts.size, dtype=bool)
    for a, b in intervals:
        inside |= (pts >= a) & (pts <= b)
    bad = ~near & (inside != (counts > 0))
    if np.any(bad):
        x = pts[np.flatnonzero(bad)[0]]
        raise LageshInputError(
            f"the crossing search contradicts the eigenvalues at {name} = {x:.6g} {unit} "
            f"({'unstable' if counts[bad][0] else 'stable'} there): a crossing was missed; "
            "narrow the range")


def _eigen_counts(model: str, params: GearParameters
                  ) -> tuple[NDArray[np.int16], NDArray[np.bool_]]:
    """(roots not surely in the left half-plane, whether one is marginal), by eigenvalues."""
    with np.errstate(all="ignore"):
        A = state_matrices(model, params)[0]
    w, err = eigen_bounds(A)
    unstable, marginal = eigen_verdicts(w, err)
    return (unstable + marginal).astype(np.int16), marginal > 0


def _spectra(model: str, at: Callable[[Array], GearParameters], x: Array) -> NDArray[np.complex128]:
    """Eigenvalues (k, n) of A at the values ``x`` (k,), nan where A is not finite."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    out = []
    for i in range(0, x.size, EIGEN_CHUNK):
        with np.errstate(all="ignore"):
            A = np.asarray(state_matrices(model, at(x[i:i + EIGEN_CHUNK]))[0], dtype=float)
        A = np.broadcast_to(A, (x[i:i + EIGEN_CHUNK].size, *A.shape[-2:]))
        ok = np.all(np.isfinite(A), axis=(-2, -1))
        w = np.linalg.eigvals(np.where(ok[:, None, None], A, 0.0))
        out.append(np.where(ok[:, None], w, np.nan))
    return np.concatenate(out) if out else np.zeros((0, 0), complex)


def _nearest_real(w: NDArray[np.complex128], target: NDArray[np.complex128]) -> Array:
    """Re of the eigenvalue in each row of ``w`` nearest that row's ``target``."""
    k = np.argmin(np.abs(np.nan_to_num(w, nan=np.inf) - target[:, None]), axis=1)
    return w[np.arange(w.shape[0]), k].real


def _confirm_candidates(model: str, at: Callable[[Array], GearParameters], lo: float,
                        hi: float, cands: list[tuple[float, str, float]]
                        ) -> tuple[list[tuple[float, str, float, complex]], list[float]]:
    """Candidates of the pencils confirmed (and refined) on the eigenvalues themselves.

    For each candidate p* the root on (or nearest) the axis there is picked — the
    upper member of a pair for "hopf", a real root for "divergence" — and its real
    part must change sign across a bracket around p* (1e-7 of the piece's scale,
    widened ×10 up to three times); it is then refined by Illinois steps to
    :data:`XTOL` of that scale. A candidate whose root only touches the axis is a
    tangency; one whose root is not there (the bialternate product's real pairs ±r,
    rounding) is dropped. Returns ([(value, kind, scale, root)], tangencies).
    """
    if not cands:
        return [], []
    p = np.array([c[0] for c in cands])
    sc = np.array([c[2] for c in cands])
    w = _spectra(model, at, p)
    with np.errstate(all="ignore"):
        A = np.asarray(state_matrices(model, at(p))[0], dtype=float)
    A = np.broadcast_to(A, (p.size, *A.shape[-2:]))
    _, err = eigen_bounds(A)
    keep, targets = [], []
    for i, (v, kind, _s) in enumerate(cands):
        wi, ei = w[i], err[i]
        if np.any(np.isnan(wi)):
            continue
        if kind == "hopf":
            pick = np.flatnonzero(wi.imag > np.maximum(ei, 1e-12 * np.abs(wi)))
        else:
            pick = np.flatnonzero(np.abs(wi.imag) <= np.maximum(ei, 1e-12 * np.abs(wi)))
        if pick.size == 0:
            continue
        j = pick[np.argmin(np.abs(wi.real[pick]))]
        keep.append(i)
        targets.append(wi[j])
    if not keep:
        return [], []
    idx = np.array(keep)
    target = np.array(targets)
    p, sc = p[idx], sc[idx]
    found_a = np.full(p.size, np.nan)
    found_b = np.full(p.size, np.nan)
    half = CANDIDATE_BRACKET * sc
    todo = np.arange(p.size)
    for _ in range(CANDIDATE_WIDEN + 1):
        if todo.size == 0:
            break
        a = np.clip(p[todo] - half[todo], lo, hi)
        b = np.clip(p[todo] + half[todo], lo, hi)
        ga = _nearest_real(_spectra(model, at, a), target[todo])
        gb = _nearest_real(_spectra(model, at, b), target[todo])
        change = (np.sign(ga) != np.sign(gb)) & np.isfinite(ga) & np.isfinite(gb)
        found_a[todo[change]], found_b[todo[change]] = a[change], b[change]
        todo = todo[~change]
        half[todo] *= 10
    ok = np.flatnonzero(np.isfinite(found_a))
    tangencies = []
    for i in np.setdiff1d(np.arange(p.size), ok):
        if cands[idx[i]][1] == "hopf" and abs(target[i].real) <= 1e-9 * abs(target[i]) + \
                float(np.max(err[idx[i]][np.isfinite(err[idx[i]])], initial=0.0)):
            tangencies.append(float(p[i]))
    if ok.size == 0:
        return [], tangencies

    def g(x: Array, j: NDArray[np.intp]) -> Array:
        return _nearest_real(_spectra(model, at, x), target[ok][j])

    a, b = found_a[ok], found_b[ok]
    roots = refine_brackets(g, a, b, g(a, np.arange(ok.size)), g(b, np.arange(ok.size)),
                            XTOL * sc[ok])
    w_root = _spectra(model, at, roots)
    out = []
    for r, i, wr in zip(roots, ok, w_root):
        lam = wr[np.argmin(np.abs(np.nan_to_num(wr, nan=np.inf) - target[i]))]
        out.append((float(r), cands[idx[i]][1], float(sc[i]), complex(lam)))
    out.sort()
    merged: list[tuple[float, str, float, complex]] = []
    for item in out:  # the same crossing found in two pieces (or as two candidates)
        if merged and item[1] == merged[-1][1] and \
                abs(item[0] - merged[-1][0]) <= 1e3 * XTOL * max(item[2], merged[-1][2]):
            continue
        merged.append(item)
    return merged, tangencies


def _exact_candidates(matrices: Callable[[Array], Array],
                      pieces: list[tuple[float, float]], n: int
                      ) -> tuple[list[tuple[float, str, float]] | None, str]:
    """Pencil candidates of every piece, or (None, why) where the exact search is not used."""
    cands: list[tuple[float, str, float]] = []
    fits = []
    for a, b in pieces:
        with np.errstate(all="ignore"):
            laurent = fit_laurent(matrices, a, b)
        if laurent is None or not bool(np.all(laurent.fits)):
            return None, "the state matrix is not a polynomial in the swept parameter"
        fits.append(laurent)
    order = max(f.high - f.low for f in fits)
    size = n * (n - 1) // 2 * order
    cost = len(pieces) * (size**3 + (n * order) ** 3)
    if cost > EXACT_BUDGET:
        return None, (f"the exact search would solve {len(pieces)} eigenvalue problem(s) of "
                      f"size {size} (the bialternate product of {n} states)")
    for (a, b), laurent in zip(pieces, fits):
        c = crossing_candidates(laurent, a, b)[0]
        sc = max(abs(a), abs(b))
        for kind in KINDS:
            cands.extend((float(v), kind, sc) for v in c[kind])
    return cands, ""


def _sampled_crossings(model: str, at: Callable[[Array], GearParameters], t: Array,
                       lo: float, hi: float
                       ) -> tuple[list[tuple[float, str, float, complex]], list[float]]:
    """Stability changes from the spectral abscissa sampled at ``t`` (sign changes and
    dips towards 0 refined by Illinois steps), and further crossings inside unstable
    stretches from changes of the right-half-plane root count (bisected)."""
    span = hi - lo

    def abscissa(x: Array) -> Array:
        w = _spectra(model, at, x)
        return np.where(np.any(np.isnan(w), axis=1), np.nan, np.nanmax(w.real, axis=1)
                        if w.size else np.nan)

    w = _spectra(model, at, t)
    alpha = np.max(w.real, axis=1)
    if np.any(np.isnan(alpha)):
        raise LageshInputError("the model has no equilibrium (or no finite linearisation) "
                               "somewhere in this range: the sampled search cannot judge it")
    roots, touch = axis_roots(abscissa, t, XTOL * span, alpha)
    found = []
    for r, wr in zip(roots, _spectra(model, at, roots) if roots.size else []):
        lam = wr[np.argmax(wr.real)]
        kind = "hopf" if abs(lam.imag) > 1e-9 * max(abs(lam), 1e-300) else "divergence"
        found.append((float(r), kind, span, complex(abs(lam.real) + 1j * abs(lam.imag))))
    count = np.sum(w.real > 0, axis=1)
    i = np.flatnonzero((count[:-1] != count[1:]) & (alpha[:-1] > 0) & (alpha[1:] > 0))
    if i.size:
        a, b = t[i].copy(), t[i + 1].copy()
        ca = count[i]
        for _ in range(60):
            m = 0.5 * (a + b)
            cm = np.sum(_spectra(model, at, m).real > 0, axis=1)
            same = cm == ca
            a, b = np.where(same, m, a), np.where(same, b, m)
            if np.all(b - a <= XTOL * span):
                break
        mid = 0.5 * (a + b)
        for r, wa, wb in zip(mid, _spectra(model, at, a), _spectra(model, at, b)):
            lam = wb[np.argmin(np.abs(wb.real))]
            kind = "hopf" if abs(lam.imag) > 1e-9 * max(abs(lam), 1e-300) else "divergence"
            found.append((float(r), kind, span, complex(lam)))
    found.sort()
    return found, [float(x) for x in touch]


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
        A model's name (or file).
    params
        The other parameters (scalars); ``name``'s own value is ignored.
    name, lo, hi
        The swept parameter and its range (in its unit, e.g. V in m/s).
    samples
        Fewest samples of a sampled search.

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
        eigenvalues, each against its own rounding error (:func:`.verdict.eigen_bounds`).
        A range whose state matrices double precision cannot analyse is refused.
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
    s = spec(name, m)

    def at(values: Array) -> GearParameters:
        return params.replace(**{name: np.clip(values, lo, hi)})

    def matrices(v: Array) -> Array:
        return state_matrices(model, at(v))[0]

    pieces = search_pieces(lo, hi, s.default)
    if len(pieces) > MAX_PIECES:
        raise LageshInputError(
            f"range {name} = {lo:g}…{hi:g} {s.unit} spans {len(pieces)} decades of {name}; "
            f"allowed: at most {MAX_PIECES} (e.g. {name} = {lo:g}…{pieces[MAX_PIECES - 1][1]:.3g} "
            f"{s.unit}): narrow the range")
    checked, checked_counts = _trusted_check(matrices, name, lo, hi, pieces, s.unit)
    cands, why = _exact_candidates(matrices, pieces, m.n_states)
    if cands is not None:
        method, resolution, note = "exact", 0.0, ""
        found, tangencies = _confirm_candidates(model, at, lo, hi, cands)
    else:
        method, note = "sampled", why
        t = sampled_search_points(name, lo, hi, samples, model)
        resolution = float(np.max(np.diff(t)))
        found, tangencies = _sampled_crossings(model, at, t, lo, hi)
    values = np.array([v for v, *_ in found])
    # Probe stability on either side, closer than any neighbouring crossing.
    gaps = np.diff(np.concatenate([[lo - span], values, [hi + span]]))
    limit = 0.25 * np.minimum(gaps[:-1], gaps[1:])
    if values.size:
        delta = np.array([PROBE * max(sc, abs(v)) for v, _k, sc, _l in found])
        before, after = probe_either_side(model, lambda v, _i: at(v), values, delta, limit,
                                          counts=_eigen_counts)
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
    ends = _eigen_counts(model, at(np.array([lo, hi])))[0]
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
    _check_consistent(name, s.unit, checked, checked_counts, intervals, values, delta_used=
                      limit if values.size else np.zeros(0))
    kinds: list[str] = []
    if intervals:
        w = _spectra(model, at, np.array([0.5 * (a + b) for a, b in intervals]))
        for wi in w:
            rhp = wi[wi.real > 0]
            kinds.append("shimmies" if np.any(np.abs(rhp.imag) > 1e-9 * np.abs(rhp))
                         else "diverges")
    fixed = fixed_values(m, params, (name,))
    return CriticalValues(
        model, name, float(lo), float(hi), fixed, tuple(crossings), tuple(others),
        tuple(sorted(tangencies)), stable_lo, stable_hi, tuple(intervals), method, resolution,
        len(pieces), note, tuple(kinds),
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
