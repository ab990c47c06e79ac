"""Vectorised Routh–Hurwitz test.

One call classifies a whole array of polynomials. The Routh array is built
row by row on arrays shaped (…, columns); the two classical special cases
are handled element-wise:

* a zero first-column entry in a non-zero row is replaced by a small
  positive ε (the ε-method: sign changes as ε → 0⁺ count the right-half-
  plane roots);
* an all-zero row (the polynomial has roots symmetric about the origin) is
  replaced by the derivative of the auxiliary polynomial formed from the
  row above.

Either case means a root on the imaginary axis or in the right half-plane,
so such polynomials are never called stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Entries below ``ZERO_RTOL`` × (largest entry of the two rows they come
#: from) count as zero. Polynomials are first rescaled (s → ω₀·s) so that
#: all coefficients are O(1); this relative band is then meaningful.
ZERO_RTOL = 1e-10
#: The ε of the ε-method, relative to the row scale.
EPSILON = 1e-7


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


def normalise(coeffs: ArrayLike) -> NDArray[np.float64]:
    """Make the polynomials monic and rescale s so all coefficients are ≤ 1 in size.

    ``coeffs`` has shape (…, n+1), highest power first. Substituting
    s = ω₀·t with ω₀ = max_k |c_k/c_0|^(1/k) (a bound on the root moduli)
    changes no root's half-plane, and removes the huge dynamic range of
    coefficients such as k_delta/Ix · V/σ.
    """
    c = np.asarray(coeffs, dtype=float)
    if np.any(c[..., 0] == 0):
        raise ValueError("leading coefficient must be non-zero")
    c = c / c[..., :1]
    n = c.shape[-1] - 1
    k = np.arange(1, n + 1)
    with np.errstate(divide="ignore"):
        w0 = np.max(np.abs(c[..., 1:]) ** (1.0 / k), axis=-1, keepdims=True)
    w0 = np.where(w0 > 0, w0, 1.0)
    return c / w0 ** np.arange(n + 1)


def routh_hurwitz(coeffs: ArrayLike) -> RouthResult:
    """Routh–Hurwitz test of polynomials with coefficients ``coeffs`` (…, n+1).

    Returns the number of right-half-plane roots of each polynomial and
    whether a special case (zero pivot, all-zero row) occurred.
    """
    c = normalise(coeffs)
    n = c.shape[-1] - 1
    lead = c.shape[:-1]
    m = n // 2 + 1
    upper = np.zeros(lead + (m,))
    lower = np.zeros(lead + (m,))
    even = c[..., 0::2]
    odd = c[..., 1::2]
    upper[..., : even.shape[-1]] = even
    lower[..., : odd.shape[-1]] = odd
    first = np.empty(lead + (n + 1,))
    first[..., 0] = upper[..., 0]
    zero_row = np.zeros(lead, dtype=bool)
    zero_pivot = np.zeros(lead, dtype=bool)
    # Column weights for the auxiliary-polynomial derivative: the row of
    # power p holds s^p, s^(p-2), …; d/ds multiplies entry j by (p − 2j).
    j = np.arange(m)
    for row in range(1, n + 1):
        power = n - row  # power of s of the row being finished (`lower`)
        scale = np.maximum(np.max(np.abs(upper), axis=-1), np.max(np.abs(lower), axis=-1))
        scale = np.where(scale > 0, scale, 1.0)
        all_zero = np.all(np.abs(lower) <= ZERO_RTOL * scale[..., None], axis=-1)
        if np.any(all_zero):
            deriv = upper * np.maximum(power + 1 - 2 * j, 0)
            lower = np.where(all_zero[..., None], deriv, lower)
            zero_row |= all_zero
            scale = np.maximum(scale, np.max(np.abs(lower), axis=-1))
        tiny = np.abs(lower[..., 0]) <= ZERO_RTOL * scale
        if np.any(tiny):
            lower[..., 0] = np.where(tiny, EPSILON * scale, lower[..., 0])
            zero_pivot |= tiny
        first[..., row] = lower[..., 0]
        if row == n:
            break
        nxt = np.zeros_like(upper)
        nxt[..., :-1] = (
            lower[..., :1] * upper[..., 1:] - upper[..., :1] * lower[..., 1:]
        ) / lower[..., :1]
        upper, lower = lower, nxt
    signs = np.sign(first)
    changes = np.sum(signs[..., 1:] * signs[..., :-1] < 0, axis=-1).astype(np.int16)
    return RouthResult(changes, zero_row, zero_pivot, first)


def hurwitz_determinants(coeffs: ArrayLike) -> NDArray[np.float64]:
    """Leading principal minors Δ₁…Δₙ of the Hurwitz matrix, shape (…, n).

    For a monic polynomial all roots lie in the open left half-plane iff
    every Δₖ > 0. Δₙ₋₁ = 0 is where a complex pair crosses the imaginary
    axis; Δₙ = c_n·Δₙ₋₁ and c_n = 0 is where a real root crosses zero.
    Computed from the normalised coefficients (see :func:`normalise`).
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
