"""Bifurcation tab: Continue branches seeds from the amplitude map shown, where it fits."""

from __future__ import annotations

import pytest

from tests.gui.helpers import choose


def _isola_gear(ui, bif) -> None:  # type: ignore[no-untyped-def]
    """1dof-friction at the isola (e = 0.1325 m, Fz = 10 kN, M_f = 20 Nm): the equilibrium
    stable at every speed, no Hopf point."""
    choose(bif.model_field, "1dof-friction")
    bif.session.set_model("1dof-friction")
    bif.session.set_value("M_f", 20.0)
    for key, text in (("e", "0.1325"), ("Fz", "10000"), ("sweep_min", "1"),
                      ("sweep_max", "200")):
        ui.type_into(bif.form[key], text)


def test_continuation_seeds_from_a_fitting_amplitude_map(qtbot, window, ui):
    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    _isola_gear(ui, bif)
    choose(bif.amp_x.choice, "M_f")
    choose(bif.amp_y.choice, "V")
    for axis, (lo, hi, n) in ((bif.amp_x, (18.0, 22.0, 3)), (bif.amp_y, (40.0, 180.0, 15))):
        axis.min.set_value(lo)
        axis.max.set_value(hi)
        axis.n.set_value(n)
    ui.type_into(bif.form["psi0"], "0.2")
    ui.type_into(bif.form["t_max"], "8")
    amap = ui.press(bif, bif.amplitude_button, timeout=300_000)
    assert amap.counts().get("limit cycle", 0) > 0
    result = ui.press(bif, bif.continue_button, timeout=300_000)
    cov = result.map_coverage
    assert cov is not None and cov.source.other == "M_f" and cov.source.other_value == 20.0
    assert cov.new_families + cov.merged > 0
    isolas = [b for b in result.relevant_branches if b.closed]
    assert isolas, "the isola, seeded from the map (or the search), is followed"
    folds = sorted(sp.value for b in isolas for sp in b.special if sp.kind == "fold")
    assert folds[0] == pytest.approx(70.0237, abs=1e-3)
    assert folds[-1] == pytest.approx(148.016, abs=1e-3)
    assert "seeded from the amplitude map's line M_f = 20" in bif.summary.text()
    # Another load: the map shown is of Fz = 10 kN, so it is not used — and the summary says why.
    ui.type_into(bif.form["Fz"], "11000")
    result = ui.press(bif, bif.continue_button, timeout=300_000)
    assert result.map_coverage is None
    assert "the amplitude map was not used to seed it" in bif.summary.text()
    assert "Fz = 10000, the continuation is at Fz = 11000" in bif.summary.text()
