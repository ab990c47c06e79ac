"""A cluster that cannot do the work fails in one line within seconds: an address where
something that is not a Dask scheduler answers (silence, HTTP, garbage, a Dask worker), a
scheduler without a worker, and a run whose last worker dies or falls silent (the lost
workers named, the pieces not done counted)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from lagesh.analysis import parallel  # (after the skip: Dask is an extra)

BIN = Path(sys.executable).parent
#: Generous bounds (s): a loaded machine must not fail these, a hang must.
IN_PROCESS_BOUND_S = 30.0
CLI_BOUND_S = 45.0  # includes starting Python and importing numpy, scipy and Dask
#: A loopback test server stops by itself after this long, whatever the test does.
SERVER_LIFETIME_S = 120.0


class NotAScheduler:
    """A TCP server on 127.0.0.1 that accepts connections but is no Dask scheduler.

    ``silent``: never sends a byte; ``http``: reads the request, answers like an HTTP
    server and hangs up; ``garbage``: sends bytes that frame an absurd Dask message;
    ``hangup``: closes each connection at once. It stops when closed, or by itself
    after :data:`SERVER_LIFETIME_S`."""

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.sock.settimeout(0.2)
        self.port = int(self.sock.getsockname()[1])
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.accepted = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        open_conns: list[socket.socket] = []
        end = time.monotonic() + SERVER_LIFETIME_S
        try:
            while not self.stop.is_set() and time.monotonic() < end:
                try:
                    conn, _ = self.sock.accept()
                except OSError:  # (a timeout is one)
                    continue
                self.accepted += 1
                if self.mode == "http":
                    conn.settimeout(2.0)
                    try:
                        conn.recv(4096)
                        conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n"
                                     b"Connection: close\r\n\r\n")
                    except OSError:
                        pass
                    conn.close()
                elif self.mode == "garbage":
                    try:  # 8 bytes read as a frame count of ~1.8e19, then more of them
                        conn.sendall(b"\xff" * 256)
                    except OSError:
                        pass
                    open_conns.append(conn)
                elif self.mode == "hangup":
                    conn.close()
                else:  # silent
                    open_conns.append(conn)
        finally:
            for conn in open_conns:
                conn.close()
            self.sock.close()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5)

    def __enter__(self) -> NotAScheduler:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


REASONS = {
    "silent": "it accepted the connection but sent no Dask handshake within",
    "http": "",  # HTTP's answer is garbage, or a hang-up, to Dask: either is named
    "garbage": "what it sent is not Dask's protocol",
    "hangup": "it closed the connection without a Dask handshake",
}


@pytest.mark.parametrize("mode", ["silent", "http", "garbage", "hangup"])
def test_a_server_that_is_not_a_scheduler_is_named_so_within_seconds(mode, monkeypatch):
    monkeypatch.setattr(parallel, "HANDSHAKE_TIMEOUT_S", 1.0)
    with NotAScheduler(mode) as server:
        t0 = time.monotonic()
        with pytest.raises(parallel.ClusterError) as info:
            parallel.connect(server.address)
        elapsed = time.monotonic() - t0
        assert server.accepted >= 1  # it was reached: the connection is not the problem
    message = str(info.value)
    assert message.startswith(f"{server.address} answered but is not a Dask scheduler (")
    assert REASONS[mode] in message
    assert message.endswith("start one with `dask scheduler`, or leave out --scheduler to "
                            "run on local processes")
    assert "\n" not in message and "EiB" not in message and "dimension" not in message
    assert elapsed < IN_PROCESS_BOUND_S


def test_the_handshake_has_its_own_time_limit_not_dasks_unbounded_wait(monkeypatch):
    """A silent server is given up on after HANDSHAKE_TIMEOUT_S, not after minutes."""
    monkeypatch.setattr(parallel, "HANDSHAKE_TIMEOUT_S", 2.0)
    with NotAScheduler("silent") as server:
        t0 = time.monotonic()
        with pytest.raises(parallel.ClusterError, match="no Dask handshake within 2 s"):
            parallel.probe_scheduler(server.address)
        elapsed = time.monotonic() - t0
    assert 1.5 < elapsed < IN_PROCESS_BOUND_S


def test_a_dask_worker_is_not_taken_for_the_scheduler(monkeypatch):
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        worker = next(iter(cluster.scheduler.workers))
        with pytest.raises(parallel.ClusterError) as info:
            parallel.connect(worker)
        assert parallel.probe_scheduler(cluster.scheduler_address)["type"] == "Scheduler"
    assert str(info.value).startswith(f"{worker} answered but is not a Dask scheduler "
                                      "(it is a Dask worker, not the scheduler)")


def test_a_scheduler_without_workers_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 2.0)
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        t0 = time.monotonic()
        with pytest.raises(parallel.ClusterError) as info:
            list(parallel.run_pieces(abs, [(1,)], scheduler=address))
        elapsed = time.monotonic() - t0
        deadline = time.monotonic() + 10
        while cluster.scheduler.clients.keys() - {"fire-and-forget"} and \
                time.monotonic() < deadline:
            time.sleep(0.1)
        assert not cluster.scheduler.clients.keys() - {"fire-and-forget"}  # client closed
    assert str(info.value) == (f"the Dask scheduler at {address} has no worker after 2 s; "
                               f"start one with `dask worker {address}`")
    assert 1.5 < elapsed < IN_PROCESS_BOUND_S


def run_cli(*args: str) -> tuple[subprocess.CompletedProcess[str], float]:
    t0 = time.monotonic()
    done = subprocess.run([str(BIN / "lagesh"), *args], capture_output=True, text=True,
                          check=False, timeout=180, env={**os.environ, "PYTHONWARNINGS": "default"})
    return done, time.monotonic() - t0


@pytest.mark.slow
@pytest.mark.parametrize("mode, command", [
    ("silent", ["amplitude-map", "--x", "e=0:0.3:5", "--y", "V=1:200:5"]),
    ("http", ["amplitude-map", "--x", "e=0:0.3:5", "--y", "V=1:200:5"]),
    ("garbage", ["amplitude-map", "--x", "e=0:0.3:5", "--y", "V=1:200:5"]),
    ("http", ["study", "--x", "e=0:0.3:11", "--y", "V=1:200:11"]),
    ("garbage", ["bifurcation", "--sweep", "V=60:180:3"]),
])
def test_the_cli_names_a_server_that_is_not_a_scheduler_in_one_line(mode, command):
    """As a user meets it: a real process, Dask's real time limits, and nothing else on
    stderr — no 'Unable to allocate 3.07 EiB', no Client.__del__ traceback at exit."""
    with NotAScheduler(mode) as server:
        done, elapsed = run_cli(*command, "--scheduler", server.address)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1, done.stderr  # exactly one line, through exit
    assert done.stderr.startswith(f"lagesh {command[0]}: error: {server.address} answered "
                                  "but is not a Dask scheduler (")
    assert "start one with `dask scheduler`" in done.stderr
    assert done.stdout == ""
    assert elapsed < CLI_BOUND_S


# --- workers lost mid-run: a real `dask scheduler` and `dask worker` processes --------------

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start(*args: str, path: list[str] | None = None,
          env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    env = {**os.environ, **(env or {}),
           "PYTHONPATH": os.pathsep.join(sys.path if path is None else path)}
    return subprocess.Popen([str(BIN / "dask"), *args], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL if p is not procs[0] else signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=20)


@pytest.fixture
def scheduler():
    """A `dask scheduler` process on 127.0.0.1 (no workers; tests start their own): its
    address, a control client, and the processes to clean up (killed at the end)."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [start("scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--no-dashboard")]
    control = None
    try:
        control = distributed.Client(address, timeout=60, set_as_default=False)
        yield address, control, procs
    finally:
        if control is not None:
            control.close(timeout=10)
        stop(procs)


def add_worker(address: str, control, procs,
               path: list[str] | None = None) -> tuple[subprocess.Popen[bytes], str]:
    """Start one `dask worker` (no nanny: killed means gone); its process and address."""
    before = set(control.scheduler_info()["workers"])
    proc = start("worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                 "--no-nanny", path=path)
    procs.append(proc)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        new = set(control.scheduler_info()["workers"]) - before
        if new:
            return proc, new.pop()
        assert proc.poll() is None, "the worker did not start"
        time.sleep(0.2)
    raise AssertionError("the worker did not register with the scheduler")


def first_then_sleeps(n: int) -> list[tuple[float]]:
    """Pieces for ``time.sleep``: one instant, then n of 2 s (one worker thread: most wait)."""
    return [(0.0,)] + [(2.0,)] * n


@pytest.mark.slow
def test_a_run_whose_last_worker_dies_fails_naming_it_and_the_pieces_left(scheduler):
    address, control, procs = scheduler
    proc, worker = add_worker(address, control, procs)
    gen = parallel.run_pieces(time.sleep, first_then_sleeps(12), scheduler=address)
    got = [next(gen)]  # the run is under way on that worker
    os.killpg(proc.pid, signal.SIGKILL)
    killed = time.monotonic()
    with pytest.raises(parallel.ClusterError) as info:
        for item in gen:
            got.append(item)
    elapsed = time.monotonic() - killed
    message = str(info.value)
    assert message.startswith(f"the Dask cluster at {address} has no worker left "
                              f"({worker} gone); ")
    assert f"; {13 - len(got)} of 13 pieces were not done; start a worker with " \
           f"`dask worker {address}` (this version of LaGeSh installed" in message
    assert len(got) < 13 and "\n" not in message
    assert elapsed < IN_PROCESS_BOUND_S
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and control.who_has():
        time.sleep(0.2)
    assert not control.who_has()  # the failed run's tasks were cancelled


@pytest.mark.slow
def test_a_run_survives_one_lost_worker_but_not_the_last(scheduler):
    """Two workers: the first killed mid-run costs nothing (the other takes over); the
    second killed fails the run, naming both."""
    address, control, procs = scheduler
    first, first_name = add_worker(address, control, procs)
    second, second_name = add_worker(address, control, procs)
    gen = parallel.run_pieces(time.sleep, first_then_sleeps(20), scheduler=address)
    got = [next(gen)]
    os.killpg(first.pid, signal.SIGKILL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(got) < 4:  # still coming, from the second
        got.append(next(gen))
    assert len(got) == 4
    os.killpg(second.pid, signal.SIGKILL)
    killed = time.monotonic()
    with pytest.raises(parallel.ClusterError) as info:
        for item in gen:
            got.append(item)
    assert time.monotonic() - killed < IN_PROCESS_BOUND_S
    assert f"has no worker left ({', '.join(sorted([first_name, second_name]))} gone); " \
           f"{21 - len(got)} of 21 pieces were not done" in str(info.value)


@pytest.mark.slow
def test_a_run_whose_last_worker_falls_silent_fails_too(scheduler, monkeypatch):
    """A stopped worker (SIGSTOP: its connection stays open, its heartbeat stops) is
    lost as well, once it has been silent for WORKER_SILENT_S."""
    monkeypatch.setattr(parallel, "WORKER_SILENT_S", 3.0)
    address, control, procs = scheduler
    proc, worker = add_worker(address, control, procs)
    gen = parallel.run_pieces(time.sleep, first_then_sleeps(12), scheduler=address)
    next(gen)
    os.killpg(proc.pid, signal.SIGSTOP)
    try:
        stopped = time.monotonic()
        with pytest.raises(parallel.ClusterError) as info:
            list(gen)
        elapsed = time.monotonic() - stopped
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
    assert f"has no worker left ({worker} silent for 3 s); " in str(info.value)
    assert 3.0 < elapsed < IN_PROCESS_BOUND_S


@pytest.mark.slow
def test_the_cli_reports_a_dead_last_worker_in_one_line(scheduler):
    """`lagesh amplitude-map --scheduler`: the only worker killed while the map runs; the
    command exits 2 with one stderr line naming the worker, soon after."""
    address, control, procs = scheduler
    proc, worker = add_worker(address, control, procs)
    cli = subprocess.Popen([str(BIN / "lagesh"), "amplitude-map", "--x", "e=0:0.3:60",
                            "--y", "V=1:200:60", "--scheduler", address],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not any(control.processing().values()):
            assert cli.poll() is None, cli.communicate()
            time.sleep(0.1)
        assert any(control.processing().values()), "the map never reached the worker"
        os.killpg(proc.pid, signal.SIGKILL)
        killed = time.monotonic()
        out, err = cli.communicate(timeout=120)
        elapsed = time.monotonic() - killed
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait(timeout=20)
    assert cli.returncode == 2, err
    assert err.count("\n") == 1, err
    assert err.startswith(f"lagesh amplitude-map: error: the Dask cluster at {address} has "
                          f"no worker left ({worker} gone); ")
    assert "pieces were not done" in err and out == ""
    assert elapsed < CLI_BOUND_S


SCHEDULER_DIES = """
import os, signal, sys, time
from lagesh.analysis import parallel
address, scheduler_pid = sys.argv[1], int(sys.argv[2])
gen = parallel.run_pieces(time.sleep, [(0.0,)] + [(2.0,)] * 12, scheduler=address)
next(gen)
os.killpg(scheduler_pid, signal.SIGKILL)
killed = time.monotonic()
try:
    list(gen)
except parallel.ClusterError as exc:
    print(f"{time.monotonic() - killed:.1f}", exc)
"""


@pytest.mark.slow
def test_a_run_whose_scheduler_dies_fails_in_one_line_and_exits_quietly(scheduler):
    """The scheduler killed mid-run: one ClusterError soon after, and nothing on stderr at
    exit (Dask's client would log its cancelled reconnect as a traceback)."""
    address, control, procs = scheduler
    add_worker(address, control, procs)
    done = subprocess.run([sys.executable, "-c", SCHEDULER_DIES, address, str(procs[0].pid)],
                          capture_output=True, text=True, check=False, timeout=180)
    assert done.returncode == 0, done.stderr
    elapsed, message = done.stdout.rstrip("\n").split(" ", 1)
    assert message.startswith(f"lost the connection to the Dask scheduler at {address}; ")
    assert message.endswith(" of 13 pieces were not done; check the scheduler and run again")
    assert float(elapsed) < IN_PROCESS_BOUND_S
    assert done.stderr == ""


@pytest.mark.slow
@pytest.mark.parametrize("scheduler_has_it", [False, True])
def test_a_cluster_that_cannot_import_the_work_is_one_line(scheduler_has_it, tmp_path,
                                                          monkeypatch):
    """A module only this process (and perhaps the scheduler) can import stands for a
    scheduler or a worker without LaGeSh."""
    (tmp_path / "only_here_pieces.py").write_text("def twice(x):\n    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import only_here_pieces

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [start("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                   path=sys.path if scheduler_has_it else
                   [p for p in sys.path if p != str(tmp_path)])]
    control = None
    try:
        control = distributed.Client(address, timeout=60, set_as_default=False)
        add_worker(address, control, procs, path=[p for p in sys.path if p != str(tmp_path)])
        with pytest.raises(parallel.ClusterError) as info:
            list(parallel.run_pieces(only_here_pieces.twice, [(1,), (2,)], scheduler=address))
    finally:
        if control is not None:
            control.close(timeout=10)
        stop(procs)
    message = str(info.value)
    if scheduler_has_it:  # Dask drops a worker that cannot read what it is sent
        assert message.startswith(f"the Dask cluster at {address} has no worker left (")
        assert message.endswith("2 of 2 pieces were not done; start a worker with `dask "
                                f"worker {address}` (this version of LaGeSh installed: a "
                                "worker that cannot import the work drops out) and run again")
    else:
        assert message == (f"the Dask scheduler at {address} cannot read the work (its "
                           "Python environment differs from this one); install this version "
                           "of LaGeSh on the scheduler and every worker")


@pytest.mark.slow
def test_a_piece_that_kills_its_workers_is_one_line():
    """Dask gives up on a piece whose workers die running it (KilledWorker; here at the
    first death): one line, while another worker is still there."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [start("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                   env={"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"})]
    control = None
    try:
        control = distributed.Client(address, timeout=60, set_as_default=False)
        add_worker(address, control, procs)
        add_worker(address, control, procs)
        t0 = time.monotonic()
        with pytest.raises(parallel.ClusterError) as info:
            list(parallel.run_pieces(os._exit, [(3,)], scheduler=address))
        elapsed = time.monotonic() - t0
    finally:
        if control is not None:
            control.close(timeout=10)
        stop(procs)
    message = str(info.value)
    assert message.startswith("piece 1 of 1 was lost with the workers that died running it (")
    assert message.endswith("; 1 of 1 pieces were not done; see the workers' logs (out of "
                            "memory?) and run again")
    assert "\n" not in message and elapsed < IN_PROCESS_BOUND_S


def test_an_unretrieved_time_out_of_a_lost_cluster_is_not_printed_at_exit():
    """After a lost cluster, the client's own futures can be collected holding a time-out:
    asyncio would log "Future exception was never retrieved" under the one-line error.
    That record (and only that kind) is dropped; other asyncio errors still show."""
    import logging

    def record(msg, exc):
        return logging.LogRecord("asyncio", logging.ERROR, __file__, 1, msg, None,
                                 (type(exc), exc, None) if exc else None)

    quiet = parallel._QUIET
    assert not quiet.filter(record("Future exception was never retrieved\nfuture: <Future>",
                                   TimeoutError("Timeout")))
    assert not quiet.filter(record("Future exception was never retrieved", OSError("closed")))
    assert quiet.filter(record("Future exception was never retrieved", ValueError("a bug")))
    assert quiet.filter(record("Task was destroyed but it is pending!", None))
    lost = logging.LogRecord("distributed.client", logging.ERROR, __file__, 1,
                             "Failed to reconnect to scheduler after 10.00 seconds, closing "
                             "client", None, None)
    assert not quiet.filter(lost)
