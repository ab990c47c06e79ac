"""Controller tabs: moment and rate limits, the nonlinear plant, and the figures of merit."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt

from lagesh.analysis.control.designs import controlled_response, design_controller
from lagesh.analysis.control.merit import figures_of_merit
from lagesh.models import get_model


@pytest.fixture(params=["1dof", "2dof"])
def ctrl(request, window):
    tab = window.tab(f"controller_{request.param}")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def core_response(ctrl, **run):  # type: ignore[no-untyped-def]
    """The same design and run computed by the core directly."""
    d = design_controller(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant),
                          ctrl.editor.controller_settings())
    return controlled_response(d, psi0=ctrl.form.value("psi0"), t_end=ctrl.form.value("t_end"), **run)


def line(ax, label: str):  # type: ignore[no-untyped-def]
    return next(ln for ln in ax.lines if ln.get_label() == label)


@pytest.mark.parametrize("kind", ["lqr", "pid"])
def test_the_moment_limit_is_respected_and_reported(qtbot, ctrl, kind, ui):
    ctrl.type_field.set_value(kind)
    limit = 800.0
    ui.type_into(ctrl.moment_limit_field, f"{limit:g}")
    resp = ui.press(ctrl, ctrl.view_buttons["moment"])
    (ax,) = ctrl.plot.figure.axes
    delivered = np.asarray(line(ax, "delivered moment").get_ydata())
    commanded = np.asarray(line(ax, "commanded moment").get_ydata())
    assert np.abs(delivered).max() <= limit * (1 + 1e-9)
    assert np.abs(commanded).max() > limit  # the controller asked for more: saturated
    assert f"limit ±{limit:.0f} Nm" in [ln.get_label() for ln in ax.lines]
    assert "moment limit reached" in ax.get_title()
    assert resp.limit_reached and resp.peak_moment == pytest.approx(limit)
    assert f"moment limit ±{limit:.0f} Nm <b>reached</b>" in ctrl.summary.text()

    expected = core_response(ctrl, moment_limit=limit)
    np.testing.assert_allclose(resp.moment, expected.moment, atol=1e-6 * limit)
    merit = figures_of_merit(expected)
    assert ctrl.merit == merit
    assert ("converges" if merit.converged else "does NOT converge") in ctrl.summary.text()


def test_the_rate_limit_is_respected_and_reported(qtbot, ctrl, ui):
    ctrl.limit_rate_box.click()
    assert ctrl.rate_limit_field.isEnabled()
    ui.type_into(ctrl.rate_limit_field, "4e5")
    resp = ui.press(ctrl, ctrl.view_buttons["moment"])
    assert resp.actuator.rate_limit == 4e5 and resp.actuator.moment_limit == 3500.0
    assert resp.rate_limit_reached and resp.peak_rate <= 4e5 * (1 + 1e-6)
    (ax,) = ctrl.plot.figure.axes
    assert "rate limit 4e+05 Nm/s reached" in ax.get_title()
    assert "rate limit 4e+05 Nm/s <b>reached</b>" in ctrl.summary.text()
    assert ctrl.merit == figures_of_merit(core_response(ctrl, moment_limit=3500.0, rate_limit=4e5))


def test_the_nonlinear_plant_is_simulated_on_request(qtbot, ctrl, ui):
    ctrl.plant_field.set_value("nonlinear")
    ui.type_into(ctrl.form["t_end"], "0.3")
    resp = ui.press(ctrl, ctrl.view_buttons["start"])
    assert resp.closed_loop.nonlinear and resp.open_loop.nonlinear
    expected = core_response(ctrl, nonlinear=True, moment_limit=3500.0)
    np.testing.assert_allclose(resp.closed_loop.state("psi"), expected.closed_loop.state("psi"),
                               atol=1e-9)
    assert "Nonlinear run" in ctrl.summary.text()


def test_figures_of_merit_in_the_summary_are_the_core_s(qtbot, ctrl, ui):
    ui.press(ctrl, ctrl.view_buttons["start"])
    m = figures_of_merit(core_response(ctrl, moment_limit=3500.0))
    assert ctrl.merit == m
    text = ctrl.summary.text()
    assert f"settling time (2 % of ψ0) <b>{m.settling_time:.3f} s</b>" in text
    assert f"damping ratio {m.damping_ratio:.3f}" in text
    assert f"yaw (shimmy) mode {m.shimmy_frequency:.1f} Hz" in text
    assert f"peak moment <b>{m.peak_moment:.0f} Nm</b>" in text
    assert m.converged and "converges" in text


def test_a_run_too_short_to_settle_says_so(qtbot, ctrl, ui):
    ui.type_into(ctrl.form["t_end"], "0.02")
    ui.press(ctrl, ctrl.view_buttons["start"])
    assert not ctrl.merit.converged
    assert "not within the run" in ctrl.summary.text() and "does NOT converge" in ctrl.summary.text()


@pytest.mark.parametrize(("field", "text", "allowed"), [
    ("moment_limit", "-5", "moment limit -5 Nm; allowed: a finite value > 0"),
    ("moment_limit", "0", "allowed: a finite value > 0"),
    ("rate_limit", "-1", "rate limit -1 Nm/s; allowed: a finite value > 0"),
])
def test_bad_limits_are_marked_and_nothing_runs(qtbot, ctrl, field, text, allowed, ui):
    if field == "rate_limit":
        ctrl.limit_rate_box.click()
    f = ctrl.form[field]
    ui.type_into(f, text)
    assert f.property("invalid") is True and allowed in ctrl.message.text()
    for button in (ctrl.view_buttons["moment"], ctrl.compare_button):
        qtbot.mouseClick(button, Qt.MouseButton.LeftButton)
        assert not ctrl.runner.busy and not ctrl.plot.has_plot
