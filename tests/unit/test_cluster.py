"""Runs on a real Dask distributed cluster: the same results as local processes, cancel
reaches the cluster, a worker killed mid-run loses nothing, no Dask needed without one."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from lagesh.analysis import parallel  # (after the skip: Dask is an extra)
from lagesh.analysis.dynamics.amplitude_map import amplitude_map, iter_amplitude_map
from lagesh.analysis.dynamics.limit_cycle import bifurcation
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.stability.study import StudyAxis, parameter_study
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import get_model

BIN = Path(sys.executable).parent
#: A short sweep through the 1dof gear's shimmy band (cycles and decays both).
SWEEP = GridAxis("V", 60.0, 180.0, 6)
RULE = SettleRule(t_max=8.0)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


def shimmy_params():
    return get_model("1dof").defaults(e=0.1325, Fz=10000.0)


def same_bifurcation(a, b) -> None:
    assert [p.status for p in a.points] == [p.status for p in b.points]
    np.testing.assert_array_equal(a.amplitude, b.amplitude)  # bit for bit: pure pieces
    np.testing.assert_array_equal(a.frequency_hz, b.frequency_hz)


def test_a_bifurcation_sweep_on_the_cluster_equals_the_local_one(cluster):
    local = bifurcation(get_model("1dof"), shimmy_params(), SWEEP, RULE, workers=1)
    remote = bifurcation(get_model("1dof"), shimmy_params(), SWEEP, RULE,
                         scheduler=cluster.scheduler_address)
    assert {"limit cycle", "decayed"} <= {p.status for p in local.points}
    same_bifurcation(local, remote)


def test_an_amplitude_map_on_the_cluster_equals_the_local_one(cluster):
    args = (get_model("1dof"), shimmy_params(), GridAxis("e", 0.05, 0.25, 8), GridAxis("V", 60, 180, 8),
            RULE)
    local = amplitude_map(*args, workers=1)
    remote = amplitude_map(*args, scheduler=cluster.scheduler_address, chunks=4)
    assert local.counts()["limit cycle"] > 0 and local.counts()["decayed"] > 0
    np.testing.assert_array_equal(local.code, remote.code)
    np.testing.assert_array_equal(local.amplitude, remote.amplitude)


def test_a_study_on_the_cluster_equals_the_local_one(cluster):
    args = (get_model("2dof"), get_model("2dof").defaults(), GridAxis("e", -0.1, 0.4, 61),
            GridAxis("V", 1, 200, 50), StudyAxis("k_psi", (100000.0, 50000.0)),
            StudyAxis("Fz", (5000.0, 20000.0)))
    local = parameter_study(*args)
    remote = parameter_study(*args, scheduler=cluster.scheduler_address)
    np.testing.assert_array_equal(local.stable_percent, remote.stable_percent)
    for lrow, rrow in zip(local.maps, remote.maps):
        for lm, rm in zip(lrow, rrow):
            np.testing.assert_array_equal(lm.stable, rm.stable)


def test_a_cancel_reaches_the_cluster(cluster):
    gen = parallel.run_pieces(time.sleep, [(0.0,)] + [(3.0,)] * 6,
                              scheduler=cluster.scheduler_address)
    next(gen)  # the first (instant) piece is back; the others are queued or running
    t0 = time.perf_counter()
    gen.close()
    assert time.perf_counter() - t0 < 2.0
    scheduler = cluster.scheduler
    deadline = time.time() + 10
    while time.time() < deadline and scheduler.tasks:
        time.sleep(0.1)
    assert not scheduler.tasks  # nothing of the cancelled run is left on the cluster


def test_an_unreachable_scheduler_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(LageshInputError, match=rf"cannot reach the Dask scheduler at "
                                                rf"tcp://127.0.0.1:{port}"):
        list(parallel.run_pieces(abs, [(1,)], scheduler=f"tcp://127.0.0.1:{port}"))
    with pytest.raises(LageshInputError, match="allowed: a Dask scheduler address"):
        list(parallel.run_pieces(abs, [(1,)], scheduler="localhost"))


def test_without_dask_installed_local_runs_need_none_and_a_cluster_asks_for_it():
    code = (
        "import sys; sys.modules['distributed'] = None\n"
        "from lagesh.analysis import parallel\n"
        "print(dict(parallel.run_pieces(abs, [(-1,), (-2,)], workers=1)))\n"
        "try:\n"
        "    list(parallel.run_pieces(abs, [(1,)], scheduler='tcp://127.0.0.1:8786'))\n"
        "except Exception as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    assert "{0: 1, 1: 2}" in out
    assert 'LageshInputError running on a cluster needs Dask distributed: pip install ' \
           '"lagesh[cluster]"' in out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_separate_scheduler_and_workers_survive_a_killed_worker(tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1: an amplitude map through
    them equals the local one; one worker is killed while a sweep runs; the sweep still
    completes, equal to the local one."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
                 "--no-dashboard", "--no-nanny"], env=env, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, start_new_session=True))
        client = parallel.connect(address)
        client.wait_for_workers(2, timeout=60)
        client.close()
        grid = (get_model("1dof"), shimmy_params(), GridAxis("e", 0.05, 0.25, 8),
                GridAxis("V", 60, 180, 8), RULE)
        remote_map = amplitude_map(*grid, scheduler=address, chunks=4)
        local_map = amplitude_map(*grid, workers=2)
        np.testing.assert_array_equal(local_map.code, remote_map.code)
        np.testing.assert_array_equal(local_map.amplitude, remote_map.amplitude)
        procs.append(subprocess.Popen(  # a third worker, to be killed during the map below
            [str(BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
             "--no-dashboard", "--no-nanny"], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True))
        client = parallel.connect(address)
        client.wait_for_workers(3, timeout=60)
        client.close()
        gen = iter_amplitude_map(*grid, scheduler=address, chunks=8)
        steps = 0
        try:
            while True:
                next(gen)
                steps += 1
                if steps == 2:  # mid-run: kill one worker outright
                    os.killpg(procs[-1].pid, signal.SIGKILL)
        except StopIteration as stop:
            killed_map = stop.value
        assert procs[-1].wait(timeout=10) == -signal.SIGKILL
        np.testing.assert_array_equal(local_map.code, killed_map.code)
        np.testing.assert_array_equal(local_map.amplitude, killed_map.amplitude)
        sweep = GridAxis("V", 60.0, 180.0, 10)
        pieces_done = []
        from lagesh.analysis.dynamics.limit_cycle import iter_bifurcation
        gen = iter_bifurcation(get_model("1dof"), shimmy_params(), sweep, RULE, scheduler=address)
        try:
            while True:
                frac = next(gen)
                pieces_done.append(frac)
                if len(pieces_done) == 2:  # mid-run: kill one worker outright
                    os.killpg(procs[1].pid, signal.SIGKILL)
        except StopIteration as stop:
            remote = stop.value
        assert procs[1].wait(timeout=10) == -signal.SIGKILL
        assert pieces_done[-1] == 1.0 and len(remote.points) == sweep.n
        local = bifurcation(get_model("1dof"), shimmy_params(), sweep, RULE, workers=2)
        same_bifurcation(local, remote)
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.mark.parametrize("command", [
    ["bifurcation", "--sweep", "V=60:180:3"],
    ["study", "--x", "e=0:0.3:11", "--y", "V=1:200:11"],
    ["amplitude-map", "--x", "e=0:0.3:5", "--y", "V=1:200:5"],
])
def test_the_cli_refuses_a_bad_or_unreachable_scheduler_in_one_line(command, capsys,
                                                                   monkeypatch):
    from lagesh.cli.main import main

    assert main([*command, "--scheduler", "localhost:8786"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "allowed: a Dask scheduler address tcp://HOST:PORT" in err
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    port = free_port()
    assert main([*command, "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in err


@pytest.mark.parametrize("address", ["tcp://[::1:1", "tcp://a..b:1"])
def test_an_address_dask_rejects_is_one_line_too(address, capsys, monkeypatch):
    from lagesh.cli.main import main

    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    assert main(["study", "--x", "e=0:0.3:11", "--y", "V=1:200:11", "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot reach the Dask scheduler at {address}" in err


def test_tls_is_refused_as_not_set_up():
    with pytest.raises(LageshInputError, match="allowed: a Dask scheduler address tcp://"):
        parallel.check_scheduler("tls://127.0.0.1:8786")


def test_wilson_interval_is_exactly_0_and_1_at_the_ends():
    from lagesh.analysis.uncertainty.robust import wilson_interval

    assert wilson_interval(0, 64)[0] == 0.0 and wilson_interval(64, 64)[1] == 1.0
