"""Parameters tab: the table, the model selector, validation and the shared session."""

from __future__ import annotations

import pytest
from PySide6.QtCore import QLocale, Qt

from lagesh.gui.fields import parse_number
from lagesh.models import SPECS, model_parameters


@pytest.fixture
def params_tab(window):
    return window.tab("parameters")


def visible_names(tab) -> list[str]:
    return [tab.table.item(r, 0).text() for r in range(tab.table.rowCount())
            if not tab.table.isRowHidden(r)]


def test_table_lists_name_description_unit_value(params_tab):
    t = params_tab.table
    assert [t.horizontalHeaderItem(c).text() for c in range(4)] == [
        "Parameter", "Description", "Unit", "Value"]
    assert t.rowCount() == len(model_parameters("1dof"))  # the model's parameters, no others
    for row, s in enumerate(model_parameters("1dof")):
        assert t.item(row, 0).text() == s.name
        assert t.item(row, 1).text() == s.description
        assert t.item(row, 2).text() == s.unit
        assert parse_number(t.cellWidget(row, 3).text()) == s.default


def test_model_selector_shows_that_models_parameters(qtbot, window, params_tab):
    assert visible_names(params_tab) == [s.name for s in model_parameters("1dof")]
    params_tab.model_field.setCurrentIndex(params_tab.model_field.findData("2dof"))
    params_tab.model_field.activated.emit(params_tab.model_field.currentIndex())
    assert visible_names(params_tab) == [s.name for s in model_parameters("2dof")]
    assert "lg" in visible_names(params_tab)
    # The other tabs start from the selected model.
    assert window.tab("stable_region").model_field.value() == "2dof"
    assert window.tab("stability").model_field.value() == "2dof"


def test_edits_reach_the_session_and_the_other_tabs(qtbot, window, params_tab, ui):
    ui.type_into(params_tab.fields["e"], "0.1325")
    ui.type_into(params_tab.fields["V"], "120")
    assert window.session.value("e") == 0.1325
    for key in ("stability", "controller_1dof", "controller_2dof"):
        assert window.tab(key).form.value("e") == 0.1325
        assert window.tab(key).form.value("V") == 120.0
    assert window.isWindowModified()


@pytest.mark.parametrize(
    ("name", "text", "allowed"),
    [
        ("k_psi", "abc", "allowed: a finite number (Nm/rad)"),
        ("Fz", "1,5", "allowed: a finite number (N)"),
        ("Fz", "1,000", "allowed: a finite number (N)"),  # no group separators
        ("V", "0", "allowed: a finite number > 0 (m/s)"),
        ("Iz", "-1", "allowed: a finite number > 0 (kg m²)"),
        ("sigma", "inf", "allowed: a finite number > 0 (m)"),
        ("c_psi", "nan", "allowed: a finite number (Nm s/rad)"),
        ("e", "", "allowed: a finite number (m)"),
        ("V", "1e400", "not finite; allowed: a finite number > 0 (m/s)"),  # overflows a double
    ],
)
def test_bad_values_are_marked_with_what_is_allowed(qtbot, window, params_tab, name, text, allowed, ui):
    field = params_tab.fields[name]
    before = window.session.value(name)
    ui.paste_into(field, text) if text else ui.type_into(field, text)
    assert field.property("invalid") is True
    assert allowed in field.error() and name in field.error()
    assert allowed in params_tab.message.text()
    assert allowed in field.toolTip()
    assert window.session.value(name) == before  # the session keeps the last valid value
    assert name in window.session.problems()
    ui.type_into(field, "2")
    assert field.property("invalid") is False
    assert params_tab.message.text() == ""
    assert window.session.value(name) == 2.0 and not window.session.problems()


def test_invalid_field_is_painted(qtbot, params_tab, ui):
    field = params_tab.fields["k_psi"]
    normal = field.grab().toImage().pixelColor(field.width() // 2, 2)
    ui.type_into(field, "x")
    marked = field.grab().toImage().pixelColor(field.width() // 2, 2)
    assert marked != normal
    assert marked.red() > marked.blue()  # a red border/background


def test_number_parsing_ignores_the_system_locale(qtbot, params_tab, ui):
    old = QLocale()
    QLocale.setDefault(QLocale(QLocale.Language.German, QLocale.Country.Germany))
    try:
        field = params_tab.fields["a"]
        ui.type_into(field, "0,2")
        assert field.property("invalid") is True
        ui.type_into(field, "0.2")
        assert field.value() == 0.2
    finally:
        QLocale.setDefault(old)


def test_unused_invalid_parameter_does_not_block_the_other_model(qtbot, window, params_tab, ui):
    params_tab.model_field.setCurrentIndex(params_tab.model_field.findData("2dof"))
    params_tab.model_field.activated.emit(params_tab.model_field.currentIndex())
    ui.type_into(params_tab.fields["lg"], "tall")
    window.session.parameters("1dof")  # lg is not used by the 1-DOF model
    with pytest.raises(Exception, match="lg"):
        window.session.parameters("2dof")


def test_restore_defaults_and_k_from_fz(qtbot, window, params_tab, ui):
    ui.type_into(params_tab.fields["Fz"], "10000")
    qtbot.mouseClick(params_tab.derive_k_button, Qt.MouseButton.LeftButton)
    assert window.session.value("K") == pytest.approx(-0.15 * 0.1**2 * 20 * 10000)
    assert parse_number(params_tab.fields["K"].text()) == pytest.approx(-300.0)
    qtbot.mouseClick(params_tab.defaults_button, Qt.MouseButton.LeftButton)
    assert window.session.values() == {s.name: s.default for s in model_parameters("1dof")}
    assert parse_number(params_tab.fields["Fz"].text()) == SPECS["Fz"].default
