"""Robust stability along a swept parameter: probability of shimmy, worst case, sensitivity.

For each value of the swept parameter (V, say) the uncertain parameters
(:mod:`.distributions`) are sampled by a scrambled, seeded Sobol' sequence,
and every sample is classified at once — all samples × all swept values,
one vectorised call per chunk of at most :data:`~.verdicts.CHUNK_EVALUATIONS`
operating points — by the plain Routh recurrence on the characteristic
polynomial (closed form for the thesis models:
:func:`~lagesh.analysis.stability.routh.first_column_sign_changes`, as the live maps use). A
sample counts as *unstable* when it is not stable: a root in the closed
right half-plane, or (never for the thesis models) no equilibrium.

**Large models.** Where Routh–Hurwitz is not trustworthy for the model
(:mod:`lagesh.analysis.stability.trust`: above 8 states, or a badly
conditioned characteristic polynomial on a sample of the sweep × samples)
every sample is classified by its eigenvalues instead (the eigenvalue map's
verdict, in chunks of :data:`~.verdicts.EIGEN_CHUNK_EVALUATIONS`), and the
worst case is the largest real part over all of them — no screen is needed.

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
samples of A and B, and the sample's parameter values — exact, up to a
relative :data:`~.worst_case.WORST_RTOL`, though only a few samples per swept
value are given eigenvalues (:mod:`.worst_case`).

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

**Fitted parameters** (``lagesh robust --vary-from-fit FIT.json``): a
:class:`~.distributions.CorrelatedNormal` among the inputs — the fit's
estimates, jointly normal with its standard errors and correlation. Its p
parameters take p Sobol' columns of A (and p of B); those unit-cube
coordinates become values together (:meth:`~.distributions.CorrelatedNormal.values`:
inverse normal CDF, the Cholesky factor of the covariance, each parameter
*truncated* — never clipped — at its bounds, which the fit's means must keep
4 SD away), so the correlation is in the samples, not added after. The
independent-inputs Sobol' indices of correlated parameters would be
meaningless (each would carry its partners' share), so the group is **one
input**: AB_g takes all p of its columns from B at once, and its first-order
and total indices are the group's (exact Sobol' group indices, the group
being independent of the other inputs); nothing is said about the
parameters inside it one by one. N·(G + 2) evaluations per swept value, G
the number of inputs (each ``--vary`` one, the fit one).
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.progress import run
from lagesh.analysis.stability.critical import CriticalValues, critical_values
from lagesh.analysis.stability.trust import spread_indices
from lagesh.analysis.stability.verdict import grid_stability
from lagesh.analysis.sweep import GridAxis, check_axis
from lagesh.analysis.uncertainty.distributions import (
    CorrelatedNormal,
    ParameterDistribution,
    check_samples,
    check_seed,
    check_variations,
    sobol_points,
)
from lagesh.analysis.uncertainty.verdicts import (
    Z95,
    check_evaluations,
    routh_trusted,
    sample_verdicts,
    wilson_interval,
)
from lagesh.analysis.uncertainty.worst_case import WorstCase
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]
#: One uncertain input: a parameter of its own, or a fit's correlated group.
Input = ParameterDistribution | CorrelatedNormal

DEFAULT_SAMPLES = 1024
DEFAULT_SEED = 0
CONFIDENCE_METHOD = "Wilson score interval, 95 %"
SENSITIVITY_METHOD = ("Sobol' first-order index of the instability indicator (Saltelli 2010 "
                      "estimator; total index: Jansen), variance-weighted over the swept values")
GROUP_METHOD = ("; a fit's correlated parameters are one input (their group's indices, "
                "not each parameter's)")


@dataclass(frozen=True)
class SensitivityIndex:
    """One input's Sobol' indices of the instability indicator over the whole sweep (an
    input: a parameter, or a fit's correlated group, named ``"k_psi+c_psi"``)."""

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

    model: GearModel
    name: str  #: the swept parameter
    values: Array  #: (n,) swept values
    varied: tuple[Input, ...]  #: the uncertain inputs (a fit's group is one)
    samples: int  #: N, Sobol' points in each of A and B
    seed: int
    fixed: dict[str, float]  #: every parameter neither swept nor varied
    nominal: dict[str, float]  #: the varied parameters' current values
    unstable: NDArray[np.int64]  #: (n,) unstable samples among the 2N of A and B
    unanalysable: NDArray[np.int64]  #: (n,) of those, samples with no equilibrium
    worst_real: Array  #: (n,) largest real part over the 2N samples, 1/s
    worst_parameters: Array  #: (n, m) the varied parameters (:attr:`parameter_names`) at
    #: that sample (NaN if none)
    first_order: Array  #: (n, G) Sobol' first-order index per value and input, NaN = undefined
    total: Array  #: (n, G) total index per value and input, NaN = undefined
    sensitivity: tuple[SensitivityIndex, ...]  #: over the sweep, ranked (largest first)
    nominal_stable: NDArray[np.bool_]  #: (n,) the deterministic verdict
    nominal_max_real: Array  #: (n,) its largest real part, 1/s
    critical: CriticalValues | None  #: the deterministic critical values over the range
    critical_problem: str = ""  #: why ``critical`` is None

    @property
    def unit(self) -> str:
        return self.model.spec(self.name).unit

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The varied parameters, a fit's group's one by one (columns of the samples)."""
        return parameter_names(self.varied)

    @property
    def correlated(self) -> bool:
        """Whether a fit's correlated group is among the inputs."""
        return any(isinstance(d, CorrelatedNormal) for d in self.varied)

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
        return {n: float(v) for n, v in zip(self.parameter_names, self.worst_parameters[i])}

    def as_dict(self) -> dict[str, object]:
        conf = self.confidence
        names = [d.name for d in self.varied]
        params = self.parameter_names
        return {
            "model": self.model.name,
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
                "parameters": [{n: _json(v) for n, v in zip(params, row)}
                               for row in self.worst_parameters],
            },
            "sensitivity": [s.as_dict() for s in self.sensitivity],
            "sensitivity_method": SENSITIVITY_METHOD + (GROUP_METHOD if self.correlated
                                                        else ""),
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



def parameter_names(varied: Sequence[Input]) -> tuple[str, ...]:
    """The parameters of the inputs, one by one, in the order of the samples' columns."""
    return tuple(n for d in varied
                 for n in (d.names if isinstance(d, CorrelatedNormal) else (d.name,)))


def input_columns(varied: Sequence[Input]) -> list[NDArray[np.intp]]:
    """For each input, its columns among :func:`parameter_names`."""
    out, j = [], 0
    for d in varied:
        p = len(d.names) if isinstance(d, CorrelatedNormal) else 1
        out.append(np.arange(j, j + p))
        j += p
    return out


def _values(varied: Sequence[Input], U: Array) -> Array:
    """(N, m) parameter values at unit-cube coordinates ``U`` (N, m): each parameter of its
    own through its inverse CDF, a correlated group's columns together."""
    cols = [d.values(U[:, c]) if isinstance(d, CorrelatedNormal) else d.values(U[:, c[0]])[:, None]
            for d, c in zip(varied, input_columns(varied))]
    return np.hstack(cols)


def sample_matrices(varied: Sequence[Input], samples: int, seed: int) -> tuple[Array, Array]:
    """Saltelli's A and B (N × m parameter values) from one 2m-dimensional Sobol' set
    (m parameters; a correlated group's are sampled jointly, from its own m columns)."""
    m = len(parameter_names(varied))
    U = sobol_points(2 * m, samples, seed)
    return _values(varied, U[:, :m]), _values(varied, U[:, m:])


def _rows_at(base: GearParameters, names: Sequence[str], X: Array, rows: NDArray[np.intp],
             B: Array | None = None, cols: Sequence[int] = ()) -> GearParameters:
    """``base`` (swept values along axis 0) with the varied parameters of ``rows`` of ``X``
    along axis 1 — columns ``cols`` (one input's) taken from ``B`` (Saltelli's AB_i) if
    given."""
    values = {n: X[rows, j][None, :] for j, n in enumerate(names)}
    if B is not None:
        for j in cols:
            values[names[j]] = B[rows, j][None, :]
    return base.replace(**values)


def check_inputs(varied: Sequence[Input], swept: str) -> None:
    """Refuse no input, a parameter varied twice (also: by --vary and by the fit), or the
    swept parameter varied."""
    independent = [d for d in varied if isinstance(d, ParameterDistribution)]
    if independent or not varied:
        check_variations(independent, (swept,), "the swept parameter (--sweep)")
    seen: set[str] = set()
    for d in varied:
        names = d.names if isinstance(d, CorrelatedNormal) else (d.name,)
        for n in names:
            if n == swept:
                raise LageshInputError(f"{n} is the swept parameter (--sweep), so it cannot also "
                                       f"be varied (it is fitted in {d.source or 'the fit'}); "
                                       "sweep another parameter")
            if n in seen:
                raise LageshInputError(f"{n} is varied twice (by --vary and by the fit); give "
                                       "one distribution each")
            seen.add(n)


def iter_robust_sweep(
    model: GearModel,
    params: GearParameters,
    sweep: GridAxis,
    varied: Sequence[Input],
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
) -> Generator[float, None, RobustSweep]:
    """Probability of instability, worst case and Sobol' indices along ``sweep``.

    A generator: yields the fraction done after each chunk (a cancel point)
    and returns the :class:`RobustSweep`; :func:`robust_sweep` runs it.

    Parameters
    ----------
    model
        The model.
    params
        The other parameters (scalars); the varied ones' values are the
        centres of their ``pm`` ranges and are reported as ``nominal``.
    sweep
        The swept parameter and its values.
    varied
        The uncertain inputs: parameters (:func:`~.distributions.parse_vary`) and a fit's
        correlated group (:func:`~.distributions.read_fit`), which is one input.
    samples
        N, a power of 2: Sobol' points in each of Saltelli's A and B.
    seed
        Seed of the scrambling (the same seed gives the same result).
    """
    check_axis(model, sweep)
    params = model.bind(params)
    if params.shape != ():
        raise LageshInputError("the fixed parameters of a robust sweep must be scalars")
    varied = tuple(varied)
    check_inputs(varied, sweep.name)
    names = list(parameter_names(varied))
    model.check_uses(*names)
    N, seed = check_samples(samples), check_seed(seed)
    k = len(varied)
    groups = input_columns(varied)
    values = sweep.values
    nv = values.size
    check_evaluations(N * (k + 2) * nv, f"a robust sweep of {nv} values × {N} samples × "
                                        f"({k} + 2) matrices")
    XA, XB = sample_matrices(varied, N, seed)
    pick_v, pick_r = spread_indices(nv, 16), spread_indices(N, 16)
    plan = sample_verdicts(model, _rows_at(params.replace(**{sweep.name: values[pick_v, None]}),
                                           names, XA, pick_r), N)
    routh, classify, R, vb = plan.routh, plan.classify, plan.rows, plan.columns
    yield 0.0

    count_a = np.zeros(nv, dtype=np.int64)
    count_b = np.zeros(nv, dtype=np.int64)
    unanalysable = np.zeros(nv, dtype=np.int64)
    s1 = np.zeros((nv, k))  # Σ f(B)·(f(AB_i) − f(A))
    st = np.zeros((nv, k))  # Σ (f(A) − f(AB_i))²
    g1 = np.zeros(k)  # row-wise terms of the variance-weighted first-order numerators …
    g2 = np.zeros(k)  # … and their squares (for its confidence half-width)
    worst = WorstCase(nv)
    total_chunks = math.ceil(N / R) * math.ceil(nv / vb)
    done = 0
    for r0 in range(0, N, R):
        rows = np.arange(r0, min(N, r0 + R))
        g_rows = np.zeros((k, rows.size))
        for v0 in range(0, nv, vb):
            v = values[v0:v0 + vb, None]
            base = params.replace(**{sweep.name: v})

            cols_a, fa, valid_a = classify(model, _rows_at(base, names, XA, rows))
            cols_b, fb, valid_b = classify(model, _rows_at(base, names, XB, rows))
            count_a[v0:v0 + vb] += fa.sum(axis=1)
            count_b[v0:v0 + vb] += fb.sum(axis=1)
            unanalysable[v0:v0 + vb] += (~valid_a).sum(axis=1) + (~valid_b).sum(axis=1)
            for i in range(k):
                fab = classify(model, _rows_at(base, names, XA, rows, XB, groups[i]))[1]
                term = fb.astype(np.int8) * (fab.astype(np.int8) - fa.astype(np.int8))
                s1[v0:v0 + vb, i] += term.sum(axis=1)
                st[v0:v0 + vb, i] += (fa != fab).sum(axis=1)
                g_rows[i] += term.sum(axis=0)
            if routh:
                worst.screen(model, params, sweep.name, values, XA, names, cols_a, valid_a, v0,
                             rows, 0)
                worst.screen(model, params, sweep.name, values, XB, names, cols_b, valid_b, v0,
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
    for j, n in enumerate(d.name for d in varied):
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
    worst_params = np.full((nv, len(names)), np.nan)
    found = worst.sample >= 0
    worst_params[found] = XAB[worst.sample[found]]
    worst_real = np.where(np.isfinite(worst.real), worst.real, np.nan)

    nominal_grid = params.replace(**{sweep.name: values})
    nominal_eigen = grid_stability(model, nominal_grid, "eigen")
    nominal = grid_stability(model, nominal_grid, "routh", trusted=True) if \
        routh and routh_trusted(model, nominal_grid) else nominal_eigen
    nominal_real = nominal_eigen.max_real
    try:
        crit: CriticalValues | None = critical_values(model, params, sweep.name, sweep.lo,
                                                      sweep.hi)
        problem = ""
    except LageshInputError as exc:
        crit, problem = None, str(exc)
    return RobustSweep(
        model=model, name=sweep.name, values=values, varied=varied, samples=N, seed=seed,
        fixed=fixed_values(model, params, (sweep.name, *names)),
        nominal=params.scalar_dict(names),
        unstable=count_a + count_b, unanalysable=unanalysable,
        worst_real=worst_real, worst_parameters=worst_params,
        first_order=first, total=tot, sensitivity=tuple(ranking),
        nominal_stable=np.asarray(nominal.stable), nominal_max_real=np.asarray(nominal_real),
        critical=crit, critical_problem=problem,
    )


def robust_sweep(model: GearModel, params: GearParameters, sweep: GridAxis,
                 varied: Sequence[Input], samples: int = DEFAULT_SAMPLES,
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
