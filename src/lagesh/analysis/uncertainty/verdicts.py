"""Verdicts on many uncertain samples at once, and what bounds their work.

Both uncertainty analyses (:mod:`.robust`, :mod:`.probability_map`) classify
arrays of operating points × samples in chunks: by the plain Routh recurrence
(:func:`not_stable`) where Routh–Hurwitz is trustworthy for the model
(:func:`routh_trusted`), by the eigenvalues otherwise (:func:`eigen_not_stable`);
:func:`sample_verdicts` chooses between them and sizes their chunks,
:func:`check_evaluations` refuses work beyond :data:`MAX_EVALUATIONS`, and
:func:`wilson_interval` is the confidence interval of every probability they
report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.routh import first_column_sign_changes
from lagesh.analysis.stability.trust import TRUST_SAMPLES, routh_trust_for
from lagesh.analysis.stability.verdict import grid_stability
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]

#: Operating points per vectorised call (as the maps': the Routh recurrence's arrays stay
#: in the CPU cache).
CHUNK_EVALUATIONS = 1 << 15
#: Sample rows per chunk (a chunk is a block of rows × a block of swept values or points).
ROW_BLOCK = 1 << 12
#: Operating points per call where the eigenvalues classify (each holds its state matrix).
EIGEN_CHUNK_EVALUATIONS = 1 << 12
#: Largest analysis accepted (model evaluations).
MAX_EVALUATIONS = 1_000_000_000
#: z of a two-sided 95 % interval.
Z95 = 1.959963984540054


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



def check_evaluations(evaluations: int, what: str) -> None:
    if evaluations > MAX_EVALUATIONS:
        raise LageshInputError(f"{what} needs {evaluations:,} model evaluations; allowed: at "
                               f"most {MAX_EVALUATIONS:,} (fewer samples or values)")



def routh_trusted(model: GearModel, grid: GearParameters) -> bool:
    """Whether the Routh recurrence may classify the points of ``grid`` (a sample of them
    is checked: :mod:`lagesh.analysis.stability.trust`)."""
    return routh_trust_for(model, grid, samples=TRUST_SAMPLES * TRUST_SAMPLES).trusted


def eigen_not_stable(model: GearModel, grid: GearParameters,
                     ) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """(largest real part, not stable, analysable) at every point held in ``grid``, by the
    eigenvalues (the eigenvalue map's verdict)."""
    g = grid_stability(model, grid, "eigen")
    return (np.asarray(g.max_real), ~np.asarray(g.stable),
            np.asarray(g.unstable_roots) >= 0)


def not_stable(model: GearModel, grid: GearParameters,
               ) -> tuple[list[Array], NDArray[np.bool_], NDArray[np.bool_]]:
    """(characteristic columns, not stable, analysable) at every point held in ``grid``, by
    the Routh recurrence (where it is trusted; else :func:`eigen_not_stable`)."""
    with np.errstate(all="ignore"):
        cols = [np.broadcast_to(np.asarray(c, dtype=float), grid.shape)
                for c in model.characteristic_columns(grid)]
    changes, decided = first_column_sign_changes(cols)
    valid = np.logical_and.reduce([np.isfinite(c) for c in cols])
    return cols, ~(decided & (changes == 0)), valid


@dataclass(frozen=True)
class SampleVerdicts:
    """How one analysis classifies its samples: the method, and its chunks of work."""

    routh: bool  #: by the Routh recurrence (else by the eigenvalues)
    rows: int  #: sample rows per chunk
    columns: int  #: swept values or grid points per chunk

    def classify(self, model: GearModel, grid: GearParameters
                 ) -> tuple[Any, NDArray[np.bool_], NDArray[np.bool_]]:
        """:func:`not_stable` or :func:`eigen_not_stable` of the points of ``grid``."""
        return (not_stable if self.routh else eigen_not_stable)(model, grid)


def sample_verdicts(model: GearModel, sample: GearParameters, samples: int) -> SampleVerdicts:
    """The classification of an analysis of ``samples`` samples per point: by the Routh
    recurrence if it is trustworthy on ``sample`` (a spread of the analysis's points ×
    samples), with chunks of at most :data:`CHUNK_EVALUATIONS` points; else by the
    eigenvalues, in chunks of at most :data:`EIGEN_CHUNK_EVALUATIONS`."""
    routh = routh_trusted(model, sample)
    chunk = CHUNK_EVALUATIONS if routh else EIGEN_CHUNK_EVALUATIONS
    rows = min(samples, ROW_BLOCK, chunk)
    return SampleVerdicts(routh, rows, max(1, chunk // rows))
