"""Stability tab, beyond the thesis: critical speeds of the operating point in words, and the
limit cycle a nonlinear run settles on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lagesh.analysis.dynamics.limit_cycle import limit_cycle
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.stability.critical import critical_values
from lagesh.gui.tabs.stability import limit_cycle_text
from lagesh.models import GearParameters, get_model


@pytest.fixture
def stab(window):
    tab = window.tab("stability")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def test_critical_speeds_of_the_operating_point(qtbot, stab, ui):
    ui.type_into(stab.form["e"], "0.1325")
    run = ui.press(stab, stab.run_button)
    expected = critical_values(get_model("1dof"), GearParameters(e=0.1325), "V", 1.0, 200.0)
    np.testing.assert_allclose(run.critical.unstable_intervals, expected.unstable_intervals,
                               rtol=1e-12)
    (lo, hi), = run.critical.unstable_intervals
    assert lo == pytest.approx(87.67, abs=0.005) and hi == pytest.approx(120.7, abs=0.05)
    text = stab.summary.text()
    assert "Critical speeds at this point:" in text
    assert ("Shimmies between V = 87.67 and 120.7 m/s (55.1–56.4 Hz); stable elsewhere in "
            "1–200 m/s.") in text
    assert run.limit_cycle is None  # linear run: no limit-cycle check


def test_critical_speeds_over_a_user_set_range(qtbot, stab, ui):
    ui.type_into(stab.form["e"], "0.1325")
    ui.type_into(stab.form["critical_V_min"], "100")
    ui.type_into(stab.form["critical_V_max"], "110")
    run = ui.press(stab, stab.run_button)
    assert run.critical.unstable_intervals == ((100.0, 110.0),)
    assert "Shimmies for all V from 100 to 110 m/s." in stab.summary.text()


@pytest.mark.parametrize(("lo", "hi", "allowed"), [("150", "100", "MIN < MAX"),
                                                   ("0", "200", "> 0")])
def test_bad_speed_range_is_marked_and_nothing_runs(qtbot, stab, ui, lo, hi, allowed):
    ui.type_into(stab.form["critical_V_min"], lo)
    ui.type_into(stab.form["critical_V_max"], hi)
    ui.click(stab.run_button)
    assert not stab.runner.busy and stab.last_run is None
    assert allowed in stab.message.text()
    assert stab.form["critical_V_min"].property("invalid") is True


def test_nonlinear_run_reports_the_limit_cycle(qtbot, stab, ui):
    for key, text in (("e", "0.1325"), ("V", "120"), ("Fz", "10000")):
        ui.type_into(stab.form[key], text)
    stab.kind_field.set_value("nonlinear")
    run = ui.press(stab, stab.run_button)
    expected = limit_cycle(get_model("1dof"), GearParameters(e=0.1325, V=120.0, Fz=10000.0),
                           SettleRule(psi0=0.1))
    cycle = run.limit_cycle
    assert cycle.status == expected.status == "limit cycle"
    assert cycle.amplitude == pytest.approx(expected.amplitude, rel=1e-12)
    assert cycle.frequency_hz == pytest.approx(expected.frequency_hz, rel=1e-12)
    assert 50 < cycle.frequency_hz < 60
    text = stab.summary.text()
    assert "limit cycle" in text
    assert f"{cycle.amplitude:.4g} rad ({math.degrees(cycle.amplitude):.2f}°)" in text
    assert f"{cycle.frequency_hz:.2f} Hz" in text
    assert "UNSTABLE" in text  # the linearised verdict stays next to it


def test_nonlinear_run_at_a_stable_point_decays(qtbot, stab, ui):
    stab.kind_field.set_value("nonlinear")
    run = ui.press(stab, stab.run_button)
    assert run.limit_cycle.status == "decayed"
    assert "decayed" in stab.summary.text()


def test_no_limit_cycle_check_from_a_start_beyond_its_range(qtbot, stab, ui):
    stab.kind_field.set_value("nonlinear")
    ui.type_into(stab.form["psi0"], "1")  # fine for a simulation, beyond π/4 for the check
    run = ui.press(stab, stab.run_button)
    assert run.limit_cycle is None
    assert "no limit-cycle check" in stab.summary.text() and "π/4" in stab.summary.text()


def test_an_unsettled_motion_is_not_called_a_cycle():
    # Growing from a small start, it cannot settle in the shortest run that can be judged.
    short = limit_cycle(get_model("1dof"), GearParameters(e=0.1325, V=120.0, Fz=10000.0),
                        SettleRule(psi0=0.005, t_max=SettleRule().shortest_run))
    assert short.status == "not settled"
    text = limit_cycle_text(short)
    assert "not settled" in text and "no limit cycle is claimed" in text
    assert "limit cycle</b>" not in text
