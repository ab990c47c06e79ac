"""Project files keep the settings of the beyond-the-thesis views: save → open round trip."""

from __future__ import annotations

import json

from lagesh.project import load_project
from tests.gui.helpers import choose


def edit_beyond(ui, window) -> None:  # type: ignore[no-untyped-def]
    region = window.tab("stable_region")
    choose(region.plane_field, "custom")
    choose(region.custom["x"].choice, "sigma")
    ui.type_into(region.form["x_max"], "0.5")
    ui.type_into(region.form["y_n"], "300")
    stab = window.tab("stability")
    ui.type_into(stab.form["critical_V_max"], "150")
    study = window.tab("study")
    choose(study.method_field, "eigen")
    choose(study.rows.choice, "Fz")
    ui.type_into(study.form["rows_values"], "8000, 12000")
    choose(study.cols.choice, "k_psi")
    ui.type_into(study.form["cols_values"], "90000, 60000")
    ui.type_into(study.form["x_n"], "201")
    bif = window.tab("bifurcation")
    choose(bif.sweep.choice, "Fz")
    ui.type_into(bif.form["sweep_n"], "20")
    ui.type_into(bif.form["t_max"], "12")
    ui.type_into(bif.form["workers"], "1")
    ui.type_into(bif.form["e"], "0.1325")


def test_save_then_open_keeps_every_new_setting(window, tmp_path, dialogs, ui):
    edit_beyond(ui, window)
    before = window.snapshot()
    path = tmp_path / "beyond.lagesh.json"
    assert window.save_project(path)

    s = load_project(path).settings
    assert s["stable_region"]["plane"] == "custom" and s["stable_region"]["x_param"] == "sigma"
    assert s["stable_region"]["x_max"] == 0.5
    assert s["stability"]["critical_V_max"] == 150.0
    assert s["study"]["rows_param"] == "Fz" and s["study"]["rows_values"] == [8000.0, 12000.0]
    assert s["study"]["cols_param"] == "k_psi" and s["study"]["cols_values"] == [90000.0, 60000.0]
    assert s["study"]["method"] == "eigen"
    assert s["bifurcation"]["sweep_param"] == "Fz" and s["bifurcation"]["sweep_n"] == 20
    assert s["bifurcation"]["workers"] == 1 and s["bifurcation"]["e"] == 0.1325

    assert window.new_project()
    study = window.tab("study")
    assert study.rows.name == "k_psi" and study.cols.name == ""
    assert window.tab("stable_region").plane_field.value() == "V-e"
    assert window.tab("bifurcation").sweep.name == "V"

    assert window.open_project(path)
    assert window.snapshot() == before
    assert study.form.value("rows_values") == (8000.0, 12000.0)
    assert study.cols.values.isEnabled()
    region = window.tab("stable_region")
    assert region.form["x_min"].isVisibleTo(region) and not region.form["e_min"].isVisibleTo(region)
    assert "sigma" in region._custom_labels["x"].text()
    bif = window.tab("bifurcation")
    assert not bif.point.fields["Fz"].isEnabled() and bif.point.fields["V"].isEnabled()
    assert not window.isWindowModified()


def test_a_bad_value_list_in_the_file_is_reported_and_changes_nothing(window, tmp_path, dialogs):
    path = tmp_path / "bad.lagesh.json"
    assert window.save_project(path)
    doc = json.loads(path.read_text())
    doc["settings"]["study"]["rows_values"] = "100000"
    path.write_text(json.dumps(doc))
    before = window.snapshot()
    assert not window.open_project(path)
    assert "settings.study.rows_values" in window.statusBar().currentMessage()
    assert window.snapshot() == before


def test_an_old_project_without_the_new_settings_opens_on_their_defaults(window, tmp_path):
    path = tmp_path / "old.lagesh.json"
    assert window.save_project(path)
    doc = json.loads(path.read_text())
    for key in ("study", "bifurcation"):
        del doc["settings"][key]
    path.write_text(json.dumps(doc))
    window.tab("study").rows.values.set_value((1.0, 2.0))
    assert window.open_project(path)
    assert window.tab("study").form.value("rows_values") == (100000.0, 75000.0, 50000.0, 25000.0)
