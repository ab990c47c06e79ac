"""Controller tabs in the project file: every new setting saves, opens and is checked."""

from __future__ import annotations

import json

import pytest

from lagesh.project import load_project


def edit_controller_tab(ui, tab) -> None:  # type: ignore[no-untyped-def]
    """Change one of everything the controller tab saves."""
    tab.type_field.set_value("place")
    ui.type_into(tab.form.sub("place")["poles"], "-60+300j, -60-300j, -400")
    ui.type_into(tab.form.sub("pid")["kd"], "45")
    ui.type_into(tab.form.sub("pid")["tf"], "0.002")
    ui.type_into(tab.form.sub("lqr")["Q_y1"], "50")
    ui.type_into(tab.moment_limit_field, "3000")
    tab.limit_moment_box.click()  # off: the value is kept for when it is on again
    tab.limit_rate_box.click()  # on
    ui.type_into(tab.rate_limit_field, "700000")
    tab.plant_field.set_value("nonlinear")
    env = tab.envelope_inputs
    env.plane_field.set_value("V-Fz")
    env.gain_field.set_value("scheduled-lqr")
    env.method_field.set_value("eigen")
    ui.type_into(tab.form.sub("envelope")["Fz_max"], "40000")
    ui.type_into(tab.form.sub("envelope")["V_n"], "50")


def test_controller_settings_round_trip_through_save_and_open(qtbot, window, tmp_path, ui):
    tab = window.tab("controller_1dof")
    window.tab_widget.setCurrentWidget(tab)
    edit_controller_tab(ui, tab)
    assert window.isWindowModified()
    before = window.snapshot()
    path = tmp_path / "ctrl.lagesh.json"
    assert window.save_project(path)

    saved = load_project(path).settings["controller_1dof"]
    assert saved["controller"] == "place"
    assert saved["place"] == {"poles": "-60+300j, -60-300j, -400"}
    assert saved["pid"] == {"kp": 2000.0, "ki": 1000.0, "kd": 45.0, "tf": 0.002}
    assert saved["lqr"]["Q_y1"] == 50.0
    assert saved["limit_moment"] is False and saved["moment_limit"] == 3000.0
    assert saved["limit_rate"] is True and saved["rate_limit"] == 7e5
    assert saved["plant"] == "nonlinear"
    assert saved["envelope"]["plane"] == "V-Fz" and saved["envelope"]["gain"] == "scheduled-lqr"
    assert saved["envelope"]["method"] == "eigen" and saved["envelope"]["Fz_max"] == 40000.0

    assert window.new_project()
    assert tab.type_field.value() == "lqr" and tab.form.sub("place").value("poles") == "default"
    assert tab.limit_moment_box.isChecked() and tab.moment_limit_field.isEnabled()
    assert not tab.limit_rate_box.isChecked() and not tab.rate_limit_field.isEnabled()
    assert tab.envelope_inputs.plane_field.value() == "V-e"

    assert window.open_project(path)
    assert window.snapshot() == before and not window.isWindowModified()
    assert tab.editor_stack.currentWidget() is tab.editors["place"]
    assert not tab.moment_limit_field.isEnabled() and tab.rate_limit_field.isEnabled()
    run = tab.run_settings()
    assert (run.moment_limit, run.rate_limit, run.nonlinear) == (None, 7e5, True)
    assert tab.editors["place"].controller_settings().poles == (-60 + 300j, -60 - 300j, -400)
    # the visible envelope rows follow the opened plane
    assert tab.envelope_inputs.range_rows["Fz"][1].isVisibleTo(tab)
    assert not tab.envelope_inputs.range_rows["e"][1].isVisibleTo(tab)
    assert "× 50 =" in tab.envelope_inputs.points_label.text()


@pytest.mark.parametrize(("settings", "message"), [
    ({"place": {"poles": 5}}, "settings.controller_1dof.place.poles: poles = 5 is not text"),
    ({"place": {"poles": "-1, -2"}}, "settings.controller_1dof.place.poles: pole placement needs exactly 3"),
    ({"limit_moment": "yes"}, "settings.controller_1dof.limit_moment: 'yes'; allowed: true or false"),
    ({"moment_limit": -3500}, "settings.controller_1dof.moment_limit: moment limit -3500 Nm"),
    ({"pid": {"tf": 0}}, "settings.controller_1dof.pid.tf: derivative filter time constant"),
    ({"envelope": {"gain": "adaptive"}}, "settings.controller_1dof.envelope.gain: 'adaptive'"),
])
def test_a_bad_controller_setting_in_a_file_is_reported_and_changes_nothing(
        window, tmp_path, settings, message):
    tab = window.tab("controller_1dof")
    before = window.snapshot()
    path = tmp_path / "bad.lagesh.json"
    doc = {"format": "lagesh-project", "version": 1, "settings": {"controller_1dof": settings}}
    path.write_text(json.dumps(doc))
    assert not window.open_project(path)
    assert message in window.statusBar().currentMessage()
    assert window.snapshot() == before and tab.type_field.value() == "lqr"


def test_an_invalid_poles_field_blocks_saving(window, tmp_path, ui):
    tab = window.tab("controller_2dof")
    ui.type_into(tab.form.sub("place")["poles"], "-1, -2")
    assert not window.save_project(tmp_path / "x.lagesh.json")
    assert "2-DOF Controller tab has an invalid value" in window.statusBar().currentMessage()
    assert not (tmp_path / "x.lagesh.json").exists()
