"""Eigenvalue verdicts of a whole map plane without an eigen-decomposition at every point.

A map of a 20-state model on a 1000 × 1000 grid costs, by batched
:func:`numpy.linalg.eigvals`, about two minutes on this kind of machine. Yet
away from the stability boundary (and from the curves where a further mode
crosses the axis) the verdict of neighbouring points is the same, and that
can be *proved* from one eigen-decomposition per block of points:

**Blocks.** The grid is cut into tiles of :data:`TOP` rows × a few hundred
columns (the Jacobian's entries of one tile are evaluated once and kept,
about :data:`TILE_ENTRIES` numbers: memory stays bounded whatever the grid;
where f(guess, p) ≡ 0 symbolically the Jacobian is evaluated directly, with
no Newton iteration), each tile into blocks of 32, 16, 8, 4 and 2 points a
side. At a block's centre c (a grid point) A(c)
is decomposed, A(c)·V = V·Λ, W = V⁻¹. Every matrix below is first balanced
by one fixed diagonal similarity (power-of-two Osborne scaling of A at the
plane's centre; eigenvalues unchanged).

**A linear model of the block.** Two matrices A_x, A_y — the secants
through the block's edge points on the centre's row and column (any choice
is sound; a good one makes the remainder small) — give
A(p) = A(c) + Δx·A_x + Δy·A_y + R(p), with Δx, Δy the point's offset from
the centre in grid steps and ‖R(p)‖_F computed at every point (expanded
from ‖A(p) − A(c)‖² and the model's terms, with an allowance for the
expansion's rounding). Then, with P = W·A_x·V, Q = W·A_y·V and E₀ = W·A(c)·V − Λ
(the decomposition's own residual),

    W·A(p)·V = Λ + E₀ + Δx·P + Δy·Q + W·R(p)·V,

a matrix similar to A(p). **Gershgorin** on its row i: every eigenvalue of
A(p) lies in a disk of centre z_i = λ_i + E₀,ii + Δx·P_ii + Δy·Q_ii (the
first-order motion of λ_i) and radius
ρ_i = Σ_{j≠i}(|E₀,ij| + |Δx|·|P_ij| + |Δy|·|Q_ij|) + n·‖W_i‖₂·‖R(p)‖_F
(‖V‖_F = √n, unit eigenvectors; plus a rounding allowance, and the
effect of W being V⁻¹ only to rounding, from the computed W·V − I).

**The certificate.** Along A(c) + t·(A(p) − A(c)), t ∈ [0, 1], the disks'
real extents move linearly (their radii at most linearly) in t. If at t = 0
and t = 1 every disk lies strictly on one side of the line
Re s = −band (the eigenvalue method's marginal band), no eigenvalue of
any matrix on the path lies on that line, so A(p) has exactly as many
eigenvalues right of it as A(c): the eigenvalue verdict and the count of
unstable roots at p are those at c. Points not certified go down to the
next, smaller block; after blocks of 2 the rest get their eigenvalues
directly (batched :func:`numpy.linalg.eigvals`, as the eigenvalue map).
The work then grows with the length of the curves where a root crosses the
axis, not with the area.

Points where the model has no equilibrium (a non-finite linearisation) get
``unstable_roots = −1``, as in the eigenvalue map.

**max_real.** Exact (the largest real part of the computed eigenvalues)
where eigenvalues were computed — block centres and the directly decided
points — and NaN where the verdict was certified by the bound;
:class:`CertifiedGrid` says which is which (``exact``).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.spectra import classify_spectra, marginal_band
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearModel, GearParameters
from lagesh.models.charpoly import _balance

#: Eigenvalue maps of models with at least this many states use the certified method
#: (smaller ones keep one batched eigen-decomposition per point: cheap, and max_real
#: exact everywhere).
CERTIFIED_MIN_STATES = 9
#: ... on grids of at least this many points (the blocks' fixed costs dominate below).
CERTIFIED_MIN_POINTS = 1024
#: Block sizes (points a side), coarsest first; the tile height is the first.
LEVELS = (32, 16, 8, 4, 2)
TOP = LEVELS[0]
#: Jacobian entries (non-constant entries × points) held per tile (≈ 32 MB).
TILE_ENTRIES = 1 << 22
EPS = float(np.finfo(float).eps)
#: Rounding allowance of the certificate, in units of eps·n·‖W_i‖·‖V‖_F·‖A‖_F.
ROUNDING_ALLOWANCE = 64.0


@dataclass
class CertifiedGrid:
    """Eigenvalue verdicts of every point of a grid (rows follow y, columns x)."""

    stable: NDArray[np.bool_]
    unstable_roots: NDArray[np.int16]  #: roots with Re ≥ −band; −1: not analysable
    max_real: NDArray[np.float64]  #: exact where ``exact``, NaN elsewhere
    exact: NDArray[np.bool_]  #: eigenvalues computed at this point
    certified: dict[int, int] = field(default_factory=dict)  #: block size → points it decided
    direct: int = 0  #: points given eigenvalues because no block could decide them
    centres: int = 0  #: block centres decomposed

    @property
    def eigen_points(self) -> int:
        """Points whose eigenvalues were computed (centres and direct)."""
        return int(np.count_nonzero(self.exact))


def uses_certified(model: GearModel, points: int | None = None) -> bool:
    """Whether an eigenvalue map of ``model`` (of ``points`` points) uses the certified method
    (below :data:`CERTIFIED_MIN_POINTS` one batched decomposition per point is cheaper)."""
    return model.n_states >= CERTIFIED_MIN_STATES and (
        points is None or points >= CERTIFIED_MIN_POINTS)


def _eigen_rows(A: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.int16],
                                                 NDArray[np.float64]]:
    """(stable, unstable roots, max real) of matrices (K, n, n) — exactly the eigenvalue
    map's classification (:func:`~lagesh.analysis.stability.verdict.grid_stability`)."""
    return classify_spectra(A)


def balancing_weights(m: GearModel, params: GearParameters, x: GridAxis,
                      y: GridAxis) -> NDArray[np.float64]:
    """(n, n) factors d_j/d_i of the balancing D⁻¹·A·D, from A at the plane's centre
    (ones where it is not finite)."""
    n = m.n_states
    centre = params.replace(**{x.name: float(x.values[x.n // 2]),
                               y.name: float(y.values[y.n // 2])})
    with np.errstate(all="ignore"):
        A = np.asarray(m.state_matrices(centre)[0], dtype=float).reshape(n, n)
    if not np.all(np.isfinite(A)):
        return np.ones((n, n))
    _, d = _balance(A[None])
    d = d[0]
    return d[None, :] / d[:, None]


_equilibrium_known: dict[str, bool] = {}


def _guess_is_equilibrium(m: GearModel) -> bool:
    """Whether f(guess, p, 0) ≡ 0 symbolically (a linear homogeneous model, usually): then
    the equilibrium is the guess at every parameter value, and the Jacobian can be
    evaluated without Newton or a residual check."""
    key = m.source.sha256
    if key not in _equilibrium_known:
        import sympy as sp

        c = m.compiled
        subs = {sp.Symbol(s, real=True): (sp.Integer(0) if g == 0 else sp.Float(float(g)))
                for s, g in zip(m.states, m._guess())}
        if m.input:
            subs[sp.Symbol(m.input, real=True)] = sp.Integer(0)
        try:
            known = bool(c.expressions) and all(
                c.expressions[s].xreplace(subs) == 0 for s in m.states)
        except Exception:  # noqa: BLE001 — any failure: not known, use the general path
            known = False
        _equilibrium_known[key] = known
    return _equilibrium_known[key]


def _jacobian_entries(m: GearModel, grid: GearParameters) -> list[object]:
    """The Jacobian's entries at the equilibrium of every point of ``grid`` (NaN where none)."""
    if m.closed is None and _guess_is_equilibrium(m):
        args = [float(g) for g in m._guess()] + m._arguments(grid) + [0.0]
        with np.errstate(all="ignore"):
            return list(m.compiled.jacobian(*args))
    with np.errstate(all="ignore"):
        return list(m.linearise(grid).jacobian)


BLOCK_POINTS = TOP * TOP


class _Buffers:
    """Scratch arrays reused from tile to tile (fresh ones of tens of MB cost page faults)."""

    def __init__(self) -> None:
        self._arrays: dict[str, NDArray[np.float64]] = {}

    def get(self, name: str, shape: tuple[int, ...]) -> NDArray[np.float64]:
        size = int(np.prod(shape))
        a = self._arrays.get(name)
        if a is None or a.size < size:
            a = self._arrays[name] = np.empty(size)
        return a[:size].reshape(shape)


class _Tile:
    """The balanced Jacobian of one tile of ``TOP`` rows × ``w`` columns of points, stored by
    column block of TOP × TOP points (point f = bc·TOP² + r·TOP + c for column block bc,
    row r and column c inside it: the coarsest blocks are contiguous), each non-constant
    entry one contiguous row of ``J``."""

    def __init__(self, m: GearModel, grid: GearParameters, w: int,
                 weights: NDArray[np.float64], buffers: _Buffers) -> None:
        n = m.n_states
        jacobian = _jacobian_entries(m, grid)
        flat_w = weights.reshape(-1)
        self.n, self.h, self.w = n, TOP, w
        self.nbc = w // TOP
        self.P = TOP * w
        shape = (self.nbc, TOP, TOP)
        self.const = np.zeros(n * n)
        var = [e for e, v in enumerate(jacobian) if np.ndim(v) != 0]
        for e, v in enumerate(jacobian):
            if np.ndim(v) == 0:
                self.const[e] = float(v) * flat_w[e]
        self.var = np.asarray(var, dtype=np.intp)
        self.J = buffers.get("J", (len(var), self.P))
        for k, e in enumerate(var):
            self.J[k] = np.broadcast_to(np.asarray(jacobian[e], dtype=float),
                                        shape).reshape(-1)
        del jacobian
        wv = flat_w[self.var]
        if self.var.size and not np.all(wv == 1.0):
            self.J *= wv[:, None]
        with np.errstate(all="ignore"):
            total = self.J.sum(axis=0) if self.J.size else np.zeros(self.P)
            self.valid = np.isfinite(total)
            if not np.all(self.valid):  # an overflowing sum of finite entries is still valid
                self.valid = np.all(np.isfinite(self.J), axis=0)
        if not np.all(np.isfinite(self.const)):
            self.valid[:] = False

    def blocks(self, a: NDArray, b: int) -> NDArray:
        """A view of per-point data (…, P) as (…, nbc, TOP/b, TOP/b, b, b): blocks of b × b
        (contiguous for b = TOP)."""
        lead = a.shape[:-1]
        v = a.reshape(*lead, self.nbc, TOP // b, b, TOP // b, b)
        return np.moveaxis(v, -3, -2)

    def to_rows(self, v: NDArray) -> NDArray:
        """Per-point data (P,) as the tile's rows (TOP, w)."""
        return v.reshape(self.nbc, TOP, TOP).transpose(1, 0, 2).reshape(TOP, self.w)

    def matrices(self, idx: NDArray[np.intp]) -> NDArray[np.float64]:
        """The balanced A at the points ``idx`` (K, n, n)."""
        M = np.tile(self.const, (idx.size, 1))
        if self.var.size:
            M[:, self.var] = self.J[:, idx].T
        return M.reshape(-1, self.n, self.n)

    def full(self, entries: NDArray[np.float64]) -> NDArray[np.float64]:
        """Matrices (nb, n, n) with the non-constant entries (m, nb) and zeros elsewhere."""
        nb = entries.shape[1]
        M = np.zeros((nb, self.n * self.n))
        if self.var.size:
            M[:, self.var] = entries.T
        return M.reshape(nb, self.n, self.n)


def _decompose(Ac: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                                               NDArray[np.complex128], NDArray[np.bool_]]:
    """(λ, V, W = V⁻¹, usable) of the centre matrices (nb, n, n)."""
    ok = np.all(np.isfinite(Ac), axis=(1, 2))
    with np.errstate(all="ignore"):
        lam, V = np.linalg.eig(np.where(ok[:, None, None], Ac, 0.0))
        try:
            W = np.linalg.inv(V)
        except np.linalg.LinAlgError:
            W = np.empty_like(V)
            for k in range(V.shape[0]):
                try:
                    W[k] = np.linalg.inv(V[k])
                except np.linalg.LinAlgError:
                    W[k] = np.nan
                    ok[k] = False
    ok &= np.all(np.isfinite(W), axis=(1, 2)) & np.all(np.isfinite(lam), axis=1)
    return lam, V, W, ok


def _offdiag_abs_sum(M: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Σ_{j≠i} |M_ij| for each row i: (nb, n)."""
    a = np.abs(M)
    return a.sum(axis=-1) - np.abs(np.diagonal(M, axis1=-2, axis2=-1))


def _level(t: _Tile, b: int, out: dict[str, NDArray], stats: CertifiedGrid,
           buffers: _Buffers) -> None:
    """Blocks of ``b`` points a side: every block holding an undecided point is decomposed
    at its centre and its points certified where the bound allows (see the module doc)."""
    n, bp = t.n, b * b
    m = t.J.shape[0]
    done_b = t.blocks(out["done"], b).reshape(-1, bp)  # (blocks, bp) copy, block-major
    sel = np.flatnonzero(~done_b.all(axis=1))
    if sel.size == 0:
        return
    nb = sel.size
    per = TOP // b
    lr, lc = np.divmod(np.arange(bp), b)  # each block's points, row-major inside it
    cl = (b // 2) * b + b // 2
    dx = (lc - b // 2).astype(float)
    dy = (lr - b // 2).astype(float)
    bcol, rest = np.divmod(sel, per * per)
    br, bc = np.divmod(rest, per)  # the block's row and column inside its TOP × TOP block
    # tile indices of every point of the selected blocks, and of their centres
    pidx = (bcol * BLOCK_POINTS)[:, None] + ((br * b)[:, None] + lr[None, :]) * TOP \
        + (bc * b)[:, None] + lc[None, :]
    cidx = pidx[:, cl]
    if nb == done_b.shape[0] and b == TOP:  # every coarsest block: contiguous, no gather
        J3 = t.J.reshape(m, nb, bp)
        D = np.subtract(J3, J3[:, :, cl:cl + 1], out=buffers.get("D", (m, nb, bp)))
    else:
        J6 = t.blocks(t.J, b)  # (m, nbc, per, per, b, b) view
        D = J6[:, bcol, br, bc].reshape(m, nb, bp)
        D -= D[:, :, cl:cl + 1].copy()
    valid = t.valid[pidx]  # (nb, bp)
    if not np.all(valid):
        D[:, ~valid] = 0.0
    # The block's model: A(c) + Δx·A_x + Δy·A_y, A_x and A_y the secants through the block's
    # edge points on the centre's row and column (any choice is sound — the remainder is
    # computed exactly at every point; a least-squares fit decided no more points, for one
    # more pass over the entries).
    X = np.stack([dx, dy], axis=1)  # (bp, K)
    K = X.shape[1]
    h = b // 2
    ends = np.array([h * b, h * b + b - 1, h, (b - 1) * b + h])  # left, right, top, bottom
    Dends = D[:, :, ends]  # (m, nb, 4), relative to the centre
    ok_ends = valid[:, ends]
    with np.errstate(all="ignore"):
        coef = np.stack([(Dends[..., 1] - Dends[..., 0]) / (b - 1 if b > 1 else 1),
                         (Dends[..., 3] - Dends[..., 2]) / (b - 1 if b > 1 else 1)], axis=-1)
    usable_fit = np.stack([ok_ends[:, 0] & ok_ends[:, 1], ok_ends[:, 2] & ok_ends[:, 3]], axis=-1)
    coef = np.where(usable_fit[None] & np.isfinite(coef), coef, 0.0)  # (m, nb, K)
    dd = np.einsum("mbp,mbp->bp", D, D)
    # Σ_m D·coef per block: one small BLAS product each (einsum's loop is far slower)
    DA = np.empty((nb, bp, K))
    for k in range(nb):
        np.matmul(D[:, k, :].T, coef[:, k, :], out=DA[k])
    del D
    G = np.einsum("mbk,mbl->bkl", coef, coef)  # (nb, K, K)
    quad = np.einsum("pk,bkl,pl->bp", X, G, X)
    cross = np.einsum("pk,bpk->bp", X, DA)
    aquad = np.einsum("pk,bkl,pl->bp", np.abs(X), np.abs(G), np.abs(X))
    across = np.einsum("pk,bpk->bp", np.abs(X), np.abs(DA))
    # ‖R(p)‖² by expansion, with its rounding allowed for (relative to the terms).
    rn = np.sqrt(np.maximum(dd - 2 * cross + quad, 0.0)
                 + 16 * (m + 4 * K) * EPS * (dd + 2 * across + aquad))  # (nb, bp)
    Ac = t.matrices(cidx)
    lam, V, W, ok = _decompose(Ac)
    stats.centres += nb
    with np.errstate(all="ignore"):
        re = lam.real
        band = marginal_band(lam)
        # the centres themselves: their eigenvalues decide them (as the eigenvalue map)
        cvalid = np.all(np.isfinite(Ac), axis=(1, 2))
        out["stable"][cidx], out["roots"][cidx], out["max_real"][cidx] = classify_spectra(
            Ac, np.where(cvalid[:, None], lam, np.nan))
        out["exact"][cidx] = cvalid
        out["done"][cidx] = True
        E0 = W @ Ac @ V
        z0 = np.diagonal(E0, axis1=1, axis2=2).real  # Re(λ_i + E₀,ii)
        e0r = _offdiag_abs_sum(E0)
        drift = np.empty((K, nb, n))  # Re (W·A_k·V)_ii: the eigenvalues' motion
        spread = np.empty((K, nb, n))  # Σ_{j≠i} |(W·A_k·V)_ij|
        for k in range(K):
            Mk = W @ t.full(coef[:, :, k]) @ V
            drift[k] = np.diagonal(Mk, axis1=1, axis2=2).real
            spread[k] = _offdiag_abs_sum(Mk)
        g = n * np.sqrt(np.sum(np.abs(W) ** 2, axis=2))  # n·‖W_i‖₂ ≥ √n·‖W_i‖₂·‖V‖₂
        anorm = np.sqrt(np.sum(Ac * Ac, axis=(1, 2)))
        slack = ROUNDING_ALLOWANCE * EPS * g * anorm[:, None]
        # W is V⁻¹ only to rounding: W·V = I + F. The exact similarity V⁻¹·A·V differs from
        # W·A·V by −F·(W·A·V) to first order; its rows are bounded by g_k·‖A‖_F (every entry
        # |(W·A·V)_kj| ≤ ‖W_k‖·‖A‖·‖V_j‖, unit V_j), so row i moves by at most
        # 2·Σ_k |F_ik|·g_k·‖A‖_F (the factor 2 covers the higher orders while ‖F‖ ≪ 1).
        F = W @ V
        F[:, np.arange(n), np.arange(n)] -= 1.0
        fg = 2.0 * np.einsum("bik,bk->bi", np.abs(F), g)  # × ‖A(p)‖_F per point
        slack += fg * anorm[:, None]
        right_of = (band)[:, None]  # a root right of the line: every point > −band + 2·band
        left_of = (-3 * band)[:, None]  # left: every point < −band − 2·band
        right = re > -band[:, None]  # the side of each eigenvalue at the centre
        ok0 = np.where(right, z0 - e0r - slack > right_of, z0 + e0r + slack < left_of)
        usable = ok & cvalid & np.all(ok0, axis=1) & np.all(np.isfinite(g), axis=1)
        # (nb, bp, n): each point's disks
        zr_ = z0[:, None, :] + np.einsum("pk,kbi->bpi", X, drift)
        rad = (e0r[:, None, :] + np.einsum("pk,kbi->bpi", np.abs(X), spread)
               + g[:, None, :] * rn[:, :, None] + slack[:, None, :]
               + fg[:, None, :] * np.sqrt(dd)[:, :, None])  # ‖A(p)‖ ≤ ‖A(c)‖ + ‖A(p) − A(c)‖
        side = np.where(right[:, None, :], zr_ - rad > right_of[:, None, :],
                        zr_ + rad < left_of[:, None, :])
    cert = usable[:, None] & np.all(side, axis=2) & valid
    cert &= ~out["done"][pidx]
    k = np.sum(right, axis=1).astype(np.int16)
    bi, pi = np.nonzero(cert)
    idx = pidx[bi, pi]
    out["stable"][idx] = k[bi] == 0
    out["roots"][idx] = k[bi]
    out["done"][idx] = True
    stats.certified[b] = stats.certified.get(b, 0) + int(idx.size)


def _tile_result(m: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                 rows: NDArray[np.intp], cols: NDArray[np.intp],
                 weights: NDArray[np.float64], stats: CertifiedGrid,
                 buffers: _Buffers) -> dict[str, NDArray]:
    xs = x.values[cols].reshape(-1, 1, TOP)  # (nbc, 1, TOP): block-major points
    ys = y.values[rows].reshape(1, TOP, 1)
    t = _Tile(m, params.replace(**{x.name: xs, y.name: ys}), cols.size, weights, buffers)
    out: dict[str, NDArray] = {
        "stable": np.zeros(t.P, dtype=bool), "roots": np.full(t.P, -1, dtype=np.int16),
        "max_real": np.full(t.P, np.nan), "exact": np.zeros(t.P, dtype=bool),
        "done": ~t.valid,
    }
    for b in LEVELS:
        _level(t, b, out, stats, buffers)
    U = np.flatnonzero(~out["done"])
    if U.size:
        s, u, mr = _eigen_rows(t.matrices(U))
        out["stable"][U], out["roots"][U], out["max_real"][U] = s, u, mr
        out["exact"][U] = True
        stats.direct += int(U.size)
    return {k: t.to_rows(v) for k, v in out.items()}


def iter_certified_grid(model: GearModel, params: GearParameters, x: GridAxis,
                        y: GridAxis) -> Generator[float, None, CertifiedGrid]:
    """The eigenvalue verdict at every point of ``x`` × ``y`` (see the module doc), tile by
    tile, yielding the fraction done."""
    n = model.n_states
    weights = balancing_weights(model, params, x, y)
    res = CertifiedGrid(np.zeros((y.n, x.n), dtype=bool),
                        np.full((y.n, x.n), -1, dtype=np.int16),
                        np.full((y.n, x.n), np.nan), np.zeros((y.n, x.n), dtype=bool))
    per_point = max(1, n * n)
    width = max(TOP, (TILE_ENTRIES // (per_point * TOP)) // TOP * TOP)
    width = min(width, -(-x.n // TOP) * TOP)
    tiles = [(r0, c0) for r0 in range(0, y.n, TOP) for c0 in range(0, x.n, width)]
    buffers = _Buffers()
    for k, (r0, c0) in enumerate(tiles):
        # Whole blocks at the grid's edge: the last row / column repeated (copies of real
        # points, dropped afterwards).
        rows = np.minimum(np.arange(r0, r0 + TOP), y.n - 1)
        cols = np.minimum(np.arange(c0, c0 + width), x.n - 1)
        out = _tile_result(model, params, x, y, rows, cols, weights, res, buffers)
        hr, wc = min(TOP, y.n - r0), min(width, x.n - c0)
        sl = (slice(r0, r0 + hr), slice(c0, c0 + wc))
        for key, target in (("stable", res.stable), ("roots", res.unstable_roots),
                            ("max_real", res.max_real), ("exact", res.exact)):
            target[sl] = out[key][:hr, :wc]
        yield (k + 1) / len(tiles)
    return res
