"""Which state is ψ, and the amplitude and frequency of its oscillation: one definition each.

The **amplitude** is half the peak-to-peak of the samples, each interior
extreme refined by the parabola through it and its two neighbours (so it
does not depend on where the samples fall on a peak). It is what the
settle rule compares window by window (simulation, batched limit cycles)
and what a continued cycle reports: one number for one motion, however it
was found. The **frequency** comes from the upward crossings of the
mid-line.

Numpy only (no integrator).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from lagesh.models import GearModel

Array = NDArray[np.float64]


def yaw_index(model: GearModel) -> int:
    """Where ψ is in ``model``'s state (the state called psi, else the first)."""
    return model.states.index("psi") if "psi" in model.states else 0


def peak_amplitudes(psi: Array) -> Array:
    """The amplitude of every row of ``psi`` (oscillations × samples, ≥ 3 samples).

    Each row's value depends only on that row (no sum across rows): a batch
    of points gives each the number it would get alone. A row without an
    interior extreme gets its largest |ψ|.
    """
    d = np.diff(psi, axis=1)
    row, col = np.nonzero(d[:, :-1] * d[:, 1:] < 0)  # interior extremes (col + 1)
    y0, y1, y2 = psi[row, col], psi[row, col + 1], psi[row, col + 2]
    den = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        ext = np.where(den != 0, y1 - 0.125 * (y2 - y0) ** 2 / den, y1)
    hi = psi.max(axis=1)
    lo = psi.min(axis=1)
    np.maximum.at(hi, row, ext)
    np.minimum.at(lo, row, ext)
    has = np.zeros(psi.shape[0], dtype=bool)
    has[row] = True
    return np.where(has, 0.5 * (hi - lo), np.max(np.abs(psi), axis=1))


def peak_amplitude(psi: Array) -> float:
    """The amplitude of one sampled oscillation (see :func:`peak_amplitudes`); with fewer
    than 3 samples, the largest |ψ| (0 for none)."""
    psi = np.asarray(psi, dtype=float)
    if psi.size < 3:
        return float(np.max(np.abs(psi))) if psi.size else 0.0
    return float(peak_amplitudes(psi[None, :])[0])


def cycle_frequency(t: Array, psi: Array) -> float:
    """Frequency (Hz) from the upward crossings of ψ's mid-line (nan if fewer than 2)."""
    x = psi - 0.5 * (psi.max() + psi.min())
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if i.size < 2:
        return math.nan
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return float((tc.size - 1) / (tc[-1] - tc[0]))
