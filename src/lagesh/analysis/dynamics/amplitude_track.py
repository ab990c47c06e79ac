"""Amplitude maps by tracking cycles (``method="track"``): shooting warm-started from neighbours.

The simulation map (:mod:`~lagesh.analysis.dynamics.amplitude_map`) runs every
point from ψ* + ``psi0`` until its motion settles. Here a cycle is found once a
row and **tracked** along the row instead:

1. **Equilibria** and their linear stability at every point (vectorised).
2. **Seeds**: in every ``stride``-th row with an unstable equilibrium, the
   point whose equilibrium is the most unstable is simulated from ψ* + ``psi0``
   for a few windows (all those seeds in one batch of the batched integrator),
   its state and period at the end corrected by Newton into a periodic orbit;
   the rows between start from the nearest seeded row's cycle (one Newton
   batch), and are simulated too if that fails. A seed is kept only if its
   cycle is stable (the run from ``psi0`` was heading to it).
3. **Tracking**: from each seed outwards, ``stride`` columns a step both ways,
   every row at once: the cycle at the next point is corrected by Newton
   (:class:`~lagesh.analysis.dynamics.amplitude_shooting.CycleShooter`:
   shooting, parameters fixed, unknown period), warm-started from the
   polynomial (in the column) through the front's last
   :data:`PREDICTOR_NODES` tracked cycles — their states where ψ is largest
   and their periods, both smooth in the parameter —, the phase plane
   through that prediction normal to the flow there (as
   :meth:`~lagesh.analysis.dynamics.branch.BranchFollower.at_peak`); then
   every column between, in one batch, from the cubic through its row's two
   nearest tracked cycles each side (within 2·``stride``). Where Newton fails
   from a prediction it is run once more from the nearest tracked cycle
   itself. A point that cannot be tracked is simulated and the front goes on
   from its last cycles (:data:`MAX_MISSES` in a row at most).
4. **Verdicts**. The Floquet multipliers (the eigenvalues of the monodromy
   matrix without the trivial one) decide. A tracked cycle is reported as a
   **limit cycle** only where it is stable beyond :data:`MULTIPLIER_MARGIN`
   *and* the equilibrium there is linearly unstable: the run from ``psi0``
   cannot stay at a repelling equilibrium, and the cycle is the attractor that
   the seed's run from ``psi0`` reached, followed without a bifurcation (a
   multiplier near 1 — a fold or a Hopf point — stops the tracking).
   Everything else is **simulated** exactly as by the simulation method (same
   rule, same integrator, same verdicts): Newton failed, the multipliers are
   within the margin, the equilibrium is stable (decay, or a stable cycle
   beside the stable equilibrium — bistable: which one ``psi0`` reaches only a
   run can tell), points past where a row's tracking stopped, rows without a
   seed, and points without an equilibrium are reported as such.

Differences from the simulation method (by design): a tracked amplitude is the
exact cycle's (half the peak-to-peak of ψ over one period, the same definition);
the simulation's is the last window's once the change is within the rule's
tolerance, so the two differ by up to about that tolerance where the cycle
attracts slowly. A point whose run would not settle by ``t_max`` (its cycle
attracts too slowly) is reported as the tracked limit cycle where the tracking
is confident (its multipliers beyond the margin); ``t_run`` is 0 for tracked
points (nothing was simulated there).

Speed (measured, ``benchmarks/bench_amplitude_map.py``): on 1dof at Fz = 19 kN
the predictions take Newton ≈ 2.5 iterations a front step and ≈ 1.4 a column
between (the benchmark prints them); the points left to simulate —
mostly the decayed region, which only a run can call decayed — run here on
threads when they are fewer than :data:`PROCESSES_FROM` (the compiled
windows run without the GIL), else on the worker processes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.amplitude_map import AmplitudeMap, checked_map_request
from lagesh.analysis.dynamics.amplitude_shooting import STEPS_PER_PERIOD, CycleShooter, _subset
from lagesh.analysis.dynamics.batched_parallel import iter_parallel_limit_cycles
from lagesh.analysis.integration import verdict
from lagesh.analysis.integration.batched import (
    BatchedCycles,
    _flat_arguments,
    _linear,
    start_points,
)
from lagesh.analysis.integration.dopri import BatchIntegrator
from lagesh.analysis.integration.settings import BATCHED, IntegrationSettings
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import Work, run
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]

#: A tracked cycle counts as stable only if every non-trivial Floquet multiplier is below
#: 1 − this in modulus, and below 1 − twice the trivial multiplier's distance from 1 (the
#: error of the difference monodromy of the fixed-step map: up to a few % where the tyre
#: saturates); closer to 1
#: (a fold, a Hopf point, a slowly attracting cycle) the point is simulated.
MULTIPLIER_MARGIN = 1e-3
#: Windows a seed is simulated from psi0 before its Newton correction (then as many more,
#: once, if that failed).
SEED_WINDOWS = 4
#: A front goes on past this many points in a row that it could not track (then stops).
MAX_MISSES = 3
#: A front's warm start: the polynomial (in the column) through its last this many tracked
#: cycles.
PREDICTOR_NODES = 3
#: The points left to simulate are run on worker processes from this many on (fewer: in this
#: process, on threads).
PROCESSES_FROM = 2000
#: The methods of an amplitude map.
METHODS = ("simulate", "track")


def largest_nontrivial(mult: Array) -> tuple[Array, Array]:
    """(largest modulus of the Floquet multipliers without the trivial one, the trivial one's
    distance from 1 — the error of the monodromy matrix) of every row (P, n); nan where
    unknown. The trivial one is the one closest to 1."""
    out = np.full(mult.shape[0], np.nan)
    err = np.full(mult.shape[0], np.nan)
    have = np.all(np.isfinite(mult), axis=1)
    if np.any(have):
        mu = mult[have]
        k = np.argmin(np.abs(mu - 1.0), axis=1)
        err[have] = np.abs(mu[np.arange(mu.shape[0]), k] - 1.0)
        mod = np.abs(mu)
        mod[np.arange(mu.shape[0]), k] = -np.inf
        out[have] = mod.max(axis=1)
    return out, err


def confidently_stable(mult: Array) -> NDArray[np.bool_]:
    """Every non-trivial multiplier below 1 − max(:data:`MULTIPLIER_MARGIN`, twice the trivial
    multiplier's distance from 1) in modulus (False where unknown)."""
    mu, err = largest_nontrivial(mult)
    with np.errstate(invalid="ignore"):
        return mu < 1.0 - np.maximum(MULTIPLIER_MARGIN, 2 * err)


@dataclass
class TrackStats:
    """What the tracking did: points tracked as limit cycles, simulated, seeds, waves."""

    tracked: int = 0
    simulated: int = 0
    no_equilibrium: int = 0
    seeds: int = 0  #: rows seeded by simulation (the others from a neighbouring row's cycle)
    rows: int = 0
    waves: int = 0
    newton_failed: int = 0
    near_one: int = 0  #: cycles with a multiplier within the margin of 1 (or beyond it)
    beside_stable: int = 0  #: stable cycles beside a stable equilibrium (simulated)
    #: Newton iterations (summed over the points) and points corrected: along the fronts, and
    #: in the columns between
    newton_front: int = 0
    points_front: int = 0
    newton_between: int = 0
    points_between: int = 0
    seconds_track: float = 0.0
    seconds_simulate: float = 0.0

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


def iter_track_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                   rule: SettleRule | None = None, workers: int = 2,
                   scheduler: str | None = None, *, chunks: int | None = None,
                   settings: IntegrationSettings = BATCHED,
                   steps: int = STEPS_PER_PERIOD, stride: int = 4) -> Work[AmplitudeMap]:
    """The amplitude map of :func:`~lagesh.analysis.dynamics.amplitude_map.iter_amplitude_map`
    (same arguments and result) by tracking cycles along the rows (see the module doc);
    the points it cannot decide are simulated by the same rule (fewer than
    :data:`PROCESSES_FROM` here, on ``workers`` threads; more on ``workers`` processes or
    ``scheduler``'s cluster, in ``chunks``). The rows are tracked every ``stride`` columns,
    the columns between filled in one batch, each from the cubic through its row's nearest
    tracked cycles. Yields the fraction done."""
    started = time.perf_counter()
    rule = rule or SettleRule()
    m = model
    params = checked_map_request(m, params, x, y, workers, chunks)
    ny, nx = y.n, x.n
    size = nx * ny
    grid = m.bind(params.replace(**{x.name: x.values[None, :], y.name: y.values[:, None]}))
    stats = TrackStats(rows=ny)
    _, found, lin_stable, max_real = _linear(m, grid, size)
    args = _flat_arguments(m, grid, size)
    args = [np.broadcast_to(a, (size,)).copy() if np.ndim(a) else a for a in args]
    shooter = CycleShooter(m, rule, settings, steps, workers if scheduler is None else 1)
    n = m.n_states
    yield 0.02

    code = np.full(size, verdict.RUNNING, dtype=np.int8)
    code[~found] = verdict.NO_EQUILIBRIUM
    amplitude = np.full(size, np.nan)
    freq = np.full(size, np.nan)
    X0 = np.full((n, size), np.nan)
    TT = np.full(size, np.nan)

    # -- seeds: the most unstable point of every row, simulated from psi0 -----------------
    idx2 = np.arange(size).reshape(ny, nx)
    cand = np.where(found & ~lin_stable, max_real, -np.inf).reshape(ny, nx)
    rows = np.flatnonzero(np.isfinite(cand.max(axis=1)))
    seed_col = np.full(ny, -1)
    cols_all = np.argmax(cand, axis=1)
    # Every ``stride``-th of those rows is simulated; the rows between start from the
    # nearest simulated row's cycle at their own most unstable point (one Newton batch);
    # a row whose start fails is simulated after all.
    for attempt in range(2):
        pick = rows[::stride] if attempt == 0 else rows
        pick = pick[seed_col[pick] < 0]
        if pick.size:
            sidx = idx2[pick, cols_all[pick]]
            seeded = _seed(m, grid, sidx, rule, settings, shooter, args)
            for r, s_, res in zip(pick, sidx, seeded):
                if res is not None:
                    X0[:, s_], TT[s_] = res
                    seed_col[r] = cols_all[r]
            stats.seeds += sum(res is not None for res in seeded)
        have_rows = np.flatnonzero(seed_col >= 0)
        rest_rows = rows[seed_col[rows] < 0]
        if attempt == 0 and have_rows.size and rest_rows.size:
            near = have_rows[np.argmin(np.abs(rest_rows[:, None] - have_rows[None, :]), axis=1)]
            base = idx2[near, seed_col[near]]
            pts = idx2[rest_rows, cols_all[rest_rows]]
            x0, T, ok, mult, _ = shooter.correct(X0[:, base], TT[base], X0[:, base],
                                                 _subset(args, pts))
            got = ok & confidently_stable(mult) & ~lin_stable[pts]
            X0[:, pts[got]], TT[pts[got]] = x0[:, got], T[got]
            seed_col[rest_rows[got]] = cols_all[rest_rows[got]]
    yield 0.15

    # -- track outwards from the seeds, both ways, every row at once ----------------------
    def accept(pts: NDArray[np.intp], x0: Array, T: Array, ok: NDArray[np.bool_],
               mult: Array, amp: Array) -> NDArray[np.bool_]:
        """Record the points whose cycle is decided; return where tracking goes on."""
        stable = ok & confidently_stable(mult)
        stats.newton_failed += int(np.count_nonzero(~ok))
        stats.near_one += int(np.count_nonzero(ok & ~stable))
        beside = stable & lin_stable[pts]
        stats.beside_stable += int(np.count_nonzero(beside))
        take = stable & ~lin_stable[pts] & found[pts] & np.isfinite(amp)
        p = pts[take]
        code[p] = verdict.LIMIT_CYCLE
        amplitude[p] = amp[take]
        freq[p] = 1.0 / T[take]
        X0[:, p], TT[p] = x0[:, take], T[take]
        return take

    seeds = np.flatnonzero(seed_col >= 0)
    if seeds.size:
        s_idx = idx2[seeds, seed_col[seeds]]
        x0, T, ok, mult, amp = shooter.correct(X0[:, s_idx], TT[s_idx], X0[:, s_idx],
                                               _subset(args, s_idx))
        live = accept(s_idx, x0, T, ok, mult, amp)
        seeds = seeds[live]
    # A front: its rows, the column it is at, the columns of its last PREDICTOR_NODES tracked
    # cycles, newest first (the warm start: the polynomial through them), consecutive misses,
    # its direction. A miss (Newton failed, or a multiplier near 1, where the equilibrium is
    # still unstable) is simulated and the front goes on from its last cycles, up to
    # MAX_MISSES in a row; it stops at a stable equilibrium (a Hopf point or bistability:
    # simulated) or at the edge.
    fronts = []
    for step in (+1, -1):
        last = np.full((seeds.size, PREDICTOR_NODES), -1)
        last[:, 0] = seed_col[seeds]
        fronts.append([seeds.copy(), seed_col[seeds].copy(), last,
                       np.zeros(seeds.size, dtype=int), step])
    wave = 0
    while any(f[0].size for f in fronts):
        wave += 1
        for f in fronts:
            r, c, last, miss, step = f
            nc = c + step * stride
            inside = (nc >= 0) & (nc < nx)
            f[:4] = r[inside], nc[inside], last[inside], miss[inside]
        pts = np.concatenate([idx2[f[0], f[1]] for f in fronts])
        if pts.size == 0:
            break
        cols = np.concatenate([f[2] for f in fronts])
        rows_ = np.concatenate([f[0] for f in fronts])
        node_pts = np.where(cols >= 0, idx2[rows_[:, None], np.maximum(cols, 0)], -1)
        target = np.concatenate([f[1] for f in fronts])
        before = shooter.iterations
        x0, T, ok, mult, amp = _correct_predicted(shooter, X0, TT, node_pts, cols, target, pts,
                                                  args)
        stats.newton_front += shooter.iterations - before
        stats.points_front += pts.size
        live = accept(pts, x0, T, ok, mult, amp)
        k = 0
        for f in fronts:
            r, c, last, miss, _ = f
            sl = live[k:k + r.size]
            here = pts[k:k + r.size]
            k += r.size
            miss = np.where(sl, 0, miss + 1)
            last = np.where(sl[:, None], np.concatenate([c[:, None], last[:, :-1]], axis=1),
                            last)
            go = (miss < MAX_MISSES) & ~lin_stable[here] & found[here]
            f[:4] = r[go], c[go], last[go], miss[go]
        yield 0.15 + 0.5 * min(1.0, wave / max(nx, 1))
    stats.waves = wave
    # -- the columns between the tracked ones: all at once, each from the polynomial through
    # its row's nearest tracked cycles (two each side, within 2·stride) ------------------------
    if stride > 1:
        codes = code.reshape(ny, nx)
        have = codes == verdict.LIMIT_CYCLE
        todo = (codes == verdict.RUNNING) & (~lin_stable & found).reshape(ny, nx)
        r_, c_ = np.nonzero(todo)
        nodes = row_nodes(have, r_, c_, 2 * stride)
        use = np.any(nodes >= 0, axis=1)
        if np.any(use):
            pts = idx2[r_[use], c_[use]]
            node_pts = np.where(nodes[use] >= 0, idx2[r_[use][:, None], np.maximum(nodes[use], 0)], -1)
            before = shooter.iterations
            x0, T, ok, mult, amp = _correct_predicted(shooter, X0, TT, node_pts,
                                                      nodes[use], c_[use], pts, args)
            stats.newton_between += shooter.iterations - before
            stats.points_between += pts.size
            accept(pts, x0, T, ok, mult, amp)
        yield 0.65
    stats.seconds_track = time.perf_counter() - started

    # -- simulate every point not decided --------------------------------------------------
    rest = np.flatnonzero(code == verdict.RUNNING)
    t_sim = time.perf_counter()
    t_run = np.zeros(size)
    last = amplitude.copy()
    steps_taken = np.zeros(size, dtype=np.int64)
    if rest.size:
        sub = m.defaults(**{name: (v if np.ndim(v) == 0 else v[rest])
                            for name, v in _param_columns(m, grid, size).items()})
        # A small remainder here, its compiled windows on ``workers`` threads (starting worker
        # processes would cost more than it saves); a large one on the worker processes.
        w = workers if rest.size >= PROCESSES_FROM or scheduler is not None else 1
        gen = iter_parallel_limit_cycles(m, sub, rule, w, scheduler, chunks=chunks,
                                         settings=settings, threads=workers)
        cyc: BatchedCycles = yield from _scaled(gen, 0.65, 0.99)
        code[rest] = cyc.code
        amplitude[rest] = cyc.amplitude
        freq[rest] = cyc.frequency_hz
        last[rest] = cyc.last_amplitude
        t_run[rest] = cyc.t_run
        steps_taken[rest] = cyc.steps
    stats.simulated = int(rest.size)
    stats.seconds_simulate = time.perf_counter() - t_sim
    stats.tracked = int(size - rest.size - np.count_nonzero(~found))
    stats.no_equilibrium = int(np.count_nonzero(~found))
    shape = (ny, nx)
    cycles = BatchedCycles(m, rule, code.reshape(shape), amplitude.reshape(shape),
                           freq.reshape(shape), last.reshape(shape), t_run.reshape(shape),
                           lin_stable.reshape(shape), max_real.reshape(shape),
                           steps_taken.reshape(shape), settings)
    yield 1.0
    return AmplitudeMap(m, x, y, fixed_values(m, params, (x.name, y.name)), rule, cycles,
                        time.perf_counter() - started, method="track", notes=stats.as_dict())


def row_nodes(have: NDArray[np.bool_], r: NDArray[np.intp], c: NDArray[np.intp],
              reach: int) -> NDArray[np.intp]:
    """For every point (r[i], c[i]): the columns (P, 4) of its row's two nearest cells of
    ``have`` on each side (left, left of that, right, right of that) within ``reach`` columns of
    c[i] (−1 where there is none)."""
    ny, nx = have.shape
    col = np.arange(nx)
    before = np.full((ny, nx + 1), -1)  # before[:, c]: the last column < c that has one
    before[:, 1:] = np.maximum.accumulate(np.where(have, col, -1), axis=1)
    after = np.full((ny, nx + 1), -1)  # after[:, c]: the first column > c that has one
    nxt = np.minimum.accumulate(np.where(have, col, nx)[:, ::-1], axis=1)[:, ::-1]
    after[:, :nx - 1] = np.where(nxt[:, 1:] < nx, nxt[:, 1:], -1)
    l1 = before[r, c]
    l2 = np.where(l1 >= 0, before[r, np.maximum(l1, 0)], -1)
    r1 = after[r, c]
    r2 = np.where(r1 >= 0, after[r, np.maximum(r1, 0)], -1)
    out = np.stack([l1, l2, r1, r2], axis=1)
    return np.where((out >= 0) & (np.abs(out - c[:, None]) <= reach), out, -1)


def lagrange_weights(nodes: Array, at: Array) -> Array:
    """The weights (P, K) at ``at`` (P,) of the polynomial through each row's nodes (P, K; a
    node < 0 is absent and weighs 0): Σ w_j·f(node_j) is that polynomial's value (the nearest
    node's value where there is one node)."""
    nodes = np.asarray(nodes, dtype=float)
    present = nodes >= 0
    w = present.astype(float)
    K = nodes.shape[1]
    for j in range(K):
        for k in range(K):
            if j != k:
                both = present[:, j] & present[:, k]
                den = np.where(both, nodes[:, j] - nodes[:, k], 1.0)
                w[:, j] *= np.where(both, (at - nodes[:, k]) / den, 1.0)
    return w


def _correct_predicted(shooter: CycleShooter, X0: Array, TT: Array, node_pts: NDArray[np.intp],
                       node_cols: NDArray[np.intp], target: NDArray[np.intp],
                       pts: NDArray[np.intp], args: list[Any],
                       ) -> tuple[Array, Array, NDArray[np.bool_], Array, Array]:
    """Newton on the cycles at ``pts`` from the polynomial (in the column) through the tracked
    cycles ``node_pts`` (P, K; −1 none) of their rows — the states where ψ is largest and the
    periods, both smooth in the parameter —, the phase plane through that prediction; where that
    fails, once more from the nearest of those cycles (the plain warm start)."""
    w = lagrange_weights(node_cols, target.astype(float))
    safe = np.maximum(node_pts, 0)
    absent = node_pts < 0
    guess_x = np.einsum("npk,pk->np", np.where(absent, 0.0, X0[:, safe]), w)
    guess_T = np.einsum("pk,pk->p", np.where(absent, 0.0, TT[safe]), w)
    x0, T, ok, mult, amp = shooter.correct(guess_x, guess_T, guess_x, _subset(args, pts))
    dist = np.where(node_pts >= 0, np.abs(node_cols - target[:, None]), np.iinfo(np.int64).max)
    nearest = node_pts[np.arange(pts.size), np.argmin(dist, axis=1)]
    again = np.flatnonzero(~ok & (np.count_nonzero(node_pts >= 0, axis=1) > 1))
    if again.size:
        b = nearest[again]
        res = shooter.correct(X0[:, b], TT[b], X0[:, b], _subset(args, pts[again]))
        x0[:, again], T[again], ok[again], mult[again], amp[again] = res
    return x0, T, ok, mult, amp


def _param_columns(m: GearModel, grid: GearParameters, size: int) -> dict[str, Any]:
    shape = grid.shape
    return {k: (v if np.ndim(v) == 0 else np.broadcast_to(v, shape).reshape(-1))
            for k, v in grid.as_dict().items()}


def _scaled(gen: Work[Any], lo: float, hi: float) -> Work[Any]:
    """``gen``'s fractions mapped onto lo…hi; returns its result."""
    try:
        while True:
            frac = next(gen)
            yield lo + (hi - lo) * float(frac)
    except StopIteration as stop:
        return stop.value
    finally:
        gen.close()


def _seed(m: GearModel, grid: GearParameters, sidx: NDArray[np.intp], rule: SettleRule,
          settings: IntegrationSettings, shooter: CycleShooter, args: list[Any],
          ) -> list[tuple[Array, float] | None]:
    """For every seed point: the (x₀, T) of the stable cycle its run from psi0 reaches
    (simulated for :data:`SEED_WINDOWS` windows, then corrected by Newton; once more after
    as many windows again if that failed), or None."""
    cols = _param_columns(m, grid, int(np.prod(grid.shape)))
    sub = m.defaults(**{k: (v if np.ndim(v) == 0 else v[sidx]) for k, v in cols.items()})
    pts = start_points(m, sub, rule, settings)
    integ = BatchIntegrator(m, rule, settings)
    out: list[tuple[Array, float] | None] = [None] * sidx.size
    todo = np.flatnonzero(pts.running)
    dt = rule.window / integ.n_win
    for _ in range(2):
        if todo.size == 0:
            break
        for _w in range(SEED_WINDOWS - 1):
            with np.errstate(all="ignore"):
                integ.window(pts, todo, pts.windows * rule.window)
            pts.windows += 1
        with np.errstate(all="ignore"):
            samples, failure = integ.window(pts, todo, pts.windows * rule.window)
        pts.windows += 1
        keep = failure == 0
        todo, samples = todo[keep], samples[keep]
        T = np.array([_period(s, dt) for s in samples])
        good = np.isfinite(T)
        todo, T = todo[good], T[good]
        if todo.size == 0:
            break
        x0 = pts.y[:, todo]
        xs, Ts, ok, mult, _amp = shooter.correct(x0, T, x0, _subset(args, sidx[todo]))
        got = ok & confidently_stable(mult)
        for j in np.flatnonzero(got):
            out[todo[j]] = (xs[:, j].copy(), float(Ts[j]))
        todo = todo[~got]
    return out


def _period(psi: Array, dt: float) -> float:
    """The period (s) from the last upward crossings of ψ's mid-line in a window (nan if
    fewer than 3)."""
    if not np.all(np.isfinite(psi)):
        return math.nan
    x = psi - 0.5 * (psi.max() + psi.min())
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if i.size < 3:
        return math.nan
    tc = (i - x[i] / (x[i + 1] - x[i])) * dt
    return float(tc[-1] - tc[-2])


def track_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
              rule: SettleRule | None = None, workers: int = 2,
              scheduler: str | None = None, **options: Any) -> AmplitudeMap:
    """Run :func:`iter_track_map` to completion (same arguments)."""
    return run(iter_track_map(model, params, x, y, rule, workers, scheduler, **options))


def iter_map(method: str, *a: Any, **k: Any) -> Work[AmplitudeMap]:
    """The amplitude map by ``method`` (one of :data:`METHODS`), as a generator of progress
    (a bad method is refused at its first step)."""
    from lagesh.analysis.dynamics.amplitude_map import iter_amplitude_map

    funcs: dict[str, Callable[..., Work[AmplitudeMap]]] = {
        "simulate": iter_amplitude_map, "track": iter_track_map}
    if method not in funcs:
        from lagesh.errors import LageshInputError

        raise LageshInputError(f"amplitude-map method {method!r}; allowed: {', '.join(METHODS)}")
    return (yield from funcs[method](*a, **k))


__all__ = [
    "METHODS",
    "MULTIPLIER_MARGIN",
    "STEPS_PER_PERIOD",
    "TrackStats",
    "confidently_stable",
    "iter_map",
    "iter_track_map",
    "largest_nontrivial",
    "track_map",
]
