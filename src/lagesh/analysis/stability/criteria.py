"""The exact crossing criteria of a characteristic polynomial, and how a crossing is
located and judged.

A root of det(sI − A) reaches the imaginary axis in two ways:

* **divergence** — a real root passes through s = 0: det A = 0 (c_n changes sign);
* **Hopf** (flutter, shimmy onset) — a complex pair ±jω crosses the axis: the
  Hurwitz determinant Δ_{n−1} changes sign with ω² = c_n·Δ_{n−3}/Δ_{n−2} > 0.

:func:`crossing_criteria` evaluates both on arrays of operating points (the
boundaries of :mod:`.boundary` are their zero curves); :func:`refine_brackets`
locates many sign changes at once (shared with the critical-value search of
:mod:`.critical`), and :func:`probe_either_side` counts the unstable roots just
either side of each crossing found.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.routh import routh_hurwitz
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import characteristic_coefficients

Array = NDArray[np.float64]
KINDS = ("hopf", "divergence")
#: How many times a probe moves out (×10) while Routh–Hurwitz cannot tell the side.
PROBE_STEPS = 5
#: Unstable-root counts at an array of operating points: (closed-RHP roots, whether a
#: root was too close to the axis to tell).
Counts = Callable[[GearModel, GearParameters], tuple[NDArray[np.int16], NDArray[np.bool_]]]


def _scaled(coeffs: Array) -> tuple[Array, Array]:
    """Monic coefficients with s rescaled by ω₀ (as :func:`.routh.normalise`), and ω₀."""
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


def crossing_criteria(model: GearModel, params: GearParameters) -> Criteria:
    """Divergence and Hopf criteria of ``model`` at every point held in ``params``."""
    a, w0 = _scaled(characteristic_coefficients(model, params))
    n = a.shape[-1] - 1
    d_n1 = _hurwitz_minor(a, n - 1)
    d_n2 = _hurwitz_minor(a, n - 2)
    d_n3 = _hurwitz_minor(a, n - 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        omega2 = a[..., n] * d_n3 / d_n2 * w0**2
    return Criteria(a[..., n], d_n1, np.where(np.isfinite(omega2), omega2, -1.0))


def routh_counts(model: GearModel, params: GearParameters
                 ) -> tuple[NDArray[np.int16], NDArray[np.bool_]]:
    """(closed-RHP root count, whether a root was too close to the axis to tell), by
    Routh–Hurwitz."""
    with np.errstate(all="ignore"):
        r = routh_hurwitz(characteristic_coefficients(model, params))
    marginal = r.zero_row | r.zero_pivot
    return (r.rhp_roots + marginal).astype(np.int16), marginal


def probe_either_side(model: GearModel,
                      at: Callable[[Array, NDArray[np.intp]], GearParameters],
                      values: Array, delta: Array, limit: Array, counts: Counts = routh_counts,
                      ) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
    """Unstable-root counts just below and just above each of ``values``.

    The probes start ``delta`` away and move out (×10 at a time, up to
    ``limit``, a fraction of the distance to the next crossing) while a root is
    still too close to the axis for the count to tell its side: next to a
    crossing of a model with a nearly undamped mode (dst7's fore-aft mode,
    ζ ≈ 2·10⁻⁴) the Routh array's entries are tiny for a while. ``counts``: how
    the roots are counted (Routh–Hurwitz by default).
    """
    d = np.minimum(np.asarray(delta, dtype=float), limit)
    every = np.arange(values.size)
    before, mb = counts(model, at(values - d, every))
    after, ma = counts(model, at(values + d, every))
    for _ in range(PROBE_STEPS):
        unsure = (mb | ma) & (d < limit)
        if not np.any(unsure):
            break
        d = np.where(unsure, np.minimum(10 * d, limit), d)
        idx = np.flatnonzero(unsure)
        b, mb_i = counts(model, at(values[idx] - d[idx], idx))
        a, ma_i = counts(model, at(values[idx] + d[idx], idx))
        before[idx], after[idx], mb[idx], ma[idx] = b, a, mb_i, ma_i
    return before, after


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
