"""Batched limit cycles on worker processes or a Dask cluster, in phases.

:func:`iter_parallel_limit_cycles` is :func:`~lagesh.analysis.integration.batched.
iter_batched_limit_cycles` for a batch too large for one process: the
points are split into independent pieces for
:func:`lagesh.analysis.parallel.run_pieces` (local worker processes, or a
Dask cluster with ``scheduler``), and worked on in phases:

1. the points are dealt into ``chunks`` pieces, each simulated for the
   first few windows — where most points decide;
2. the points still running in all pieces are gathered and dealt again
   into as many pieces as they keep busy, simulated for four times longer;
   and so on until every point has its verdict. A phase of one piece runs
   in this process, window by window.

Why phases: a batch of few points costs nearly as much per step as a batch
of thousands (numpy's per-call overhead), so the few slow points of every
piece are worth running together rather than once per piece. A point's
result does not depend on which batch it is in (see
:mod:`~lagesh.analysis.integration.batched`), so the result is identical
however the points are chunked or phased. The nonlinear amplitude map
(:mod:`~lagesh.analysis.dynamics.amplitude_map`) deals its grid's rows the
same way.

The generators yield the fraction of the work done after every piece (and
every window of a phase run here); closing one cancels: the worker
processes stop at once.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.integration.batched import BatchedCycles, PointSet, iter_advance, start_points
from lagesh.analysis.integration.settings import BATCHED, IntegrationSettings
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.parallel import check_chunks, check_workers, deal, piece_count, run_pieces
from lagesh.analysis.progress import Work, run
from lagesh.models import GearModel, GearParameters

#: Windows simulated in the first phase beyond the shortest run that can reach a verdict
#: (``SettleRule.shortest_run``): most points decide within them.
FIRST_PHASE_WINDOWS = 4
#: Each later phase simulates this many times the windows of the one before.
PHASE_GROWTH = 4
#: A later phase gets one piece per this many running points (at least one): fewer points
#: would not keep a worker's batch busy.
POINTS_PER_PIECE = 400
#: A window of a small batch costs about as much as this many points' windows in a large
#: one (numpy's per-call overhead; for the progress bar only).
OVERHEAD_POINTS = 300


def first_phase_windows(rule: SettleRule) -> int:
    """Windows of the first phase (see :data:`FIRST_PHASE_WINDOWS`)."""
    return math.ceil(rule.shortest_run / rule.window - 1e-9) + FIRST_PHASE_WINDOWS


def _batch_piece(model: GearModel, params: GearParameters, index: NDArray[np.intp],
                 rule: SettleRule, settings: IntegrationSettings, until: int,
                 threads: int = 1) -> PointSet:
    """The points ``index`` of a batch (``params`` holds theirs, flat) up to ``until``
    windows (module level: worker processes unpickle it by name)."""
    pts = start_points(model, params, rule, settings)
    pts.index = index[pts.index]
    return run(iter_advance(model, pts, rule, settings, until, threads))


def _resume_piece(model: GearModel, pts: PointSet, rule: SettleRule,
                  settings: IntegrationSettings, until: int | None) -> PointSet:
    """Running points carried on up to ``until`` windows (None: to their verdicts)."""
    return run(iter_advance(model, pts, rule, settings, until))


def _deal(pts: PointSet, n: int) -> Iterator[PointSet]:
    """``pts`` dealt into ``n`` sets (point i to set i mod n)."""
    for index in deal(pts.size, n):
        yield pts.take(index)


class _Meter:
    """The fraction of the work done, for the progress bar.

    Work is counted in point-windows, with every window the batch still has
    to step through costing as much as :data:`OVERHEAD_POINTS` points (the
    per-step cost of a small batch), and every running point expected to run
    to ``t_max`` (so the fraction only ever grows, by a jump when points
    settle early).
    """

    def __init__(self, rule: SettleRule, size: int) -> None:
        self.window = rule.window
        self.most = math.ceil(rule.t_max / rule.window - 1e-9)
        self.pending = size  # points not started yet

    def __call__(self, sets: Sequence[PointSet], front: float) -> float:
        done = expected = 0.0
        for p in sets:
            w = np.round(p.t_run / self.window)
            done += float(w.sum())
            expected += float(np.where(p.running, self.most, w).sum())
        expected += self.pending * self.most
        return min(1.0, (done + OVERHEAD_POINTS * min(front, self.most))
                   / max(expected + OVERHEAD_POINTS * self.most, 1.0))


def iter_phases(m: GearModel, func: Callable[..., PointSet], pieces: Sequence[tuple[Any, ...]],
                size: int, rule: SettleRule, settings: IntegrationSettings, workers: int,
                scheduler: str | None, threads: int = 1) -> Work[PointSet]:
    """Run the first phase's ``pieces`` (``func(*piece)`` returns the piece's points after
    :func:`first_phase_windows`; together they hold ``size`` points, indexed 0…size−1),
    then the later phases; return every point with its verdict."""
    first = first_phase_windows(rule)
    meter = _Meter(rule, size)
    finished: list[PointSet] = []  # points with their verdicts
    running: list[PointSet] = []  # points to carry on, all at the same window
    # (closing: a cancel stops the worker processes at once)
    with contextlib.closing(run_pieces(func, pieces, workers, scheduler)) as gen:
        for done, (_, pts) in enumerate(gen, start=1):
            finished.append(pts.take(~pts.running))
            running.append(pts.take(pts.running))
            meter.pending -= pts.size
            yield meter(finished + running, first * done / len(pieces))
    until = first
    while sum(p.size for p in running):
        pts = PointSet.concat(running)
        start, until = until, until * PHASE_GROWTH
        n = max(1, min(pts.size // POINTS_PER_PIECE,
                       workers if scheduler is None else len(pieces)))
        running = []
        if n == 1:  # here, window by window (a cancel point after each)
            with contextlib.closing(iter_advance(m, pts, rule, settings, None,
                                                 threads)) as inner:
                for _ in inner:  # (pts is carried on in place)
                    yield meter(finished + [pts], pts.windows)
            finished.append(pts)
            break
        parts = list(_deal(pts, n))
        resumed = run_pieces(_resume_piece, [(m, p, rule, settings, until) for p in parts],
                             workers, scheduler)
        with contextlib.closing(resumed) as gen:
            for done, (k, part) in enumerate(gen, start=1):
                finished.append(part.take(~part.running))
                running.append(part.take(part.running))
                parts[k] = part.take(np.zeros(0, dtype=np.intp))
                yield meter(finished + running + parts,
                            start + (until - start) * done / len(parts))
    return PointSet.concat(finished)


def iter_parallel_limit_cycles(model: GearModel, params: GearParameters,
                               rule: SettleRule | None = None, workers: int = 2,
                               scheduler: str | None = None, *, chunks: int | None = None,
                               settings: IntegrationSettings = BATCHED,
                               threads: int = 1) -> Work[BatchedCycles]:
    """:func:`~lagesh.analysis.integration.batched.iter_batched_limit_cycles` (the same
    ``model``, ``params``, ``rule`` and ``settings``) on ``workers`` processes (1: in this
    process, its compiled windows on ``threads`` threads) or the Dask cluster at
    ``scheduler``: the same result, whatever ``chunks`` (pieces of the first phase; default
    :data:`~lagesh.analysis.parallel.CHUNKS_PER_WORKER` per worker) or ``threads``.

    Yields the fraction of the work done; returns arrays of the batch's shape.
    """
    rule = rule or SettleRule()
    m = model
    check_workers(workers)
    check_chunks(chunks)
    params = m.bind(params)
    shape = params.shape
    size = int(np.prod(shape))
    flat = {k: (v if np.ndim(v) == 0 else np.broadcast_to(v, shape).reshape(-1))
            for k, v in params.as_dict().items()}
    here = threads if workers == 1 and scheduler is None else 1  # threads of this process
    pieces = []
    for index in deal(size, piece_count(size, workers, chunks)):
        sub = m.defaults(**{name: (v if np.ndim(v) == 0 else v[index])
                            for name, v in flat.items()})
        pieces.append((m, sub, index, rule, settings, first_phase_windows(rule), here))
    pts = yield from iter_phases(m, _batch_piece, pieces, size, rule, settings, workers,
                                 scheduler, here)
    return BatchedCycles.from_points(m, rule, pts, shape, settings)


def parallel_limit_cycles(model: GearModel, params: GearParameters,
                          rule: SettleRule | None = None, workers: int = 2,
                          scheduler: str | None = None, **options: Any) -> BatchedCycles:
    """Run :func:`iter_parallel_limit_cycles` to completion (same arguments)."""
    return run(iter_parallel_limit_cycles(model, params, rule, workers, scheduler, **options))
