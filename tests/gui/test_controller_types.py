"""Controller tabs: each controller type designs on the defaults, pole placement and PID inputs."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from PySide6.QtCore import Qt

from lagesh.analysis.control.designs import default_poles, design_controller, sort_poles
from lagesh.analysis.control.settings import ControllerSettings
from lagesh.gui.tabs.controller_types import gain_text, parse_pole_text
from lagesh.models import STATE_NAMES, get_model

REQUESTED = {
    "1dof": "-60+300j, -60-300j, -400",
    "2dof": "-20+100j, -20-100j, -60+330j, -60-330j, -400",
}
IMPOSSIBLE = {"1dof": "-1e6, -2e6, -3e6", "2dof": "-1e5, -2e5, -3e5, -4e5, -5e5"}


@pytest.fixture(params=["1dof", "2dof"])
def ctrl(request, window):
    tab = window.tab(f"controller_{request.param}")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def poles_drawn(ax) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """(open-loop, closed-loop) poles as the Roots plot shows them."""
    ol, cl = [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    return (sort_poles(ol[:, 0] + 1j * ol[:, 1]), sort_poles(cl[:, 0] + 1j * cl[:, 1]))


@pytest.mark.parametrize("kind", ["lqr", "place", "pid"])
def test_each_type_designs_on_the_defaults_and_every_view_draws(qtbot, ctrl, kind, ui):
    ctrl.type_field.set_value(kind)
    resp = ui.press(ctrl, ctrl.view_buttons["start"])
    settings = ctrl.editors[kind].controller_settings()
    expected = design_controller(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant), settings)
    assert resp.design.kind == kind
    np.testing.assert_allclose(resp.design.gain, expected.gain, rtol=1e-12)
    assert resp.design.state_names == expected.state_names
    assert resp.design.closed_loop_stable

    (ax,) = ctrl.plot.figure.axes
    assert [ln.get_label() for ln in ax.lines] == ["without controller", "with controller"]
    assert f"{expected.label} controller" in ax.get_title()
    np.testing.assert_allclose(ax.lines[1].get_ydata(), resp.closed_loop.state("psi"))
    if kind == "pid":  # its own gains, not the augmented state feedback
        assert f"kp = {settings.kp:.5g} Nm/rad" in ctrl.gain_label.text()
    else:
        for name, k in zip(expected.state_names, expected.gain):
            assert gain_text(name, k) in ctrl.gain_label.text()
    assert expected.label in ctrl.summary.text() and "converges" in ctrl.summary.text()

    # Roots and Moment draw the same design at once, without a new computation.
    qtbot.mouseClick(ctrl.view_buttons["roots"], Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and ctrl.response is resp
    (ax,) = ctrl.plot.figure.axes
    ol, cl = poles_drawn(ax)
    np.testing.assert_allclose(ol, expected.open_loop_poles)
    np.testing.assert_allclose(cl, expected.closed_loop_poles, rtol=1e-9)
    assert f"{expected.label} poles (closed loop stable)" in ax.get_title()

    qtbot.mouseClick(ctrl.view_buttons["moment"], Qt.MouseButton.LeftButton)
    (ax,) = ctrl.plot.figure.axes
    delivered = next(ln for ln in ax.lines if ln.get_label() == "delivered moment")
    np.testing.assert_allclose(delivered.get_ydata(), resp.moment)
    assert f"{expected.label} actuator moment" in ax.get_title()


def test_pid_shows_its_own_gains_not_the_augmented_vector(qtbot, ctrl, ui):
    ctrl.type_field.set_value("pid")
    resp = ui.press(ctrl, ctrl.view_buttons["start"])
    assert resp.design.state_names == STATE_NAMES[ctrl.model] + ("int_psi", "psi_f")
    text = ctrl.gain_label.text()
    kp, ki, kd, tf = (ctrl.form.sub("pid").value(k) for k in ("kp", "ki", "kd", "tf"))
    assert f"kp = {kp:.5g} Nm/rad" in text and f"ki = {ki:.5g} Nm/(rad s)" in text
    assert f"kd = {kd:.5g} Nm s/rad" in text and f"tf = {1000 * tf:.4g} ms" in text
    assert f"{kp + kd / tf:.5g}" not in text  # the augmented state-feedback gain on ψ


def test_pid_without_integral_drops_its_state(qtbot, ctrl, ui):
    ctrl.type_field.set_value("pid")
    ui.type_into(ctrl.form.sub("pid")["ki"], "0")
    resp = ui.press(ctrl, ctrl.view_buttons["roots"])
    assert resp.design.controller_state_names == ("psi_f",)
    assert "ki = 0 Nm/(rad s)" in ctrl.gain_label.text()


def test_pole_placement_puts_the_poles_where_asked(qtbot, ctrl, ui):
    ctrl.type_field.set_value("place")
    ui.type_into(ctrl.form.sub("place")["poles"], REQUESTED[ctrl.model])
    resp = ui.press(ctrl, ctrl.view_buttons["roots"])
    (ax,) = ctrl.plot.figure.axes
    _, cl = poles_drawn(ax)
    requested = sort_poles(parse_pole_text(ctrl.plant, REQUESTED[ctrl.model]))
    np.testing.assert_allclose(cl, requested, rtol=1e-6)
    np.testing.assert_allclose(resp.design.closed_loop_poles, requested, rtol=1e-6)
    assert ctrl.form.sub("place")["poles"].property("invalid") is False


def test_default_poles_can_be_filled_in_and_edited(qtbot, ctrl, ui):
    ctrl.type_field.set_value("place")
    ui.type_into(ctrl.form["V"], "120")
    ui.click(ctrl.editors["place"].fill_button)
    field = ctrl.form.sub("place")["poles"]
    filled = parse_pole_text(ctrl.plant, field.value())
    expected = default_poles(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant))
    np.testing.assert_allclose(sort_poles(filled), sort_poles(expected), rtol=1e-5)
    resp = ui.press(ctrl, ctrl.view_buttons["roots"])
    np.testing.assert_allclose(resp.design.closed_loop_poles, sort_poles(filled), rtol=1e-6)


@pytest.mark.parametrize(("text", "allowed"), [
    ("abc", "is not a number; write poles as a+bj"),
    ("-50+300j", "needs exactly"),
    ("-50+300j, -50-200j{real}", "conjugate pairs"),
    ("", "no poles given"),
])
def test_bad_poles_are_marked_and_nothing_runs(qtbot, ctrl, text, allowed, ui):
    ctrl.type_field.set_value("place")
    field = ctrl.form.sub("place")["poles"]
    n_real = len(STATE_NAMES[ctrl.model]) - 2  # the right count, so only the pairing is wrong
    ui.type_into(field, text.format(real="".join(f", -{i + 1}" for i in range(n_real))))
    assert field.property("invalid") is True
    assert allowed in ctrl.message.text()
    for button in (*ctrl.view_buttons.values(), ctrl.compare_button, ctrl.envelope_button):
        qtbot.mouseClick(button, Qt.MouseButton.LeftButton)
        assert not ctrl.runner.busy and not ctrl.plot.has_plot
    assert allowed in ctrl.message.text()


def test_an_impossible_pole_set_gets_the_core_s_message_at_the_field(qtbot, ctrl, window, ui):
    ctrl.type_field.set_value("place")
    field = ctrl.form.sub("place")["poles"]
    ui.type_into(field, IMPOSSIBLE[ctrl.model])
    assert field.property("invalid") is False  # well-formed: only the design can tell
    with pytest.raises(Exception, match="cannot be placed accurately"):
        design_controller(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant),
                          ControllerSettings("place", poles=parse_pole_text(ctrl.plant, field.text())))
    with qtbot.waitSignal(ctrl.runner.failed, timeout=30_000):
        ctrl.view_buttons["start"].click()
    assert field.property("invalid") is True
    assert "cannot be placed accurately" in field.toolTip()
    assert "cannot be placed accurately" in ctrl.message.text()
    assert "cannot be placed accurately" in window.statusBar().currentMessage()
    assert window.feedback.log[-1].level == "problem"
    assert not ctrl.plot.has_plot
    # Editing the poles clears the mark; a placeable set then designs.
    ui.type_into(field, REQUESTED[ctrl.model])
    assert field.property("invalid") is False and ctrl.message.text() == ""
    ui.press(ctrl, ctrl.view_buttons["start"])


def test_an_impossible_pole_set_is_marked_from_another_type_s_compare(qtbot, ctrl, ui):
    ctrl.type_field.set_value("place")
    ui.type_into(ctrl.form.sub("place")["poles"], IMPOSSIBLE[ctrl.model])
    ctrl.type_field.set_value("lqr")
    with qtbot.waitSignal(ctrl.runner.failed, timeout=30_000):
        ctrl.compare_button.click()
    assert ctrl.type_field.value() == "place"  # the inputs at fault are shown
    assert ctrl.form.sub("place")["poles"].property("invalid") is True


@pytest.mark.parametrize(("key", "text", "allowed"), [
    ("tf", "0", "allowed: 0 < tf ≤ 1 s"),
    ("tf", "2", "allowed: 0 < tf ≤ 1 s"),
    ("kd", "nan", "not finite"),
    ("kp", "1,5", "is not a number"),
])
def test_bad_pid_inputs_are_marked_and_nothing_runs(qtbot, ctrl, key, text, allowed, ui):
    ctrl.type_field.set_value("pid")
    field = ctrl.form.sub("pid")[key]
    ui.type_into(field, text)
    assert field.property("invalid") is True
    assert allowed in ctrl.message.text()
    qtbot.mouseClick(ctrl.view_buttons["start"], Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and not ctrl.plot.has_plot


def test_a_bad_input_of_another_type_stops_compare_and_shows_that_type(qtbot, ctrl, ui):
    ctrl.type_field.set_value("pid")
    ui.type_into(ctrl.form.sub("pid")["tf"], "0")
    ctrl.type_field.set_value("lqr")
    qtbot.mouseClick(ctrl.compare_button, Qt.MouseButton.LeftButton)
    assert not ctrl.runner.busy and not ctrl.plot.has_plot
    assert ctrl.type_field.value() == "pid"
    assert "allowed: 0 < tf ≤ 1 s" in ctrl.message.text()
