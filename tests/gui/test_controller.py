"""Controller tabs: Start, Roots and Moment on the defaults, the gain, and bad input.

The other controller types, actuator limits, Compare, Envelope and the project
file are in the other test_controller_*.py files.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from PySide6.QtCore import Qt

from lagesh.analysis.control.designs import design_lqr
from lagesh.analysis.control.settings import DEFAULT_PID, DEFAULT_Q, DEFAULT_R, MARKET_MOMENT
from lagesh.models import STATE_NAMES, get_model


@pytest.fixture(params=["1dof", "2dof"])
def ctrl(request, window):
    tab = window.tab(f"controller_{request.param}")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def test_three_types_and_their_defaults(ctrl):
    assert ctrl.type_field.keys() == ["lqr", "place", "pid"]
    assert [ctrl.type_field.itemText(i) for i in range(3)] == ["LQR", "Pole placement", "PID"]
    assert ctrl.type_field.currentText() == "LQR"
    lqr = ctrl.form.sub("lqr")
    names = STATE_NAMES[ctrl.model]
    assert [lqr.value(f"Q_{s}") for s in names] == list(DEFAULT_Q[ctrl.model])
    assert lqr.value("R") == DEFAULT_R
    assert ctrl.form.sub("place").value("poles") == "default"
    assert ctrl.form.sub("pid").values() == DEFAULT_PID
    assert ctrl.form.value("psi0") == 0.1
    # 3500 Nm offered and on; no rate limit; the linear plant
    assert ctrl.form.value("limit_moment") is True and ctrl.form.value("moment_limit") == MARKET_MOMENT
    assert ctrl.form.value("limit_rate") is False and not ctrl.rate_limit_field.isEnabled()
    assert ctrl.form.value("plant") == "linear"


def test_the_selector_shows_the_chosen_type_s_inputs(qtbot, ctrl):
    for kind in ("place", "pid", "lqr"):
        ctrl.type_field.set_value(kind)
        assert ctrl.editor_stack.currentWidget() is ctrl.editors[kind]
        assert ctrl.editors[kind].isVisible()


def test_start_plots_without_and_with_the_controller(qtbot, ctrl, ui):
    resp = ui.press(ctrl, ctrl.view_buttons["start"])
    (ax,) = ctrl.plot.figure.axes
    assert [ln.get_label() for ln in ax.lines] == ["without controller", "with controller"]
    assert ax.get_xlabel() == "time t (s)" and ax.get_ylabel() == "yaw angle ψ (rad)"
    assert "LQR controller" in ax.get_title()
    expected = design_lqr(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant))
    np.testing.assert_allclose(resp.design.gain, expected.gain)
    for k in expected.gain:
        assert f"{k:.5g}" in ctrl.gain_label.text()
    assert "Nm/rad" in ctrl.gain_label.text()
    # The controller damps the shimmy much faster than the gear alone.
    with_c = np.abs(resp.closed_loop.state("psi")[-500:]).max()
    without = np.abs(resp.open_loop.state("psi")[-500:]).max()
    assert with_c < 0.01 * without


def test_roots_shows_open_and_closed_loop_poles(qtbot, ctrl, ui):
    resp = ui.press(ctrl, ctrl.view_buttons["roots"])
    (ax,) = ctrl.plot.figure.axes
    scatters = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert len(scatters) == 2
    n = len(STATE_NAMES[ctrl.model])
    assert [len(s.get_offsets()) for s in scatters] == [n, n]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["open loop", "closed loop"]
    closed = scatters[1].get_offsets()
    assert np.all(closed[:, 0] < 0)
    assert resp.design.closed_loop_stable
    assert "closed loop stable" in ax.get_title()
    assert ax.get_xlabel() == "real part (1/s)"


def test_moment_marks_the_peak_and_the_market_limit(qtbot, ctrl, ui):
    resp = ui.press(ctrl, ctrl.view_buttons["moment"])
    (ax,) = ctrl.plot.figure.axes
    labels = [ln.get_label() for ln in ax.lines]
    assert labels[:2] == ["commanded moment", "delivered moment"]
    assert f"peak |M| = {resp.peak_moment:.0f} Nm" in labels
    assert f"limit ±{MARKET_MOMENT:.0f} Nm" in labels
    assert "moment limit not reached" in ax.get_title()
    assert 0 < resp.peak_moment < MARKET_MOMENT  # DESIGN.md §5
    text = ctrl.summary.text()
    assert f"{resp.peak_moment:.0f} Nm" in text and "within" in text and "not reached" in text


def test_without_a_limit_the_moment_is_drawn_against_the_market_actuator(qtbot, ctrl, ui):
    ctrl.limit_moment_box.click()
    assert ctrl.form.value("limit_moment") is False and not ctrl.moment_limit_field.isEnabled()
    resp = ui.press(ctrl, ctrl.view_buttons["moment"])
    assert resp.actuator.moment_limit is None and not resp.actuator.limited
    (ax,) = ctrl.plot.figure.axes
    labels = [ln.get_label() for ln in ax.lines]
    assert labels[0] == "actuator moment" and f"limit ±{MARKET_MOMENT:.0f} Nm" in labels
    assert "moment limit" not in ctrl.summary.text()


def test_views_share_one_design_until_an_input_changes(qtbot, ctrl, ui):
    first = ui.press(ctrl, ctrl.view_buttons["start"])
    qtbot.mouseClick(ctrl.view_buttons["roots"], Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and ctrl.response is first  # drawn at once from the same result
    ui.type_into(ctrl.form.sub("lqr")["R"], "0.1")
    second = ui.press(ctrl, ctrl.view_buttons["roots"])
    assert second is not first and second.design.settings["R"] == 0.1
    assert np.abs(second.design.gain).max() < np.abs(first.design.gain).max()


@pytest.mark.parametrize(("key", "text", "allowed"),
                         [("R", "0", "allowed: a finite value > 0"),
                          ("Q_psi", "-1", "finite and ≥ 0"),
                          ("Q_dpsi", "x", "allowed: a finite number ≥ 0")])
def test_bad_weights_are_marked_and_nothing_runs(qtbot, ctrl, key, text, allowed, ui):
    field = ctrl.form.sub("lqr")[key]
    ui.type_into(field, text)
    assert field.property("invalid") is True
    assert allowed in ctrl.message.text()
    qtbot.mouseClick(ctrl.view_buttons["start"], Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and ctrl.response is None and not ctrl.plot.has_plot


def test_roots_data_export(qtbot, ctrl, tmp_path, ui):
    ui.press(ctrl, ctrl.view_buttons["roots"])
    ui.export(ctrl.plot, tmp_path / "poles.csv")
    lines = (tmp_path / "poles.csv").read_text().splitlines()
    assert lines[0] == "closed_loop,re,im"
    assert len(lines) == 1 + 2 * len(STATE_NAMES[ctrl.model])


def test_a_design_the_core_refuses_is_a_readable_problem(qtbot, ctrl, window, monkeypatch):
    from lagesh.errors import LageshInputError
    from lagesh.gui.tabs import controller as controller_tab

    def refuse(*_args):  # type: ignore[no-untyped-def]
        raise LageshInputError("LQR design failed at this point: (A, B) not stabilisable")

    monkeypatch.setattr(controller_tab, "design_controller", refuse)
    with qtbot.waitSignal(ctrl.runner.failed, timeout=30_000):
        ctrl.view_buttons["start"].click()
    assert "not stabilisable" in ctrl.message.text()
    assert "not stabilisable" in window.statusBar().currentMessage()
    assert window.feedback.log[-1].level == "problem"  # not an "unexpected error" dialog
    assert not ctrl.runner.busy and not ctrl.plot.has_plot
