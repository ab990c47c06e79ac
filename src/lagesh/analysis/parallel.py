"""Independent pieces of work on local worker processes or a Dask cluster, as a generator.

:func:`run_pieces` runs ``func(*args)`` for every argument tuple on a pool
of worker processes (or in this process for one worker) and yields
``(index, result)`` as each piece completes; :func:`iter_pieces` is the same
as a progress generator (the fraction of pieces done) returning the results
in order, and :func:`deal` / :func:`piece_count` split items into pieces. Closing the generator early —
a cancel — terminates the workers at once; finishing it closes and joins
them, so no worker, pipe or management thread outlives the call (the
``concurrent.futures`` pool it replaces left its management thread to an
exit handler, which then failed on the closed pipe at interpreter exit).

Workers are started with ``forkserver`` (``spawn`` where that is missing):
never fork a process that may run GUI or worker threads.

With ``scheduler="tcp://HOST:PORT"`` (plain TCP: no TLS settings are passed) the pieces
run on that **Dask distributed** cluster instead (``pip install "lagesh[cluster]"``; Dask is
imported only then). Each piece is one task of the cluster; a worker that
dies mid-run loses nothing — the scheduler runs its tasks again elsewhere —
and closing the generator (a cancel) cancels the tasks still queued or
running. A piece is a pure function of its arguments, so its result is the
same wherever it runs. The workers must have this version of LaGeSh
installed (they import ``func`` by name).

A cluster that cannot do the work fails in one line (:class:`ClusterError`)
within seconds: the address is first asked who it is, with time limits of
its own (a server that is not a Dask scheduler — silent, HTTP, garbage, a
Dask worker — is named as such, and no half-made ``Client`` is left to fail
at exit); a scheduler without a worker; and a run whose last worker is lost
(gone from the scheduler, or its heartbeat silent), naming the lost workers
and how many pieces were not done.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import re
import time
import uuid
from collections.abc import Callable, Generator, Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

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
#: Seconds a server that accepted the connection has to answer Dask's handshake (a
#: scheduler does in milliseconds; an HTTP server or a plain socket never does).
HANDSHAKE_TIMEOUT_S = 5.0
#: How often the scheduler may lose a piece's worker before the piece counts as failed
#: (Dask's "allowed failures" is a scheduler setting; this is the retry of an exception).
PIECE_RETRIES = 1
#: Seconds a client may take to close (a scheduler that is gone must not hold the exit).
CLOSE_TIMEOUT_S = 5.0
#: How often a run asks the scheduler which workers it has, while no piece completes.
POLL_S = 1.0
#: A worker whose heartbeat stands still this long counts as lost (SIGSTOP, a cut network).
WORKER_SILENT_S = 30.0
#: Seconds without any worker before a run fails (room for a nanny's restart).
LAST_WORKER_GRACE_S = 3.0
#: Sleep between looks at the completed pieces.
WAIT_S = 0.05


def check_scheduler(address: object) -> str:
    """``address`` as ``tcp://HOST:PORT``, else raise saying what is allowed."""
    if not isinstance(address, str) or not SCHEDULER_PATTERN.match(address.strip()):
        raise LageshInputError(f"scheduler {address!r}; allowed: a Dask scheduler address "
                               "tcp://HOST:PORT")
    return address.strip()


#: Pieces per worker process a computation is split into by default (more: finer progress,
#: a little more overhead).
CHUNKS_PER_WORKER = 2


def check_chunks(chunks: object) -> None:
    """Refuse a number of pieces that is not an integer ≥ 1 (None: the default)."""
    if chunks is not None and (isinstance(chunks, bool) or not isinstance(chunks, int)
                               or chunks < 1):
        raise LageshInputError(f"chunks = {chunks!r}; allowed: an integer ≥ 1")


def deal(count: int, pieces: int) -> list[NDArray[np.intp]]:
    """Items 0…count−1 dealt into ``pieces`` index arrays (item i to piece i mod pieces), so
    that every piece gets its share of a slow stretch."""
    return [np.arange(k, count, pieces) for k in range(pieces)]


def piece_count(count: int, workers: int, chunks: int | None = None) -> int:
    """How many pieces ``count`` items are split into: ``chunks``, else
    :data:`CHUNKS_PER_WORKER` per worker; at least 1 and at most ``count``."""
    return max(1, min(count, CHUNKS_PER_WORKER * workers if chunks is None else chunks))


def iter_pieces(func: Callable[..., R], pieces: Sequence[tuple[Any, ...]], workers: int = 2,
                scheduler: str | None = None) -> Generator[float, None, list[R]]:
    """:func:`run_pieces` as work: yields the fraction of the pieces done, returns their
    results in the order of ``pieces``; closing it early (a cancel) stops the workers."""
    results: list[Any] = [None] * len(pieces)
    with contextlib.closing(run_pieces(func, pieces, workers, scheduler)) as gen:
        for done, (k, result) in enumerate(gen, start=1):
            results[k] = result
            yield done / len(pieces)
    return results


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


class ClusterError(LageshInputError):
    """The Dask cluster cannot do the work: not a scheduler, no worker, or the last worker
    lost mid-run (one line: what failed, what to do)."""


def _reason(exc: BaseException) -> str:
    """The first line of ``exc``, else its type's name."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


async def _ask_identity(address: str, deadline: float) -> tuple[str, Any]:
    """Dask's handshake and an ``identity`` request to ``address``: a connection before
    ``deadline`` (``time.monotonic()``), then :data:`HANDSHAKE_TIMEOUT_S` for the answers.
    ``("reply", identity)``, ``("unreachable", reason)`` when no connection is made, or
    ``("not dask", reason)`` when something answered that does not speak Dask's protocol.
    The connection is ours from the first byte, so it is closed whatever happens (no
    dangling comm, no warning at exit)."""
    import asyncio

    from distributed.comm.addressing import parse_address
    from distributed.comm.registry import get_backend

    limit = deadline  # of the connection, then of the answers

    def left() -> float:
        return max(0.0, limit - time.monotonic())

    try:
        scheme, location = parse_address(address)
        connector = get_backend(scheme).get_connector()
    except Exception as exc:  # noqa: BLE001 — an address Dask rejects
        return "unreachable", _reason(exc)
    comm = None
    backoff = 0.01
    reason = "timed out"
    while comm is None:  # refused: retry until the deadline (a scheduler may be starting)
        if left() <= 0:
            return "unreachable", reason
        try:
            comm = await asyncio.wait_for(connector.connect(location), left())
        except (OSError, asyncio.TimeoutError) as exc:
            reason = f"timed out after {CONNECT_TIMEOUT_S:g} s" if isinstance(
                exc, asyncio.TimeoutError) else _reason(exc.__cause__ or exc)
            await asyncio.sleep(min(backoff, left()))
            backoff = min(2 * backoff, 0.5)
        except Exception as exc:  # noqa: BLE001 — e.g. a host name Dask cannot parse
            return "unreachable", _reason(exc)
    limit = time.monotonic() + HANDSHAKE_TIMEOUT_S
    waited_for = "no Dask handshake"
    try:
        local = comm.handshake_info()
        await asyncio.wait_for(comm.write(local), left())
        remote = await asyncio.wait_for(comm.read(), left())
        if not isinstance(remote, dict):
            return "not dask", "its first message is not a Dask handshake"
        comm.remote_info = {**remote, "address": comm.peer_address}
        comm.local_info = {**local, "address": comm.local_address}
        comm.handshake_options = comm.handshake_configuration(comm.local_info,
                                                              comm.remote_info)
        waited_for = "no answer to Dask's identity request"
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), left())
        return "reply", await asyncio.wait_for(comm.read(), left())
    except asyncio.TimeoutError:
        return "not dask", (f"it accepted the connection but sent {waited_for} within "
                            f"{HANDSHAKE_TIMEOUT_S:g} s")
    except OSError:  # closed on us (CommClosedError is an OSError)
        return "not dask", "it closed the connection without a Dask handshake"
    except Exception:  # noqa: BLE001 — garbage: absurd frame sizes, undecodable bytes
        return "not dask", "what it sent is not Dask's protocol"
    finally:
        comm.abort()


def probe_scheduler(address: str) -> dict[str, Any]:
    """The identity of the Dask scheduler at ``address``, asked within
    :data:`CONNECT_TIMEOUT_S` + :data:`HANDSHAKE_TIMEOUT_S`; raises :class:`ClusterError`
    when nothing answers there or what answers is not a Dask scheduler (an HTTP server,
    garbage, silence, a Dask worker)."""
    import asyncio
    import threading

    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    outcome: list[tuple[str, Any]] = []

    def ask() -> None:  # a loop of its own: the caller may be any thread
        try:
            outcome.append(asyncio.run(_ask_identity(address, deadline)))
        except BaseException as exc:  # noqa: BLE001 — reported below
            outcome.append(("not dask", f"the connection failed: {_reason(exc)}"))

    thread = threading.Thread(target=ask, name="lagesh-scheduler-probe", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT_S + HANDSHAKE_TIMEOUT_S + 2.0)
    kind, detail = outcome[0] if outcome else (
        "not dask", f"no Dask handshake within {HANDSHAKE_TIMEOUT_S:g} s")
    if kind == "unreachable":
        raise ClusterError(f"cannot reach the Dask scheduler at {address} ({detail}); "
                           "start one with `dask scheduler`, or leave out --scheduler "
                           "to run on local processes")
    if kind == "reply" and not (isinstance(detail, dict) and detail.get("type") == "Scheduler"):
        what = detail.get("type") if isinstance(detail, dict) else None
        detail = (f"it is a Dask {what.lower()}, not the scheduler"
                  if isinstance(what, str) and what
                  else "it answers Dask's handshake but not as a scheduler")
        kind = "not dask"
    if kind == "not dask":
        raise ClusterError(f"{address} answered but is not a Dask scheduler ({detail}); "
                           "start one with `dask scheduler`, or leave out --scheduler to run "
                           "on local processes")
    return detail


class _NoShutdownNoise:
    """Drops the ``CancelledError`` tracebacks ``distributed.client`` logs when Python exits
    while a client that lost its scheduler is still retrying to reconnect, and the
    "Future exception was never retrieved" (a time-out or a closed connection) asyncio
    logs when the client's own futures are collected after a lost cluster: the run has
    already failed in one line; a traceback at exit would say nothing more."""

    def filter(self, record: Any) -> bool:
        import asyncio

        exc = record.exc_info[1] if record.exc_info else None
        if isinstance(exc, asyncio.CancelledError):
            return False
        if record.name == "distributed.client" and str(record.msg).startswith(
                "Failed to reconnect to scheduler"):
            return False  # the run has failed already, saying the scheduler was lost
        if record.name == "asyncio" and str(record.msg).startswith(
                "Future exception was never retrieved"):
            return not isinstance(exc, (TimeoutError, asyncio.TimeoutError, OSError))
        return True


_QUIET = _NoShutdownNoise()


def connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` with at least one worker;
    raises :class:`LageshInputError` (one line: what failed, what to do) otherwise.

    The scheduler is asked who it is first (:func:`probe_scheduler`): ``Client`` itself
    waits for a handshake without a time limit, reads garbage as absurd frame sizes, and
    leaves a half-made client whose ``__del__`` fails at exit."""
    try:
        from distributed import Client
    except ImportError:
        raise LageshInputError(
            "running on a cluster needs Dask distributed: pip install \"lagesh[cluster]\"; "
            "without --scheduler the work runs on local processes") from None
    probe_scheduler(address)
    import logging

    for name in ("distributed.client", "asyncio"):
        logging.getLogger(name).addFilter(_QUIET)  # (once: filters are a set)
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 — gone between the probe and now
        raise ClusterError(f"cannot reach the Dask scheduler at {address} ({_reason(exc)}); "
                           "start one with `dask scheduler`, or leave out --scheduler "
                           "to run on local processes") from None
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except Exception:  # noqa: BLE001 — timed out (or the scheduler went away meanwhile)
        _close(client)
        raise ClusterError(f"the Dask scheduler at {address} has no worker after "
                           f"{CONNECT_TIMEOUT_S:g} s; start one with `dask worker "
                           f"{address}`") from None
    return client


def _close(client: Any) -> None:
    """Close ``client`` within a few seconds, whatever state the cluster is in."""
    with contextlib.suppress(Exception):  # the scheduler is gone: nothing left to close
        client.close(timeout=CLOSE_TIMEOUT_S)


def _names(addresses: Sequence[str]) -> str:
    shown = ", ".join(sorted(addresses)[:3])
    return shown + (f" and {len(addresses) - 3} more" if len(addresses) > 3 else "")


class _Watch:
    """Whether the cluster can still finish the run: the scheduler's workers, polled.

    A worker counts as lost when the scheduler no longer lists it (it died, or was
    removed) or when its heartbeat has not moved for :data:`WORKER_SILENT_S`. Once no
    worker is left for :data:`LAST_WORKER_GRACE_S` (time for a nanny or a new worker),
    :meth:`check` raises :class:`ClusterError` naming the lost workers."""

    def __init__(self, client: Any, address: str) -> None:
        self.client = client
        self.address = address
        self.seen: dict[str, tuple[Any, float]] = {}  # worker -> (last heartbeat, noticed)
        self.lost_since: float | None = None
        self.next_poll = 0.0
        self.silent_after = WORKER_SILENT_S

    def check(self, left: int, total: int) -> None:
        now = time.monotonic()
        if now < self.next_poll:
            return
        self.next_poll = now + POLL_S
        problem = None
        try:
            info = self.client.sync(self.client.scheduler.identity, n_workers=-1,
                                    callback_timeout=CLOSE_TIMEOUT_S)
            workers = dict(info.get("workers") or {})
        except Exception as exc:  # noqa: BLE001 — the scheduler is gone or frozen
            workers = {}
            problem = (f"lost the connection to the Dask scheduler at {self.address} "
                       f"({_reason(exc)})")
        alive = []
        n = len(workers)  # Dask's heartbeat interval grows with the cluster:
        beat_s = 0.5 if n <= 10 else 1.0 if n < 50 else 2.0 if n < 200 else n / 200 + 1
        self.silent_after = max(WORKER_SILENT_S, 3.0 * beat_s)
        for name, worker in workers.items():
            beat = worker.get("last_seen", worker.get("last-seen"))
            before = self.seen.get(name)
            if before is None or before[0] != beat:
                self.seen[name] = (beat, now)
            elif now - before[1] > self.silent_after:
                continue  # listed, but silent: counts as lost
            alive.append(name)
        if alive:
            self.lost_since = None
            return
        if self.lost_since is None:
            self.lost_since = now
        if now - self.lost_since < LAST_WORKER_GRACE_S:
            return
        if problem is None:
            gone = [n for n in self.seen if n not in workers]
            silent = [n for n in self.seen if n in workers]
            parts = ([f"{_names(gone)} gone"] if gone else []) + (
                [f"{_names(silent)} silent for {self.silent_after:g} s"] if silent else [])
            problem = (f"the Dask cluster at {self.address} has no worker left"
                       + (f" ({'; '.join(parts)})" if parts else ""))
        raise ClusterError(f"{problem}; {left} of {total} pieces were not done; start a "
                           f"worker with `dask worker {self.address}` (this version of LaGeSh "
                           "installed: a worker that cannot import the work drops out) and "
                           "run again")


def _run_on_cluster(func: Callable[..., R], pieces: Sequence[tuple[Any, ...]],
                    address: str) -> Generator[tuple[int, R], None, None]:
    client = connect(address)  # (reports a missing Dask as such)
    futures: list[Any] = []
    try:
        from concurrent.futures import CancelledError  # (what a cancelled Future raises)

        from distributed import KilledWorker, as_completed

        run = uuid.uuid4().hex[:12]  # keys of this run only: never a cached result of another
        for i, args in enumerate(pieces):
            futures.append(client.submit(func, *args, key=f"lagesh-{run}-{i}", pure=False,
                                         retries=PIECE_RETRIES))
        index = {f.key: i for i, f in enumerate(futures)}
        pending = as_completed(futures, loop=client.loop)
        watch = _Watch(client, address)
        watch.check(len(futures), len(futures))  # the workers there are now, to name them
        done = 0
        while not pending.is_empty():
            batch = pending.next_batch(block=False)
            if not batch:  # nothing new: is there still a worker to do the rest?
                watch.check(len(futures) - done, len(futures))
                time.sleep(WAIT_S)
                continue
            for future in batch:
                try:
                    result = future.result()
                except KilledWorker as exc:
                    raise ClusterError(
                        f"piece {index[future.key] + 1} of {len(futures)} was lost with the "
                        f"workers that died running it ({_reason(exc)}); "
                        f"{len(futures) - done} of {len(futures)} pieces were not done; see "
                        "the workers' logs (out of memory?) and run again") from None
                except RuntimeError as exc:
                    if "deserialization of the task graph" not in str(exc):
                        raise
                    raise ClusterError(
                        f"the Dask scheduler at {address} cannot read the work (its Python "
                        "environment differs from this one); install this version of LaGeSh "
                        "on the scheduler and every worker") from None
                except CancelledError as exc:  # not by us: we cancel only after the loop
                    lost = "scheduler-connection-lost" in str(exc)
                    what = (f"lost the connection to the Dask scheduler at {address}" if lost
                            else f"piece {index[future.key] + 1} of {len(futures)} was "
                                 f"cancelled on the Dask cluster at {address}")
                    raise ClusterError(f"{what}; {len(futures) - done} of {len(futures)} "
                                       "pieces were not done; check the scheduler and run "
                                       "again") from None
                done += 1
                yield index[future.key], result
    finally:  # finished, failed or cancelled: nothing of this run stays on the cluster
        if futures:
            with contextlib.suppress(Exception):  # the scheduler is gone: nothing to cancel
                client.cancel(futures)
        _close(client)
