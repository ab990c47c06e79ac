"""Periodic orbits by continuation: stable and unstable limit cycles along a parameter.

Simulating until the motion settles finds only *stable* cycles. Here every
cycle born at a Hopf point is followed as the swept parameter p changes,
stable or not, the way AUTO-07p does — but by **shooting** on the flow
rather than by collocation, because the tyres' ``clip``/``where`` make the
right-hand side only piecewise smooth and an adaptive integrator steps over
the kinks without losing accuracy.

* **Hopf points** come from :func:`~lagesh.analysis.stability.critical.critical_values`
  (exact where A is polynomial in p). At each, the first Lyapunov
  coefficient l₁ (Kuznetsov's formula, with the multilinear forms B and C
  taken as central differences of the *exact* Jacobian) says whether it is
  *supercritical* (l₁ < 0: small stable cycles are born on the side where the
  equilibrium is unstable) or *subcritical* (l₁ > 0: unstable cycles on the
  stable side).
* **Cycles**: unknowns (x₀, T, p) with the equations φ(T; x₀, p) − x₀ = 0
  (periodicity), a phase condition (x₀ on the plane through the previous
  cycle's x₀ normal to the flow there) and the pseudo-arclength condition.
  Newton's method uses the monodromy matrix M = ∂φ/∂x₀ and the sensitivity
  ∂φ/∂p from the variational equations, integrated with the flow (DOP853,
  tight tolerances). The step length adapts to Newton's convergence.
* **Stability** from the Floquet multipliers, the eigenvalues of M: one is
  1 (the flow direction; how close it comes is reported as a check), and
  the cycle is stable when every other lies inside the unit circle by more
  than :data:`FLOQUET_BAND` (dst7's nearly undamped fore-aft mode keeps
  multipliers within 2·10⁻³ of the circle: the band must be much tighter).
* **Special points** where the number of multipliers outside the circle
  changes: a real one through +1 where p turns back (**fold** of cycles),
  through −1 (**period doubling**), a complex pair (**torus**,
  Neimark–Sacker); each located by interpolating the crossing multiplier's
  distance to the circle along the branch.
* **Bistable** stretches of p: a stable cycle coexists with the stable
  equilibrium — a large enough disturbance starts a shimmy that never stops.
* **Families not born at a Hopf point** (an isola, or a branch whose Hopf
  point is outside the range searched): the motion is simulated from large
  disturbances at sampled values (:mod:`~lagesh.analysis.dynamics.seeds`),
  and each settled cycle that lies on no branch already followed is
  corrected and followed both ways (:mod:`~lagesh.analysis.dynamics.seeded`).
  What was searched is the result's :attr:`Continuation.coverage`. With an
  amplitude map's line (:mod:`~lagesh.analysis.dynamics.map_seeds`), runs from
  the map's cycles seed families the same way (:attr:`Continuation.map_coverage`).
* **Period-doubled branches**: at each located period doubling the branch of twice the
  period is switched onto and followed like any other, down a cascade
  (:mod:`~lagesh.analysis.dynamics.period_doubling`).

The amplitude of a cycle is half the peak-to-peak of ψ over it (rad), as
for a simulated cycle (:func:`~lagesh.analysis.integration.amplitude.
peak_amplitude`). The pieces: the flow and its Newton step
(:mod:`~lagesh.analysis.dynamics.shooting`), the Hopf points
(:mod:`~lagesh.analysis.dynamics.hopf`) and one branch's continuation
(:mod:`~lagesh.analysis.dynamics.branch`); this module gathers them along a
sweep.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.branch import (
    FLOQUET_BAND,
    KINDS,
    Branch,
    BranchFollower,
    ContinuationSettings,
    CyclePoint,
    SpecialPoint,
)
from lagesh.analysis.dynamics.hopf import HopfPoint, hopf_points
from lagesh.analysis.dynamics.map_seeds import MapLine, iter_map_seeds
from lagesh.analysis.dynamics.period_doubling import iter_doubled_branches
from lagesh.analysis.dynamics.point import scalar_point
from lagesh.analysis.dynamics.seeded import iter_seeded_branches
from lagesh.analysis.dynamics.seeds import Coverage, SeedSearch, iter_seeds
from lagesh.analysis.dynamics.shooting import Flow, NoConvergence
from lagesh.analysis.integration import SHOOTING, integrate
from lagesh.analysis.progress import Work, forward, run
from lagesh.analysis.stability.critical import CriticalValues, critical_values, within
from lagesh.analysis.sweep import check_sweep_range
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]

__all__ = ["FLOQUET_BAND", "KINDS", "Branch", "Continuation", "ContinuationSettings",
           "Coverage", "CyclePoint", "HopfPoint", "Orbit", "SeedSearch", "SpecialPoint",
           "continuation", "iter_continuation", "search_range"]


@dataclass(frozen=True)
class Orbit:
    """One continued cycle over a period."""

    cycle: CyclePoint
    t: Array  #: s, from 0 to the period
    states: Array  #: (n, samples)
    state_names: tuple[str, ...]
    yaw: int  #: row of ψ


@dataclass(frozen=True)
class Continuation:
    """Every Hopf point along the sweep, the branch of cycles from each, and the bistable
    stretches (a stable cycle beside the stable equilibrium)."""

    model: GearModel
    name: str
    lo: float
    hi: float
    fixed: dict[str, float]
    critical: CriticalValues
    hopf: tuple[HopfPoint, ...]
    branches: tuple[Branch, ...]
    bistable: tuple[tuple[float, float], ...]
    params: GearParameters = field(repr=False)  #: of the run (the swept one at its default)
    searched: tuple[float, float] = (math.nan, math.nan)  #: where Hopf points were looked for
    #: what the search by simulation for cycles not born at a Hopf point covered (None: none)
    coverage: Coverage | None = None
    #: what the runs from an amplitude map's cycles covered (None: no map given)
    map_coverage: Coverage | None = None

    def in_range(self, value: float) -> bool:
        return self.lo <= value <= self.hi

    @property
    def relevant_branches(self) -> tuple[Branch, ...]:
        """Each branch once (not again from its other end), and only those with a cycle
        in the range."""
        return tuple(b for b in self.branches if b.repeats is None
                     and any(self.in_range(c.value) for c in b.points))

    def cycles_at(self, value: float) -> tuple[CyclePoint, ...]:
        """Every continued cycle at exactly ``value`` of the swept parameter — one where a
        branch crosses it — each corrected by Newton (p held) from the nearer continued
        cycle. Raises :class:`LageshInputError` if a correction does not converge."""
        if not math.isfinite(value):
            raise LageshInputError(f"{self.name} = {value!r}; allowed: a finite number")
        m = self.model
        follower = BranchFollower(m, self.params, self.name, *self.searched,
                             ContinuationSettings())
        out = []
        for b in self.relevant_branches:
            for u, v in itertools.pairwise(b.points):
                if (u.value - value) * (v.value - value) > 0 or u.value == v.value:
                    continue
                start = u if abs(u.value - value) <= abs(v.value - value) else v
                w = follower.w = follower.scales(start.period)
                X = np.concatenate([start.x0, [start.period, start.value]])
                tangent = np.zeros(X.size)
                tangent[-1] = 1.0 / w[-1]  # along p, of unit weighted length
                ds = w[-1] * (value - start.value)
                f = follower.flow.rhs(start.x0, start.value)
                try:
                    Xn, Jm, psi = follower.correct(X + ds * tangent, f / np.linalg.norm(f),
                                                   start.x0, tangent, X, ds, w)
                except NoConvergence as exc:
                    raise LageshInputError(
                        f"the cycle at {self.name} = {value:g} next to the continued one at "
                        f"{start.value:.6g} did not converge ({exc})") from None
                out.append(follower._cycle(follower.state(Xn, Jm, psi)))
        return tuple(out)

    def orbit(self, cycle: CyclePoint, samples: int = 401) -> Orbit:
        """The states over one period of ``cycle`` (a point of one of the branches)."""
        m = self.model
        flow = Flow(m, self.params, self.name)
        t = np.linspace(0.0, cycle.period, samples)
        sol = integrate(lambda _t, x: flow.rhs(x, cycle.value), (0.0, cycle.period), cycle.x0,
                        SHOOTING, t_eval=t)  # (raises IntegrationError if it fails)
        return Orbit(cycle, t, sol.y, tuple(m.states), flow.yaw)

    def as_dict(self) -> dict[str, Any]:
        return {"model": self.model.name,
                "sweep": {"name": self.name, "min": self.lo, "max": self.hi},
                "hopf_searched": list(self.searched),
                "hopf": [h.as_dict() | {"in_range": self.in_range(h.value)} for h in self.hopf],
                "branches": [b.as_dict() for b in self.branches],
                "bistable": [list(iv) for iv in self.bistable],
                "equilibrium_unstable_intervals": [list(iv) for iv in
                                                   self.critical.unstable_intervals],
                "fixed": self.fixed,
                "search": None if self.coverage is None else self.coverage.as_dict(),
                "map_search": None if self.map_coverage is None else self.map_coverage.as_dict()}



def _stable_stretches(branch: Branch) -> list[tuple[float, float]]:
    """The stretches of p a branch's stable cycles cover (ends at its special points)."""
    pts = branch.points
    out = []
    for k, (u, v) in enumerate(itertools.pairwise(pts)):
        if u.stable and v.stable:
            out.append((u.value, v.value))
        elif u.stable or v.stable:
            ends = [sp.value for sp in branch.special if sp.after == k]
            end = (min(ends, key=lambda e: abs(e - (u.value if u.stable else v.value)))
                   if ends else None)
            if end is not None:
                out.append((u.value, end) if u.stable else (end, v.value))
    return [(min(a, b), max(a, b)) for a, b in out]


def _bistable(critical: CriticalValues, branches: Sequence[Branch]) -> tuple[tuple[float, float], ...]:
    """Stretches of p in the sweep where a stable cycle exists while the equilibrium is
    stable."""
    stable_cycles = [iv for b in branches for iv in _stable_stretches(b)]
    out: list[tuple[float, float]] = []
    for lo, hi in _union(stable_cycles):
        pieces = [(max(lo, critical.lo), min(hi, critical.hi))]
        for ulo, uhi in critical.unstable_intervals:  # minus where the equilibrium is unstable
            pieces = [seg for a, b in pieces for seg in ((a, min(b, ulo)), (max(a, uhi), b))
                      if seg[1] > seg[0]]
        out.extend(pieces)
    return tuple((a, b) for a, b in _union(out) if b > a)


def _union(intervals: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for a, b in sorted(intervals):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return [(a, b) for a, b in merged]


# --- the entry points ------------------------------------------------------------


#: Hopf points are searched beyond the range by this fraction of its width on either side
#: (within the parameter's bounds): a branch born just outside may reach into the range.
SEARCH_MARGIN = 0.5


#: The search by simulation for cycles not born at a Hopf point that a continuation does unless
#: told otherwise (``search=None``: none).
DEFAULT_SEARCH = SeedSearch()


def search_range(model: GearModel, name: str, lo: float, hi: float) -> tuple[float, float]:
    """Where Hopf points are looked for: [lo, hi] widened by :data:`SEARCH_MARGIN`, never
    past the parameter's bounds (at most halfway to a bound)."""
    sp = model.spec(name)
    width = SEARCH_MARGIN * (hi - lo)
    a, b = lo - width, hi + width
    if sp.minimum is not None:
        a = max(a, 0.5 * (sp.minimum + lo))
    if sp.maximum is not None:
        b = min(b, 0.5 * (sp.maximum + hi))
    return a, b


def iter_continuation(model: GearModel, params: GearParameters, name: str, lo: float,
                      hi: float, settings: ContinuationSettings | None = None,
                      search: SeedSearch | None = DEFAULT_SEARCH,
                      seed_map: MapLine | None = None,
                      map_runs: SeedSearch | None = None) -> Work[Continuation]:
    """Hopf points along ``name`` and the branch of cycles from each, for [lo, hi]; then,
    unless ``search`` is None, the families through the stable cycles that simulation from
    large disturbances finds (:class:`SeedSearch`) on none of those branches; then, with
    ``seed_map`` (:func:`~lagesh.analysis.dynamics.map_seeds.map_line`), those through the
    cycles that runs from an amplitude map's cycles along ``name`` settle on (the settle rule
    and length of ``map_runs``, else of ``search``, else of the default search).

    Hopf points are looked for over :func:`search_range` (the range and a margin on
    either side), and their branches followed over it too, so that cycles born just
    outside the range that reach into it are seen. Yields the fraction done (a cancel
    point between continuation steps) and returns a :class:`Continuation`.
    """
    s = settings or ContinuationSettings()
    m = model
    check_sweep_range(name, lo, hi, m)
    if seed_map is not None and seed_map.name != name:
        raise LageshInputError(f"the amplitude map's line is along {seed_map.name}; the "
                               f"continuation sweeps {name}")
    params = scalar_point(m, params, "the fixed parameters of a continuation must be scalars")
    wide_lo, wide_hi = search_range(m, name, lo, hi)
    wide = critical_values(m, params, name, wide_lo, wide_hi)
    # The range's own: the wide search's crossings in it (an exact search), else its own search.
    critical = within(wide, params, lo, hi) or critical_values(m, params, name, lo, hi)
    yield 0.02
    follower = BranchFollower(m, params, name, wide_lo, wide_hi, s)
    hopf = hopf_points(m, params, wide, follower.flow)
    follower.hopf = hopf
    branches: list[Branch] = []
    hopf_share = 0.95 if search is None and seed_map is None else 0.49
    for k, h in enumerate(hopf):
        # A branch that ended at this Hopf point is this point's branch too, from its end.
        same = next((b for b in branches if b.ends_at == h.value and b.repeats is None), None)
        if same is not None:
            last = len(same.points) - 2
            special = tuple(dataclasses.replace(sp, after=last - sp.after)
                            for sp in same.special[::-1])
            branches.append(Branch(h, same.points[::-1], special,
                                   f"the branch from {name} = {same.start:.6g}, "
                                   "followed from its other end", same.start, same.start))
            continue
        started = time.perf_counter()
        share = hopf_share / len(hopf)
        branch = yield from forward(follower.follow(h), 0.02 + k * share, 0.02 + (k + 1) * share)
        branches.append(dataclasses.replace(branch, seconds=time.perf_counter() - started))
    # The period-doubled branches of those (and down a cascade), before the search: a
    # doubled cycle the search finds then lies on a branch already followed.
    hopf_end = 0.02 + hopf_share
    branches.extend((yield from forward(iter_doubled_branches(follower, branches, branches),
                                        hopf_end, hopf_end + 0.01)))
    coverage = map_coverage = None
    sources = [(search, False)] if search is not None else []
    if seed_map is not None:
        sources.append((map_runs or search or DEFAULT_SEARCH, True))
    for k, (how, from_map) in enumerate(sources):
        lo_k = 0.52 + 0.46 * k / len(sources)
        share = 0.46 / len(sources)
        runs = (iter_map_seeds(m, params, seed_map, how) if from_map and seed_map is not None
                else iter_seeds(m, params, name, lo, hi, how))
        cov = yield from forward(runs, lo_k, lo_k + 0.6 * share)
        seeded, cov = yield from forward(iter_seeded_branches(follower, cov, branches),
                                         lo_k + 0.6 * share, lo_k + 0.95 * share)
        branches.extend(seeded)
        branches.extend((yield from forward(iter_doubled_branches(follower, seeded, branches),
                                            lo_k + 0.95 * share, lo_k + share)))
        if from_map:
            map_coverage = cov
        else:
            coverage = cov
    return Continuation(m, name, float(lo), float(hi), fixed_values(m, params, (name,)),
                        critical, hopf, tuple(branches), _bistable(critical, branches), params,
                        (wide_lo, wide_hi), coverage, map_coverage)


def continuation(model: GearModel, params: GearParameters, name: str, lo: float, hi: float,
                 settings: ContinuationSettings | None = None,
                 search: SeedSearch | None = DEFAULT_SEARCH,
                 seed_map: MapLine | None = None,
                 map_runs: SeedSearch | None = None) -> Continuation:
    """Run :func:`iter_continuation` to completion."""
    return run(iter_continuation(model, params, name, lo, hi, settings, search, seed_map,
                                 map_runs))
