"""Where a large disturbance starts shimmy: the bistable region of a map plane.

At a point of the region the equilibrium is stable (the linear model says
"no shimmy") and yet a stable limit cycle exists beside it: a bump or a
braking jolt large enough throws the gear onto that cycle, and the shimmy
never stops. The region is bounded by the **fold-of-cycles curve** (where
the stable and the unstable cycle meet and vanish) and the **subcritical
Hopf curve** (where the unstable cycle shrinks onto the equilibrium).

It is found in four steps:

1. **Lines**: a continuation of limit cycles
   (:func:`~lagesh.analysis.dynamics.continuation.continuation`) along the
   map's y axis at each of a few values of x (in worker processes). Each
   line's bistable stretches are exact, and its folds seed step 2.
2. **Fold curves**, continued in both parameters from the seeds: unknowns
   (x₀, T, y, x) with periodicity, a phase condition, the fold condition —
   the bordered matrix of (M − I, f) is singular, tested by the last entry
   of a bordered solve — and pseudo-arclength; Newton with the exact
   monodromy and parameter sensitivities, and the fold condition's row by
   forward differences. A curve ends where it leaves the plane, closes on
   itself, or meets the Hopf curve (a Bautin point, where the cycle's
   amplitude vanishes). The lines' **period doublings and tori** are
   continued the same way into period-doubling curves (M + I singular) and
   torus curves (M² − 2κM + I singular twice over, |κ| < 1): one
   :class:`~lagesh.analysis.dynamics.special_curves.CurveTracer`, its
   defining condition pluggable.
3. **Components**: the fold, period-doubling and torus curves drawn into the
   grid (as 8-connected walls) and the map's own stable/unstable field cut the
   stable points into 4-connected pieces; within one, the number and stability
   of the cycles cannot change, so a piece is bistable as a whole or not at all.
   (Past a supercritical torus the attractor is a torus, not a cycle: a line
   there counts no stable cycle, though a large disturbance may still shimmy,
   quasi-periodically — its search by simulation reports such runs as not
   settled.)
4. **Classification** of each piece by the lines that cross it (majority of
   its points on a line); a piece no line crosses gets a line of its own
   through its widest column (up to :data:`EXTRA_LINES`), and a piece still
   without one is reported as undetermined — never guessed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.ndimage
from numpy.typing import NDArray

# BISTABLE_LINES (the default number of lines, continuations along y), the fewest and the
# most: stated once, in a module light enough for the CLI's help to read.
from lagesh.analysis.dynamics.bistable_settings import (
    BISTABLE_LINES,
    MAX_BISTABLE_LINES,
    MIN_BISTABLE_LINES,
)
from lagesh.analysis.dynamics.continuation import (
    ContinuationSettings,
    SpecialPoint,
    continuation,
    search_range,
)
from lagesh.analysis.dynamics.point import scalar_point
from lagesh.analysis.dynamics.seeds import SeedSearch
from lagesh.analysis.dynamics.special_curves import (
    CurveTracer,
    FoldCurve,
    SpecialCurve,
    traced,
)
from lagesh.analysis.parallel import check_workers, iter_pieces
from lagesh.analysis.progress import Work, forward
from lagesh.analysis.stability.maps import StabilityMap
from lagesh.errors import LageshError, LageshInputError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]

#: Lines added for pieces of the plane that no line crosses.
EXTRA_LINES = 8
#: A seed within this scaled distance of a traced curve (of its kind, and within 10 % of
#: its period) lies on it.
SEED_COVERED = 0.03


@dataclass(frozen=True)
class BistableLine:
    """The continuation along y at one value of x, reduced to what the map needs."""

    x: float
    bistable: tuple[tuple[float, float], ...]
    folds: tuple[tuple[float, float], ...]  #: (y, amplitude) of each fold of cycles
    subcritical: tuple[float, ...]  #: y of each subcritical Hopf point
    seeds: tuple[tuple[Array, float, float], ...] = field(default=(), repr=False)
    #: (x₀, T, y) of each fold, to start a fold curve from
    problem: str = ""  #: why this line has no answer ("" if it has one)
    #: (kind, x₀, T, y, κ) of each period doubling and torus (κ = cos θ of a torus's pair;
    #: nan for a period doubling), on any of the line's branches — a period-doubled one's too
    special_seeds: tuple[tuple[str, Array, float, float, float], ...] = field(default=(),
                                                                             repr=False)


@dataclass(frozen=True)
class BistableRegion:
    """Where a stable cycle coexists with the stable equilibrium over a map plane."""

    model: GearModel
    x_name: str
    y_name: str
    lines: tuple[BistableLine, ...]
    curves: tuple[FoldCurve, ...]
    mask: NDArray[np.bool_] = field(repr=False)  #: (ny, nx): stable and bistable
    undetermined: NDArray[np.bool_] = field(repr=False)  #: (ny, nx): stable, no answer
    #: period-doubling and torus curves continued from the lines' special points
    special_curves: tuple[SpecialCurve, ...] = ()

    def curves_of(self, kind: str) -> tuple[SpecialCurve, ...]:
        """The fold, period-doubling or torus curves."""
        return self.curves if kind == "fold" else \
            tuple(c for c in self.special_curves if c.kind == kind)

    @property
    def bistable_percent(self) -> float:
        """Share of the map's points (%) that are stable yet bistable."""
        return 100.0 * float(self.mask.mean())

    @property
    def undetermined_percent(self) -> float:
        return 100.0 * float(self.undetermined.mean())

    @property
    def failed(self) -> tuple[BistableLine, ...]:
        return tuple(ln for ln in self.lines if ln.problem)

    def summary(self) -> dict[str, Any]:
        return {"percent": self.bistable_percent,
                "undetermined_percent": self.undetermined_percent,
                "lines": [{"value": ln.x, "bistable": [list(iv) for iv in ln.bistable],
                           "folds": [f[0] for f in ln.folds],
                           "subcritical_hopf": list(ln.subcritical),
                           "period_doublings": [sd[3] for sd in ln.special_seeds
                                                if sd[0] == "period-doubling"],
                           "tori": [sd[3] for sd in ln.special_seeds if sd[0] == "torus"],
                           **({"problem": ln.problem} if ln.problem else {})}
                          for ln in self.lines],
                "fold_curves": [c.as_dict() for c in self.curves],
                "period_doubling_curves": [c.as_dict() for c in
                                           self.curves_of("period-doubling")],
                "torus_curves": [c.as_dict() for c in self.curves_of("torus")],
                "along": self.y_name, "at": self.x_name}


# --- step 1: lines -------------------------------------------------------------------


def _line(model: GearModel, params: GearParameters, x_name: str, x: float, y_name: str,
          lo: float, hi: float, settings: ContinuationSettings,
          search: SeedSearch | None = None) -> BistableLine:
    """One line (module level, so worker processes can run it); with ``search``, the folds
    of families found by simulation (an isola's) seed fold curves too."""
    try:
        r = continuation(model, params.replace(**{x_name: x}), y_name, lo, hi, settings,
                         search=search)
    except LageshError as exc:  # a refusal or a failed integration: this line has no answer
        return BistableLine(x, (), (), (), (), str(exc))
    folds = [sp for b in r.branches if b.repeats is None for sp in b.special
             if sp.kind == "fold" and sp.located]
    sub = tuple(h.value for h in r.hopf if h.criticality == "subcritical")
    others = tuple((sp.kind, sp.x0, sp.period, sp.value, _kappa(sp)) for b in r.branches
                   if b.repeats is None for sp in b.special
                   if sp.kind in ("period-doubling", "torus") and sp.located)
    return BistableLine(x, r.bistable, tuple((sp.value, sp.amplitude) for sp in folds), sub,
                        tuple((sp.x0, sp.period, sp.value) for sp in folds),
                        special_seeds=others)


def _kappa(sp: SpecialPoint) -> float:
    """cos θ of a torus's pair e^{±iθ} (the non-real multiplier nearest the unit circle);
    nan for another kind."""
    mu = sp.multipliers[1:]
    pair = mu[np.abs(mu.imag) > 1e-6]
    if sp.kind != "torus" or not pair.size:
        return math.nan
    z = pair[int(np.argmin(np.abs(np.abs(pair) - 1.0)))]
    return float(math.cos(abs(np.angle(z))))


# --- step 2: fold curves ----------------------------------------------------------------


def _near(curve: SpecialCurve, x: float, y: float, xr: float, yr: float,
          period: float | None = None) -> bool:
    d = np.hypot((curve.x - x) / xr, (curve.y - y) / yr)
    if period is not None:  # (a period-4 curve may run beside the period-2 one)
        d = np.where(np.abs(curve.period - period) <= 0.1 * period, d, np.inf)
    return bool(d.size) and float(d.min()) < SEED_COVERED


# --- steps 3 and 4: pieces of the plane and their classification --------------------


def _walls(curves: Sequence[SpecialCurve], xs: Array, ys: Array) -> NDArray[np.bool_]:
    """Grid cells the fold curves pass through (8-connected along each curve)."""
    walls = np.zeros((ys.size, xs.size), dtype=bool)
    dx = (xs[-1] - xs[0]) / max(xs.size - 1, 1)
    dy = (ys[-1] - ys[0]) / max(ys.size - 1, 1)
    for c in curves:
        fi = (c.x - xs[0]) / dx
        fj = (c.y - ys[0]) / dy
        for a in range(fi.size - 1):
            steps = int(np.ceil(2 * max(abs(fi[a + 1] - fi[a]), abs(fj[a + 1] - fj[a])))) + 1
            s = np.linspace(0.0, 1.0, steps + 1)
            ci = np.rint(fi[a] + s * (fi[a + 1] - fi[a])).astype(int)
            cj = np.rint(fj[a] + s * (fj[a + 1] - fj[a])).astype(int)
            ok = (ci >= 0) & (ci < xs.size) & (cj >= 0) & (cj < ys.size)
            walls[cj[ok], ci[ok]] = True
    return walls


def _line_column(line: BistableLine, ys: Array) -> NDArray[np.bool_]:
    out = np.zeros(ys.size, dtype=bool)
    for a, b in line.bistable:
        out |= (ys >= a) & (ys <= b)
    return out


def iter_bistable_region(model: GearModel, params: GearParameters, stability: StabilityMap,
                         lines: int = BISTABLE_LINES, workers: int = 2,
                         settings: ContinuationSettings | None = None,
                         search: SeedSearch | None = None,
                         ) -> Work[BistableRegion]:
    """The bistable region over the plane of ``stability`` (see the module doc), yielding
    the fraction done (closing the generator cancels the work not yet done). With ``search``
    each line also seeds from simulation: an isola's folds seed the curve where it is born."""
    m = model
    if m.name != stability.model.name:
        raise LageshInputError(f"the map is of {stability.model.name}, not {m.name}")
    check_workers(workers)
    if isinstance(lines, bool) or not isinstance(lines, int) or \
            not MIN_BISTABLE_LINES <= lines <= MAX_BISTABLE_LINES:
        raise LageshInputError(f"{lines!r} lines; allowed: an integer from "
                               f"{MIN_BISTABLE_LINES} to {MAX_BISTABLE_LINES}")
    params = scalar_point(m, params, "the fixed parameters of a bistable region must be scalars")
    s = settings or ContinuationSettings()
    X, Yax = stability.x, stability.y
    xs, ys = stability.x_values, stability.y_values
    stable = np.asarray(stability.stable, dtype=bool)
    cols = sorted({round(v) for v in np.linspace(0, xs.size - 1, min(lines, xs.size))})

    def run_lines(columns: Sequence[int]) -> Work[dict[int, BistableLine]]:
        pieces = [(m, params, X.name, float(xs[j]), Yax.name, Yax.lo, Yax.hi, s, search)
                  for j in columns]
        got = yield from iter_pieces(_line, pieces, workers)
        return dict(zip(columns, got))

    # Step 1: lines.
    done: dict[int, BistableLine] = dict((yield from forward(run_lines(cols), 0.0, 0.6)))
    # Step 2: fold curves from the lines' folds; period-doubling and torus curves from their
    # period doublings and tori.
    xr, yr = X.hi - X.lo, Yax.hi - Yax.lo
    tracers: dict[str, CurveTracer] = {}

    # A period doubling or torus a line finds beyond the plane (a line's continuation
    # reaches past it) may lie on a curve that enters the plane: those curves are traced
    # over the lines' own reach in y (and drawn clipped to the plane).
    wide = search_range(m, Yax.name, Yax.lo, Yax.hi)

    def tracer(kind: str) -> CurveTracer:
        if kind not in tracers:
            tracers[kind] = CurveTracer(m, params, X.name, Yax.name, (X.lo, X.hi),
                                        (Yax.lo, Yax.hi) if kind == "fold" else wide, kind)
        return tracers[kind]

    curves: list[FoldCurve] = []
    seeds = [(seed, ln.x) for ln in done.values() for seed in ln.seeds]
    for k, ((x0, T, y), xv) in enumerate(seeds):
        if any(_near(c, xv, y, xr, yr) for c in curves):
            continue
        at = 0.6 + 0.2 * k / max(len(seeds), 1)
        curve = yield from traced(tracer("fold").trace(x0, T, y, xv, s.start_amplitude),
                                   at, 0.2 / max(len(seeds), 1))
        if curve is not None:
            curves.append(curve)
    special: list[SpecialCurve] = []
    others = [(seed, ln.x) for ln in done.values() for seed in ln.special_seeds]
    for k, ((kind, x0, T, y, kappa), xv) in enumerate(others):
        if not wide[0] <= y <= wide[1]:
            continue
        if any(c.kind == kind and _near(c, xv, y, xr, yr, T) for c in special):
            continue
        at = 0.8 + 0.1 * k / max(len(others), 1)
        curve = yield from traced(
            tracer(kind).trace(x0, T, y, xv, s.start_amplitude,
                               None if math.isnan(kappa) else kappa),
            at, 0.1 / max(len(others), 1))
        if curve is not None:
            special.append(curve)
    # Step 3: pieces of the stable plane between the fold curves.
    # (Across a period-doubling or torus curve the cycles' stability changes too: walls.)
    walls = _walls([*curves, *special], xs, ys)
    labels, n_pieces = scipy.ndimage.label(stable & ~walls)
    # Step 4: classify each piece by the lines crossing it, adding lines where none does.
    verdict = np.full(n_pieces + 1, -1, dtype=int)  # -1 undetermined, 0 no, 1 bistable
    extra = 0
    while True:
        votes_yes = np.zeros(n_pieces + 1)
        votes_all = np.zeros(n_pieces + 1)
        for j, ln in done.items():
            if ln.problem:
                continue
            col = labels[:, j]
            yes = _line_column(ln, ys)
            np.add.at(votes_all, col, 1)
            np.add.at(votes_yes, col, yes.astype(float))
        known = votes_all > 0
        verdict[known] = (votes_yes[known] > 0.5 * votes_all[known]).astype(int)
        verdict[0] = 0
        missing = [p for p in range(1, n_pieces + 1) if verdict[p] < 0]
        if not missing or extra >= EXTRA_LINES:
            break
        # A line through the widest column of the largest piece no line crosses.
        sizes = [(int((labels == p).sum()), p) for p in missing]
        _, p = max(sizes)
        j = int(np.argmax((labels == p).sum(axis=0)))
        if j in done:
            break  # the line there had no answer
        done.update((yield from forward(run_lines([j]), 0.9 + 0.1 * extra / EXTRA_LINES,
                                        0.9 + 0.1 * (extra + 1) / EXTRA_LINES)))
        extra += 1
        yield 0.9 + 0.1 * extra / EXTRA_LINES
    mask = verdict[labels] == 1
    undetermined = (verdict[labels] < 0) & stable & ~walls
    # Wall cells that are stable join a bistable neighbour (half a cell of the boundary).
    grown = scipy.ndimage.binary_dilation(mask)
    mask = mask | (walls & stable & grown)
    ordered = tuple(done[j] for j in sorted(done))
    return BistableRegion(m, X.name, Yax.name, ordered, tuple(curves), mask, undetermined,
                          tuple(special))
