"""Independent pieces of work on local worker processes, as a progress generator.

:func:`run_pieces` runs ``func(*args)`` for every argument tuple on a pool
of worker processes (or in this process for one worker) and yields
``(index, result)`` as each piece completes. Closing the generator early —
a cancel — terminates the workers at once; finishing it closes and joins
them, so no worker, pipe or management thread outlives the call (the
``concurrent.futures`` pool it replaces left its management thread to an
exit handler, which then failed on the closed pipe at interpreter exit).

Workers are started with ``forkserver`` (``spawn`` where that is missing):
never fork a process that may run GUI or worker threads.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Generator, Sequence
from typing import Any, TypeVar

from lagesh.errors import LageshInputError

R = TypeVar("R")
MAX_WORKERS = 64


def check_workers(workers: object) -> int:
    """``workers`` as an int from 1 to :data:`MAX_WORKERS`, else raise with the allowed range."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise LageshInputError(f"workers = {workers!r}; allowed: an integer from 1 to {MAX_WORKERS}")
    return workers


def _call(job: tuple[Callable[..., Any], int, tuple[Any, ...]]) -> tuple[int, Any]:
    func, index, args = job
    return index, func(*args)


def run_pieces(func: Callable[..., R], pieces: Sequence[tuple[Any, ...]],
               workers: int = 2) -> Generator[tuple[int, R], None, None]:
    """Run ``func(*pieces[i])`` for every i; yield ``(i, result)`` in order of completion.

    ``func`` and its arguments must be picklable (a module-level function).
    An exception in a piece is raised here, and the remaining pieces are dropped.
    """
    check_workers(workers)
    if workers == 1 or len(pieces) <= 1:
        for i, args in enumerate(pieces):
            yield i, func(*args)
        return
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    pool = ctx.Pool(processes=min(workers, len(pieces)))
    finished = False
    try:
        yield from pool.imap_unordered(_call, [(func, i, a) for i, a in enumerate(pieces)])
        finished = True
    finally:
        if finished:
            pool.close()
        else:  # cancelled or failed: stop the pieces still running
            pool.terminate()
        pool.join()
