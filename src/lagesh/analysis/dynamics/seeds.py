"""Stable cycles found by simulation, as seeds for continuation (cycles not born at a Hopf point).

Continuation from Hopf points sees every branch that is connected to the
equilibrium — but not an **isola**, a closed family of cycles born at a fold
pair of its own, nor a large cycle on a branch whose Hopf point lies outside
the range searched. Where the equilibrium is stable at every value such a
family makes a band of the swept parameter *bistable*, and Hopf continuation
alone would call it safe.

So, beside the Hopf points, the nonlinear motion is simulated from large
disturbances at sampled values of the swept parameter — one batch of every
(value, ψ₀) pair with the batched DOP853
(:mod:`~lagesh.analysis.integration.batched`), ψ deviated by ψ₀ from its
equilibrium, the other states at theirs — until each settles (the settle
rule of the amplitude map and bifurcation sweep). A run that settles on a
limit cycle gives a :class:`Seed`: its state at the end (on the cycle) and
the period of its last window. :mod:`~lagesh.analysis.dynamics.continuation`
corrects each seed by Newton at its value and follows it both ways, unless
it lies on a branch already followed.

What was searched — the values, the ψ₀, the verdicts, the runs that did not
settle — is a :class:`Coverage`: "no other attractor" is a claim with stated
limits, not a silence.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.integration import verdict
from lagesh.analysis.integration.amplitude import cycle_frequency
from lagesh.analysis.integration.batched import iter_advance, start_points
from lagesh.analysis.integration.points import PointSet
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import Work
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]

#: Threads sharing the search's compiled windows (they run without the GIL; every run's result
#: is its own, whatever the number) …
SEARCH_THREADS = max(1, min(4, os.cpu_count() or 1))


def search_threads() -> int:
    """… in the main process; one in a worker process (whose siblings share the cores)."""
    return 1 if multiprocessing.parent_process() is not None else SEARCH_THREADS


@dataclass(frozen=True)
class SeedSearch:
    """Where stable cycles are looked for by simulation: ``values`` evenly spaced values of
    the swept parameter (the midpoints of equal cells of the range), from each of
    ``amplitudes`` initial yaw deviations ψ₀ = ``psi0_max``·2^−k (k = amplitudes − 1 … 0),
    each run at most ``t_max`` s."""

    values: int = 8
    psi0_max: float = 0.4  #: rad, the largest initial disturbance
    amplitudes: int = 3
    t_max: float = 8.0  #: s
    tolerance: float = 5e-3  #: relative amplitude change per window that counts as settled

    def __post_init__(self) -> None:
        checks = [(isinstance(self.values, int) and 1 <= self.values <= 200,
                   f"search values = {self.values!r}; allowed: an integer from 1 to 200"),
                  (isinstance(self.amplitudes, int) and 1 <= self.amplitudes <= 8,
                   f"search amplitudes = {self.amplitudes!r}; allowed: an integer from 1 to 8"),
                  (math.isfinite(self.psi0_max) and 0 < self.psi0_max <= math.pi / 4,
                   f"search psi0 = {self.psi0_max:g} rad; allowed: 0 < psi0 ≤ π/4")]
        for ok, message in checks:
            if not ok:
                raise LageshInputError(message)
        self.rule(self.psi0_max)  # checks t_max and the tolerance

    def rule(self, psi0: float) -> SettleRule:
        return SettleRule(psi0=psi0, t_max=self.t_max, tolerance=self.tolerance)

    def sample_values(self, lo: float, hi: float) -> Array:
        return lo + (np.arange(self.values) + 0.5) * (hi - lo) / self.values

    @property
    def psi0s(self) -> Array:
        return self.psi0_max * 2.0 ** -np.arange(self.amplitudes - 1, -1, -1.0)


@dataclass(frozen=True)
class Seed:
    """A run that settled on a limit cycle."""

    value: float  #: of the swept parameter
    psi0: float  #: rad, the run's initial yaw deviation
    x0: Array = field(repr=False)  #: the state at the end of the run (on the cycle)
    period: float  #: s, from the last window's frequency (nan: too slow to measure there)
    amplitude: float  #: rad, ψ amplitude of the last window

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "psi0": self.psi0, "period": self.period,
                "amplitude": self.amplitude}


@dataclass(frozen=True)
class Coverage:
    """What the search by simulation looked at and found."""

    search: SeedSearch
    values: tuple[float, ...]
    verdicts: dict[str, int]  #: runs of each verdict
    seeds: tuple[Seed, ...]  #: every run that settled on a cycle (before merging)
    not_settled: tuple[tuple[float, float], ...]  #: (value, ψ₀) of runs without a verdict
    diverged: tuple[tuple[float, float], ...]  #: (value, ψ₀) of runs that left |ψ| ≤ π/2
    new_families: int = 0  #: branches followed from seeds (not on a branch already known)
    merged: int = 0  #: seeds that lay on a branch already followed
    failed: int = 0  #: seeds whose Newton correction to a cycle did not converge
    #: where the runs started from: None, the search's sampled values and ψ₀; or the line of an
    #: amplitude map (:class:`~lagesh.analysis.dynamics.map_seeds.MapLine`)
    source: Any = None

    @property
    def runs(self) -> int:
        return sum(self.verdicts.values())

    def text(self, name: str, unit: str) -> str:
        s = self.search
        vals = np.asarray(self.values)
        if self.source is not None:
            if not self.runs:
                return self.source.text() + ": nothing to seed"
            head = (f"{self.source.text()}; runs from psi0 = {self.source.psi0:g} rad and from "
                    f"each cycle's amplitude, at most {s.t_max:g} s: "
                    + ", ".join(f"{n} {k}" for k, n in self.verdicts.items() if n))
        else:
            head = (f"searched psi0 up to {s.psi0_max:g} rad "
                    f"({', '.join(f'{a:.3g}' for a in s.psi0s)}) at {vals.size} values of {name} "
                    f"({vals.min():.4g}–{vals.max():.4g} {unit}), runs of at most {s.t_max:g} s: "
                    + ", ".join(f"{n} {k}" for k, n in self.verdicts.items() if n))
        among = " among the runs that settled" if self.not_settled or self.diverged else ""
        if not self.seeds:
            found = "; no other attractor found" + among
        elif self.new_families:
            fam = "family" if self.new_families == 1 else "families"
            found = (f"; {len(self.seeds)} runs settled on a cycle: {self.new_families} {fam} "
                     f"not born at a Hopf point followed (the cycles found at "
                     f"{self.merged} other value(s) lie on a branch already followed)")
        else:
            found = (f"; {len(self.seeds)} runs settled on a cycle, "
                     + ("the corrected ones" if self.failed else "all")
                     + " on branches already known"
                     + ("" if self.failed else ": no other attractor found" + among))
        out = head + found
        if self.failed:
            out += (f"; {self.failed} settled cycle(s) could not be corrected by Newton (not "
                    "followed: what lies there is unknown)")
        for label, runs in (("did not settle", self.not_settled), ("diverged", self.diverged)):
            if runs:
                where = ", ".join(sorted({f"{v:.4g}" for v, _ in runs}, key=float))
                out += (f"; {len(runs)} runs {label} (at {name} = {where} {unit}): what they "
                        "approach is unknown")
        return out

    def as_dict(self) -> dict[str, Any]:
        s = self.search
        where: dict[str, Any] = (
            {"psi0_max": s.psi0_max, "psi0": [float(a) for a in s.psi0s]} if self.source is None
            else {"amplitude_map": self.source.as_dict()})
        return {**where,
                "values": list(self.values), "t_max": s.t_max, "tolerance": s.tolerance,
                "runs": self.runs, "verdicts": dict(self.verdicts),
                "seeds": [sd.as_dict() for sd in self.seeds],
                "not_settled": [list(r) for r in self.not_settled],
                "diverged": [list(r) for r in self.diverged],
                "new_families": self.new_families, "merged": self.merged,
                "not_corrected": self.failed,
                "other_attractor_found": self.new_families > 0}


def iter_seeds(model: GearModel, params: GearParameters, name: str, lo: float, hi: float,
               search: SeedSearch) -> Work[Coverage]:
    """Simulate every (value, ψ₀) pair of ``search`` over [lo, hi] in one batch; yields the
    fraction done after each window and returns the :class:`Coverage` (seeds included)."""
    values = search.sample_values(lo, hi)
    psi0s = search.psi0s
    batch = params.replace(**{name: values})
    sets = [start_points(model, batch, search.rule(float(a))) for a in psi0s]
    pts: PointSet = PointSet.concat(sets)
    rule = search.rule(float(psi0s[-1]))  # (the windows and limits are the same for all)
    pts = yield from iter_advance(model, pts, rule, threads=search_threads())
    return coverage_of(search, tuple(float(v) for v in values), np.tile(values, psi0s.size),
                       np.repeat(psi0s, values.size), pts)


def coverage_of(search: SeedSearch, values: tuple[float, ...], v_of: Array, a_of: Array,
                pts: PointSet | None, source: Any = None) -> Coverage:
    """The :class:`Coverage` of the runs ``pts`` (run k at value v_of[k] from ψ₀ a_of[k]; None:
    no runs) at the sampled ``values``."""
    seeds, not_settled, diverged = [], [], []
    size = 0 if pts is None else pts.size
    for k in range(size):
        assert pts is not None
        run = (float(v_of[k]), float(a_of[k]))
        code = int(pts.code[k])
        if code == verdict.NOT_SETTLED:
            not_settled.append(run)
        elif code == verdict.DIVERGED:
            diverged.append(run)
        elif code == verdict.LIMIT_CYCLE:
            # (a cycle slower than the window has no frequency there: its period is measured
            # when it is corrected, see period_of)
            f = float(pts.frequency_hz[k])
            seeds.append(Seed(run[0], run[1], pts.y[:, k].copy(), 1.0 / f if f > 0 else math.nan,
                              float(pts.amplitude[k])))
    counts = ({} if pts is None else
              {s: int(np.count_nonzero(pts.code == c)) for c, s in enumerate(verdict.VERDICTS)})
    return Coverage(search, values, {k: n for k, n in counts.items() if n}, tuple(seeds),
                    tuple(not_settled), tuple(diverged), source=source)


def period_of(model: GearModel, params: GearParameters, name: str, seed: Seed,
              t_span: float = 1.5) -> float:
    """The period of a seed's cycle from ψ's mid-line crossings over ``t_span`` s from its
    state (for a cycle too slow for the search's windows); nan if fewer than two."""
    from lagesh.analysis.dynamics.shooting import Flow
    from lagesh.analysis.integration import TIME_HISTORY, integrate

    flow = Flow(model, params, name)
    t = np.linspace(0.0, t_span, 8001)
    sol = integrate(lambda _t, x: flow.rhs(x, seed.value), (0.0, t_span), seed.x0, TIME_HISTORY,
                    t_eval=t)
    f = cycle_frequency(sol.t, sol.y[flow.yaw])
    return 1.0 / f if f > 0 else math.nan


def distinct(seeds: tuple[Seed, ...], rtol: float = 2e-2) -> list[Seed]:
    """One seed per (value, cycle): runs from different ψ₀ that settled on the same cycle
    (amplitude and period within ``rtol``) count once."""
    out: list[Seed] = []
    for sd in seeds:
        if not any(o.value == sd.value and abs(o.amplitude - sd.amplitude) <= rtol * o.amplitude
                   and (abs(o.period - sd.period) <= rtol * o.period
                        or math.isnan(o.period) and math.isnan(sd.period)) for o in out):
            out.append(sd)
    return out


def with_counts(cov: Coverage, new_families: int, merged: int, failed: int) -> Coverage:
    return dataclasses.replace(cov, new_families=new_families, merged=merged, failed=failed)
