"""File menu: New, Open, Save, Save As, recent files, unsaved changes, QSettings."""

from __future__ import annotations

import json

import pytest
from PySide6.QtCore import QSettings
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import QMessageBox

from lagesh.gui import create_main_window
from lagesh.project import load_project


def edit_everything(ui, window) -> None:  # type: ignore[no-untyped-def]
    """Change a value on every tab (parameters and per-tab settings)."""
    params = window.tab("parameters")
    ui.type_into(params.fields["k_psi"], "75000")
    params.model_field.setCurrentIndex(params.model_field.findData("2dof"))
    params.model_field.activated.emit(params.model_field.currentIndex())
    ui.type_into(params.fields["lg"], "2.2")  # a 2-DOF parameter: shown once 2-DOF is chosen
    region = window.tab("stable_region")
    region.plane_field.set_value("V-Fz")
    ui.type_into(region.form["Fz_max"], "40000")
    ui.type_into(region.form["V_n"], "300")
    stab = window.tab("stability")
    ui.type_into(stab.form["e"], "0.1325")
    ui.type_into(stab.form["t_end"], "0.5")
    stab.kind_field.set_value("nonlinear")
    ctrl = window.tab("controller_1dof")
    ui.type_into(ctrl.form.sub("lqr")["R"], "0.05")
    ui.type_into(ctrl.form["psi0"], "0.05")


def test_menu_has_the_usual_actions_and_shortcuts(window):
    assert window.new_action.shortcut() == QKeySequence(QKeySequence.StandardKey.New)
    assert window.open_action.shortcut() == QKeySequence(QKeySequence.StandardKey.Open)
    assert window.save_action.shortcut() == QKeySequence(QKeySequence.StandardKey.Save)
    assert not window.save_as_action.shortcut().isEmpty()
    assert not window.quit_action.shortcut().isEmpty()
    file_menu = window.menuBar().actions()[0].menu()
    texts = [a.text() for a in file_menu.actions() if a.text()]
    assert texts == ["&New", "&Open…", "Open &Recent", "Open &Model…", "Open Recent M&odel",
                     "&Cluster (Dask scheduler)…",
                     "&Save", "Save &As…", "&Quit"]


def test_save_then_open_round_trip(window, tmp_path, dialogs, ui):
    edit_everything(ui, window)
    assert window.isWindowModified()
    before = window.snapshot()
    path = tmp_path / "gear.lagesh.json"
    dialogs.save_path = str(path)
    window.save_as_action.trigger()
    assert window.path == path and not window.isWindowModified()
    assert "gear.lagesh.json" in window.windowTitle()

    # The file is the core's project format: the CLI's --params reads it.
    project = load_project(path)
    assert project.parameters.k_psi == 75000.0 and project.parameters.lg == 2.2
    assert project.settings["stability"]["simulation"] == "nonlinear"
    assert project.settings["controller_1dof"]["lqr"]["R"] == 0.05

    assert window.new_project()
    assert window.session.value("k_psi") == 100000.0
    assert window.tab("stable_region").plane_field.value() == "V-e"
    assert window.path is None and window.snapshot() != before

    assert window.open_project(path)
    assert window.snapshot() == before
    assert window.session.model.name == "2dof"
    assert window.tab("stable_region").form.value("Fz_max") == 40000.0
    assert window.tab("stability").form.value("e") == 0.1325
    assert not window.isWindowModified()


def test_save_writes_atomically_to_the_current_file(qtbot, window, tmp_path, ui):
    path = tmp_path / "a.lagesh.json"
    assert window.save_project(path)
    ui.type_into(window.tab("parameters").fields["c_psi"], "60")
    assert window.isWindowModified()
    window.save_action.trigger()  # no dialog: the current file
    assert json.loads(path.read_text())["parameters"]["c_psi"] == 60.0
    assert [p.name for p in tmp_path.iterdir()] == ["a.lagesh.json"]  # no temporary left


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("{not json", "not valid JSON"),
        ('{"format": "something-else", "version": 1}', "not a LaGeSh project"),
        ('{"format": "lagesh-project", "version": 1, "parameters": {"V": 0}}', "V = 0"),
        ('{"format": "lagesh-project", "version": 1, "parameters": {"warp": 9}}', "unknown parameter"),
        ('{"format": "lagesh-project", "version": 1, "settings": {"stability": {"t_end": -1}}}',
         "settings.stability.t_end"),
        ('{"format": "lagesh-project", "version": 1, "settings": {"stable_region": {"plane": 3}}}',
         "settings.stable_region.plane"),
        ('{"format": "lagesh-project", "version": 1, "settings": {"controller_2dof": {"lqr": []}}}',
         "settings.controller_2dof.lqr must be an object"),
        # a new user's findings (issue 18): a corrupt file, never an "unexpected error"
        ('{"format": "lagesh-project", "version": 2, "parameters": {"e": ' + "1" * 5000 + "}}",
         "holds an integer of 5,000 digits; not a valid LaGeSh project"),
        ("null", "not a LaGeSh project (the top level must be an object)"),
    ],
)
def test_corrupt_file_is_reported_and_current_work_kept(qtbot, window, tmp_path, content, reason, ui):
    edit_everything(ui, window)
    good = tmp_path / "good.lagesh.json"
    assert window.save_project(good)
    ui.type_into(window.tab("parameters").fields["Fz"], "12345")  # unsaved work
    before = window.snapshot()
    bad = tmp_path / "bad.lagesh.json"
    bad.write_text(content)
    assert not window.open_project(bad)
    assert window.snapshot() == before
    assert window.path == good and window.isWindowModified()
    assert reason in window.statusBar().currentMessage()
    assert window._dialog is not None and reason in window._dialog.text()
    assert window.feedback.log[-1].level == "problem"


def test_missing_recent_file_is_reported_and_dropped(qtbot, window, tmp_path):
    path = tmp_path / "gone.lagesh.json"
    assert window.save_project(path)
    assert str(path.resolve()) in window.recent_files()
    path.unlink()
    assert not window.open_recent(str(path.resolve()))
    assert "no such file" in window.statusBar().currentMessage()
    assert str(path.resolve()) not in window.recent_files()


def test_recent_files_menu_opens_a_file(qtbot, window, tmp_path, ui):
    first = tmp_path / "one.lagesh.json"
    second = tmp_path / "two.lagesh.json"
    ui.type_into(window.tab("parameters").fields["k_psi"], "50000")
    window.save_project(first)
    ui.type_into(window.tab("parameters").fields["k_psi"], "25000")
    window.save_project(second)
    assert window.recent_files() == [str(second.resolve()), str(first.resolve())]
    actions = [a for a in window.recent_menu.actions() if a.text().startswith("&")]
    assert [a.text() for a in actions] == ["&1 two.lagesh.json", "&2 one.lagesh.json"]
    actions[1].trigger()
    assert window.path == first and window.session.value("k_psi") == 50000.0


def test_save_refuses_invalid_input(qtbot, window, tmp_path, ui):
    ui.type_into(window.tab("stability").form["t_end"], "-3")
    path = tmp_path / "x.lagesh.json"
    assert not window.save_project(path)
    assert not path.exists()
    assert "Stability tab has an invalid value" in window.statusBar().currentMessage()
    assert window.tab_widget.currentWidget() is window.tab("stability")


def test_close_with_unsaved_changes_asks(qtbot, window, dialogs, tmp_path, ui):
    ui.type_into(window.tab("parameters").fields["Iz"], "2")
    dialogs.answer = QMessageBox.StandardButton.Cancel
    assert not window.close()
    assert window.isVisible() and len(dialogs.questions) == 1
    assert "unsaved changes" in dialogs.questions[0]

    dialogs.answer = QMessageBox.StandardButton.Save
    dialogs.save_path = str(tmp_path / "kept.lagesh.json")
    assert window.close()
    assert load_project(tmp_path / "kept.lagesh.json").parameters.Iz == 2.0


def test_close_discarding_and_without_changes(qtbot, window, dialogs, ui):
    assert window.confirm_discard() and dialogs.questions == []  # nothing changed: no prompt
    ui.type_into(window.tab("parameters").fields["Iz"], "3")
    dialogs.answer = QMessageBox.StandardButton.Discard
    assert window.close() and len(dialogs.questions) == 1


def test_new_and_open_ask_before_replacing_work(qtbot, window, dialogs, tmp_path, ui):
    ui.type_into(window.tab("parameters").fields["Iz"], "3")
    dialogs.answer = QMessageBox.StandardButton.Cancel
    window.new_action.trigger()
    assert window.session.value("Iz") == 3.0
    dialogs.open_path = str(tmp_path / "whatever.lagesh.json")
    window.open_action.trigger()
    assert window.session.value("Iz") == 3.0 and len(dialogs.questions) == 2


def test_geometry_is_kept_in_qsettings(qtbot, window):
    window.resize(720, 520)  # inside the offscreen screen (800 × 600), unlike the default size
    size = window.size()
    assert window.close()
    assert QSettings().value("geometry") is not None
    again = create_main_window()
    qtbot.addWidget(again)
    assert again.size() == size
