"""Independent pieces of work on local worker processes or a Dask cluster, as a generator.

:func:`run_pieces` runs ``func(*args)`` for every argument tuple on a pool
of worker processes (or in this process for one worker) and yields
``(index, result)`` as each piece completes. Closing the generator early —
a cancel — terminates the workers at once; finishing it closes and joins
them, so no worker, pipe or management thread outlives the call (the
``concurrent.futures`` pool it replaces left its management thread to an
exit handler, which then failed on the closed pipe at interpreter exit).

Workers are started with ``forkserver`` (``spawn`` where that is missing):
never fork a process that may run GUI or worker threads.

With ``scheduler="tcp://HOST:PORT"`` (plain TCP: no TLS settings are passed) the pieces run on that **Dask
distributed** cluster instead (``pip install "lagesh[cluster]"``; Dask is
imported only then). Each piece is one task of the cluster; a worker that
dies mid-run loses nothing — the scheduler runs its tasks again elsewhere —
and closing the generator (a cancel) cancels the tasks still queued or
running. A piece is a pure function of its arguments, so its result is the
same wherever it runs. The workers must have this version of LaGeSh
installed (they import ``func`` by name).
"""

from __future__ import annotations

import multiprocessing
import re
import uuid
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


#: What a scheduler address looks like (Dask's own protocols).
SCHEDULER_PATTERN = re.compile(r"^tcp://[A-Za-z0-9._\-\[\]:]+:\d{1,5}$")
#: Seconds to reach the scheduler, and to wait for a first worker, before giving up.
CONNECT_TIMEOUT_S = 10.0
#: How often the scheduler may lose a piece's worker before the piece counts as failed
#: (Dask's "allowed failures" is a scheduler setting; this is the retry of an exception).
PIECE_RETRIES = 1


def check_scheduler(address: object) -> str:
    """``address`` as ``tcp://HOST:PORT``, else raise saying what is allowed."""
    if not isinstance(address, str) or not SCHEDULER_PATTERN.match(address.strip()):
        raise LageshInputError(f"scheduler {address!r}; allowed: a Dask scheduler address "
                               "tcp://HOST:PORT")
    return address.strip()


def _call(job: tuple[Callable[..., Any], int, tuple[Any, ...]]) -> tuple[int, Any]:
    func, index, args = job
    return index, func(*args)


def run_pieces(func: Callable[..., R], pieces: Sequence[tuple[Any, ...]],
               workers: int = 2, scheduler: str | None = None,
               ) -> Generator[tuple[int, R], None, None]:
    """Run ``func(*pieces[i])`` for every i; yield ``(i, result)`` in order of completion.

    ``func`` and its arguments must be picklable (a module-level function).
    An exception in a piece is raised here, and the remaining pieces are dropped.
    ``scheduler``: run on that Dask cluster (``workers`` is then the cluster's business).
    """
    if scheduler is not None:
        yield from _run_on_cluster(func, pieces, check_scheduler(scheduler))
        return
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


def connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` with at least one worker;
    raises :class:`LageshInputError` (one line: what failed, what to do) otherwise."""
    try:
        from distributed import Client
    except ImportError:
        raise LageshInputError(
            "running on a cluster needs Dask distributed: pip install \"lagesh[cluster]\"; "
            "without --scheduler the work runs on local processes") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 — refused, timed out, or an address Dask rejects
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise LageshInputError(f"cannot reach the Dask scheduler at {address} ({reason}); "
                               "start one with `dask scheduler`, or leave out --scheduler "
                               "to run on local processes") from None
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError):
        client.close()
        raise LageshInputError(f"the Dask scheduler at {address} has no worker after "
                               f"{CONNECT_TIMEOUT_S:g} s; start one with `dask worker "
                               f"{address}`") from None
    return client


def _run_on_cluster(func: Callable[..., R], pieces: Sequence[tuple[Any, ...]],
                    address: str) -> Generator[tuple[int, R], None, None]:
    client = connect(address)  # (reports a missing Dask as such)
    futures: list[Any] = []
    try:
        from distributed import as_completed

        run = uuid.uuid4().hex[:12]  # keys of this run only: never a cached result of another
        for i, args in enumerate(pieces):
            futures.append(client.submit(func, *args, key=f"lagesh-{run}-{i}", pure=False,
                                         retries=PIECE_RETRIES))
        index = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(futures, loop=client.loop):
            yield index[future.key], future.result()
    finally:  # finished, failed or cancelled: nothing of this run stays on the cluster
        if futures:
            client.cancel(futures)
        client.close()
