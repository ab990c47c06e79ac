"""How :func:`~.critical.critical_values` finds every crossing of a swept range.

**Exact, decade by decade.** The range is cut into pieces no wider than a
decade of |p| (:func:`search_pieces`: V = 1e-6…200 m/s is nine pieces,
e = −1e6…1e6 m fifteen); where A is a Laurent polynomial in p on every
piece, every candidate is a real root of two polynomial eigenvalue problems
on the piece's scaled variable (:func:`exact_candidates`, :mod:`.pencil`):
det A = 0 and the singular bialternate product 2A⊙I. Each candidate is
confirmed on the eigenvalues — the crossing root's real part must change
sign across it — and refined there by Illinois steps
(:func:`confirm_candidates`).

**Sampled.** Where A is not polynomial in p, or the pencils would be too
large (the bialternate product of ~30 states or more has 435+ rows), the
spectral abscissa is sampled on a grid tied to the parameter's scale
(:func:`sampled_search_points`) and its sign changes and dips refined
(:func:`sampled_crossings`).

**Checks.** Before the search, a range reaching state matrices double
precision cannot analyse is refused, naming the range that can be
(:func:`check_analysable`); after it, the answer must agree with the
eigenvalues at every piece's ends and middle (:func:`check_consistent`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.criteria import KINDS, refine_brackets
from lagesh.analysis.stability.pencil import crossing_candidates, fit_laurent
from lagesh.analysis.stability.spectra import MAX_ENTRY, eigen_bounds, eigen_verdicts
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]
#: A candidate found: (value, kind, its piece's scale, the crossing root).
Found = tuple[float, str, float, complex]
#: Bracket width at which refinement stops, relative to the swept range.
XTOL = 1e-13
#: Samples of each criterion over the range (uniform; plus a geometric set
#: near the low end of wide positive ranges such as V = 1…200 m/s).
SAMPLES = 4001
#: Half-width of the bracket around an exact-method candidate (relative to its piece's
#: scale), widened ×10 up to CANDIDATE_WIDEN times while the root's side does not change.
CANDIDATE_BRACKET = 1e-7
CANDIDATE_WIDEN = 3
#: Largest work (≈ Σ size³ of the pencils' eigenvalue problems) of an exact search;
#: beyond it (the bialternate product of ~30 states or more) the search is sampled.
EXACT_BUDGET = 4e8
#: Operating points per batched eigenvalue call.
EIGEN_CHUNK = 4096
#: A sampled search resolves stretches of this fraction of the parameter's scale ...
SAMPLED_RESOLUTION = 1e-3
#: ... with at most this many samples per criterion.
MAX_SAMPLES = 200_001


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


def sampled_search_points(name: str, lo: float, hi: float, model: GearModel,
                          samples: int = SAMPLES) -> Array:
    """Samples for a criterion that is not polynomial in ``name``, fine enough to be trusted.

    The spacing must resolve stretches of :data:`SAMPLED_RESOLUTION` × the
    parameter's scale (its default value, or the range's own size for a
    default of 0); more samples are taken as needed, up to
    :data:`MAX_SAMPLES`. A range that would need more is refused, naming the
    widest range that can be searched — never searched coarsely.
    """
    s = model.spec(name)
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


def check_analysable(matrices: Callable[[Array], Array], name: str, lo: float, hi: float,
                   pieces: list[tuple[float, float]], unit: str
                   ) -> tuple[Array, NDArray[np.int16]]:
    """Refuse a range reaching state matrices double precision cannot analyse, naming
    the range that can be: entries beyond :data:`~.spectra.MAX_ENTRY` or not finite,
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


def check_consistent(name: str, unit: str, pts: Array, counts: NDArray[np.int16],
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


def eigen_counts(model: GearModel, params: GearParameters
                  ) -> tuple[NDArray[np.int16], NDArray[np.bool_]]:
    """(roots not surely in the left half-plane, whether one is marginal), by eigenvalues."""
    with np.errstate(all="ignore"):
        A = model.state_matrices(params)[0]
    w, err = eigen_bounds(A)
    unstable, marginal = eigen_verdicts(w, err)
    return (unstable + marginal).astype(np.int16), marginal > 0


def spectra_at(model: GearModel, at: Callable[[Array], GearParameters], x: Array) -> NDArray[np.complex128]:
    """Eigenvalues (k, n) of A at the values ``x`` (k,), nan where A is not finite."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    out = []
    for i in range(0, x.size, EIGEN_CHUNK):
        with np.errstate(all="ignore"):
            A = np.asarray(model.state_matrices(at(x[i:i + EIGEN_CHUNK]))[0], dtype=float)
        A = np.broadcast_to(A, (x[i:i + EIGEN_CHUNK].size, *A.shape[-2:]))
        ok = np.all(np.isfinite(A), axis=(-2, -1))
        w = np.linalg.eigvals(np.where(ok[:, None, None], A, 0.0))
        out.append(np.where(ok[:, None], w, np.nan))
    return np.concatenate(out) if out else np.zeros((0, 0), complex)


def _nearest_real(w: NDArray[np.complex128], target: NDArray[np.complex128]) -> Array:
    """Re of the eigenvalue in each row of ``w`` nearest that row's ``target``."""
    k = np.argmin(np.abs(np.nan_to_num(w, nan=np.inf) - target[:, None]), axis=1)
    return w[np.arange(w.shape[0]), k].real


def confirm_candidates(model: GearModel, at: Callable[[Array], GearParameters], lo: float,
                        hi: float, cands: list[tuple[float, str, float]]
                        ) -> tuple[list[Found], list[float]]:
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
    w = spectra_at(model, at, p)
    with np.errstate(all="ignore"):
        A = np.asarray(model.state_matrices(at(p))[0], dtype=float)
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
        ga = _nearest_real(spectra_at(model, at, a), target[todo])
        gb = _nearest_real(spectra_at(model, at, b), target[todo])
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
        return _nearest_real(spectra_at(model, at, x), target[ok][j])

    a, b = found_a[ok], found_b[ok]
    roots = refine_brackets(g, a, b, g(a, np.arange(ok.size)), g(b, np.arange(ok.size)),
                            XTOL * sc[ok])
    w_root = spectra_at(model, at, roots)
    out = []
    for r, i, wr in zip(roots, ok, w_root):
        lam = wr[np.argmin(np.abs(np.nan_to_num(wr, nan=np.inf) - target[i]))]
        out.append((float(r), cands[idx[i]][1], float(sc[i]), complex(lam)))
    out.sort()
    merged: list[Found] = []
    for item in out:  # the same crossing found in two pieces (or as two candidates)
        if merged and item[1] == merged[-1][1] and \
                abs(item[0] - merged[-1][0]) <= 1e3 * XTOL * max(item[2], merged[-1][2]):
            continue
        merged.append(item)
    return merged, tangencies


def exact_candidates(matrices: Callable[[Array], Array],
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


def sampled_crossings(model: GearModel, at: Callable[[Array], GearParameters], t: Array,
                       lo: float, hi: float
                       ) -> tuple[list[Found], list[float]]:
    """Stability changes from the spectral abscissa sampled at ``t`` (sign changes and
    dips towards 0 refined by Illinois steps), and further crossings inside unstable
    stretches from changes of the right-half-plane root count (bisected)."""
    span = hi - lo

    def abscissa(x: Array) -> Array:
        w = spectra_at(model, at, x)
        return np.where(np.any(np.isnan(w), axis=1), np.nan, np.nanmax(w.real, axis=1)
                        if w.size else np.nan)

    w = spectra_at(model, at, t)
    alpha = np.max(w.real, axis=1)
    if np.any(np.isnan(alpha)):
        raise LageshInputError("the model has no equilibrium (or no finite linearisation) "
                               "somewhere in this range: the sampled search cannot judge it")
    roots, touch = axis_roots(abscissa, t, XTOL * span, alpha)
    found = []
    for r, wr in zip(roots, spectra_at(model, at, roots) if roots.size else []):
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
            cm = np.sum(spectra_at(model, at, m).real > 0, axis=1)
            same = cm == ca
            a, b = np.where(same, m, a), np.where(same, b, m)
            if np.all(b - a <= XTOL * span):
                break
        mid = 0.5 * (a + b)
        for r, wa, wb in zip(mid, spectra_at(model, at, a), spectra_at(model, at, b)):
            lam = wb[np.argmin(np.abs(wb.real))]
            kind = "hopf" if abs(lam.imag) > 1e-9 * max(abs(lam), 1e-300) else "divergence"
            found.append((float(r), kind, span, complex(lam)))
    found.sort()
    return found, [float(x) for x in touch]
