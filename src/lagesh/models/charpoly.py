"""Characteristic polynomials of many matrices at once (batched, numpy only).

det(sI − A) and adj(sI − A) of stacked matrices by the Faddeev–LeVerrier
recurrence on an exactly balanced, power-of-two scaled copy (n ≤ ~10 here):
the numeric path for models without a closed form or a small symbolic
characteristic polynomial, and the closed loops of the envelope maps.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Osborne balancing sweeps before Faddeev–LeVerrier.
BALANCE_SWEEPS = 2


def balance(M: ArrayLike, sweeps: int = BALANCE_SWEEPS) -> NDArray[np.float64]:
    """D⁻¹·M·D with D diagonal powers of two (exact) equalising row and column norms.

    Vectorised Osborne iteration over the leading axes; the eigenvalues (and
    the characteristic polynomial) are unchanged, only rounding improves.
    """
    return _balance(M, sweeps)[0]


def _balance(M: ArrayLike, sweeps: int = BALANCE_SWEEPS) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(D⁻¹·M·D, diag D) — see :func:`balance`."""
    M = np.array(M, dtype=float, copy=True)
    n = M.shape[-1]
    d = np.ones(M.shape[:-1])
    off = ~np.eye(n, dtype=bool)
    for _ in range(sweeps):
        for i in range(n):
            c = np.sum(np.abs(M[..., :, i]) * off[:, i], axis=-1)
            r = np.sum(np.abs(M[..., i, :]) * off[i, :], axis=-1)
            ok = (c > 0) & (r > 0)
            ratio = np.where(ok, r, 1.0) / np.where(ok, c, 1.0)
            f = np.exp2(np.round(0.5 * np.log2(ratio)))
            M[..., :, i] *= f[..., None]
            M[..., i, :] /= f[..., None]
            d[..., i] *= f
    return M, d


def faddeev_leverrier(A: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """det(sI − A) and adj(sI − A) of stacked matrices (…, n, n), batched.

    Returns ``(coeffs, adj)``: ``coeffs`` (…, n+1) highest power first, and
    ``adj`` (…, n, n, n) with adj(sI − A) = Σₖ adj[..., k, :, :]·s^(n−1−k).
    The recurrence (c_k = −tr(A·M_k)/k, M_{k+1} = A·M_k + c_k·I) runs on
    the balanced matrix scaled by a power of two to O(1) entries, both
    exact transformations that are undone afterwards; n ≤ 7 here.
    """
    Ab, d = _balance(A)
    n = Ab.shape[-1]
    w = np.max(np.abs(Ab), axis=(-2, -1))
    w = np.exp2(np.ceil(np.log2(np.where(w > 0, w, 1.0))))
    Ab = Ab / w[..., None, None]
    lead = Ab.shape[:-2]
    coeffs = np.empty(lead + (n + 1,))
    coeffs[..., 0] = 1.0
    adj = np.empty(lead + (n, n, n))
    eye = np.eye(n)
    Mk = np.broadcast_to(eye, Ab.shape).copy()
    for k in range(1, n + 1):
        adj[..., k - 1, :, :] = Mk
        AM = Ab @ Mk
        ck = -np.trace(AM, axis1=-2, axis2=-1) / k
        coeffs[..., k] = ck
        Mk = AM + ck[..., None, None] * eye
    wk = w[..., None] ** np.arange(n + 1)
    coeffs *= wk
    adj *= wk[..., :n, None, None]
    # adj(sI − A) = D·adj(sI − D⁻¹AD)·D⁻¹
    adj *= d[..., None, :, None] / d[..., None, None, :]
    return coeffs, adj


def characteristic_polynomials(M: ArrayLike) -> NDArray[np.float64]:
    """Coefficients of det(sI − M), highest power first, for stacked matrices (…, n, n)."""
    return faddeev_leverrier(M)[0]
