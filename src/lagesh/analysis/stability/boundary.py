"""Exact stability boundaries of a map plane, as curves.

A pixel map shows the stable region only to its grid's resolution. Here the
boundary itself is computed from the characteristic polynomial's exact
criteria (:mod:`lagesh.analysis.stability.criteria`): **Hopf** curves, where a
complex pair crosses the imaginary axis (Δ_{n−1} = 0 with ω² > 0), and
**divergence** curves, where a real root crosses zero (c_n = 0).

How: both criteria are sampled on a grid of ``resolution`` × ``resolution``
lines spanning the plane (independent of any map's grid). Every sign change
along a horizontal line (fixed y) or a vertical line (fixed x) brackets a
boundary point, so steep and flat parts of a curve are both caught; all
brackets are refined together, by vectorised Illinois/bisection steps, to
1e-12 of the axis span along their line. Marching squares on the same grid
joins the refined points into curves. Each point is then checked by
Routh–Hurwitz just either side along its line: points where stability
really changes form the stability boundary (``borders_stable``); crossings
of a further mode inside an unstable region are kept, flagged, for the
plot to show differently.

Only where Routh–Hurwitz is trustworthy for the plane (:mod:`.trust`): for
other models the boundary is refused (:class:`~.trust.RouthUntrusted`, one
line); their maps' eigenvalue verdicts are what there is.

Limits: a closed curve smaller than one sampling cell, or a curve that
crosses one cell edge twice, can be missed; where a Hopf curve ends on a
divergence curve (ω² → 0) the drawn curve stops up to one cell short.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.criteria import (
    KINDS,
    Criteria,
    crossing_criteria,
    probe_either_side,
    refine_brackets,
)
from lagesh.analysis.stability.maps import StabilityMap, map_parameters
from lagesh.analysis.stability.pencil import crossing_candidates, fit_laurent
from lagesh.analysis.stability.trust import RouthUntrusted, routh_trust_for
from lagesh.analysis.sweep import GridAxis, plane
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]

#: Sampling lines per direction (independent of the map's grid).
DEFAULT_RESOLUTION = 400
MIN_RESOLUTION, MAX_RESOLUTION = 8, 4000
#: Finest sampling the exact line check may ask for by itself (≈ 2 s of work).
REFINE_LIMIT = 2000
#: Refinement stops at this fraction of the axis span along each line.
XTOL = 1e-12
#: Stability is probed this fraction of the axis span either side of a point.
PROBE = 1e-7


@dataclass(frozen=True)
class BoundaryCurve:
    """One boundary curve: a polyline of exact boundary points."""

    kind: str  #: "hopf" or "divergence"
    x: Array  #: (m,), x parameter's unit
    y: Array  #: (m,), y parameter's unit
    frequency_hz: Array  #: (m,) ω/2π of the crossing pair (Hopf); nan for divergence
    borders_stable: bool  #: True: the stable region's edge; False: a further mode crossing
    closed: bool = False  #: the polyline closes on itself

    @property
    def n_points(self) -> int:
        return int(self.x.size)

    @property
    def points(self) -> Array:
        """(m, 2) array of (x, y)."""
        return np.column_stack([self.x, self.y])


@dataclass(frozen=True)
class StabilityBoundary:
    """All boundary curves of one model over one plane."""

    model: GearModel
    x_name: str
    y_name: str
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    fixed: dict[str, float]  #: every other parameter's value
    resolution: int  #: sampling lines per direction (raised until the exact check passes)
    curves: tuple[BoundaryCurve, ...]
    #: Exact crossings along the sampling lines that even the finest sampling could not
    #: separate (they lie closer together than a cell); not part of any drawn curve.
    unresolved: int = 0
    #: Why there are no curves at all ("" if there was no obstacle): the characteristic
    #: polynomial they come from is not trustworthy for the model (:mod:`.trust`).
    problem: str = ""

    def select(self, kind: str | None = None, borders_stable: bool | None = None) -> list[BoundaryCurve]:
        return [c for c in self.curves
                if (kind is None or c.kind == kind)
                and (borders_stable is None or c.borders_stable == borders_stable)]

    def points(self, kind: str | None = None, borders_stable: bool | None = None) -> Array:
        """(m, 2) array of every (x, y) boundary point matching the filters."""
        sel = self.select(kind, borders_stable)
        if not sel:
            return np.zeros((0, 2))
        return np.concatenate([c.points for c in sel])

    def counts(self) -> dict[str, int]:
        """Boundary points on the stability boundary per kind."""
        return {k: int(sum(c.n_points for c in self.select(k, True))) for k in KINDS}

    def summary(self) -> dict[str, object]:
        """A JSON-friendly digest: points and curves per kind, Hopf frequency range."""
        hopf = self.select("hopf", True)
        f = np.concatenate([c.frequency_hz for c in hopf]) if hopf else np.zeros(0)
        return {
            "resolution": self.resolution,
            "points": self.counts(),
            "curves": {k: len(self.select(k, True)) for k in KINDS},
            "other_mode_points": int(sum(c.n_points for c in self.select(None, False))),
            "hopf_frequency_hz": [float(f.min()), float(f.max())] if f.size else None,
            "unresolved_crossings": self.unresolved,
        } | ({"problem": self.problem} if self.problem else {})


def _check_resolution(resolution: int) -> int:
    if not isinstance(resolution, (int, np.integer)) or not (
        MIN_RESOLUTION <= resolution <= MAX_RESOLUTION
    ):
        raise LageshInputError(
            f"boundary resolution {resolution!r}; allowed: an integer from "
            f"{MIN_RESOLUTION} to {MAX_RESOLUTION} lines per direction"
        )
    return int(resolution)


def _chain(u: NDArray[np.intp], v: NDArray[np.intp], n_nodes: int) -> list[tuple[list[int], bool]]:
    """Join segments (u[i], v[i]) between nodes into polylines (node lists, closed?)."""
    ends = np.concatenate([u, v])
    other = np.concatenate([v, u])
    order = np.argsort(ends, kind="stable")
    ends, other = ends[order], other[order]
    nbr = np.full((n_nodes, 2), -1, dtype=np.intp)
    nodes, first, count = np.unique(ends, return_index=True, return_counts=True)
    nbr[nodes, 0] = other[first]
    two = count > 1
    nbr[nodes[two], 1] = other[first[two] + 1]
    degree = (nbr >= 0).sum(axis=1)
    links = nbr.tolist()
    seen = [False] * n_nodes
    lines: list[tuple[list[int], bool]] = []
    # Graph walking is inherently sequential; it touches each node once.
    starts = [int(i) for i in np.nonzero(degree == 1)[0]] + [int(i) for i in np.nonzero(degree == 2)[0]]
    for s in starts:
        if seen[s]:
            continue
        path, prev, cur, closed = [s], -1, s, False
        seen[s] = True
        while True:
            a, b = links[cur]
            nxt = a if a != prev else b
            if nxt < 0:
                break
            if seen[nxt]:
                closed = nxt == s and len(path) > 2
                break
            seen[nxt] = True
            path.append(nxt)
            prev, cur = cur, nxt
        lines.append((path, closed))
    return lines


def _kind_curves(
    model: GearModel,
    params: GearParameters,
    kind: str,
    xa: GridAxis,
    ya: GridAxis,
    F: Array,
) -> list[BoundaryCurve]:
    xs, ys = xa.values, ya.values
    S = F >= 0
    Hc = S[:, :-1] != S[:, 1:]  # crossing on horizontal edge (i, j)–(i, j+1)
    Vc = S[:-1, :] != S[1:, :]  # crossing on vertical edge (i, j)–(i+1, j)
    hi_, hj = np.nonzero(Hc)
    vi, vj = np.nonzero(Vc)
    if hi_.size + vi.size == 0:
        return []
    xspan, yspan = xa.hi - xa.lo, ya.hi - ya.lo

    def crit(xv: Array, yv: Array) -> Array:
        return crossing_criteria(model, params.replace(**{xa.name: xv, ya.name: yv})).of(kind)

    # Exact points: along x on horizontal edges, along y on vertical edges.
    hy = ys[hi_]
    hx = refine_brackets(lambda x, idx: crit(x, hy[idx]), xs[hj], xs[hj + 1],
                         F[hi_, hj], F[hi_, hj + 1], XTOL * xspan)
    vx = xs[vj]
    vy = refine_brackets(lambda y, idx: crit(vx[idx], y), ys[vi], ys[vi + 1],
                         F[vi, vj], F[vi + 1, vj], XTOL * yspan)
    px = np.concatenate([hx, vx])
    py = np.concatenate([hy, vy])
    nh = hi_.size
    # Node numbers: edge id → index into px/py.
    node_h = np.full(Hc.shape, -1, dtype=np.intp)
    node_h[hi_, hj] = np.arange(nh)
    node_v = np.full(Vc.shape, -1, dtype=np.intp)
    node_v[vi, vj] = nh + np.arange(vi.size)
    # Marching squares: each cell's crossing edges (bottom, top, left, right).
    E = np.stack([node_h[:-1, :], node_h[1:, :], node_v[:, :-1], node_v[:, 1:]], axis=-1)
    has = E >= 0
    cnt = has.sum(axis=-1)
    ci, cj = np.nonzero(cnt == 2)
    pairs = E[ci, cj][has[ci, cj]].reshape(-1, 2)
    si, sj = np.nonzero(cnt == 4)
    if si.size:
        centre = crit(0.5 * (xs[sj] + xs[sj + 1]), 0.5 * (ys[si] + ys[si + 1])) >= 0
        e = E[si, sj]
        joined = centre == S[si, sj]  # corners 00 and 11 connected through the centre
        b, t, l_, r = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
        pairs = np.concatenate([
            pairs,
            np.column_stack([b, np.where(joined, r, l_)]),
            np.column_stack([t, np.where(joined, l_, r)]),
        ])
    # Which side is stable, probed along each point's own line.
    n_nodes = px.size
    along_x = np.arange(n_nodes) < nh
    dx = np.where(along_x, PROBE * xspan, 0.0)
    dy = np.where(along_x, 0.0, PROBE * yspan)

    # Along its line each point is a parameter value t (x or y); probe at t ∓ d.
    t0 = np.where(along_x, px, py)
    lo_t = np.where(along_x, xa.lo, ya.lo)
    hi_t = np.where(along_x, xa.hi, ya.hi)
    step = np.where(along_x, xs[1] - xs[0], ys[1] - ys[0])

    def at(t: Array, idx: NDArray[np.intp]) -> GearParameters:
        t = np.clip(t, lo_t[idx], hi_t[idx])
        return params.replace(**{xa.name: np.where(along_x[idx], t, px[idx]),
                                 ya.name: np.where(along_x[idx], py[idx], t)})

    before, after = probe_either_side(model, at, t0, dx + dy, 0.25 * step)
    valid = before != after
    borders = (before == 0) != (after == 0)
    at_nodes = crossing_criteria(model, params.replace(**{xa.name: px, ya.name: py}))
    if kind == "hopf":
        valid &= at_nodes.omega2 > 0
        freq = at_nodes.frequency_hz
    else:
        freq = np.full(n_nodes, np.nan)
    curves: list[BoundaryCurve] = []
    for path, closed in _chain(pairs[:, 0], pairs[:, 1], n_nodes):
        idx = np.array(path)
        ok, bd = valid[idx], borders[idx]
        # Split into runs of valid points with the same borders flag; adjacent
        # valid runs share their joining point so the drawn curve has no gap.
        start = 0
        for k in range(1, idx.size + 1):
            if k < idx.size and ok[k] == ok[start] and bd[k] == bd[start]:
                continue
            if ok[start]:
                stop = k + 1 if k < idx.size and ok[k] else k
                run = idx[start:stop]
                whole = closed and start == 0 and k == idx.size
                if whole:
                    run = np.append(run, run[0])
                if run.size >= 2:
                    curves.append(BoundaryCurve(kind, px[run], py[run], freq[run],
                                                bool(bd[start]), whole))
            start = k
    return curves


def stability_boundary(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                       resolution: int = DEFAULT_RESOLUTION) -> StabilityBoundary:
    """Exact Hopf and divergence boundary curves of ``model`` over the x–y plane.

    ``params`` are the fixed parameters (scalars; x's and y's values are ignored);
    of ``x`` and ``y`` only the names and ranges are used (their N is not).
    ``resolution`` is the sampling lines per direction used to find the curves: the
    points themselves are exact (1e-12 of the axis span along their line) whatever
    the resolution; it only bounds the smallest feature found.
    """
    params = map_parameters(model, params, x, y, "a boundary")
    res = _check_resolution(resolution)
    trust = routh_trust_for(model, params, x, y)
    if not trust.trusted:
        # The curves come from the characteristic polynomial's criteria (Hurwitz
        # determinants): where it is not trustworthy there are no exact curves to draw.
        raise RouthUntrusted("no exact boundary curves: " + trust.reason.removesuffix(
            "; use --method eigen") + " (the map's eigenvalue verdicts stand)")
    xa, ya, crit = _sample(model, params, x, y, res)
    # Along every sampling line where A is polynomial in the line's parameter, the exact
    # crossings show whether the sampled grid saw them all; if not, sample once as finely as
    # the closest pair needs — if that is within REFINE_LIMIT lines (features smaller still
    # are not drawable on the plane anyway: they are counted as unresolved instead).
    missed, needed = missed_crossings(model, params, xa, ya, crit)
    if missed and res < needed <= max(res, REFINE_LIMIT):
        res = needed
        xa, ya, crit = _sample(model, params, x, y, res)
        missed, _ = missed_crossings(model, params, xa, ya, crit)
    curves: list[BoundaryCurve] = []
    for kind in KINDS:
        curves.extend(_kind_curves(model, params, kind, xa, ya, crit.of(kind)))
    fixed = fixed_values(model, params, (x.name, y.name))
    return StabilityBoundary(model, x.name, y.name, (x.lo, x.hi), (y.lo, y.hi), fixed, res,
                             tuple(curves), missed)


def _sample(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
            res: int) -> tuple[GridAxis, GridAxis, Criteria]:
    """The sampling grid of ``res`` lines per direction and the criteria on it."""
    xa, ya = GridAxis(x.name, x.lo, x.hi, res), GridAxis(y.name, y.lo, y.hi, res)
    with np.errstate(all="ignore"):
        return xa, ya, crossing_criteria(model, plane(params, xa, ya))


def missed_crossings(model: GearModel, params: GearParameters, xa: GridAxis, ya: GridAxis,
                     crit: Criteria) -> tuple[int, int]:
    """(exact crossings the grid's sign changes miss, sampling lines that would resolve them).

    For each horizontal line (y fixed) and each vertical one (x fixed) whose
    state matrix is a Laurent polynomial in the line's parameter
    (:mod:`.pencil`, all lines of a direction in one batch), the exact
    divergence and Hopf (ω² > 0) crossings are counted on the lines where the
    sampled criteria change sign nowhere — neither on the line nor on its two
    neighbours: there the sampling missed a feature entirely (near the tip of
    a curve it did draw, lines without a sign change are expected). The
    resolution needed is what puts two samples between the closest pair of
    such crossings on nine in ten of those lines. Lines where A is not
    polynomial are not checked.
    """
    missed, needs = 0, [0]
    for along, axis, other, others in ((xa.name, xa, ya.name, ya.values),
                                       (ya.name, ya, xa.name, xa.values)):
        def matrices(p: Array, along: str = along, other: str = other,
                     others: Array = others) -> Array:
            grid = params.replace(**{along: p[None, :], other: others[:, None]})
            return model.state_matrices(grid)[0]

        with np.errstate(all="ignore"):
            laurent = fit_laurent(matrices, axis.lo, axis.hi)
        if laurent is None:
            continue
        lines = crossing_candidates(laurent, axis.lo, axis.hi)
        span = axis.hi - axis.lo
        for kind in KINDS:
            F = crit.of(kind)
            Fl = F if along == xa.name else F.T  # one row per line
            sampled = np.count_nonzero((Fl[:, :-1] >= 0) != (Fl[:, 1:] >= 0), axis=1)
            quiet = sampled == 0
            # A line where the grid saw nothing, between lines that saw nothing either: a
            # feature the sampling missed entirely (not just the tip of a curve it drew).
            alone = quiet & np.r_[True, quiet[:-1]] & np.r_[quiet[1:], True]
            for k in np.flatnonzero(alone):
                roots = lines[k][kind]
                if roots.size and kind == "hopf":
                    line = params.replace(**{other: float(others[k]), along: roots})
                    with np.errstate(all="ignore"):
                        roots = roots[crossing_criteria(model, line).omega2 > 0]
                count = _off_samples(roots, axis.values)
                if count:
                    missed += count
                    gap = float(np.min(np.diff(roots))) if roots.size > 1 else span
                    needs.append(int(min(1e9, np.ceil(2 * span / max(gap, 1e-300)))) + 1)
    # What resolves nine in ten of the missed lines (the last ones lie at a feature's very tip).
    return missed, int(np.percentile(needs, 90))


def _off_samples(roots: Array, samples: Array) -> int:
    """Roots not on (within 1e-9 of the spacing of) a sample point."""
    if roots.size == 0:
        return 0
    step = samples[1] - samples[0]
    nearest = np.min(np.abs(roots[:, None] - samples[None, :]), axis=1)
    return int(np.count_nonzero(nearest > 1e-9 * step))


def map_boundary(result: StabilityMap, resolution: int = DEFAULT_RESOLUTION) -> StabilityBoundary:
    """The exact boundary of the plane a :class:`StabilityMap` covers — with no curves and
    its ``problem`` saying why where they cannot be trusted (the map itself stands)."""
    params = result.model.defaults(**result.fixed)
    try:
        return stability_boundary(result.model, params, result.x, result.y, resolution)
    except RouthUntrusted as exc:
        x, y = result.x, result.y
        return StabilityBoundary(result.model, x.name, y.name, (x.lo, x.hi), (y.lo, y.hi),
                                 dict(result.fixed), _check_resolution(resolution), (),
                                 problem=str(exc))
