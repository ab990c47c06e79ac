"""Test data tab: records with their operating points, free parameters, Fit, the parameter
table, "Use these values", stale results, bad files, the project file and the layout."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtWidgets import QComboBox, QLineEdit, QPushButton

from lagesh.analysis.dynamics.simulation import simulate
from lagesh.gui.fields import NumberField
from lagesh.models import get_model
from tests.gui.helpers import choose

#: The gear the synthetic records come from (the Parameters tab starts at 50 and 0.3).
TRUTH = {"c_psi": 80.0, "sigma": 0.25}
SPEEDS = (10.0, 30.0)
NOISE = 2e-4  # rad


def write_record(path: Path, V: float, seed: int, psi0: float = 0.05) -> Path:
    """A 1dof run at V from lagesh's own simulation, with known noise, as CSV t,psi."""
    m = get_model("1dof")
    sim = simulate(m, m.defaults(V=V, **TRUTH), psi0=psi0, t_end=1.0)
    rng = np.random.default_rng(seed)
    psi = sim.yaw + NOISE * rng.standard_normal(sim.t.size)
    rows = "\n".join(f"{t:.6f},{y:.8e}" for t, y in zip(sim.t, psi))
    path.write_text("t,psi\n" + rows + "\n", encoding="utf-8")
    return path


@pytest.fixture
def tab(window):
    t = window.tab("test_data")
    window.tab_widget.setCurrentWidget(t)
    return t


@pytest.fixture
def records(tmp_path) -> list[Path]:
    return [write_record(tmp_path / f"run_V{V:g}.csv", V, seed=k) for k, V in enumerate(SPEEDS)]


def load(tab, records) -> None:  # type: ignore[no-untyped-def]
    for path, V in zip(records, SPEEDS):
        assert tab.add_records([path], {"V": V}) == []


def choose_free(ui, tab, names) -> None:  # type: ignore[no-untyped-def]
    for name in names:
        tab.free.checks[name].click()  # (as a click does, also when scrolled out of view)
        assert tab.free.checks[name].isChecked()


def interval(text: str) -> tuple[float, float]:
    lo, hi = re.match(r"\[(\S+), (\S+)\]", text).groups()  # type: ignore[union-attr]
    return float(lo), float(hi)


@pytest.mark.slow
def test_fit_two_records_intervals_contain_the_truth_and_use_these_values(
        qtbot, window, ui, tab, records):
    load(tab, records)
    assert [r.path.name for r in tab.records.usable()] == ["run_V10.csv", "run_V30.csv"]
    assert tab.records.names == ("V", "e", "Fz")  # the 1dof's operating point, V first
    choose_free(ui, tab, ["c_psi", "sigma"])
    # A free parameter's bounds: from its value in the Parameters tab (specs leave them open).
    assert tab.free.lows["c_psi"].value() == 5.0 and tab.free.highs["c_psi"].value() == 500.0
    assert tab.free.lows["sigma"].value() == 0.03
    ui.type_into(tab.starts_field, "1")  # (the given values and one more start: quicker)
    result = ui.press(tab, tab.fit_button, timeout=120_000)
    assert tab.message.text() == ""
    assert result.converged, result.message
    assert set(result.parameters) == {"c_psi", "sigma"}
    assert [r.at["V"] for r in result.request.records] == list(SPEEDS)

    table = tab.parameter_table
    assert table.rowCount() == 2
    shown = {table.item(k, 0).text().split()[0]: k for k in range(2)}
    for name, truth in TRUTH.items():
        k = shown[name]
        lo, hi = interval(table.item(k, 3).text())
        assert lo < truth < hi, (name, lo, hi)
        assert table.item(k, 4).text() == "yes"
        assert abs(float(table.item(k, 1).text()) - truth) < 0.1 * truth
    # The figure: measured against fitted per record; the residual rms per record below.
    assert len(tab.plot.figure.axes) >= 2
    assert "Residual rms" in tab.summary.text() and "run_V10.csv" in tab.summary.text()
    assert not tab.check_stale()

    # "Use these values" into the Parameters tab's fields.
    params = window.tab("parameters")
    assert params.fields["c_psi"].value() == 50.0
    assert tab.use_button.isEnabled()
    ui.click(tab.use_button)
    for name in TRUTH:
        value = result.parameters[name].value
        assert params.fields[name].value() == pytest.approx(value, rel=1e-5)
        assert window.session.value(name) == pytest.approx(value, rel=1e-5)
    assert not tab.check_stale()  # (the free parameters are estimated, not inputs)

    # Changing a record's operating point makes the result out of date.
    row = tab.records.usable()[1]
    ui.type_into(row.fields["V"], "35")
    qtbot.waitUntil(lambda: tab.stale_note.isVisible())
    assert "V of run_V30.csv" in tab.stale_note.text() and "30 → 35" in tab.stale_note.text()
    ui.type_into(row.fields["V"], "30")
    qtbot.waitUntil(lambda: not tab.stale_note.isVisible())
    # So does another free parameter, or a bound of one.
    ui.type_into(tab.free.highs["sigma"], "2")
    qtbot.waitUntil(lambda: tab.stale_note.isVisible())


def test_cancel_stops_the_fit_and_leaves_the_tab_as_it_was(qtbot, window, ui, tab, records):
    load(tab, records)
    choose_free(ui, tab, ["c_psi", "sigma"])
    ui.click(tab.fit_button)
    assert tab.runner.busy and tab.progress.cancel_button.isEnabled()
    assert "fit of c_psi, sigma to 2 record(s)" in tab.progress.label.text()
    with qtbot.waitSignal(tab.runner.cancelled, timeout=5_000):
        ui.click(tab.progress.cancel_button)
    assert not tab.runner.busy and tab.result is None and not tab.plot.has_plot
    assert not tab.use_button.isEnabled() and tab.message.text() == ""


def test_a_bad_csv_shows_its_message_in_its_row_and_keeps_the_earlier_records(
        qtbot, window, tab, records, tmp_path):
    load(tab, records)
    before = [r.record for r in tab.records.usable()]
    text = records[0].read_text(encoding="utf-8").splitlines()
    bad = {
        "unsorted.csv": "\n".join([text[0], text[2], text[1], *text[3:]]),
        "nan.csv": "\n".join([text[0], text[1], "0.0006,nan", *text[3:]]),
        "columns.csv": "\n".join(["t,yaw", *text[1:]]),
        "degrees.csv": "\n".join([text[0]] + [f"{line.split(',')[0]},{float(line.split(',')[1]) * 1000:g}"
                                              for line in text[1:]]),
        "short.csv": "\n".join(text[:30]),
    }
    for name, body in bad.items():
        path = tmp_path / name
        path.write_text(body + "\n", encoding="utf-8")
        problems = tab.add_records([path], {"V": 10.0})
        assert len(problems) == 1 and "\n" not in problems[0], (name, problems)
        assert name in problems[0]
        assert problems[0] in tab.message.text()
        row = tab.records.rows[-1]
        assert row.path.name == name and row.record is None and row.problem == problems[0]
        assert problems[0] in tab.records.table.cellWidget(len(tab.records.rows) - 1, 1).text()
    assert [r.record for r in tab.records.usable()] == before  # untouched
    missing = tab.add_records([tmp_path / "gone.csv"])
    assert len(missing) == 1 and "gone.csv" in missing[0]
    # Removing the bad rows leaves the good ones and takes the message down.
    tab.records.remove(range(2, len(tab.records.rows)))
    tab._show_file_problems()
    assert tab.message.text() == "" and len(tab.records.rows) == 2


def test_no_free_parameter_or_no_data_is_a_message_not_a_run(qtbot, ui, tab, records):
    ui.click(tab.fit_button)
    assert "no free parameter" in tab.message.text() and not tab.runner.busy
    choose_free(ui, tab, ["c_psi"])
    ui.click(tab.fit_button)
    assert "no data" in tab.message.text() and not tab.runner.busy
    load(tab, records)
    ui.type_into(tab.free.lows["c_psi"], "600")
    ui.click(tab.fit_button)
    assert "lower bound must be below the upper" in tab.message.text() and not tab.runner.busy


def test_the_project_file_keeps_files_operating_points_free_parameters_and_bounds(
        qtbot, window, ui, tab, records, tmp_path):
    load(tab, records)
    ui.type_into(tab.records.usable()[1].fields["Fz"], "12000")
    choose_free(ui, tab, ["c_psi", "sigma"])
    ui.type_into(tab.free.highs["c_psi"], "300")
    tab.set_modal(tmp_path / "no-such-modal.csv")  # a file that cannot be read: kept, shown
    assert "no-such-modal.csv" in tab.modal.label.text()
    path = tmp_path / "fit.lagesh.json"
    assert window.save_project(path)
    saved = tab.settings()
    assert saved["free"] == ["c_psi", "sigma"] and saved["bounds"]["c_psi"] == [5.0, 300.0]
    assert saved["records"][1] == {"path": str(records[1]),
                                   "at": {"V": 30.0, "e": 0.05, "Fz": 12000.0}}

    assert window.new_project()
    assert tab.records.rows == [] and tab.free.free() == () and tab.modal.path is None
    assert window.open_project(path)
    assert tab.settings() == saved
    assert [r.path for r in tab.records.usable()] == records
    assert tab.free.highs["c_psi"].value() == 300.0
    assert not window.is_modified()

    # A bad settings section is refused, naming the key, and changes nothing.
    doc = window.current_project().settings
    doc["test_data"]["free"] = ["nope"]
    with pytest.raises(Exception, match="settings.test_data.free"):
        tab.check_settings(doc["test_data"], "p: settings.test_data", "1dof")


def test_a_model_change_rebuilds_the_free_parameters_and_reads_the_files_again(
        qtbot, window, tab, records):
    load(tab, records)
    params = window.tab("parameters")
    choose(params.model_field, "2dof")
    assert tab.model_field.value() == "2dof"
    m = get_model("2dof")
    assert list(tab.free.checks) == list(m.parameter_names)
    assert tab.records.names == tuple(n for n in ("V", "e", "Fz") if m.uses(n))
    assert all(r.problem or r.record is not None for r in tab.records.rows)


def test_every_control_has_a_tooltip_and_the_tab_fits_1024_by_640(qtbot, window, tab, records):
    load(tab, records)
    for w in tab.findChildren(QLineEdit) + tab.findChildren(QComboBox) + tab.findChildren(QPushButton):
        if isinstance(w.parent(), QComboBox):
            continue
        assert w.toolTip().strip(), f"{type(w).__name__} {getattr(w, 'text', lambda: '')()}"
    for f in tab.findChildren(NumberField):
        assert f.spec.description in f.toolTip() and (f.spec.unit or "no unit") in f.toolTip()
        assert "Allowed:" in f.toolTip()
    hint = tab.minimumSizeHint()
    assert hint.width() <= 1024 and hint.height() <= 640, hint
    window.resize(1024, 640)
    qtbot.waitUntil(lambda: window.width() == 1024)
    for b in (tab.fit_button, tab.use_button, tab.progress.cancel_button):
        top_left = b.mapTo(tab, b.rect().topLeft())
        bottom = top_left.y() + b.height()
        assert 0 <= top_left.y() and bottom <= tab.height() and top_left.x() + b.width() <= tab.width()


def test_bounds_follow_the_parameters_tab_until_the_parameter_is_free(qtbot, window, ui, tab):
    params = window.tab("parameters")
    ui.type_into(params.fields["c_psi"], "60")
    assert (tab.free.lows["c_psi"].value(), tab.free.highs["c_psi"].value()) == (6.0, 600.0)
    choose_free(ui, tab, ["c_psi"])
    ui.type_into(tab.free.highs["c_psi"], "400")
    ui.type_into(params.fields["c_psi"], "70")
    assert (tab.free.lows["c_psi"].value(), tab.free.highs["c_psi"].value()) == (6.0, 400.0)
