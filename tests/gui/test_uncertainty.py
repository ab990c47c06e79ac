"""Uncertainty tab: the probability of shimmy under uncertain parameters, as `lagesh robust`."""

from __future__ import annotations

import numpy as np
import pytest

from lagesh.analysis.sweep import GridAxis
from lagesh.analysis.uncertainty.distributions import parse_vary
from lagesh.analysis.uncertainty.robust import robust_sweep
from lagesh.models import get_model


@pytest.fixture
def tab(window):
    t = window.tab("uncertainty")
    window.tab_widget.setCurrentWidget(t)
    return t


def test_run_equals_the_core_and_draws_the_three_panels(qtbot, window, ui, tab):
    ui.type_into(window.tab("parameters").fields["Fz"], "10000")
    ui.type_into(window.tab("parameters").fields["e"], "0.1325")
    tab.samples_field.set_value(256)
    result = ui.press(tab, tab.run_button)
    params = get_model("1dof").defaults(Fz=10000.0, e=0.1325)
    varied = [parse_vary(v, get_model("1dof"), params) for v in ("k_psi=pm:20%", "C_f_alpha=pm:10%")]
    expected = robust_sweep(get_model("1dof"), params, GridAxis("V", 1.0, 200.0, 200), varied, 256, 0)
    np.testing.assert_array_equal(result.probability, expected.probability)
    assert result.probability[0] == 0.0 and 0.9 < result.probability.max() < 1.0
    titles = " ".join(ax.get_title() for ax in tab.plot.figure.axes)
    assert "probability" in titles and "Sobol'" in titles
    assert "Largest probability" in tab.summary.text() and "k_psi" in tab.summary.text()
    assert "0 &lt; P &lt; 1 at V" in tab.summary.text()  # shown as text, not read as a tag
    # The samples and the uncertain parameters are inputs: changing one makes it out of date.
    assert not tab.check_stale()
    tab.samples_field.set_value(512)
    assert tab.check_stale()


@pytest.mark.parametrize(("text", "says"), [
    ("k_psi=pm20%", "is not NAME=DIST"),
    ("V=pm:10%", "V is the swept parameter"),
    ("k_psi=pm:20%; k_psi=pm:5%", "varied twice"),
    ("sigma=uniform:-1:1", "sigma"),
])
def test_bad_uncertain_parameters_are_marked_and_nothing_runs(qtbot, ui, tab, text, says):
    ui.type_into(tab.vary_field, text)
    tab.run_button.click()
    assert not tab.runner.busy
    assert says in tab.message.text()


def test_samples_must_be_a_power_of_two(qtbot, ui, tab):
    ui.type_into(tab.samples_field, "1000")
    assert not tab.samples_field.is_valid()
    assert "power of 2" in tab.samples_field.error()
