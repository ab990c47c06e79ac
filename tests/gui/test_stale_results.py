"""A shown result follows its inputs or says plainly that it no longer matches them."""

from __future__ import annotations

import pytest


@pytest.fixture
def region(window):
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def shrink_map(ui, region):
    ui.type_into(region.form["e_n"], "60")
    ui.type_into(region.form["V_n"], "50")


def test_changing_k_psi_marks_the_map_out_of_date_naming_it(window, region, ui):
    shrink_map(ui, region)
    ui.press(region, region.routh_button)
    assert region.stale_note.isHidden()
    params = window.tab("parameters")
    window.tab_widget.setCurrentWidget(params)
    ui.type_into(params.fields["k_psi"], "75000")
    window.tab_widget.setCurrentWidget(region)
    ui.qtbot.waitUntil(lambda: region.stale_note.isVisible(), timeout=2000)
    text = region.stale_note.text()
    assert "k_psi" in text and "100000" in text and "75000" in text and "Out of date" in text
    # Back to the value the map was drawn with: the note goes away.
    ui.type_into(params.fields["k_psi"], "100000")
    ui.qtbot.waitUntil(lambda: region.stale_note.isHidden(), timeout=2000)
    # Recomputing with the new value: current again.
    ui.type_into(params.fields["k_psi"], "75000")
    ui.press(region, region.routh_button)
    assert region.stale_note.isHidden()


def test_a_swept_parameter_does_not_make_the_map_stale(window, region, ui):
    shrink_map(ui, region)
    ui.press(region, region.routh_button)
    ui.type_into(window.tab("parameters").fields["V"], "120")  # V is on the map's axis
    ui.qtbot.wait(20)
    assert region.stale_note.isHidden()


def test_the_tabs_own_fields_count_too(window, region, ui):
    shrink_map(ui, region)
    ui.press(region, region.routh_button)
    ui.type_into(region.form["e_max"], "0.3")
    ui.qtbot.waitUntil(lambda: region.stale_note.isVisible(), timeout=2000)
    assert "e max" in region.stale_note.text()


def test_a_stability_run_goes_stale_when_the_parameters_tab_changes_its_point(window, ui):
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    ui.type_into(stab.form["t_end"], "0.1")
    ui.press(stab, stab.run_button)
    ui.type_into(window.tab("parameters").fields["e"], "0.2")  # copied into the tab's e field
    ui.qtbot.waitUntil(lambda: stab.stale_note.isVisible(), timeout=2000)
    assert "e" in stab.stale_note.text() and "0.2" in stab.stale_note.text()


def test_problem_messages_go_away_once_fixed(window, region, ui):
    params = window.tab("parameters")
    ui.type_into(params.fields["k_psi"], "abc")
    ui.click(region.routh_button)
    assert "k_psi" in region.message.text()
    assert "k_psi" in window.statusBar().currentMessage()
    ui.type_into(params.fields["k_psi"], "100000")
    assert region.message.text() == ""
    assert window.statusBar().currentMessage() == ""
