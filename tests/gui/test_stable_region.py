"""Stable Region tab: maps on the defaults, clicking a point, validation, cancel, superseding."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.image import AxesImage
from PySide6.QtCore import Qt, QTimer

from lagesh.analysis.stability import maps
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.stability.verdict import point_stability
from lagesh.analysis.sweep import GridAxis
from lagesh.app import maps as app_maps
from lagesh.gui.fields import round_significant
from lagesh.gui.worker import active_workers
from lagesh.models import GearParameters, get_model

REFERENCE_SHARE = 87.09  # DESIGN.md §3: 1-DOF, e–V plane, Fz = 10000 N, k_psi = 100000


@pytest.fixture
def region(window):
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def set_fz(ui, window, value: str) -> None:
    ui.type_into(window.tab("parameters").fields["Fz"], value)


def test_defaults_are_the_thesis_ranges_and_cli_resolution(region):
    f = region.form
    assert region.plane_field.value() == "V-e"
    assert (f.value("e_min"), f.value("e_max"), f.value("e_n")) == (-0.1, 0.4, 501)
    assert (f.value("V_min"), f.value("V_max"), f.value("V_n")) == (1.0, 200.0, 400)
    assert (f.value("Fz_min"), f.value("Fz_max")) == (0.0, 50000.0)
    assert "501 × 400 = 200,400 points" in region.points_label.text()


@pytest.mark.parametrize("button", ["eigen_button", "routh_button"])
def test_reference_map_at_fz_10000(qtbot, window, region, button, ui):
    set_fz(ui, window, "10000")
    result = ui.press(region, getattr(region, button))
    assert result.stable_percent == pytest.approx(REFERENCE_SHARE, abs=0.2)
    assert result.method == ("eigen" if button == "eigen_button" else "routh")
    assert result.fixed["Fz"] == 10000.0 and result.fixed["k_psi"] == 100000.0
    # What was drawn: one map axes with labelled axes, legend, share and fixed values.
    (ax,) = region.plot.figure.axes
    assert ax.get_xlabel() == "caster length (trail) e (m)"
    assert ax.get_ylabel() == "aircraft (rolling) speed V (m/s)"
    images = [c for c in ax.images if isinstance(c, AxesImage)]
    assert len(images) == 1  # a uniform grid is one image, its pixels the grid's points
    assert images[0].get_array().shape == (400, 501)
    x0, x1, y0, y1 = images[0].get_extent()
    assert (x0 + x1) / 2 == pytest.approx(0.15) and (y0 + y1) / 2 == pytest.approx(100.5)
    legend = ax.get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    # The two regions, then the exact boundary drawn over them (issue 4).
    assert labels[:2] == ["stable", "unstable (shimmy)"]
    assert len(labels) == 3 and labels[2].startswith("Hopf boundary (exact)")
    colours = [to_rgba(h.get_facecolor()) for h in legend.legend_handles[:2]]
    assert colours[0] != colours[1]
    assert f"stable {result.stable_percent:.2f} %" in ax.get_title()
    assert "Fz = 10000 N" in ax.get_title()
    assert f"{result.stable_percent:.2f} %" in region.summary.text()
    assert region.plot.has_plot


def test_both_methods_agree_off_the_boundary(qtbot, window, region, ui):
    set_fz(ui, window, "10000")
    eig = ui.press(region, region.eigen_button)
    rh = ui.press(region, region.routh_button)
    differ = np.count_nonzero(eig.stable != rh.stable)
    assert differ <= 0.001 * eig.n_points


def test_v_fz_plane_matches_the_core(qtbot, region, ui):
    region.plane_field.set_value("V-Fz")
    assert region.form["Fz_min"].isVisible() and not region.form["e_min"].isVisible()
    result = ui.press(region, region.routh_button)
    expected = stability_map(get_model("1dof"), GearParameters(), GridAxis("Fz", 0, 50000, 501),
                             GridAxis("V", 1, 200, 400), "routh")
    np.testing.assert_array_equal(result.stable, expected.stable)
    assert 0 < result.stable_percent < 100
    ax = region.plot.figure.axes[0]
    assert ax.get_xlabel() == "vertical (normal) tyre force Fz (N)"
    assert "e = 0.05 m" in ax.get_title()


def test_2dof_map_follows_the_model_selector(qtbot, region, ui):
    region.model_field.set_value("2dof")
    result = ui.press(region, region.routh_button)
    assert result.model.name == "2dof"
    assert "2-DOF" in region.plot.figure.axes[0].get_title()
    assert "lg = 2.5 m" in region.plot.figure.axes[0].get_title()


def test_clicking_the_map_reports_the_point_and_sends_it(qtbot, window, region, ui):
    ui.press(region, region.eigen_button)
    # DESIGN.md §3: e = 0.1325 m is unstable at V = 120 m/s and stable at 85 m/s.
    ui.click_data_point(region, 0.1325, 85.0)
    picked = region.picked
    assert picked is not None and picked.stability.stable
    assert picked.values["e"] == pytest.approx(0.1325, abs=0.001)
    assert picked.values["V"] == pytest.approx(85.0, abs=0.5)
    assert "stable" in region.point_label.text() and "unstable" not in region.point_label.text()
    ui.click_data_point(region, 0.1325, 120.0)
    assert not region.picked.stability.stable
    assert "unstable" in region.point_label.text()
    assert not region.picked.grid_stable  # the map agrees at that cell
    markers = [ln for ln in region.plot.figure.axes[0].lines if ln.get_label() == "_keep picked point"]
    assert len(markers) == 1  # the old marker was replaced

    qtbot.mouseClick(region.to_stability_button, Qt.MouseButton.LeftButton)
    stability = window.tab("stability")
    assert window.tab_widget.currentWidget() is stability
    # A grid point arrives at six significant digits (not 99.75187969924812).
    assert stability.form.value("e") == round_significant(region.picked.values["e"], 6)
    assert stability.form.value("V") == round_significant(region.picked.values["V"], 6)
    run = ui.press(stability, stability.run_button)
    assert not run.stability.stable
    sent = {k: round_significant(v, 6) for k, v in region.picked.values.items()}
    expected = point_stability(get_model("1dof"), GearParameters.from_mapping({**region.result.fixed, **sent}))
    assert run.stability.max_real == pytest.approx(expected.max_real, rel=1e-9)


def test_point_goes_to_the_controller_tab_of_the_map_model(qtbot, window, region, ui):
    region.model_field.set_value("2dof")
    ui.press(region, region.routh_button)
    ui.click_data_point(region, 0.2, 150.0)
    qtbot.mouseClick(region.to_controller_button, Qt.MouseButton.LeftButton)
    tab = window.tab("controller_2dof")
    assert window.tab_widget.currentWidget() is tab
    assert tab.form.value("e") == round_significant(region.picked.values["e"], 6)


@pytest.mark.parametrize(
    ("key", "text", "allowed"),
    [
        ("e_min", "abc", "is not a number"),
        ("e_max", "1,5", "is not a number"),
        ("V_min", "0", "allowed: a value > 0"),
        ("e_n", "1", "allowed: a whole number ≥ 2"),
        ("V_n", "2.5", "is not a whole number"),
    ],
)
def test_bad_range_fields_are_marked_and_nothing_runs(qtbot, region, key, text, allowed, ui):
    field = region.form[key]
    ui.type_into(field, text)
    assert field.property("invalid") is True
    assert allowed in field.error()
    assert allowed in region.message.text()
    assert allowed in field.toolTip()
    qtbot.mouseClick(region.eigen_button, Qt.MouseButton.LeftButton)
    assert not region.runner.busy and region.result is None
    assert not region.plot.has_plot
    # Fixing it clears the mark and the message.
    ui.type_into(field, str(region.form._defaults[key]))
    assert field.property("invalid") is False and region.message.text() == ""


def test_min_not_below_max_marks_both_ends(qtbot, region, ui):
    ui.type_into(region.form["e_min"], "0.5")
    qtbot.mouseClick(region.routh_button, Qt.MouseButton.LeftButton)
    assert not region.runner.busy and region.result is None
    for key in ("e_min", "e_max"):
        assert region.form[key].property("invalid") is True
    assert "MIN < MAX" in region.message.text()
    ui.type_into(region.form["e_min"], "-0.1")
    assert region.form["e_max"].property("invalid") is False


def test_too_large_grid_is_refused_with_the_limit(qtbot, region, ui):
    ui.type_into(region.form["e_n"], "10000")
    ui.type_into(region.form["V_n"], "10000")
    qtbot.mouseClick(region.routh_button, Qt.MouseButton.LeftButton)
    assert not region.runner.busy
    assert f"{maps.MAX_MAP_POINTS:,}" in region.message.text()
    assert region.form["e_n"].property("invalid") is True


def test_invalid_parameter_blocks_the_map(qtbot, window, region, ui):
    ui.type_into(window.tab("parameters").fields["k_psi"], "stiff")
    qtbot.mouseClick(region.eigen_button, Qt.MouseButton.LeftButton)
    assert not region.runner.busy and region.result is None
    assert "k_psi" in region.message.text() and "Parameters tab" in region.message.text()


def test_exports_figure_and_data(qtbot, region, tmp_path, dialogs, ui):
    ui.press(region, region.routh_button)
    for suffix, magic in (("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")):
        path = tmp_path / f"map.{suffix}"
        ui.export(region.plot, path, "figure")
        assert path.read_bytes().startswith(magic)
    dialogs.save_path = str(tmp_path / "points")  # no suffix: ".csv" is added
    with qtbot.waitSignal(region.plot.exported, timeout=60_000):
        region.plot.export_data_action.trigger()
    lines = (tmp_path / "points.csv").read_text().splitlines()
    assert lines[0] == "e,V,stable,unstable_roots"
    assert len(lines) == 1 + 501 * 400


def test_export_to_bad_format_is_reported(qtbot, region, tmp_path, dialogs, ui):
    ui.press(region, region.routh_button)
    dialogs.save_path = str(tmp_path / "map.bmp")
    with qtbot.waitSignal(region.plot.exportFailed, timeout=30_000):
        region.plot.export_figure_action.trigger()
    assert "unknown figure format" in region.message.text()


# -- running work: cancel, supersede, responsiveness ------------------------------


class Gate:
    """Wraps the core's map generator: records its yields and can hold it after the first."""

    def __init__(self, hold_method: str | None = None) -> None:
        self.release = threading.Event()
        self.hold_method = hold_method
        self.yields: list[float] = []
        self.completed: list[str] = []

    def run(self, model, params, x, y, method):  # type: ignore[no-untyped-def]
        gen = maps.iter_stability_map(model, params, x, y, method)
        first = True
        while True:
            try:
                value = next(gen)
            except StopIteration as stop:
                self.completed.append(method)
                return stop.value
            self.yields.append(value)
            yield value
            if first and method == self.hold_method:
                first = False
                assert self.release.wait(30), "the test never released the worker"


def test_cancel_stops_a_running_map_between_chunks(qtbot, monkeypatch, region, ui):
    gate = Gate(hold_method="eigen")
    monkeypatch.setattr(app_maps, "iter_stability_map", gate.run)
    ui.type_into(region.form["e_n"], "1000")
    ui.type_into(region.form["V_n"], "1000")  # eigen: 8 chunks
    with qtbot.waitSignal(region.runner.progressed, timeout=30_000):
        qtbot.mouseClick(region.eigen_button, Qt.MouseButton.LeftButton)
    assert region.runner.busy and region.progress.cancel_button.isEnabled()
    assert 0 < region.progress.bar.value() < 1000
    with qtbot.waitSignal(region.runner.cancelled, timeout=5000):
        qtbot.mouseClick(region.progress.cancel_button, Qt.MouseButton.LeftButton)
    assert not region.runner.busy  # idle at once for the user
    assert region.progress.label.text() == "Ready"
    gate.release.set()
    qtbot.waitUntil(lambda: active_workers() == 0, timeout=30_000)
    qtbot.wait(50)  # let any stray queued signal arrive (there must be none)
    assert gate.completed == []  # the generator was abandoned, not run to the end
    # Held after its first chunk until the cancel was clicked, it ran at most one more of 8.
    assert len(gate.yields) <= 2
    assert region.result is None and not region.plot.has_plot


def test_a_new_request_supersedes_the_running_one(qtbot, monkeypatch, region, ui):
    gate = Gate(hold_method="eigen")
    monkeypatch.setattr(app_maps, "iter_stability_map", gate.run)
    ui.type_into(region.form["e_n"], "1000")
    ui.type_into(region.form["V_n"], "1000")
    with qtbot.waitSignal(region.runner.progressed, timeout=30_000):
        qtbot.mouseClick(region.eigen_button, Qt.MouseButton.LeftButton)
    # The user changes the resolution and asks for a Routh–Hurwitz map instead.
    ui.type_into(region.form["e_n"], "101")
    ui.type_into(region.form["V_n"], "80")
    shown = []
    region.resultShown.connect(shown.append)
    result = ui.press(region, region.routh_button)
    assert result.method == "routh" and result.n_points == 101 * 80
    gate.release.set()
    qtbot.waitUntil(lambda: active_workers() == 0, timeout=30_000)
    qtbot.wait(50)
    assert shown == [result]  # the old map never reached the screen
    assert region.result is result
    assert gate.completed == ["routh"]
    assert region.plot.figure.axes[0].images[0].get_array().shape == (80, 101)


def test_window_stays_responsive_during_a_million_point_map(qtbot, window, region, ui):
    # The eigenvalue method on the 2-DOF model is the slowest map there is (seconds).
    region.model_field.set_value("2dof")
    ui.type_into(region.form["e_n"], "1000")
    ui.type_into(region.form["V_n"], "1000")
    ticks: list[float] = []
    timer = QTimer()
    timer.setInterval(10)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    done: list[float] = []  # when the last chunk's progress arrived (before any drawing)
    region.runner.progressed.connect(lambda f: done.append(time.perf_counter()) if f >= 1 else None)
    timer.start()
    start = time.perf_counter()
    with qtbot.waitSignal(region.resultShown, timeout=120_000):
        qtbot.mouseClick(region.eigen_button, Qt.MouseButton.LeftButton)
    timer.stop()
    during = [t for t in ticks if t <= done[0]]
    computing = done[0] - start
    assert computing > 0.5, "the map was too quick to tell anything about responsiveness"
    gaps = np.diff([start, *during])
    # On the GUI thread the loop would stall for the whole computation. The bound is
    # relative, so that a machine busy with other work (which slows the map as much as
    # the timer) does not fail it: no stall of more than a third of the computation.
    assert gaps.max() < max(0.25, computing / 3), \
        f"event loop stalled {gaps.max():.3f} s during a {computing:.1f} s map"
    assert len(during) >= 6
    assert region.result.n_points == 1_000_000


def test_escape_cancels_the_running_map(qtbot, monkeypatch, region, ui):
    gate = Gate(hold_method="eigen")
    monkeypatch.setattr(app_maps, "iter_stability_map", gate.run)
    ui.type_into(region.form["e_n"], "1000")
    ui.type_into(region.form["V_n"], "1000")
    with qtbot.waitSignal(region.runner.progressed, timeout=30_000):
        ui.click(region.eigen_button)
    with qtbot.waitSignal(region.runner.cancelled, timeout=5000):
        qtbot.keyClick(region.eigen_button, Qt.Key.Key_Escape)
    gate.release.set()
    qtbot.waitUntil(lambda: active_workers() == 0, timeout=30_000)
    assert gate.completed == [] and region.result is None
