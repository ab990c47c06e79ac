"""Parameter Study tab: the table of stable shares and the small maps, against the core."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt

from lagesh.analysis.stability.study import StudyAxis, parameter_study, study_table
from lagesh.analysis.sweep import GridAxis
from lagesh.gui.worker import active_workers
from lagesh.models import GearParameters, get_model
from tests.gui.helpers import choose

#: DESIGN.md §3: 1-DOF, e–V plane, Fz = 10000 N, k_psi = 100000, 75000, 50000, 25000.
REFERENCE_ROW = (87.09, 76.48, 65.38, 54.47)


@pytest.fixture
def study(window):
    tab = window.tab("study")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def table_values(tab) -> np.ndarray:  # type: ignore[no-untyped-def]
    t = tab.table
    return np.array([[t.item(i, j).data(Qt.ItemDataRole.UserRole) for j in range(t.columnCount())]
                     for i in range(t.rowCount())], dtype=float)


def small_grid(ui, tab) -> None:  # type: ignore[no-untyped-def]
    ui.type_into(tab.form["x_n"], "51")
    ui.type_into(tab.form["y_n"], "40")


def test_defaults_are_the_thesis_table(study):
    f = study.form
    assert (study.x_axis.name, study.y_axis.name) == ("e", "V")
    assert (f.value("x_min"), f.value("x_max"), f.value("x_n")) == (-0.1, 0.4, 501)
    assert (f.value("y_min"), f.value("y_max"), f.value("y_n")) == (1.0, 200.0, 400)
    assert study.rows.name == "k_psi"
    assert f.value("rows_values") == (100000.0, 75000.0, 50000.0, 25000.0)
    assert study.cols.name == "" and not study.cols.values.isEnabled()
    assert study.method_field.value() == "routh"


def test_reference_row_on_the_defaults(qtbot, window, study, ui):
    ui.type_into(window.tab("parameters").fields["Fz"], "10000")
    result = ui.press(study, study.run_button)
    np.testing.assert_allclose(result.stable_percent[:, 0], REFERENCE_ROW, atol=0.2)
    values = table_values(study)
    np.testing.assert_array_equal(values[:, 0], result.stable_percent[:, 0])
    assert len(study.plot.figure.axes) == 4


def test_table_equals_the_core_study(qtbot, study, ui):
    small_grid(ui, study)
    ui.type_into(study.form["rows_values"], "100000, 50000, 25000")
    choose(study.cols.choice, "Fz")
    assert study.cols.values.isEnabled()
    ui.type_into(study.form["cols_values"], "5000, 10000")
    result = ui.press(study, study.run_button)
    expected = parameter_study(get_model("1dof"), GearParameters(), GridAxis("e", -0.1, 0.4, 51),
                               GridAxis("V", 1, 200, 40), StudyAxis("k_psi", (1e5, 5e4, 2.5e4)),
                               StudyAxis("Fz", (5000.0, 10000.0)), "routh")
    np.testing.assert_array_equal(result.stable_percent, expected.stable_percent)
    values = table_values(study)
    assert values.shape == (3, 4)
    np.testing.assert_array_equal(values[:, 0::2], expected.stable_percent)
    assert np.all(np.isnan(values[0, 1::2]))  # no row above the first
    np.testing.assert_allclose(values[1:, 1::2], expected.row_change_percent, rtol=1e-12)
    t = study.table
    assert t.item(1, 2).text() == f"{expected.stable_percent[1, 1]:.2f}"
    assert t.item(1, 3).text() == f"{expected.row_change_percent[0, 1]:+.1f}"
    assert t.verticalHeaderItem(0).text() == "k_psi = 100000 Nm/rad"
    assert "Fz = 10000 N" in t.horizontalHeaderItem(2).text()
    assert "change from row above" in t.horizontalHeaderItem(3).text()
    # The small maps behind the table, row by row, titled with their values and share.
    axes = study.plot.figure.axes
    assert len(axes) == 6
    assert "k_psi = 50000, Fz = 10000" in axes[3].get_title()
    assert f"stable {expected.stable_percent[1, 1]:.2f} %" in axes[3].get_title()
    assert axes[-1].get_xlabel() == "e (m)" and axes[0].get_ylabel() == "V (m/s)"
    assert "k_psi = 100000" in study.summary.text()


def test_exports_the_table_as_csv(qtbot, study, ui, tmp_path):
    small_grid(ui, study)
    result = ui.press(study, study.run_button)
    path = tmp_path / "study.csv"
    ui.export(study.plot, path)
    lines = path.read_text().splitlines()
    header, columns = study_table(result)
    assert lines[0] == ",".join(header) == "k_psi,stable_percent,row_change_percent,row_change_points"
    assert len(lines) == 1 + 4
    assert float(lines[2].split(",")[1]) == pytest.approx(columns[1][1], rel=1e-11)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("rows_values", "100000, abc"), "is not a comma-separated list of numbers"),
        (("rows_values", "100000, 100000"), "values repeat"),
        (("rows_values", ""), "is empty"),
    ],
)
def test_bad_values_are_marked_and_nothing_runs(qtbot, study, ui, edit, message):
    key, text = edit
    ui.type_into(study.form[key], text)
    assert study.form[key].property("invalid") is True
    assert message in study.message.text()
    ui.click(study.run_button)
    assert not study.runner.busy and study.result is None


def test_values_a_parameter_may_not_take_are_refused_at_run(qtbot, study, ui):
    choose(study.rows.choice, "sigma")
    ui.type_into(study.form["rows_values"], "-0.1, 0.3")
    ui.click(study.run_button)
    assert not study.runner.busy and study.result is None
    assert "sigma = -0.1 is out of range" in study.message.text()
    assert study.form["rows_values"].property("invalid") is True


def test_a_parameter_on_two_roles_is_refused(qtbot, study, ui):
    choose(study.rows.choice, "e")  # e is already the x axis
    ui.click(study.run_button)
    assert not study.runner.busy and study.result is None
    assert "four different parameters" in study.message.text()


def test_cancel_stops_the_study(qtbot, study, ui):
    study.method_field.set_value("eigen")
    ui.type_into(study.form["x_n"], "1000")
    ui.type_into(study.form["y_n"], "1000")  # 4 maps of a million points: many seconds
    shown = []
    study.resultShown.connect(shown.append)
    with qtbot.waitSignal(study.runner.progressed, timeout=30_000):
        ui.click(study.run_button)
    assert study.progress.cancel_button.isEnabled()
    with qtbot.waitSignal(study.runner.cancelled, timeout=5000):
        ui.click(study.progress.cancel_button)
    assert not study.runner.busy and study.progress.label.text() == "Ready"
    qtbot.waitUntil(lambda: active_workers() == 0, timeout=30_000)
    assert shown == [] and study.result is None and not study.plot.has_plot
