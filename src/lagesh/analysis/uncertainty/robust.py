"""Robust stability along a swept parameter: probability of shimmy, worst case, sensitivity.

For each value of the swept parameter (V, say) the uncertain parameters
(:mod:`.distributions`) are sampled by a scrambled, seeded Sobol' sequence,
and every sample is classified at once — all samples × all swept values,
one vectorised call per chunk of at most :data:`CHUNK_EVALUATIONS`
operating points — by the plain Routh recurrence on the characteristic
polynomial (closed form for the thesis models: :func:`~lagesh.analysis.
stability.routh.first_column_sign_changes`, as the live maps use). A
sample counts as *unstable* when it is not stable: a root in the closed
right half-plane, or (never for the thesis models) no equilibrium.

**Large models.** Where Routh–Hurwitz is not trustworthy for the model
(:mod:`lagesh.analysis.stability.trust`: above 8 states, or a badly
conditioned characteristic polynomial on a sample of the sweep × samples)
every sample is classified by its eigenvalues instead (the eigenvalue map's
verdict, in chunks of :data:`EIGEN_CHUNK_EVALUATIONS`), and the worst case
is the largest real part over all of them — no screen is needed.

**Design.** Saltelli's: two N × k matrices A and B (the first and last k
coordinates of a 2k-dimensional Sobol' sequence, N = ``samples``, a power
of 2) and, for each parameter i, AB_i = A with column i taken from B;
N·(k + 2) evaluations per swept value.

**Probability** of instability: the share of the 2N samples of A and B
that are unstable, with a 95 % **Wilson score interval** (n = 2N). That
interval assumes independent samples; for scrambled Sobol' points the
error of the share is usually well below the independent-sampling one (for
a boundary that cuts the parameter box smoothly it falls nearly as 1/N,
not 1/√N), so the interval is conservative there. Where every sample
agrees, the share is 0 or 1 and the interval still has its width
(e.g. [0, 0.0019] for 2N = 2048): *no sample shimmied* is not *cannot shimmy*.

**Worst case**: the largest real part of the eigenvalues (1/s) over the 2N
samples of A and B, and the sample's parameter values. Eigenvalues cost
about 40 times a Routh verdict, so not every sample gets them: each sample's
characteristic polynomial, shifted to the worst real part found so far
(p(s + α*), a Taylor shift), is tested by the same Routh recurrence, and
only the samples that may exceed α* — a few per swept value — are given
eigenvalues (batched :func:`numpy.linalg.eigvals` of their state matrices).
The result is the exact maximum over the samples, up to a relative
:data:`WORST_RTOL`.

**Sensitivity**: Sobol' indices of the instability indicator (1 unstable,
0 stable) — the first-order index S_i (Saltelli et al. 2010:
S_i = mean(f(B)·(f(AB_i) − f(A))) / Var f), the share of the indicator's
variance that parameter i explains alone, and the total index S_Ti (Jansen
1999: mean((f(A) − f(AB_i))²) / 2 Var f), which adds its interactions.
Var f = p(1 − p) over the 2N samples of A and B. Per swept value the indices
are *undefined* (NaN) where the verdict does not vary (p = 0 or 1), never 0.
Over the whole sweep they are **variance-weighted**: Σ_v numerator(v) /
Σ_v Var f(v) — the swept value treated as a fixed design variable, each
value weighing by how uncertain its verdict is (values where every sample
agrees add nothing); undefined if the verdict varies nowhere. The ranking
is by the first-order index, with a 95 % half-width from the N row-wise
terms of its estimator (the variance's own noise neglected).
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.sweep import GridAxis, check_axis
from lagesh.analysis.progress import run
from lagesh.analysis.stability.critical import CriticalValues, critical_values
from lagesh.analysis.stability.routh import first_column_sign_changes
from lagesh.analysis.stability.verdict import grid_stability
from lagesh.analysis.uncertainty.distributions import (
    ParameterDistribution,
    check_samples,
    check_seed,
    check_variations,
    sobol_points,
)
from lagesh.errors import LageshInputError
from lagesh.models import (
    GearModel,
    GearParameters,
    ModelLike,
    characteristic_columns,
    fixed_values,
    get_model,
    spec,
    state_matrices,
)

Array = NDArray[np.float64]

#: Operating points per vectorised call (as the maps': the Routh recurrence's arrays stay
#: in the CPU cache).
CHUNK_EVALUATIONS = 1 << 15
#: Sample rows per chunk (a chunk is a block of rows × a block of swept values).
ROW_BLOCK = 1 << 12
#: Operating points per call where the eigenvalues classify (each holds its state matrix).
EIGEN_CHUNK_EVALUATIONS = 1 << 12
#: Largest analysis accepted (model evaluations: samples · (k + 2) · swept values).
MAX_EVALUATIONS = 1_000_000_000
#: Samples per swept value given eigenvalues before the shifted Routh screen starts.
WORST_SEED_SAMPLES = 16
#: The worst case is exact up to this relative margin (the screen's shift above α*).
WORST_RTOL = 1e-9
#: z of a two-sided 95 % interval.
Z95 = 1.959963984540054
DEFAULT_SAMPLES = 1024
DEFAULT_SEED = 0
CONFIDENCE_METHOD = "Wilson score interval, 95 %"
SENSITIVITY_METHOD = ("Sobol' first-order index of the instability indicator (Saltelli 2010 "
                      "estimator; total index: Jansen), variance-weighted over the swept values")


def wilson_interval(count: NDArray | int, n: int, z: float = Z95) -> NDArray[np.float64]:
    """Wilson score interval of a binomial share ``count / n``: (…, 2) [lo, hi]."""
    k = np.asarray(count, dtype=float)
    p = k / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * np.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # exactly 0 and 1 at the ends (rounding would leave ~1e-18 there)
    lo = np.where(k == 0, 0.0, np.clip(centre - half, 0.0, 1.0))
    hi = np.where(k == n, 1.0, np.clip(centre + half, 0.0, 1.0))
    return np.stack([lo, hi], axis=-1)


@dataclass(frozen=True)
class SensitivityIndex:
    """One parameter's Sobol' indices of the instability indicator over the whole sweep."""

    name: str
    first_order: float  #: NaN: undefined (the verdict varies nowhere)
    first_order_ci: float  #: 95 % half-width of ``first_order``
    total: float

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "index": _json(self.first_order),
                "index_ci95": _json(self.first_order_ci), "total": _json(self.total)}


def _json(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class RobustSweep:
    """Probability of linear instability, worst case and sensitivities along a sweep."""

    model: str
    name: str  #: the swept parameter
    values: Array  #: (n,) swept values
    varied: tuple[ParameterDistribution, ...]
    samples: int  #: N, Sobol' points in each of A and B
    seed: int
    fixed: dict[str, float]  #: every parameter neither swept nor varied
    nominal: dict[str, float]  #: the varied parameters' current values
    unstable: NDArray[np.int64]  #: (n,) unstable samples among the 2N of A and B
    unanalysable: NDArray[np.int64]  #: (n,) of those, samples with no equilibrium
    worst_real: Array  #: (n,) largest real part over the 2N samples, 1/s
    worst_parameters: Array  #: (n, k) the varied parameters at that sample (NaN if none)
    first_order: Array  #: (n, k) Sobol' first-order index per value, NaN = undefined
    total: Array  #: (n, k) total index per value, NaN = undefined
    sensitivity: tuple[SensitivityIndex, ...]  #: over the sweep, ranked (largest first)
    nominal_stable: NDArray[np.bool_]  #: (n,) the deterministic verdict
    nominal_max_real: Array  #: (n,) its largest real part, 1/s
    critical: CriticalValues | None  #: the deterministic critical values over the range
    critical_problem: str = ""  #: why ``critical`` is None

    @property
    def unit(self) -> str:
        return spec(self.name, self.model).unit

    @property
    def n_probability(self) -> int:
        """Samples behind each probability (A and B)."""
        return 2 * self.samples

    @property
    def evaluations(self) -> int:
        """Model evaluations (Routh verdicts) of the whole sweep."""
        return self.samples * (len(self.varied) + 2) * int(self.values.size)

    @property
    def probability(self) -> Array:
        """(n,) probability of linear instability at each swept value."""
        return self.unstable / self.n_probability

    @property
    def confidence(self) -> Array:
        """(n, 2) its 95 % Wilson interval."""
        return wilson_interval(self.unstable, self.n_probability)

    def worst_sample(self, i: int) -> dict[str, float]:
        """The varied parameters of the worst sample at the ``i``-th value."""
        return {d.name: float(v) for d, v in zip(self.varied, self.worst_parameters[i])}

    def as_dict(self) -> dict[str, object]:
        conf = self.confidence
        names = [d.name for d in self.varied]
        return {
            "model": self.model,
            "sweep": {"name": self.name, "min": float(self.values[0]),
                      "max": float(self.values[-1]), "n": int(self.values.size),
                      "unit": self.unit},
            "values": self.values.tolist(),
            "probability_unstable": self.probability.tolist(),
            "confidence": conf.tolist(),
            "confidence_method": CONFIDENCE_METHOD,
            "samples": self.samples, "samples_per_probability": self.n_probability,
            "seed": self.seed, "evaluations": self.evaluations,
            "vary": [d.as_dict() for d in self.varied],
            "worst_case": {
                "max_real": [_json(x) for x in self.worst_real],
                "parameters": [{n: _json(v) for n, v in zip(names, row)}
                               for row in self.worst_parameters],
            },
            "sensitivity": [s.as_dict() for s in self.sensitivity],
            "sensitivity_method": SENSITIVITY_METHOD,
            "sensitivity_per_value": {
                n: {"index": [_json(x) for x in self.first_order[:, j]],
                    "total": [_json(x) for x in self.total[:, j]]}
                for j, n in enumerate(names)},
            "unanalysable": self.unanalysable.tolist(),
            "deterministic": {
                "stable": self.nominal_stable.tolist(),
                "max_real": [_json(x) for x in self.nominal_max_real],
                "critical": None if self.critical is None else
                [c.as_dict() for c in self.critical.crossings],
                "unstable_intervals": None if self.critical is None else
                [list(iv) for iv in self.critical.unstable_intervals],
            },
            "nominal": self.nominal,
            "fixed": self.fixed,
        }


# --- the vectorised verdicts ----------------------------------------------------------


def routh_trusted(model: GearModel, grid: GearParameters) -> bool:
    """Whether the Routh recurrence may classify the points of ``grid`` (a sample of them
    is checked: :mod:`lagesh.analysis.stability.trust`)."""
    from lagesh.analysis.stability.trust import TRUST_SAMPLES, routh_trust_for

    return routh_trust_for(model, grid, samples=TRUST_SAMPLES * TRUST_SAMPLES).trusted


def eigen_not_stable(model: GearModel, grid: GearParameters,
                     ) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """(largest real part, not stable, analysable) at every point held in ``grid``, by the
    eigenvalues (the eigenvalue map's verdict)."""
    g = grid_stability(model.name, grid, "eigen")
    return (np.asarray(g.max_real), ~np.asarray(g.stable),
            np.asarray(g.unstable_roots) >= 0)


def not_stable(model: GearModel, grid: GearParameters,
               ) -> tuple[list[Array], NDArray[np.bool_], NDArray[np.bool_]]:
    """(characteristic columns, not stable, analysable) at every point held in ``grid``, by
    the Routh recurrence (where it is trusted; else :func:`eigen_not_stable`)."""
    with np.errstate(all="ignore"):
        cols = [np.broadcast_to(np.asarray(c, dtype=float), grid.shape)
                for c in characteristic_columns(model, grid)]
    changes, decided = first_column_sign_changes(cols)
    valid = np.logical_and.reduce([np.isfinite(c) for c in cols])
    return cols, ~(decided & (changes == 0)), valid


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
        A, _ = state_matrices(model, grid)
    A = A.reshape((-1,) + A.shape[-2:])
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    out = np.full(A.shape[0], np.nan)
    if np.any(valid):
        out[valid] = np.linalg.eigvals(A[valid]).real.max(axis=-1)
    return out


class _Worst:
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


# --- the sweep ----------------------------------------------------------------------


def check_evaluations(evaluations: int, what: str) -> None:
    if evaluations > MAX_EVALUATIONS:
        raise LageshInputError(f"{what} needs {evaluations:,} model evaluations; allowed: at "
                               f"most {MAX_EVALUATIONS:,} (fewer samples or values)")


def sample_matrices(varied: Sequence[ParameterDistribution], samples: int,
                    seed: int) -> tuple[Array, Array]:
    """Saltelli's A and B (N × k parameter values) from one 2k-dimensional Sobol' set."""
    k = len(varied)
    U = sobol_points(2 * k, samples, seed)
    A = np.column_stack([d.values(U[:, j]) for j, d in enumerate(varied)])
    B = np.column_stack([d.values(U[:, k + j]) for j, d in enumerate(varied)])
    return A, B


def _rows_at(base: GearParameters, names: Sequence[str], X: Array, rows: NDArray[np.intp],
             B: Array | None = None, i: int = -1) -> GearParameters:
    """``base`` (swept values along axis 0) with the varied parameters of ``rows`` of ``X``
    along axis 1 — column ``i`` taken from ``B`` (Saltelli's AB_i) if given."""
    cols = {n: X[rows, j][None, :] for j, n in enumerate(names)}
    if B is not None:
        cols[names[i]] = B[rows, i][None, :]
    return base.replace(**cols)


def iter_robust_sweep(
    model: ModelLike,
    params: GearParameters,
    sweep: GridAxis,
    varied: Sequence[ParameterDistribution],
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
) -> Generator[float, None, RobustSweep]:
    """Probability of instability, worst case and Sobol' indices along ``sweep``.

    A generator: yields the fraction done after each chunk (a cancel point)
    and returns the :class:`RobustSweep`; :func:`robust_sweep` runs it.

    Parameters
    ----------
    model
        A model name (or the model).
    params
        The other parameters (scalars); the varied ones' values are the
        centres of their ``pm`` ranges and are reported as ``nominal``.
    sweep
        The swept parameter and its values.
    varied
        The uncertain parameters (:func:`~.distributions.parse_vary`).
    samples
        N, a power of 2: Sobol' points in each of Saltelli's A and B.
    seed
        Seed of the scrambling (the same seed gives the same result).
    """
    m = get_model(model)
    check_axis(m, sweep)
    params = m.bind(params)
    if params.shape != ():
        raise LageshInputError("the fixed parameters of a robust sweep must be scalars")
    varied = tuple(varied)
    check_variations(varied, (sweep.name,), "the swept parameter (--sweep)")
    m.check_uses(*(d.name for d in varied))
    N, seed = check_samples(samples), check_seed(seed)
    k = len(varied)
    names = [d.name for d in varied]
    values = sweep.values
    nv = values.size
    check_evaluations(N * (k + 2) * nv, f"a robust sweep of {nv} values × {N} samples × "
                                        f"({k} + 2) matrices")
    XA, XB = sample_matrices(varied, N, seed)
    pick_v = np.unique(np.linspace(0, nv - 1, min(nv, 16)).round().astype(np.intp))
    pick_r = np.unique(np.linspace(0, N - 1, min(N, 16)).round().astype(np.intp))
    routh = routh_trusted(m, _rows_at(params.replace(**{sweep.name: values[pick_v, None]}),
                                      names, XA, pick_r))
    yield 0.0

    count_a = np.zeros(nv, dtype=np.int64)
    count_b = np.zeros(nv, dtype=np.int64)
    unanalysable = np.zeros(nv, dtype=np.int64)
    s1 = np.zeros((nv, k))  # Σ f(B)·(f(AB_i) − f(A))
    st = np.zeros((nv, k))  # Σ (f(A) − f(AB_i))²
    g1 = np.zeros(k)  # row-wise terms of the variance-weighted first-order numerators …
    g2 = np.zeros(k)  # … and their squares (for its confidence half-width)
    worst = _Worst(nv)
    chunk = CHUNK_EVALUATIONS if routh else EIGEN_CHUNK_EVALUATIONS
    R = min(N, ROW_BLOCK, chunk)
    vb = max(1, chunk // R)
    total_chunks = math.ceil(N / R) * math.ceil(nv / vb)
    done = 0
    for r0 in range(0, N, R):
        rows = np.arange(r0, min(N, r0 + R))
        g_rows = np.zeros((k, rows.size))
        for v0 in range(0, nv, vb):
            v = values[v0:v0 + vb, None]
            base = params.replace(**{sweep.name: v})

            cols_a, fa, valid_a = (not_stable if routh else eigen_not_stable)(
                m, _rows_at(base, names, XA, rows))
            cols_b, fb, valid_b = (not_stable if routh else eigen_not_stable)(
                m, _rows_at(base, names, XB, rows))
            count_a[v0:v0 + vb] += fa.sum(axis=1)
            count_b[v0:v0 + vb] += fb.sum(axis=1)
            unanalysable[v0:v0 + vb] += (~valid_a).sum(axis=1) + (~valid_b).sum(axis=1)
            for i in range(k):
                fab = (not_stable if routh else eigen_not_stable)(
                    m, _rows_at(base, names, XA, rows, XB, i))[1]
                term = fb.astype(np.int8) * (fab.astype(np.int8) - fa.astype(np.int8))
                s1[v0:v0 + vb, i] += term.sum(axis=1)
                st[v0:v0 + vb, i] += (fa != fab).sum(axis=1)
                g_rows[i] += term.sum(axis=0)
            if routh:
                worst.screen(m, params, sweep.name, values, XA, names, cols_a, valid_a, v0,
                             rows, 0)
                worst.screen(m, params, sweep.name, values, XB, names, cols_b, valid_b, v0,
                             rows, N)
            else:  # the eigenvalues are there already: the largest real part of each sample
                worst.take(np.asarray(cols_a), v0, rows, 0)
                worst.take(np.asarray(cols_b), v0, rows, N)
            done += 1
            yield done / total_chunks
        g1 += g_rows.sum(axis=1)
        g2 += (g_rows ** 2).sum(axis=1)

    n2 = 2 * N
    p = (count_a + count_b) / n2
    var = p * (1 - p)
    varies = var > 0
    with np.errstate(all="ignore"):
        first = np.where(varies[:, None], s1 / N / var[:, None], np.nan)
        tot = np.where(varies[:, None], st / n2 / var[:, None], np.nan)
    var_sum = float(var.sum())
    ranking = []
    for j, n in enumerate(names):
        if var_sum > 0:
            mean_g = g1[j] / N
            sd_g = math.sqrt(max(g2[j] / N - mean_g ** 2, 0.0))
            ranking.append(SensitivityIndex(n, float(s1[:, j].sum() / N / var_sum),
                                            Z95 * sd_g / math.sqrt(N) / var_sum,
                                            float(st[:, j].sum() / n2 / var_sum)))
        else:
            ranking.append(SensitivityIndex(n, math.nan, math.nan, math.nan))
    ranking.sort(key=lambda s: -s.first_order if math.isfinite(s.first_order) else math.inf)

    XAB = np.vstack([XA, XB])
    worst_params = np.full((nv, k), np.nan)
    found = worst.sample >= 0
    worst_params[found] = XAB[worst.sample[found]]
    worst_real = np.where(np.isfinite(worst.real), worst.real, np.nan)

    nominal_grid = params.replace(**{sweep.name: values})
    nominal_eigen = grid_stability(m.name, nominal_grid, "eigen")
    nominal = grid_stability(m.name, nominal_grid, "routh", trusted=True) if \
        routh and routh_trusted(m, nominal_grid) else nominal_eigen
    nominal_real = nominal_eigen.max_real
    try:
        crit: CriticalValues | None = critical_values(m.name, params, sweep.name, sweep.lo,
                                                      sweep.hi)
        problem = ""
    except LageshInputError as exc:
        crit, problem = None, str(exc)
    return RobustSweep(
        model=m.name, name=sweep.name, values=values, varied=varied, samples=N, seed=seed,
        fixed=fixed_values(m, params, (sweep.name, *names)),
        nominal=params.scalar_dict(names),
        unstable=count_a + count_b, unanalysable=unanalysable,
        worst_real=worst_real, worst_parameters=worst_params,
        first_order=first, total=tot, sensitivity=tuple(ranking),
        nominal_stable=np.asarray(nominal.stable), nominal_max_real=np.asarray(nominal_real),
        critical=crit, critical_problem=problem,
    )


def robust_sweep(model: ModelLike, params: GearParameters, sweep: GridAxis,
                 varied: Sequence[ParameterDistribution], samples: int = DEFAULT_SAMPLES,
                 seed: int = DEFAULT_SEED) -> RobustSweep:
    """:func:`iter_robust_sweep` run to its result."""
    return run(iter_robust_sweep(model, params, sweep, varied, samples, seed))


def describe_probability(result: RobustSweep) -> str:
    """Where along the sweep the probability is 0, strictly between, and 1 — as stretches of
    the swept values (``"P = 0 at V 1–55.3, 171–200 m/s; …"``)."""
    p = result.probability
    classes = np.where(p == 0, 0, np.where(p == 1, 2, 1))
    v = result.values
    parts = []
    for c, label in ((0, "P = 0"), (1, "0 < P < 1"), (2, "P = 1")):
        idx = np.flatnonzero(classes == c)
        if idx.size == 0:
            continue
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        text = ", ".join(f"{v[r[0]]:.4g}" if r.size == 1 else f"{v[r[0]]:.4g}–{v[r[-1]]:.4g}"
                         for r in runs)
        parts.append(f"{label} at {result.name} {text} {result.unit}".rstrip())
    return "; ".join(parts)
