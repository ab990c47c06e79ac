"""Stability tab: Run on the defaults, linear and nonlinear, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt

from lagesh.analysis.dynamics.simulation import simulate
from lagesh.analysis.stability.verdict import point_stability
from lagesh.models import GearParameters, get_model


@pytest.fixture
def stab(window):
    tab = window.tab("stability")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def test_defaults(stab):
    assert stab.form.value("psi0") == 0.1
    assert stab.form.value("t_end") == 1.0
    assert stab.kind_field.value() == "linear"
    assert (stab.form.value("e"), stab.form.value("V"), stab.form.value("Fz")) == (0.05, 100.0, 9000.0)


def test_run_on_the_defaults_1dof(qtbot, stab, ui):
    run = ui.press(stab, stab.run_button)
    expected = point_stability(get_model("1dof"), GearParameters())
    assert run.stability.stable and expected.stable
    assert run.stability.max_real == pytest.approx(expected.max_real)
    axes = stab.plot.figure.axes
    assert [ax.get_ylabel() for ax in axes] == ["yaw angle ψ (rad)", "tyre deflection y₁ (m)"]
    assert axes[-1].get_xlabel() == "time t (s)"
    (line,) = axes[0].lines
    t, psi = line.get_data()
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.0)
    assert psi[0] == pytest.approx(0.1)
    assert np.abs(psi[-200:]).max() < 0.1  # a stable run decays
    assert "linearised stable" in axes[0].get_title()
    text = stab.summary.text()
    assert "STABLE" in text
    assert f"{expected.max_real:+.4g} 1/s" in text
    assert f"{expected.shimmy_frequency:.2f} Hz" in text
    assert 50 < expected.shimmy_frequency < 60


def test_run_2dof_shows_three_states(qtbot, stab, ui):
    stab.model_field.set_value("2dof")
    run = ui.press(stab, stab.run_button)
    assert run.simulation.model.name == "2dof"
    assert [ax.get_ylabel() for ax in stab.plot.figure.axes] == [
        "yaw angle ψ (rad)", "lateral angle δ (rad)", "tyre deflection y₁ (m)"]


def test_unstable_point_grows_linear_and_settles_nonlinear(qtbot, stab, ui):
    ui.type_into(stab.form["e"], "0.1325")
    ui.type_into(stab.form["V"], "120")
    ui.type_into(stab.form["Fz"], "10000")
    linear = ui.press(stab, stab.run_button)
    assert not linear.stability.stable
    assert "UNSTABLE" in stab.summary.text()
    psi = linear.simulation.state("psi")
    assert np.abs(psi[-200:]).max() > 0.1  # it grows
    stab.kind_field.set_value("nonlinear")
    nonlinear = ui.press(stab, stab.run_button)
    assert nonlinear.simulation.nonlinear
    assert "nonlinear model" in stab.plot.figure.axes[0].get_title()
    expected = simulate(get_model("1dof"), GearParameters(e=0.1325, V=120.0, Fz=10000.0), psi0=0.1,
                        t_end=1.0, nonlinear=True)
    np.testing.assert_allclose(nonlinear.simulation.states, expected.states)


@pytest.mark.parametrize(
    ("key", "text", "allowed"),
    [("psi0", "2", "|psi0| ≤ π/2"), ("t_end", "0", "0 < t_end ≤ 600 s"),
     ("t_end", "1e4", "0 < t_end ≤ 600 s"), ("V", "-5", "> 0")],
)
def test_bad_input_is_marked_and_nothing_runs(qtbot, stab, key, text, allowed, ui):
    ui.type_into(stab.form[key], text)
    assert stab.form[key].property("invalid") is True
    assert allowed in stab.message.text()
    qtbot.mouseClick(stab.run_button, Qt.MouseButton.LeftButton)
    assert not stab.runner.busy and stab.last_run is None and not stab.plot.has_plot


def test_exports_the_time_history(qtbot, stab, tmp_path, ui):
    ui.press(stab, stab.run_button)
    path = tmp_path / "run.csv"
    ui.export(stab.plot, path)
    lines = path.read_text().splitlines()
    assert lines[0] == "t,psi,dpsi,y1"
    assert len(lines) == 1 + stab.last_run.simulation.t.size
    ui.export(stab.plot, tmp_path / "run.svg", "figure")
    assert "<svg" in (tmp_path / "run.svg").read_text()


def test_ctrl_r_runs(qtbot, stab):
    with qtbot.waitSignal(stab.resultShown, timeout=30_000):
        qtbot.keyClick(stab.psi0_field, Qt.Key.Key_R, Qt.KeyboardModifier.ControlModifier)
    assert stab.last_run is not None
