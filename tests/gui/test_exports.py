"""Exports run off the GUI thread with progress and Cancel, like computations."""

from __future__ import annotations

import time

import pytest
from PySide6.QtCore import QTimer

from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearParameters, get_model

BIG = (GridAxis("e", -0.1, 0.4, 2000), GridAxis("V", 1.0, 200.0, 1500))  # 3 million points


@pytest.fixture
def region(qtbot, window):
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    tab.show_map(stability_map(get_model("1dof"), GearParameters(Fz=10000.0), *BIG))
    qtbot.wait(300)  # the window's first layout and the map's own drawing happen now,
    tab.plot.canvas.draw()  # not during the measured export
    return tab


def test_a_large_csv_export_keeps_the_window_responsive(qtbot, region, tmp_path):
    ticks: list[float] = []
    timer = QTimer()
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start(20)
    path = tmp_path / "map.csv"
    start = time.perf_counter()
    with qtbot.waitSignal(region.plot.exported, timeout=120_000):
        region.plot.export_data(path)
        assert region.plot._progress_action.isVisible()
        assert region.plot.export_progress.cancel_button.isEnabled()
    took = time.perf_counter() - start
    timer.stop()
    assert took > 0.3, "too quick to tell anything about responsiveness"
    gaps = [b - a for a, b in zip([start, *ticks], ticks)]
    # Relative: a busy machine slows the export as much as the timer (no stall of more
    # than a third of the export; on the GUI thread it would be all of it).
    assert max(gaps) < max(0.25, took / 3), \
        f"the event loop stalled {max(gaps):.2f} s during a {took:.1f} s export"
    with path.open() as fh:
        assert fh.readline() == "e,V,stable,unstable_roots\n"
        assert sum(1 for _ in fh) == 2000 * 1500
    assert not region.plot._progress_action.isVisible()


def test_cancelling_an_export_leaves_no_file(qtbot, region, tmp_path):
    path = tmp_path / "map.csv"
    with qtbot.waitSignal(region.plot.runner.progressed, timeout=60_000):
        region.plot.export_data(path)
    with qtbot.waitSignal(region.plot.runner.cancelled, timeout=5000):
        region.plot.export_progress.cancel_button.click()
    qtbot.waitUntil(lambda: region.plot.runner.thread_count == 0, timeout=60_000)
    assert not path.exists()
    assert not list(tmp_path.iterdir())  # nor its temporary file
