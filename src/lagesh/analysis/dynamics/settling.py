"""When a nonlinear motion has settled: the rule, the amplitude and the frequency of ψ.

Numpy only (no integrator): the verdict logic that :mod:`lagesh.analysis.dynamics.limit_cycle`
applies window by window, and the rule's defaults that the CLI and GUI show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError

Array = NDArray[np.float64]


STATUSES = ("limit cycle", "decayed", "not settled", "diverged")
#: Longest run one point may take (s).
MAX_RUN = 600.0


@dataclass(frozen=True)
class SettleRule:
    """How long to simulate and when to call the motion settled."""

    psi0: float = 0.1  #: initial yaw angle, rad (all other states 0)
    window: float = 0.25  #: s, amplitude-comparison window (~14 shimmy periods)
    t_min: float = 1.0  #: s, simulated before any verdict (initial transient)
    t_max: float = 30.0  #: s, give up ("not settled") after this
    tolerance: float = 5e-3  #: relative amplitude change per window, and still to come
    decay_amplitude: float = 1e-5  #: rad, below this the motion has decayed

    @property
    def shortest_run(self) -> float:
        """The shortest run that can reach a verdict (s): the transient and three windows."""
        return self.t_min + 3 * self.window

    def __post_init__(self) -> None:
        checks = [
            (math.isfinite(self.psi0) and 0 < abs(self.psi0) <= math.pi / 4,
             f"psi0 = {self.psi0:g} rad; allowed: 0 < |psi0| ≤ π/4"),
            (math.isfinite(self.window) and 0.02 <= self.window <= 10,
             f"window = {self.window:g} s; allowed: 0.02 … 10 s"),
            (math.isfinite(self.t_min) and 0 <= self.t_min <= MAX_RUN,
             f"transient t_min = {self.t_min:g} s; allowed: 0 … {MAX_RUN:g} s"),
            (math.isfinite(self.t_max) and self.shortest_run <= self.t_max <= MAX_RUN,
             (f"longest run t_max = {self.t_max:g} s; allowed: {self.shortest_run:g} … "
             f"{MAX_RUN:g} s (the first {self.t_min:g} s are a transient, then the ψ amplitude "
             f"of at least three {self.window:g} s stretches is compared)")),
            (math.isfinite(self.tolerance) and 0 < self.tolerance < 0.5,
             f"tolerance = {self.tolerance:g}; allowed: 0 < tolerance < 0.5"),
            (math.isfinite(self.decay_amplitude) and self.decay_amplitude > 0,
             f"decay amplitude = {self.decay_amplitude:g} rad; allowed: > 0"),
        ]
        for ok, message in checks:
            if not ok:
                raise LageshInputError(message)


def peak_amplitude(psi: Array) -> float:
    """Half the peak-to-peak of ψ, with each extreme refined by a parabola through 3 samples."""
    if psi.size < 3:
        return float(np.max(np.abs(psi))) if psi.size else 0.0
    d = np.diff(psi)
    i = np.nonzero(d[:-1] * d[1:] < 0)[0] + 1  # interior extremes
    if i.size == 0:
        return float(np.max(np.abs(psi)))
    y0, y1, y2 = psi[i - 1], psi[i], psi[i + 1]
    den = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        ext = np.where(den != 0, y1 - 0.125 * (y2 - y0) ** 2 / den, y1)
    return float(0.5 * (max(ext.max(), psi.max()) - min(ext.min(), psi.min())))


def cycle_frequency(t: Array, psi: Array) -> float:
    """Frequency (Hz) from the upward zero crossings of ψ − mean(ψ) (nan if < 2)."""
    x = psi - 0.5 * (psi.max() + psi.min())
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if i.size < 2:
        return math.nan
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return float((tc.size - 1) / (tc[-1] - tc[0]))


def judge(amps: Array, rule: SettleRule, linear_rate: float, linear_stable: bool) -> str | None:
    """Verdict on the window amplitudes so far, or None to keep simulating."""
    if amps[-1] < rule.decay_amplitude:
        return "decayed"
    if amps.size < 4:
        return None
    a1, a2, a3, a4 = amps[-4:]
    d = np.array([a2 - a1, a3 - a2, a4 - a3])
    rel = np.abs(d) / np.array([a2, a3, a4])
    if linear_stable and np.all(d[1:] < 0):
        rates = np.log(np.array([a3 / a2, a4 / a3])) / rule.window
        if np.all(np.abs(rates - linear_rate) <= 0.1 * abs(linear_rate)):
            return "decayed"
    if np.any(rel > rule.tolerance):
        return None
    if d[1] * d[2] > 0 and abs(d[2]) >= abs(d[1]) and rel[2] > 1e-6:
        return None  # the change is not shrinking: a slow drift, not a cycle
    if d[1] * d[2] > 0:
        q = d[2] / d[1]
        remaining = abs(d[2]) * q / (1 - q) if q < 1 else abs(d[2])
    else:
        remaining = abs(d[2])  # changes alternate: measurement-level jitter
    return "limit cycle" if remaining <= rule.tolerance * a4 else None
