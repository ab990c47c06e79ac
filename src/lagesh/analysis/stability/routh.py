"""Vectorised Routh–Hurwitz test.

One call classifies a whole array of polynomials. The Routh array is built
row by row, each entry one contiguous array over all the polynomials; the
two classical special cases are handled element-wise:

* a zero first-column entry in a non-zero row is replaced by a small
  positive ε (the ε-method), and the polynomial's right-half-plane roots
  are then recounted exactly (:func:`_exact_rhp_roots`): the ε-method's
  count fails when roots also lie on the imaginary axis, and is unreliable
  in floating point;
* an all-zero row (the polynomial has roots symmetric about the origin) is
  replaced by the derivative of the auxiliary polynomial formed from the
  row above.

Either case means a root on the imaginary axis or in the right half-plane,
so such polynomials are never called stable.

Deciding that an entry "is zero" in floating point needs a yardstick. Each
entry carries a magnitude: the sum of the absolute values of everything it
was computed from (a first-order bound on its rounding error, divided by
the machine epsilon). An entry that cancelled to a tiny fraction of its
magnitude is zero; so is one that is tiny next to the rows it sits in.
Without the propagated magnitude, a row that is zero in exact arithmetic
but follows rows that shrank (or an ε pivot) keeps rounding noise far above
any fixed row-relative threshold and is read as a genuine sign.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import pairwise

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: An entry counts as zero when it is at most ``ZERO_RTOL`` × the largest
#: entry of the two rows it comes from, or at most ``NOISE_RTOL`` × its
#: propagated magnitude (a first-order rounding-error bound over the machine
#: epsilon, so rounding noise stays far below it). Polynomials are first
#: rescaled (s → ω₀·s) so that all coefficients are O(1); these relative
#: bands are then meaningful.
ZERO_RTOL = 1e-10
NOISE_RTOL = 1e-12
#: The ε of the ε-method, relative to the row scale.
EPSILON = 1e-7
#: At most this many zero-pivot polynomials per call are recounted exactly.
EXACT_RECOUNT_LIMIT = 1000


@dataclass(frozen=True)
class RouthResult:
    """Routh–Hurwitz verdict for an array of polynomials (shape = leading axes)."""

    rhp_roots: NDArray[np.int16]  #: right-half-plane roots (sign changes)
    zero_row: NDArray[np.bool_]  #: an all-zero row occurred (roots ±r or ±jω)
    zero_pivot: NDArray[np.bool_]  #: a zero first-column entry occurred
    first_column: NDArray[np.float64]  #: first column after the special cases

    @property
    def stable(self) -> NDArray[np.bool_]:
        """Every root strictly in the left half-plane."""
        return (self.rhp_roots == 0) & ~self.zero_row & ~self.zero_pivot


def _monic_scaled(columns: Sequence[ArrayLike]) -> list[NDArray[np.float64]]:
    """:func:`normalise` on a list of broadcastable coefficient arrays, one per power.

    Working on one contiguous array per coefficient (instead of a (…, n+1)
    array whose short last axis numpy handles slowly) is what makes
    million-point maps fast; the arithmetic is the same.
    """
    cols = [np.asarray(c, dtype=float) for c in columns]
    n = len(cols) - 1
    if n < 1:
        raise ValueError("a polynomial of degree ≥ 1 is needed")
    c0 = cols[0]
    if np.any(c0 == 0):
        raise ValueError("leading coefficient must be non-zero")
    shape = np.broadcast_shapes(*(c.shape for c in cols))
    monic = [c / c0 for c in cols[1:]]
    # ω₀ = max_k |c_k|^(1/k); low powers by sqrt/cbrt, which are cheaper than pow.
    w0: NDArray[np.float64] | None = None
    for k, c in enumerate(monic, start=1):
        a = np.abs(c)
        if k == 2:
            a = np.sqrt(a)
        elif k == 3:
            a = np.cbrt(a)
        elif k == 4:
            a = np.sqrt(np.sqrt(a))
        elif k > 4:
            a = a ** (1.0 / k)
        w0 = a if w0 is None else np.maximum(w0, a)
    assert w0 is not None
    w0 = np.where(w0 > 0, w0, 1.0)
    out = [np.ones(shape)]
    wk = w0
    for k, c in enumerate(monic, start=1):
        if k > 1:
            wk = wk * w0
        out.append(np.broadcast_to(c / wk, shape))
    return out


def normalise(coeffs: ArrayLike) -> NDArray[np.float64]:
    """Make the polynomials monic and rescale s so all coefficients are ≤ 1 in size.

    ``coeffs`` has shape (…, n+1), highest power first. Substituting
    s = ω₀·t with ω₀ = max_k |c_k/c_0|^(1/k) (a bound on the root moduli)
    changes no root's half-plane, and removes the huge dynamic range of
    coefficients such as k_delta/Ix · V/σ.
    """
    c = np.asarray(coeffs, dtype=float)
    return np.stack(_monic_scaled([c[..., k] for k in range(c.shape[-1])]), axis=-1)


def routh_hurwitz(coeffs: ArrayLike) -> RouthResult:
    """Routh–Hurwitz test of polynomials with coefficients ``coeffs`` (…, n+1).

    Returns the number of right-half-plane roots of each polynomial and
    whether a special case (zero pivot, all-zero row) occurred.
    """
    c = np.asarray(coeffs, dtype=float)
    return routh_hurwitz_columns([c[..., k] for k in range(c.shape[-1])])


def routh_hurwitz_columns(columns: Sequence[ArrayLike]) -> RouthResult:
    """:func:`routh_hurwitz` for coefficients given as one array per power.

    ``columns[k]`` holds the coefficient of s^(n−k) for every polynomial;
    the arrays broadcast against each other (so a coefficient that depends
    on one grid axis only can stay one-dimensional).
    """
    cols = _monic_scaled(columns)
    n = len(cols) - 1
    lead = cols[0].shape
    flat = [np.ascontiguousarray(c).reshape(-1) for c in cols]
    changes, zero_row, zero_pivot, first = _routh_array(flat)
    # The ε-method's count is right in the limit ε → 0⁺ only if no root is
    # on the imaginary axis, and in floating point with a fixed ε it is not
    # reliable at all (entries of order 1/ε cancel; a second ε is no longer
    # small next to them). Zero pivots are rare (none occur on the thesis
    # maps), so those polynomials' right-half-plane roots are recounted
    # exactly (≈ 0.1–1 ms each; beyond EXACT_RECOUNT_LIMIT per call the
    # ε-method's count is kept). The verdict stays "not stable" (zero_pivot
    # is kept), so a map's stable region never depends on the recount.
    hits = np.flatnonzero(zero_pivot)[:EXACT_RECOUNT_LIMIT]
    if hits.size:
        raw = [np.broadcast_to(np.asarray(c, dtype=float), lead).reshape(-1) for c in columns]
        for i in hits:
            if not all(np.isfinite(c[i]) for c in raw):
                continue
            count, symmetric = _exact_rhp_roots([float(c[i]) for c in raw])
            changes[i] = count
            zero_row[i] |= symmetric
    return RouthResult(
        changes.reshape(lead),
        zero_row.reshape(lead),
        zero_pivot.reshape(lead),
        np.stack(first, axis=-1).reshape(lead + (n + 1,)),
    )


def _routh_array(
    flat: list[NDArray[np.float64]],
) -> tuple[NDArray[np.int16], NDArray[np.bool_], NDArray[np.bool_], list[NDArray[np.float64]]]:
    """Sign changes, zero-row and zero-pivot flags and first column, in floating point.

    ``flat`` holds normalised coefficients, one contiguous 1-D array per power.
    """
    n = len(flat) - 1
    # Rows of the Routh array as lists of 1-D arrays; the row of power p has
    # p//2 + 1 entries (the zeros that pad it in the textbook layout are
    # never stored: they cannot change a maximum, an all-zero test or the
    # recurrence's result). ``mag_*`` are the entries' magnitudes.
    upper, lower = flat[0::2], flat[1::2]
    abs_upper = [np.abs(v) for v in upper]
    abs_lower = [np.abs(v) for v in lower]
    mag_upper, mag_lower = abs_upper, abs_lower
    first = [upper[0]]
    zero_row = np.zeros(flat[0].shape, dtype=bool)
    zero_pivot = np.zeros(flat[0].shape, dtype=bool)
    for row in range(1, n + 1):
        power = n - row  # power of s of the row being finished (`lower`)
        scale = _max_of(abs_upper + abs_lower)
        scale = np.where(scale > 0, scale, 1.0)
        floor = ZERO_RTOL * scale
        all_zero = _is_zero(abs_lower[0], mag_lower[0], floor)
        for a, m in zip(abs_lower[1:], mag_lower[1:]):
            all_zero &= _is_zero(a, m, floor)
        if np.any(all_zero):
            # The auxiliary polynomial's derivative: the row of power p + 1
            # holds s^(p+1), s^(p−1), …; d/ds multiplies entry j by (p + 1 − 2j).
            weights = [max(power + 1 - 2 * j, 0) for j in range(len(lower))]
            lower = [np.where(all_zero, upper[j] * w, lower[j]) for j, w in enumerate(weights)]
            mag_lower = [
                np.where(all_zero, mag_upper[j] * w, mag_lower[j]) for j, w in enumerate(weights)
            ]
            abs_lower = [np.abs(v) for v in lower]
            zero_row |= all_zero
            scale = np.maximum(scale, _max_of(abs_lower))
            floor = ZERO_RTOL * scale
        tiny = _is_zero(abs_lower[0], mag_lower[0], floor)
        if np.any(tiny):
            # ε is exact by definition: its magnitude is itself.
            eps = EPSILON * scale
            lower = [np.where(tiny, eps, lower[0]), *lower[1:]]
            mag_lower = [np.where(tiny, eps, mag_lower[0]), *mag_lower[1:]]
            abs_lower = [np.abs(lower[0]), *abs_lower[1:]]
            zero_pivot |= tiny
        first.append(lower[0])
        if row == n:
            break
        l0, u0 = lower[0], upper[0]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv_l0 = 1.0 / abs_lower[0]
            ratio = abs_upper[0] * inv_l0  # |u0 / l0|
            pivot_mag = (mag_upper[0] + ratio * mag_lower[0]) * inv_l0
            nxt, mag_nxt = [], []
            for j in range((power - 1) // 2 + 1):
                term = l0 * upper[j + 1]
                mag = mag_upper[j + 1]
                if j + 1 < len(lower):
                    term = term - u0 * lower[j + 1]
                    mag = mag + ratio * mag_lower[j + 1] + abs_lower[j + 1] * pivot_mag
                nxt.append(term / l0)
                mag_nxt.append(mag)
        upper, lower = lower, nxt
        abs_upper, mag_upper = abs_lower, mag_lower
        abs_lower, mag_lower = [np.abs(v) for v in lower], mag_nxt
    changes = np.zeros(flat[0].shape, dtype=np.int16)
    neg_prev, pos_prev = first[0] < 0, first[0] > 0
    for f in first[1:]:
        neg, pos = f < 0, f > 0
        changes += (neg_prev & pos) | (pos_prev & neg)
        neg_prev, pos_prev = neg, pos
    return changes, zero_row, zero_pivot, first


# --- exact recount for zero pivots -------------------------------------------
# Polynomials here are lists of Fractions, lowest power first, without
# trailing zeros ([] is the zero polynomial).
Poly = list[Fraction]


def _trim(p: Poly) -> Poly:
    while p and p[-1] == 0:
        p = p[:-1]
    return p


def _rem(a: Poly, b: Poly) -> Poly:
    a = list(a)
    while len(a) >= len(b):
        q = a[-1] / b[-1]
        shift = len(a) - len(b)
        for k, bk in enumerate(b):
            a[shift + k] -= q * bk
        a = _trim(a[:-1])
    return a


def _quotient(a: Poly, b: Poly) -> Poly:
    a = list(a)
    out = [Fraction(0)] * max(0, len(a) - len(b) + 1)
    while len(a) >= len(b):
        q = a[-1] / b[-1]
        shift = len(a) - len(b)
        out[shift] = q
        for k, bk in enumerate(b):
            a[shift + k] -= q * bk
        a = _trim(a[:-1])
    if a:
        raise ArithmeticError("inexact polynomial division")
    return out


def _gcd(a: Poly, b: Poly) -> Poly:
    while b:
        a, b = b, _rem(a, b)
    return [c / a[-1] for c in a]


def _derivative(p: Poly) -> Poly:
    return [k * c for k, c in enumerate(p)][1:]


def _sturm_index(r0: Poly, r1: Poly) -> int:
    """Cauchy index of r1/r0 over the real line: V(−∞) − V(+∞) of the Sturm chain."""
    chain = [r0, r1]
    while chain[-1]:
        chain.append([-c for c in _rem(chain[-2], chain[-1])])
    chain = chain[:-1]

    def variations(at_minus: bool) -> int:
        signs = [(c[-1] > 0) ^ (at_minus and len(c) % 2 == 0) for c in chain]
        return sum(s != t for s, t in pairwise(signs))

    return variations(True) - variations(False)


def _real_roots_with_multiplicity(p: Poly) -> int:
    count = 0
    while len(p) > 1:
        dp = _derivative(p)
        count += _sturm_index(p, dp)  # distinct real roots of p
        p = _gcd(p, dp)
    return count


def _boundary_parts(b: Poly) -> tuple[Poly, Poly]:
    """P0, P1 with p(iy) = P0(y) + i·P1(y) for p(s) = Σ b_k s^k."""
    zero = Fraction(0)
    unit = (1, 1, -1, -1)  # real or imaginary part of i^k
    p0 = [c * unit[k % 4] if k % 2 == 0 else zero for k, c in enumerate(b)]
    p1 = [c * unit[k % 4] if k % 2 == 1 else zero for k, c in enumerate(b)]
    return _trim(p0), _trim(p1)


def _exact_rhp_roots(coeffs: Sequence[float]) -> tuple[int, bool]:
    """Right-half-plane roots of one polynomial (highest power first), exactly.

    Every float is a rational number, so this is exact for the polynomial
    as given, whatever the pattern of zero pivots. Writing p(iy) = P0 + i·P1,
    g = gcd(P0, P1) belongs to the factor G of p whose roots come in pairs
    ±s (what makes a Routh row vanish). For h = p/G the argument principle
    gives #LHP − #RHP as a Cauchy index, computed with a Sturm chain (which,
    unlike the Routh array, does not mind degree drops); G has as many roots
    in the right half-plane as in the left, plus the real roots of g on the
    axis. Returns the count and whether G is non-trivial.
    """
    b = _trim([Fraction(c) for c in reversed(coeffs)])
    p0, p1 = _boundary_parts(b)
    g = _gcd(p0, p1)
    # G(s) ∝ g(−i·s): g is even or odd, so G is real up to a constant.
    G = _trim([c * (1, -1)[(k // 2) % 2] if k % 2 == len(g[:-1]) % 2 else Fraction(0)
               for k, c in enumerate(g)])
    h = _quotient(b, G)
    rhp_G = (len(G) - 1 - _real_roots_with_multiplicity(g)) // 2
    m = len(h) - 1
    if m == 0:
        return rhp_G, len(G) > 1
    h0, h1 = _boundary_parts(h)
    if len(h1) > len(h0):
        lhp_minus_rhp = _sturm_index(h1, h0)
    else:
        lhp_minus_rhp = -_sturm_index(h0, h1)
    return (m - lhp_minus_rhp) // 2 + rhp_G, len(G) > 1


def _is_zero(
    value_abs: NDArray[np.float64], magnitude: NDArray[np.float64], floor: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """|value| ≤ ZERO_RTOL·scale (given as ``floor``) or ≤ NOISE_RTOL·magnitude."""
    return value_abs <= np.maximum(floor, NOISE_RTOL * magnitude)


def _max_of(arrays: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    out = arrays[0]
    for a in arrays[1:]:
        out = np.maximum(out, a)
    return out


def hurwitz_determinants(coeffs: ArrayLike) -> NDArray[np.float64]:
    """Leading principal minors Δ₁…Δₙ of the Hurwitz matrix, shape (…, n).

    For a monic polynomial all roots lie in the open left half-plane iff
    every Δₖ > 0. Δₙ₋₁ = 0 is where a complex pair crosses the imaginary
    axis; Δₙ = c_n·Δₙ₋₁ and c_n = 0 is where a real root crosses zero.
    Computed from the normalised coefficients (see :func:`normalise`) with
    floating-point determinants: when the roots span many decades the minors
    underflow (≈ 1e-59 for moduli 1e-2 … 1e5) and their signs are not
    reliable; :func:`routh_hurwitz` is the robust test.
    """
    c = normalise(coeffs)
    n = c.shape[-1] - 1
    H = np.zeros(c.shape[:-1] + (n, n))
    for i in range(n):
        for k in range(n):
            idx = 2 * k - i + 1  # H[i, k] = c_{2k-i+1} (1-based Hurwitz layout)
            if 0 <= idx <= n:
                H[..., i, k] = c[..., idx]
    return np.stack([np.linalg.det(H[..., :k, :k]) for k in range(1, n + 1)], axis=-1)


def first_column_sign_changes(columns: Sequence[ArrayLike]) -> tuple[NDArray[np.int16], NDArray[np.bool_]]:
    """The plain Routh recurrence: sign changes in the first column, and where it is decided.

    No ε-method, no auxiliary polynomial, no rescaling: for a live preview
    (:func:`lagesh.analysis.stability.maps.quick_stability_map`), about six
    times faster than :func:`routh_hurwitz_columns`. Off the stability
    boundary it counts the same right-half-plane roots; a polynomial whose
    first column has a zero — exact, or an entry that cancelled to rounding
    noise (at most :data:`NOISE_RTOL` × what it was computed from): on the
    boundary, or where the array itself meets a zero — or a non-finite
    coefficient is reported as undecided (second array False); it is then not
    stable, as in the full test.
    """
    cols = [np.asarray(c, dtype=float) for c in columns]
    n = len(cols) - 1
    if n < 1:
        raise ValueError("a polynomial of degree ≥ 1 is needed")
    shape = np.broadcast_shapes(*(c.shape for c in cols))
    upper, lower = cols[0::2], cols[1::2]
    prev = np.broadcast_to(upper[0], shape)
    decided = np.isfinite(prev) & (prev != 0)
    changes = np.zeros(shape, dtype=np.int16)
    size = np.abs(lower[0])  # what the lower row's first entry was computed from
    with np.errstate(all="ignore"):
        for row in range(1, n + 1):
            l0 = lower[0]
            decided &= np.isfinite(l0) & (np.abs(l0) > NOISE_RTOL * size)
            changes += (prev * l0 < 0)
            if row == n:
                break
            ratio = upper[0] / l0
            nxt = [upper[j + 1] - ratio * lower[j + 1] if j + 1 < len(lower) else upper[j + 1]
                   for j in range(len(upper) - 1)]
            size = (np.abs(upper[1]) + np.abs(ratio * lower[1]) if len(lower) > 1
                    else np.abs(upper[1]))
            prev = l0
            upper, lower = lower, nxt
    return changes, decided
