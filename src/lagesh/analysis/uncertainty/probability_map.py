"""The probability of shimmy over a map plane, with uncertain parameters.

At every grid point of the x–y plane the same N scrambled Sobol' samples of
the uncertain parameters (common random numbers: the map is smooth, and
two points differ only by where they are) are classified by the plain Routh
recurrence, vectorised over grid points × samples in chunks of at most
:data:`~lagesh.analysis.uncertainty.verdicts.CHUNK_EVALUATIONS` evaluations.
The probability of linear instability at a point is the unstable share of
its N samples, with a 95 % Wilson interval (:func:`~.verdicts.wilson_interval`). The
deterministic map (the current values, exact Routh–Hurwitz) comes with it,
for reference. Where Routh–Hurwitz is not trustworthy for the model (a
sample of the plane × samples is checked,
:mod:`lagesh.analysis.stability.trust`) the samples are classified by their
eigenvalues instead, and the deterministic map is an eigenvalue map.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.progress import forward, run
from lagesh.analysis.stability.maps import StabilityMap, iter_stability_map, map_parameters
from lagesh.analysis.stability.trust import spread_indices
from lagesh.analysis.sweep import GridAxis
from lagesh.analysis.uncertainty.distributions import (
    ParameterDistribution,
    check_samples,
    check_seed,
    check_variations,
    sobol_points,
)
from lagesh.analysis.uncertainty.verdicts import check_evaluations, sample_verdicts, wilson_interval
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

#: Default Sobol' points per grid point (a 500 × 400 map: 5·10⁷ evaluations).
DEFAULT_MAP_SAMPLES = 256


@dataclass(frozen=True)
class ProbabilityMap:
    """Probability of linear instability over a grid: rows follow ``y``, columns ``x``."""

    model: GearModel
    x: GridAxis
    y: GridAxis
    varied: tuple[ParameterDistribution, ...]
    samples: int  #: N, Sobol' points per grid point
    seed: int
    fixed: dict[str, float]  #: every parameter neither an axis nor varied
    nominal: dict[str, float]  #: the varied parameters' current values
    unstable: NDArray[np.int64]  #: (ny, nx) unstable samples of the N
    unanalysable: int  #: samples with no equilibrium, over the whole map (counted unstable)
    deterministic: StabilityMap  #: the map at the current values

    @property
    def probability(self) -> NDArray[np.float64]:
        """(ny, nx) probability of linear instability."""
        return self.unstable / self.samples

    @property
    def confidence(self) -> NDArray[np.float64]:
        """(ny, nx, 2) its 95 % Wilson interval."""
        return wilson_interval(self.unstable, self.samples)

    @property
    def n_points(self) -> int:
        return int(self.unstable.size)

    def shares(self) -> tuple[float, float, float]:
        """Percent of the grid points where P = 0, 0 < P < 1, P = 1."""
        n = self.unstable.size
        zero = np.count_nonzero(self.unstable == 0)
        one = np.count_nonzero(self.unstable == self.samples)
        return 100 * zero / n, 100 * (n - zero - one) / n, 100 * one / n

    def as_dict(self) -> dict[str, object]:
        zero, between, one = self.shares()
        return {
            "model": self.model.name,
            "x": {"name": self.x.name, "min": self.x.lo, "max": self.x.hi, "n": self.x.n},
            "y": {"name": self.y.name, "min": self.y.lo, "max": self.y.hi, "n": self.y.n},
            "n_points": self.n_points, "samples": self.samples, "seed": self.seed,
            "vary": [d.as_dict() for d in self.varied],
            "probability_unstable": self.probability.tolist(),
            "percent_points": {"probability_0": zero, "between": between, "probability_1": one},
            "confidence_method": "Wilson score interval, 95 % (n = samples)",
            "unanalysable_samples": self.unanalysable,
            "deterministic_stable_percent": self.deterministic.stable_percent,
            "nominal": self.nominal, "fixed": self.fixed,
        }


def iter_probability_map(
    model: GearModel,
    params: GearParameters,
    x: GridAxis,
    y: GridAxis,
    varied: Sequence[ParameterDistribution],
    samples: int = DEFAULT_MAP_SAMPLES,
    seed: int = 0,
) -> Generator[float, None, ProbabilityMap]:
    """Probability of shimmy at every point of ``x`` × ``y``, chunk by chunk.

    Parameters
    ----------
    model, params
        The model and the other parameters (scalars).
    x, y
        The map's axes (neither may be varied).
    varied
        The uncertain parameters (:func:`~.distributions.parse_vary`).
    samples
        N, a power of 2: Sobol' points per grid point.
    seed
        Seed of the scrambling.
    """
    params = map_parameters(model, params, x, y)
    varied = tuple(varied)
    check_variations(varied, (x.name, y.name), "an axis of the map")
    model.check_uses(*(d.name for d in varied))
    N, seed = check_samples(samples), check_seed(seed)
    names = [d.name for d in varied]
    n_points = x.n * y.n
    check_evaluations(n_points * N, f"a probability map of {n_points:,} points × {N} samples")
    U = sobol_points(len(varied), N, seed)
    X = np.column_stack([d.values(U[:, j]) for j, d in enumerate(varied)])
    yield 0.0

    xs, ys = x.values, y.values
    pick_x, pick_y, pick_r = spread_indices(x.n, 8), spread_indices(y.n, 8), spread_indices(N, 4)
    corners = params.replace(**{x.name: np.tile(xs[pick_x], pick_y.size)[:, None],
                                y.name: np.repeat(ys[pick_y], pick_x.size)[:, None]},
                             **{n: X[pick_r, j][None, :] for j, n in enumerate(names)})
    plan = sample_verdicts(model, corners, N)
    routh, classify, R, G = plan.routh, plan.classify, plan.rows, plan.columns
    unstable = np.zeros(n_points, dtype=np.int64)
    unanalysable = 0
    chunks = math.ceil(n_points / G) * math.ceil(N / R)
    done = 0
    for g0 in range(0, n_points, G):
        flat = np.arange(g0, min(n_points, g0 + G))
        base = params.replace(**{x.name: xs[flat % x.n][:, None],
                                 y.name: ys[flat // x.n][:, None]})
        for r0 in range(0, N, R):
            grid = base.replace(**{n: X[r0:r0 + R, j][None, :] for j, n in enumerate(names)})
            _, unst, valid = classify(model, grid)
            unstable[flat] += unst.sum(axis=1)
            unanalysable += int(np.count_nonzero(~valid))
            done += 1
            yield 0.9 * done / chunks
    deterministic = yield from forward(
        iter_stability_map(model, params, x, y, "routh" if routh else "eigen"), 0.9, 1.0)
    return ProbabilityMap(
        model=model, x=x, y=y, varied=varied, samples=N, seed=seed,
        fixed=fixed_values(model, params, (x.name, y.name, *names)),
        nominal=params.scalar_dict(names), unstable=unstable.reshape(y.n, x.n),
        unanalysable=unanalysable, deterministic=deterministic,
    )


def probability_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                    varied: Sequence[ParameterDistribution], samples: int = DEFAULT_MAP_SAMPLES,
                    seed: int = 0) -> ProbabilityMap:
    """:func:`iter_probability_map` run to its result."""
    return run(iter_probability_map(model, params, x, y, varied, samples, seed))
