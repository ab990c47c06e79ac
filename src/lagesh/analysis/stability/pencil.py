"""Every stability change along a parameter, found exactly when A depends on it polynomially.

Sampling a stability criterion over a range can step over a narrow unstable
interval (a shimmy band 5 cm wide in a caster-length range of ±10 km). When
the state matrix is a Laurent polynomial in the swept parameter p,

    A(p) = Σ_{k=d0}^{d1} p^k · A_k        (the thesis models: d0 ≥ −1, d1 ≤ 1),

every crossing is a root of a *polynomial eigenvalue problem*, and all of
them are found at once, wherever they are in the range:

* **divergence** (a real root through 0): det A(p) = 0, i.e. p^(−d0)·A(p)
  is singular;
* **Hopf** (a pair ±jω through the axis): λ_i + λ_j = 0 for two eigenvalues
  of A, i.e. the *bialternate product* 2A⊙I — whose eigenvalues are all the
  sums λ_i + λ_j, i < j — is singular. It is linear in A, so it inherits the
  Laurent form (Guckenheimer, Myers & Sturmfels 1997, "Computing Hopf
  bifurcations I").

A polynomial matrix P(p) = Σ C_k p^k is singular at p = r exactly when the
Möbius-transformed Q(μ) = μ^m·P(p0 + 1/μ), whose leading coefficient P(p0)
is regular for a p0 that is no root, is singular at μ = 1/(r − p0); Q's
block-companion matrix gives all of them as one standard eigenvalue
problem, batched over many lines at once (a map's sampling lines). Its real
finite roots in the range are the candidates, which the callers confirm and
refine (:mod:`.critical`: on the eigenvalues themselves).

The pencil is first written in the scaled variable q = p/s (|q| ≤ 1 on the
range) and equilibrated by a two-sided diagonal scaling (which moves no
singular point), so that an entry of 1 beside one of 10¹⁰ (a caster length of
10 km) does not make every Möbius centre look singular; a line without a
regular centre is solved by QZ on the companion linearisation. Over ranges
spanning decades the callers solve one piece per decade
(:func:`.crossing_search.search_pieces`): within a piece every term has its own size.

Whether A(p) has that form is established numerically: the coefficients are
fitted at a few values of p and the fit is verified at others to 1e-9 of
each entry's own terms. Models whose A depends on p otherwise (a
trigonometric rake angle, an equilibrium that moves with p) are searched by
sampling instead, with a stated resolution.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from math import comb

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: p values (k,) → matrices (..., k, n, n): one line, or many lines at once.
MatrixOf = Callable[[Array], Array]

#: Laurent degree ranges tried, simplest first.
DEGREES: tuple[tuple[int, int], ...] = ((0, 1), (-1, 1), (0, 2), (-2, 2))
#: A fit is accepted when every entry matches to this fraction of its terms' size.
FIT_RTOL = 1e-9
#: A root μ of the transformed pencil is real when |Im| ≤ this × |μ|.
REAL_RTOL = 1e-7
#: Where (as a fraction of the range) the Möbius centre p0 is first tried.
CENTRES = (0.318309886, 0.577215665, 0.141421356)


@dataclass(frozen=True)
class LaurentMatrix:
    """A(p) = Σ_k p^k · coeffs[..., k − low, :, :] (leading axes: lines)."""

    low: int
    coeffs: Array  #: (..., high − low + 1, n, n)
    fits: NDArray[np.bool_]  #: (...,) lines whose fit was verified

    @property
    def high(self) -> int:
        return self.low + self.coeffs.shape[-3] - 1

    def __call__(self, p: Array) -> Array:
        """A at p (k,) for every line: (..., k, n, n)."""
        powers = np.stack([np.asarray(p, dtype=float) ** k
                           for k in range(self.low, self.high + 1)], axis=-1)  # (k, K)
        return np.einsum("pk,...kij->...pij", powers, self.coeffs)

    def magnitude(self, p: Array) -> Array:
        """Σ_k |p^k · A_k| entrywise: the size an entry's rounding is measured against."""
        powers = np.stack([np.abs(np.asarray(p, dtype=float)) ** k
                           for k in range(self.low, self.high + 1)], axis=-1)
        return np.einsum("pk,...kij->...pij", powers, np.abs(self.coeffs))


def _probe_points(lo: float, hi: float, count: int, geometric: bool = False) -> Array:
    """``count`` distinct, irregularly spread values in [lo, hi] (spread evenly in
    log |p| if ``geometric`` — for negative powers, on a range of one sign)."""
    frac = np.clip((np.arange(count) + 0.5) / count + 0.11 * np.sin(7.3 * np.arange(count)),
                   0.02, 0.98)
    if geometric and lo * hi > 0:
        return np.sign(lo) * abs(lo) * (hi / lo) ** frac
    return lo + (hi - lo) * frac


def fit_laurent(matrix_of: MatrixOf, lo: float, hi: float) -> LaurentMatrix | None:
    """A(p) on [lo, hi] as a Laurent polynomial in p, verified line by line.

    Returns the first degree range of :data:`DEGREES` that fits at least one
    line (``fits`` says which), or None if none fits any (A depends on p in
    another way). Negative powers are not tried on a range containing 0.
    """
    for d0, d1 in DEGREES:
        if d0 < 0 and lo <= 0 <= hi:
            continue
        k = d1 - d0 + 1
        fit_p = _probe_points(lo, hi, k + 1, d0 < 0)
        check_p = _probe_points(lo, hi, 2 * k + 3, d0 < 0)[1::2]
        with np.errstate(all="ignore"):
            A_fit = np.asarray(matrix_of(fit_p), dtype=float)
            A_check = np.asarray(matrix_of(check_p), dtype=float)
        if not (np.all(np.isfinite(A_fit)) and np.all(np.isfinite(A_check))):
            return None
        lead, n = A_fit.shape[:-3], A_fit.shape[-1]
        # Fitted in q = p/s (|q| ≤ 1): the Vandermonde matrix stays O(1) however far
        # the range is from 1 (V = 1e-6…1e-5, e = 1e5…1e6).
        s = max(abs(lo), abs(hi)) if d0 >= 0 else math.sqrt(abs(lo) * abs(hi))
        V = np.stack([(fit_p / s)**j for j in range(d0, d1 + 1)], axis=-1)  # (k + 1, k)
        col = np.max(np.abs(V), axis=0)
        rhs = np.moveaxis(A_fit, -3, 0).reshape(len(fit_p), -1)
        try:
            sol, *_ = np.linalg.lstsq(V / col, rhs, rcond=None)  # (k, lines·n·n)
        except np.linalg.LinAlgError:
            return None
        with np.errstate(all="ignore"):
            sol = sol / (col * s ** np.arange(d0, d1 + 1, dtype=float))[:, None]
        if not np.all(np.isfinite(sol)):
            return None
        coeffs = np.moveaxis(sol.reshape((k, *lead, n, n)), 0, -3)
        laurent = LaurentMatrix(d0, coeffs, np.ones(lead, dtype=bool))
        err = np.abs(laurent(check_p) - A_check)
        ok = np.all(err <= FIT_RTOL * (laurent.magnitude(check_p) + 1e-300), axis=(-3, -2, -1))
        if np.any(ok):
            return LaurentMatrix(d0, coeffs, ok)
    return None


@cache
def _bialternate_index(n: int) -> tuple[NDArray[np.intp], ...]:
    """Index arrays of 2A⊙I's entries as ± entries of A (see :func:`bialternate`)."""
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    rows, cols, src_i, src_j, sign = [], [], [], [], []
    for r, (i, j) in enumerate(pairs):
        for c, (k, l) in enumerate(pairs):
            for cond, a, b, s in ((l == j, i, k, 1), (l == i, j, k, -1),
                                  (k == i, j, l, 1), (k == j, i, l, -1)):
                if cond:
                    rows.append(r)
                    cols.append(c)
                    src_i.append(a)
                    src_j.append(b)
                    sign.append(s)
    return tuple(np.array(v, dtype=np.intp) for v in (rows, cols, src_i, src_j, sign))


def bialternate(A: Array) -> Array:
    """2A⊙I of square matrices (…, n, n): eigenvalues λ_i + λ_j (i < j), size n(n−1)/2.

    On the basis e_i ∧ e_j (i < j): (A⊗I + I⊗A)(e_k ∧ e_l) = (A e_k) ∧ e_l + e_k ∧ (A e_l).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[-1]
    m = n * (n - 1) // 2
    rows, cols, src_i, src_j, sign = _bialternate_index(n)
    out = np.zeros(A.shape[:-2] + (m * m,))
    np.add.at(out, (..., rows * m + cols), sign * A[..., src_i, src_j])
    return out.reshape(A.shape[:-2] + (m, m))


def pencil_real_roots(coeffs: Array, lo: float, hi: float) -> list[Array]:
    """For each line: the real p in [lo, hi] where Σ_k p^k · coeffs[..., k, :, :] is singular.

    ``coeffs`` has shape (L, m + 1, N, N) (or (m + 1, N, N) for one line); the
    result is one ascending array per line.
    """
    C = np.asarray(coeffs, dtype=float)
    single = C.ndim == 3
    if single:
        C = C[None]
    L, m1, N = C.shape[0], C.shape[1], C.shape[-1]
    m = m1 - 1
    if m == 0:
        return [np.zeros(0)] * (1 if single else L)
    span = hi - lo
    # Scale p so that the pencil's terms are of one size: p = s·q.
    s = max(abs(lo), abs(hi), 1e-300)
    powers = s ** np.arange(m1)
    C = C * powers[None, :, None, None]
    C = equilibrate(C)
    out: list[Array | None] = [None] * L
    todo = np.arange(L)
    for centre in CENTRES:
        if todo.size == 0:
            break
        q0 = (lo + centre * span) / s
        # Q(μ) = Σ_j μ^{m−j} D_j, D_j = Σ_{k ≥ j} binom(k, j) q0^{k−j} C_k; D_0 = P(q0).
        D = np.stack([sum(comb(k, j) * q0 ** (k - j) * C[todo, k] for k in range(j, m1))
                      for j in range(m1)], axis=1)
        lead = D[:, 0]
        inv = _inverses(lead)
        with np.errstate(all="ignore"):  # 1-norm condition number, from the inverse itself
            cond = (np.max(np.sum(np.abs(lead), axis=-2), axis=-1)
                    * np.max(np.sum(np.abs(inv), axis=-2), axis=-1))
        good = np.isfinite(cond) & (cond < 1e12)
        if not np.any(good):
            continue
        idx, D, inv = todo[good], D[good], inv[good]
        comp = np.zeros((idx.size, m * N, m * N))
        for b in range(m - 1):
            comp[:, (b + 1) * N:(b + 2) * N, b * N:(b + 1) * N] = np.eye(N)
        for j in range(1, m1):  # first block row: −D_0⁻¹·D_j
            comp[:, 0:N, (j - 1) * N:j * N] = -inv @ D[:, j]
        mu = np.linalg.eigvals(comp)
        for row, line in enumerate(idx):
            u = mu[row]
            u = u[(np.abs(u) > 1e-300) & (np.abs(u.imag) <= REAL_RTOL * np.abs(u))]
            r = np.sort((q0 + 1.0 / u.real) * s)
            out[line] = r[(r >= lo - 1e-9 * span) & (r <= hi + 1e-9 * span)]
        todo = todo[~good]
    for line in todo:  # no regular centre: the generalized (QZ) eigenvalues of the pencil
        out[line] = _qz_real_roots(C[line], lo / s, hi / s) * s
    result = [np.zeros(0) if r is None else r for r in out]
    return result[:1] if single else result


def _inverses(M: Array) -> Array:
    """Inverses of square matrices (L, N, N); nan for a singular one."""
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        out = np.full(M.shape, np.nan)
        for i, Mi in enumerate(M):
            try:
                out[i] = np.linalg.inv(Mi)
            except np.linalg.LinAlgError:
                pass
        return out


def equilibrate(C: Array, sweeps: int = 8) -> Array:
    """Two-sided diagonal scaling D₁·C_k·D₂ of pencils (L, m + 1, N, N), powers of two.

    Rows and columns of Σ_k |C_k| are brought to comparable size (max-norm
    equilibration, alternated), which changes no singular value of p — det(D₁PD₂) = 0
    exactly where det P = 0 — but keeps an entry of 1 beside one of 10¹⁰ (a huge caster
    length) from making every Möbius centre look singular. The result is normalised
    to largest entry 1 per line.
    """
    C = np.array(C, dtype=float)
    for _ in range(sweeps):
        M = np.sum(np.abs(C), axis=1)  # (L, N, N)
        r = np.max(M, axis=2)
        r = np.where(r > 0, 2.0 ** -np.round(np.log2(np.where(r > 0, r, 1.0))), 1.0)
        C = C * r[:, None, :, None]
        M = np.sum(np.abs(C), axis=1)
        c = np.max(M, axis=1)
        c = np.where(c > 0, 2.0 ** -np.round(np.log2(np.where(c > 0, c, 1.0))), 1.0)
        C = C * c[:, None, None, :]
        if np.all(np.abs(np.log2(np.where(r > 0, r, 1))) <= 1) and \
                np.all(np.abs(np.log2(np.where(c > 0, c, 1))) <= 1):
            break
    return C / np.maximum(np.max(np.abs(C), axis=(1, 2, 3), keepdims=True), 1e-300)


def _qz_real_roots(C: Array, lo: float, hi: float) -> Array:
    """Real q in [lo, hi] where Σ_k q^k C_k (m + 1, N, N) is singular: the first companion
    linearisation's generalized eigenvalues by QZ (no regular point needed)."""
    import scipy.linalg

    m1, N = C.shape[0], C.shape[-1]
    m = m1 - 1
    X = np.eye(m * N)
    X[-N:, -N:] = C[m]
    Y = np.zeros((m * N, m * N))
    for b in range(m - 1):
        Y[b * N:(b + 1) * N, (b + 1) * N:(b + 2) * N] = -np.eye(N)
    for k in range(m):
        Y[-N:, k * N:(k + 1) * N] = C[k]
    # (q·X + Y)·[v; q·v; …] = 0  ⇔  Σ q^k C_k v = 0
    try:
        alpha, beta = scipy.linalg.eigvals(-Y, X, homogeneous_eigvals=True)
    except (np.linalg.LinAlgError, ValueError):
        return np.zeros(0)
    with np.errstate(all="ignore"):
        q = alpha / beta
    span = hi - lo
    ok = np.isfinite(q) & (np.abs(q.imag) <= REAL_RTOL * np.maximum(np.abs(q), span))
    r = np.sort(q[ok].real)
    return r[(r >= lo - 1e-9 * span) & (r <= hi + 1e-9 * span)]


def crossing_candidates(laurent: LaurentMatrix, lo: float, hi: float) -> list[dict[str, Array]]:
    """For each line: every p in [lo, hi] where A(p) may have a root on the imaginary axis.

    ``"divergence"``: det A(p) = 0; ``"hopf"``: 2A(p)⊙I singular (a pair λ_i + λ_j = 0,
    which includes real pairs ±r — the caller keeps those with ω² > 0). Lines whose
    Laurent fit failed get empty arrays (their caller must search them otherwise).
    """
    # p^(−low)·A(p) = Σ_k p^k · coeffs[k]: a polynomial with the same roots in range
    # (which excludes p = 0 whenever low < 0).
    coeffs = laurent.coeffs.reshape((-1, *laurent.coeffs.shape[-3:]))
    div = pencil_real_roots(coeffs, lo, hi)
    hopf = pencil_real_roots(bialternate(coeffs), lo, hi)
    fits = laurent.fits.reshape(-1)
    empty = np.zeros(0)
    return [{"divergence": d if ok else empty, "hopf": h if ok else empty}
            for d, h, ok in zip(div, hopf, fits)]
