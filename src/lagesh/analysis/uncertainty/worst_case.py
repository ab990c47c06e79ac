"""The worst case of a robust sweep: the largest real part over its samples, exactly.

Eigenvalues cost about 40 times a Routh verdict, so not every sample gets
them: each sample's characteristic polynomial, shifted to the worst real part
found so far (p(s + α*), :func:`taylor_shift`), is tested by the same Routh
recurrence, and only the samples that may exceed α* — a few per swept value —
are given eigenvalues (:func:`max_real_parts`). :class:`WorstCase` keeps the
running maximum of each swept value, exact up to a relative :data:`WORST_RTOL`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.routh import first_column_sign_changes
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]
#: Samples per swept value given eigenvalues before the shifted Routh screen starts.
WORST_SEED_SAMPLES = 16
#: The worst case is exact up to this relative margin (the screen's shift above α*).
WORST_RTOL = 1e-9


def taylor_shift(cols: Sequence[Array], alpha: Array) -> list[Array]:
    """Coefficients of p(s + α) from those of p(s) (highest power first), α broadcasting."""
    c = [np.asarray(x, dtype=float) for x in cols]
    n = len(c) - 1
    with np.errstate(all="ignore"):
        for i in range(n):
            for j in range(1, n + 1 - i):
                c[j] = c[j] + alpha * c[j - 1]
    return c


def max_real_parts(model: GearModel, grid: GearParameters) -> Array:
    """Largest real part of the eigenvalues at every point of a 1-D ``grid`` (NaN where the
    state matrix is not finite)."""
    with np.errstate(all="ignore"):
        A, _ = model.state_matrices(grid)
    A = A.reshape((-1,) + A.shape[-2:])
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    out = np.full(A.shape[0], np.nan)
    if np.any(valid):
        out[valid] = np.linalg.eigvals(A[valid]).real.max(axis=-1)
    return out


class WorstCase:
    """The running worst case (largest real part) of each swept value."""

    def __init__(self, n: int) -> None:
        self.real = np.full(n, -np.inf)
        self.sample = np.full(n, -1, dtype=np.int64)  #: index into the 2N rows of [A; B]
        self.eigen_evaluations = 0

    def offer(self, model: GearModel, params: GearParameters, name: str, values: Array,
              X: Array, names: Sequence[str], iv: NDArray[np.intp], ir: NDArray[np.intp],
              v0: int, r_offset: int) -> None:
        """Give eigenvalues to the candidates (value ``v0 + iv``, row ``ir`` of ``X``)."""
        if iv.size == 0:
            return
        grid = params.replace(**{name: values[v0 + iv]},
                              **{n: X[ir, j] for j, n in enumerate(names)})
        alpha = np.nan_to_num(max_real_parts(model, grid), nan=-np.inf)
        self.eigen_evaluations += int(iv.size)
        gv = v0 + iv
        best = self.real.copy()
        np.maximum.at(best, gv, alpha)
        better = (alpha == best[gv]) & (alpha > self.real[gv])
        if np.any(better):
            first_v, first = np.unique(gv[better], return_index=True)
            self.real[first_v] = best[first_v]
            self.sample[first_v] = r_offset + ir[better][first]

    def take(self, alpha: Array, v0: int, rows: NDArray[np.intp], r_offset: int) -> None:
        """Update the worst case with the largest real parts ``alpha`` (values ``v0…`` ×
        ``rows``) of a chunk classified by eigenvalues."""
        a = np.where(np.isfinite(alpha), alpha, -np.inf)
        self.eigen_evaluations += int(a.size)
        best = np.argmax(a, axis=1)
        top = a[np.arange(a.shape[0]), best]
        vs = slice(v0, v0 + a.shape[0])
        better = top > self.real[vs]
        self.real[vs] = np.where(better, top, self.real[vs])
        self.sample[vs] = np.where(better, r_offset + rows[best], self.sample[vs])

    def screen(self, model: GearModel, params: GearParameters, name: str, values: Array,
               X: Array, names: Sequence[str], cols: list[Array], valid: NDArray[np.bool_],
               v0: int, rows: NDArray[np.intp], r_offset: int) -> None:
        """Update the worst case with one chunk (values ``v0…``, rows ``rows`` of ``X``)."""
        nv = cols[0].shape[0]
        vs = slice(v0, v0 + nv)
        unseeded = ~np.isfinite(self.real[vs])
        if np.any(unseeded):  # eigenvalues of a few samples give the screen its first α*
            m0 = min(rows.size, WORST_SEED_SAMPLES)
            iv, jr = np.nonzero(unseeded[:, None] & valid[:, :m0])
            self.offer(model, params, name, values, X, names, iv, rows[jr], v0, r_offset)
            unseeded = ~np.isfinite(self.real[vs])
        thr = self.real[vs]
        shift = np.where(unseeded, 0.0, thr + WORST_RTOL * (1.0 + np.abs(thr)))[:, None]
        changes, decided = first_column_sign_changes(taylor_shift(cols, shift))
        maybe = (~(decided & (changes == 0)) | unseeded[:, None]) & valid
        iv, jr = np.nonzero(maybe)
        self.offer(model, params, name, values, X, names, iv, rows[jr], v0, r_offset)

