"""Controller tabs: Envelope — the fixed gain (or a gain-scheduled LQR) over a whole plane."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import AxesImage
from PySide6.QtCore import Qt

from lagesh.analysis.control.designs import design_controller
from lagesh.analysis.control.envelope import REGION_LABELS, envelope_map, scheduled_map
from lagesh.analysis.control.settings import MAX_SCHEDULED_POINTS, ControllerSettings
from lagesh.analysis.sweep import GridAxis
from lagesh.gui.tabs import stable_region
from lagesh.models import get_model


@pytest.fixture(params=["1dof", "2dof"])
def ctrl(request, window):
    tab = window.tab(f"controller_{request.param}")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def set_grid(ui, ctrl, plane: str, nx: int, ny: int) -> None:  # type: ignore[no-untyped-def]
    env = ctrl.form.sub("envelope")
    ctrl.envelope_inputs.plane_field.set_value(plane)
    x = stable_region.PLANE_BY_KEY[plane].x
    ui.type_into(env[f"{x}_n"], str(nx))
    ui.type_into(env["V_n"], str(ny))


def test_the_planes_are_the_stable_region_tab_s(ctrl):
    field = ctrl.envelope_inputs.plane_field
    assert field.keys() == [p.key for p in stable_region.PLANES]
    env = ctrl.form.sub("envelope")
    for name, (lo, hi, _) in stable_region.DEFAULT_RANGES.items():
        assert (env.value(f"{name}_min"), env.value(f"{name}_max")) == (lo, hi)


@pytest.mark.parametrize(("kind", "plane"), [("lqr", "V-e"), ("pid", "V-Fz"), ("place", "V-Fz")])
def test_fixed_gain_envelope_equals_the_core_s(qtbot, ctrl, kind, plane, ui):
    ctrl.type_field.set_value(kind)
    ui.type_into(ctrl.form["V"], "120")
    ui.type_into(ctrl.form["e"], "0.1325")
    set_grid(ui, ctrl, plane, 21, 17)
    result = ui.press(ctrl, ctrl.envelope_button)

    params = ctrl.point.parameters(ctrl.plant)
    x_name = stable_region.PLANE_BY_KEY[plane].x
    lo, hi, _ = stable_region.DEFAULT_RANGES[x_name]
    x, y = GridAxis(x_name, lo, hi, 21), GridAxis("V", 1.0, 200.0, 17)
    settings = ctrl.editors[kind].controller_settings()
    expected = envelope_map(get_model(ctrl.model), params, x, y, settings, "routh")
    assert result.region_percent() == expected.region_percent()
    assert result.stable_percent == expected.stable_percent
    assert result.open_loop_stable_percent == expected.open_loop_stable_percent
    np.testing.assert_array_equal(result.regions, expected.regions)
    np.testing.assert_allclose(result.design.gain,
                               design_controller(get_model(ctrl.model), params, settings).gain, rtol=1e-12)
    assert result.base == {x_name: getattr(params, x_name), "V": 120.0}

    (ax,) = ctrl.plot.figure.axes
    (image,) = [c for c in ax.images if isinstance(c, AxesImage)]
    np.testing.assert_array_equal(np.asarray(image.get_array()), expected.regions)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    shares = expected.region_percent()
    for code, label in REGION_LABELS.items():
        assert f"{label}: {shares[code]:.1f} %" in legend
    assert any(t.startswith("design point") for t in legend)
    assert f"closed loop stable {expected.stable_percent:.2f} %" in ax.get_title()
    assert ax.get_ylabel() == "aircraft (rolling) speed V (m/s)"
    text = ctrl.summary.text()
    assert f"<b>{expected.stable_percent:.2f} %</b>" in text
    assert f"open loop {expected.open_loop_stable_percent:.2f} %" in text
    for code, label in REGION_LABELS.items():
        assert f"{label} {shares[code]:.1f} %" in text


def test_gain_scheduled_lqr_envelope_equals_the_core_s(qtbot, ctrl, ui):
    ctrl.type_field.set_value("pid")  # scheduling is always LQR, with the LQR inputs
    ui.type_into(ctrl.form.sub("lqr")["R"], "0.05")
    ctrl.envelope_inputs.gain_field.set_value("scheduled-lqr")
    set_grid(ui, ctrl, "V-Fz", 6, 5)
    assert f"at most {MAX_SCHEDULED_POINTS:,}" in ctrl.envelope_inputs.points_label.text()
    result = ui.press(ctrl, ctrl.envelope_button)
    expected = scheduled_map(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant),
                             GridAxis("Fz", 0.0, 50000.0, 6), GridAxis("V", 1.0, 200.0, 5),
                             q=ctrl.editors["lqr"].controller_settings().q, r=0.05)
    assert result.kind == "scheduled-lqr" and result.design is None
    assert result.region_percent() == expected.region_percent()
    np.testing.assert_array_equal(result.regions, expected.regions)
    assert "gain-scheduled LQR" in ctrl.plot.figure.axes[0].get_title()
    assert "re-designed at every grid point" in ctrl.summary.text()


def test_a_scheduled_grid_above_the_cap_is_refused_with_the_reason(qtbot, ctrl, ui):
    ctrl.envelope_inputs.gain_field.set_value("scheduled-lqr")
    set_grid(ui, ctrl, "V-e", 201, 201)  # 40 401 points
    qtbot.mouseClick(ctrl.envelope_button, Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and not ctrl.plot.has_plot
    env = ctrl.form.sub("envelope")
    assert env["e_n"].property("invalid") is True and env["V_n"].property("invalid") is True
    assert f"allowed: at most {MAX_SCHEDULED_POINTS:,} points" in ctrl.message.text()
    assert "Riccati" in ctrl.message.text()
    # the fixed gain has no such cap
    ctrl.envelope_inputs.gain_field.set_value("fixed")
    ui.type_into(env["V_n"], "200")
    ui.press(ctrl, ctrl.envelope_button)


@pytest.mark.parametrize(("key", "text", "allowed"), [
    ("V_min", "0", "allowed: a value > 0"),
    ("e_n", "1", "allowed: a whole number ≥ 2"),
    ("e_max", "-0.2", "must have finite MIN < MAX"),
])
def test_bad_envelope_ranges_are_marked_and_nothing_runs(qtbot, ctrl, key, text, allowed, ui):
    field = ctrl.form.sub("envelope")[key]
    ui.type_into(field, text)
    qtbot.mouseClick(ctrl.envelope_button, Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and not ctrl.plot.has_plot
    assert field.property("invalid") is True
    assert allowed in ctrl.message.text()


def test_the_envelope_runs_off_the_gui_thread_with_progress_and_cancel(qtbot, ctrl, window, ui):
    ctrl.envelope_inputs.gain_field.set_value("scheduled-lqr")
    set_grid(ui, ctrl, "V-e", 200, 200)  # minutes of Riccati solutions: must be cancelled
    with qtbot.waitSignal(ctrl.runner.progressed, timeout=30_000,
                          check_params_cb=lambda f: 0 < f < 1):
        ctrl.envelope_button.click()
    assert ctrl.runner.busy and ctrl.progress.cancel_button.isEnabled()
    assert "40,000 points" in ctrl.progress.label.text()
    with qtbot.waitSignal(ctrl.runner.cancelled, timeout=5_000):
        qtbot.mouseClick(ctrl.progress.cancel_button, Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and not ctrl.plot.has_plot and ctrl.envelope is None
    assert "cancelled" in window.statusBar().currentMessage()


def test_envelope_data_export(qtbot, ctrl, tmp_path, ui):
    set_grid(ui, ctrl, "V-e", 5, 4)
    result = ui.press(ctrl, ctrl.envelope_button)
    ui.export(ctrl.plot, tmp_path / "envelope.csv")
    lines = (tmp_path / "envelope.csv").read_text().splitlines()
    assert lines[0] == "e,V,open_loop_stable,closed_loop_stable,region"
    assert len(lines) == 1 + 20
    regions = np.array([int(r.split(",")[-1]) for r in lines[1:]])
    np.testing.assert_array_equal(regions, result.regions.ravel())


def test_a_design_the_core_refuses_stops_the_envelope(qtbot, ctrl, ui):
    ctrl.type_field.set_value("place")
    ui.type_into(ctrl.form.sub("place")["poles"],
                 {"1dof": "-1e6, -2e6, -3e6", "2dof": "-1e5, -2e5, -3e5, -4e5, -5e5"}[ctrl.model])
    with qtbot.waitSignal(ctrl.runner.failed, timeout=30_000):
        ctrl.envelope_button.click()
    assert ctrl.form.sub("place")["poles"].property("invalid") is True
    assert not ctrl.plot.has_plot
    # A fixed design inside the map is one ControllerSettings: the core's own check agrees.
    with pytest.raises(Exception, match="cannot be placed"):
        design_controller(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant),
                          ControllerSettings("place", poles=ctrl.editors["place"].requested_poles()))
