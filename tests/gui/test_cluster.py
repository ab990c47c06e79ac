"""File ▸ Cluster…: long runs of the window on a real Dask cluster, and back to local."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QInputDialog

distributed = pytest.importorskip("distributed")

from lagesh.analysis import parallel  # (after the skip: Dask is an extra)
from lagesh.gui.main_window import SCHEDULER_KEY


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


def small_sweep(bif) -> None:
    bif.point.set_values({"e": 0.1325})
    for field, value in ((bif.sweep.min, 60.0), (bif.sweep.max, 180.0), (bif.sweep.n, 4)):
        field.set_value(value)
    bif.t_max_field.set_value(5.0)


def test_a_bifurcation_sweep_runs_on_the_cluster_as_locally(qtbot, window, ui, cluster,
                                                           monkeypatch):
    address = cluster.scheduler_address
    monkeypatch.setattr(QInputDialog, "getText", lambda *a, **k: (address, True))
    window.cluster_action.trigger()
    assert window.session.scheduler == address
    assert window.cluster_label.text() == f"Runs: Dask cluster {address}"
    assert QSettings().value(SCHEDULER_KEY) == address  # remembered for the next start
    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    small_sweep(bif)
    remote = ui.press(bif, bif.run_button)
    assert window.set_scheduler("")  # local processes again
    assert window.cluster_label.text() == "Runs: local processes"
    local = ui.press(bif, bif.run_button)
    np.testing.assert_array_equal(remote.amplitude, local.amplitude)
    assert [p.status for p in remote.points] == [p.status for p in local.points]


def test_a_bad_address_changes_nothing_and_an_unreachable_one_is_one_message(
        qtbot, window, ui, monkeypatch):
    assert not window.set_scheduler("localhost:8786")  # no protocol
    assert window.session.scheduler is None
    assert "allowed: a Dask scheduler address tcp://HOST:PORT" in window.statusBar().currentMessage()
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert window.set_scheduler(f"tcp://127.0.0.1:{port}")
    study = window.tab("study")
    window.tab_widget.setCurrentWidget(study)
    with qtbot.waitSignal(study.runner.failed, timeout=60_000):
        study.run_button.click()
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in study.message.text()
    assert "\n" not in study.message.text()
    window.set_scheduler("")
