"""The eigenvalues' verdict: each root against its own rounding error.

A single operating point is judged by :func:`eigen_bounds` (a bound on each
eigenvalue's error), :func:`eigen_verdicts` and :func:`verdict_of`; a whole
grid by :func:`classify_spectra`, against a broad band (:func:`marginal_band`)
first and by each root's own bound where a root lies inside it. Routh–Hurwitz
decides instead only where it can be trusted (:mod:`.trust`) and must agree
with these verdicts there.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

#: The broad band of whole-grid classifications: |Re λ| ≤ MARGINAL_RTOL·max(1, |λ|max).
#: A grid point with a root inside it, and every single operating point, is judged by
#: :func:`eigen_bounds` (each eigenvalue against its own rounding error).
MARGINAL_RTOL = 1e-9
#: The rounding error of a state matrix's entries, in units of eps·n·|A| (each entry is
#: computed from the parameters in a few operations; the residual adds its own).
ROUNDING_FACTOR = 8.0
EPS = float(np.finfo(float).eps)
Verdict = Literal["stable", "unstable", "marginal"]
#: Largest |entry| of a state matrix analysed (its characteristic polynomial's
#: coefficients are products of up to n entries and must stay finite).
MAX_ENTRY = 1e150


def marginal_band(eigenvalues: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Half-width of the band around Re = 0 inside which a root counts as marginal."""
    return MARGINAL_RTOL * np.maximum(1.0, np.max(np.abs(eigenvalues), axis=-1))


def eigen_bounds(A: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Eigenvalues of state matrices (…, n, n) and a bound on each one's error.

    The bound is first-order and a posteriori: with right eigenvectors x_i, left ones
    y_i (rows of X⁻¹, so y_iᴴx_i = 1), residual r_i = A·x_i − λ_i·x_i and entries of A
    known to δ = ROUNDING_FACTOR·n·eps·|A|,

        |Δλ_i| ≤ |y_i|ᵀ·(|r_i| + δ·|x_i|).

    It measures each eigenvalue against what its own eigenvectors touch, so it does
    not change under a diagonal similarity (units of the states): a root of
    −4·10⁻⁶ 1/s beside one of −3·10⁸ 1/s (V → 0) is resolved, where a band
    relative to the largest |λ| would swallow it. Where the error discs of m
    eigenvalues overlap (a multiple root: eigenvectors nearly dependent) the Hölder
    bound ‖A‖·(δ/‖A‖)^(1/m) is used if larger. Non-finite matrices get nan eigenvalues and
    infinite bounds.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[-1]
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    A = np.where(valid[..., None, None], A, 0.0)
    with np.errstate(all="ignore"):
        w, X = np.linalg.eig(A)
        try:
            Y = np.linalg.inv(X)
        except np.linalg.LinAlgError:
            Y = np.linalg.pinv(X)
        R = A @ X - X * w[..., None, :]
        absA = np.abs(A)
        delta = ROUNDING_FACTOR * n * EPS * (absA @ np.abs(X))
        first = np.einsum("...ij,...ji->...i", np.abs(Y), np.abs(R) + delta)
        norm = np.sqrt(np.sum(absA**2, axis=(-2, -1)))[..., None] if n else 0.0
        # First-order theory holds while an eigenvalue's error disc holds no other
        # eigenvalue. Where m of them overlap (a multiple root, nearly dependent
        # eigenvectors) they can move by up to ‖A‖·(δ/‖A‖)^(1/m) (Hölder): the larger
        # of the two is used.
        first = np.where(np.isfinite(first), first, np.inf)
        tol = ROUNDING_FACTOR * n * EPS
        reach = np.maximum(first[..., :, None], first[..., None, :])
        cluster = np.sum(np.abs(w[..., :, None] - w[..., None, :]) <= reach, axis=-1)
        holder = norm * tol ** (1.0 / np.maximum(cluster, 1))
        err = np.where(cluster > 1, np.maximum(first, holder), first)
    w = np.where(valid[..., None], w, np.nan)
    err = np.where(valid[..., None] & np.isfinite(err), err, np.inf)
    return w, err


def eigen_verdicts(w: NDArray[np.complex128], err: NDArray[np.float64]
                   ) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
    """(surely unstable roots, marginal roots) of each spectrum from :func:`eigen_bounds`.

    A root is unstable when Re λ > its error bound, marginal when |Re λ| is within it:
    the sign of its real part cannot be told in double precision.
    """
    with np.errstate(invalid="ignore"):
        re = w.real
        unstable = np.sum(re > err, axis=-1).astype(np.int16)
        marginal = np.sum(~(re > err) & ~(re < -err), axis=-1).astype(np.int16)
    return unstable, marginal


def verdict_of(unstable: int, marginal: int) -> Verdict:
    """The one verdict: unstable if a root is surely in the right half-plane, else
    marginal if one is within its rounding error of the axis, else stable."""
    return "unstable" if unstable else "marginal" if marginal else "stable"


def classify_spectra(A: NDArray[np.float64], ev: NDArray[np.complex128] | None = None
                     ) -> tuple[NDArray[np.bool_], NDArray[np.int16], NDArray[np.float64]]:
    """(stable, roots not surely stable, largest real part) of state matrices (…, n, n):
    the eigenvalue map's classification, the same as :func:`~.verdict.point_stability`'s verdict.

    Every point is first judged against the broad band of :func:`marginal_band`
    (relative to its largest |λ|); a point with a root inside that band — near
    the axis, or beside a much larger root (V → 0) — is judged again by each
    root's own error bound (:func:`eigen_bounds`): stable when every real part is
    surely negative. ``ev`` are the eigenvalues if computed already. Non-finite
    matrices: not stable, −1 roots (not analysable), nan.
    """
    A = np.asarray(A, dtype=float)
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    if ev is None:
        with np.errstate(all="ignore"):
            ev = np.linalg.eigvals(np.where(valid[..., None, None], A, 0.0))
    re = ev.real
    band = marginal_band(ev)[..., None]
    unstable = np.sum(re >= -band, axis=-1).astype(np.int16)
    near = valid & np.any(np.abs(re) <= band, axis=-1)
    if np.any(near):
        w, err = eigen_bounds(A[near])
        surely, marginal = eigen_verdicts(w, err)
        unstable[near] = surely + marginal
    unstable = np.where(valid, unstable, -1).astype(np.int16)
    return (unstable == 0) & valid, unstable, np.where(valid, re.max(axis=-1), np.nan)
