"""Stable Region, beyond the thesis: exact boundary on every map, critical speeds of a clicked
point in words, and a custom plane of any two parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from lagesh.analysis.stability.boundary import map_boundary, stability_boundary
from lagesh.analysis.stability.critical import critical_values, describe_unstable_intervals
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.gui.tabs.sweep_fields import default_range
from lagesh.models import GearParameters, get_model, model_parameters
from lagesh.plotting.maps import KIND_COLORS
from tests.gui.helpers import choose


@pytest.fixture
def region(window):
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def boundary_lines(ax, kind: str):  # type: ignore[no-untyped-def]
    colour = to_rgba(KIND_COLORS[kind])
    return [ln for ln in ax.lines if to_rgba(ln.get_color()) == colour]


def test_every_map_draws_its_exact_boundary(qtbot, region, ui):
    result = ui.press(region, region.routh_button)
    expected = map_boundary(result)
    b = region.boundary
    assert b is not None and b.x_name == "e" and b.y_name == "V"
    assert len(b.curves) == len(expected.curves) >= 1
    (ax,) = region.plot.figure.axes
    lines = boundary_lines(ax, "hopf")
    assert len(lines) == len(b.select("hopf"))
    for line, curve in zip(lines, b.select("hopf")):
        x, y = line.get_data()
        np.testing.assert_allclose(x, curve.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(y, curve.y, rtol=0, atol=1e-12)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("Hopf boundary (exact)") for t in labels)
    assert "Exact boundary" in region.summary.text() and "Hopf curve" in region.summary.text()
    # The eigenvalue map gets the same boundary: it does not depend on the map's method or grid.
    ui.press(region, region.eigen_button)
    np.testing.assert_allclose(region.boundary.points(), b.points(), rtol=0, atol=1e-12)


def test_divergence_and_hopf_are_labelled_by_kind(qtbot, region, ui):
    # e–Fz: c3 = 0 on e = (C_m − k_psi/Fz)/C_f, a divergence curve (DESIGN.md §2's 1-DOF).
    choose(region.plane_field, "custom")
    choose(region.custom["x"].choice, "e")
    choose(region.custom["y"].choice, "Fz")
    ui.type_into(region.form["x_min"], "-1")
    ui.type_into(region.form["x_n"], "141")
    ui.type_into(region.form["y_n"], "101")
    result = ui.press(region, region.routh_button)
    assert (result.x.name, result.y.name) == ("e", "Fz")
    b = region.boundary
    expected = stability_boundary(get_model("1dof"), GearParameters(), GridAxis("e", -1, 0.4, 2),
                                  GridAxis("Fz", 0, 50000, 2))
    assert b.counts() == expected.counts()
    assert b.counts()["divergence"] > 0 and b.counts()["hopf"] > 0
    ax = region.plot.figure.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[:2] == ["stable", "unstable (shimmy)"]
    assert "divergence boundary (exact)" in labels
    assert any(t.startswith("Hopf boundary (exact)") for t in labels)
    assert boundary_lines(ax, "divergence") and boundary_lines(ax, "hopf")
    assert "divergence curve" in region.summary.text()


def test_clicked_point_gives_the_critical_speeds_in_words(qtbot, region, ui):
    ui.type_into(region.form["e_n"], "201")  # e = 0.1325 m is then a grid point
    ui.press(region, region.routh_button)
    ui.click_data_point(region, 0.1325, 100.0)
    picked = region.picked
    assert picked.values["e"] == pytest.approx(0.1325, abs=1e-12)
    speeds = critical_values(get_model("1dof"), GearParameters(e=picked.values["e"]), "V", 1.0, 200.0)
    sentence = describe_unstable_intervals(speeds)
    assert sentence == ("Shimmies between V = 87.67 and 120.7 m/s (55.1–56.4 Hz); "
                        "stable elsewhere in 1–200 m/s.")
    along_v, along_e = region.critical
    assert along_v.swept == "V" and along_v.held == "e"
    np.testing.assert_allclose(along_v.result.unstable_intervals, speeds.unstable_intervals,
                               rtol=1e-12)
    text = region.critical_label.text()
    assert "Critical speeds at e = 0.1325 m:" in text and sentence in text
    # …and along e at the clicked speed.
    v = picked.values["V"]
    es = critical_values(get_model("1dof"), GearParameters(V=v), "e", -0.1, 0.4)
    assert along_e.swept == "e" and describe_unstable_intervals(es) in text
    assert f"Critical e at V = {v:.6g} m/s:" in text


def test_custom_plane_k_psi_v_equals_the_core_map(qtbot, region, ui):
    choose(region.plane_field, "custom")
    assert region.custom["x"].name == "k_psi" and region.custom["y"].name == "V"
    assert region.form["x_min"].isVisible() and not region.form["e_min"].isVisible()
    ui.type_into(region.form["x_min"], "10000")
    ui.type_into(region.form["x_max"], "150000")
    ui.type_into(region.form["x_n"], "141")
    ui.type_into(region.form["y_n"], "120")
    assert "141 × 120 = 16,920 points" in region.points_label.text()
    result = ui.press(region, region.eigen_button)
    expected = stability_map(get_model("1dof"), GearParameters(), GridAxis("k_psi", 10000, 150000, 141),
                             GridAxis("V", 1, 200, 120), "eigen")
    np.testing.assert_array_equal(result.stable, expected.stable)
    assert result.stable_percent == expected.stable_percent
    ax = region.plot.figure.axes[0]
    assert ax.get_xlabel() == "torsional (yaw) spring rate k_psi (Nm/rad)"
    assert "e = 0.05 m" in ax.get_title() and "k_psi" not in ax.get_title().split("\n", 1)[1]
    # A k_psi point cannot go to the Stability tab (it sets e, V, Fz only): say so, don't drop it.
    ui.click_data_point(region, 50000.0, 100.0)
    assert not region.to_stability_button.isEnabled()
    assert "k_psi" in region.to_stability_button.toolTip()
    assert "Critical speeds at k_psi = 50000 Nm/rad" in region.critical_label.text()


def test_picking_a_parameter_starts_from_its_own_range(qtbot, region):
    choose(region.plane_field, "custom")
    choose(region.custom["x"].choice, "sigma")
    lo, hi, _n = default_range("sigma")
    assert (region.form.value("x_min"), region.form.value("x_max")) == (lo, hi)
    assert lo > 0  # a positive-only parameter starts from a positive range
    assert "sigma (m)" in region._custom_labels["x"].text()


def test_the_axis_choices_list_the_model_s_parameters(qtbot, region):
    x = region.custom["x"].choice
    assert x.keys() == [s.name for s in model_parameters("1dof")]
    assert x.findData("lg") < 0  # a 2-DOF parameter is not offered on the 1-DOF model
    region.model_field.set_value("2dof")
    assert x.keys() == [s.name for s in model_parameters("2dof")]
    choose(region.plane_field, "custom")
    choose(x, "lg")
    region.model_field.set_value("1dof")  # lg is gone: the axis falls back to its default
    assert region.custom["x"].name == "k_psi"
    assert (region.form.value("x_min"), region.form.value("x_max")) == default_range("k_psi")[:2]


def test_a_project_file_with_an_axis_the_model_lacks_is_refused(qtbot, window, region, tmp_path):
    path = tmp_path / "lg.lagesh.json"
    assert window.save_project(path)
    doc = json.loads(path.read_text())
    doc["settings"]["stable_region"].update(plane="custom", x_param="lg")
    path.write_text(json.dumps(doc))
    before = window.snapshot()
    assert not window.open_project(path)
    message = window.statusBar().currentMessage()
    assert "settings.stable_region.x_param: lg is not a parameter of the 1dof model" in message
    assert "its parameters: k_psi" in message
    assert window.snapshot() == before


@pytest.mark.parametrize(
    ("x", "y", "edits", "message", "marked"),
    [
        ("V", "V", {}, "x and y must be different parameters", ["y_param"]),
        ("V", "e", {"x_min": "0"}, "V range starts at 0; allowed: a finite number > 0 (m/s)", ["x_min", "x_max"]),
        ("sigma", "V", {"x_min": "-0.1"}, "sigma range starts at -0.1", ["x_min", "x_max"]),
        ("e", "V", {"x_min": "0.5"}, "MIN < MAX", ["x_min", "x_max"]),
    ],
)
def test_custom_axes_are_validated(qtbot, region, ui, x, y, edits, message, marked):
    choose(region.plane_field, "custom")
    for which, name in (("x", x), ("y", y)):
        choose(region.custom[which].choice, name)
    for key, text in edits.items():
        ui.type_into(region.form[key], text)
    ui.click(region.routh_button)
    assert not region.runner.busy and region.result is None
    assert message in region.message.text()
    for key in marked:
        field = region.form[key]
        if key.endswith("_param"):
            assert field.hasFocus()
        else:
            assert field.property("invalid") is True and message in field.error()
