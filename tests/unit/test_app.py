"""lagesh.app: the use cases both shells call, checked against the analyses they stand on
(and free of Qt)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from lagesh.analysis.control.designs import design_controller
from lagesh.analysis.control.merit import compare_controllers
from lagesh.analysis.control.settings import ControllerSettings
from lagesh.analysis.progress import run
from lagesh.analysis.stability.boundary import map_boundary
from lagesh.analysis.stability.critical import critical_values, describe_unstable_intervals
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.stability.verdict import point_stability
from lagesh.analysis.sweep import GridAxis
from lagesh.app.compare import RunSettings, compare, comparison_document, refused_texts
from lagesh.app.maps import (
    MAP_SHARE,
    boundary_text,
    critical_lines,
    map_with_boundary,
    planes_of,
)
from lagesh.app.points import clicked_point, nearest_point
from lagesh.errors import LageshInputError
from lagesh.models import get_model, load_model_file

E = GridAxis("e", -0.1, 0.4, 51)
V = GridAxis("V", 1.0, 200.0, 40)

#: A plant with a mode no actuator moment reaches, growing at 2 1/s: no pole set helps.
STUCK_MODEL = """
[model]
name = "{name}"
title = "Yaw with a mode the actuator cannot move"
states = ["psi", "dpsi", "z"]
input = "M"

[parameters]
k_psi = {{ default = 100000, unit = "Nm/rad", description = "torsional spring rate" }}
c_psi = {{ default = 50, unit = "Nm s/rad", description = "torsional damping" }}
Iz = {{ default = 1, unit = "kg m²", description = "yaw moment of inertia", min = 0 }}
lam = {{ default = 2, unit = "1/s", description = "growth rate of the unreachable mode" }}

[equations]
psi = "dpsi"
dpsi = "(-k_psi*psi - c_psi*dpsi + M)/Iz"
z = "lam*z"
"""


def stuck_model(tmp_path, name: str = "app-stuck"):  # type: ignore[no-untyped-def]
    path = tmp_path / f"{name}.toml"
    path.write_text(STUCK_MODEL.format(name=name), encoding="utf-8")
    return load_model_file(path)


def test_map_with_boundary_is_the_map_and_its_boundary():
    m = get_model("1dof")
    steps = []
    gen = map_with_boundary(m, m.defaults(), E, V, "routh")
    while True:
        try:
            steps.append(next(gen))
        except StopIteration as stop:
            result = stop.value
            break
    assert steps == sorted(steps) and steps[-1] == 1.0
    assert max(f for f in steps if f < 1.0) <= MAP_SHARE  # the boundary is the last step
    expected = stability_map(m, m.defaults(), E, V, "routh")
    np.testing.assert_array_equal(result.map.stable, expected.stable)
    boundary = map_boundary(expected)
    assert result.boundary is not None and result.drawable_boundary is result.boundary
    assert result.boundary.summary() == boundary.summary()
    no_boundary = run(map_with_boundary(m, m.defaults(), E, V, "routh", boundary=False))
    assert no_boundary.boundary is None and no_boundary.boundary_problem == ""


def test_boundary_text_says_what_the_boundary_holds():
    m = get_model("1dof")
    result = run(map_with_boundary(m, m.defaults(), E, V, "routh"))
    digest = result.boundary.summary()
    lo, hi = digest["hopf_frequency_hz"]
    n = digest["curves"]["hopf"]
    text = boundary_text(result.boundary)
    assert text.startswith(f"{n} Hopf curve")
    assert f"shimmy onset at {lo:.1f}–{hi:.1f} Hz" in text
    assert "divergence" not in text  # the thesis's plane has none
    calm = run(map_with_boundary(m, m.defaults(), GridAxis("e", 0.3, 0.4, 11),
                                 GridAxis("V", 1.0, 20.0, 11), "routh"))
    assert boundary_text(calm.boundary) == "no stability change inside this plane"


def test_critical_lines_are_the_critical_values_through_the_point():
    m = get_model("1dof")
    result = stability_map(m, m.defaults(), E, V, "routh")
    values = {"e": 0.1325, "V": 85.0}
    along_v, along_e = critical_lines(result, values)
    speeds = critical_values(m, m.defaults(e=0.1325), "V", 1.0, 200.0)
    assert along_v.swept == "V" and along_v.held == "e"
    assert along_v.result.unstable_intervals == speeds.unstable_intervals
    assert along_v.title == "Critical speeds at e = 0.1325 m"
    assert along_v.sentence == describe_unstable_intervals(speeds)
    es = critical_values(m, m.defaults(V=85.0), "e", -0.1, 0.4)
    assert along_e.title == "Critical e at V = 85 m/s"
    assert along_e.result.unstable_intervals == es.unstable_intervals


def test_a_clicked_point_is_the_nearest_grid_point_with_its_verdict():
    m = get_model("1dof")
    result = stability_map(m, m.defaults(), E, V, "routh")
    values, grid_stable = nearest_point(result, 0.131, 84.0)
    ix = int(np.argmin(abs(result.x_values - 0.131)))
    iy = int(np.argmin(abs(result.y_values - 84.0)))
    assert values == {"e": result.x_values[ix], "V": result.y_values[iy]}
    assert grid_stable == bool(result.stable[iy, ix])
    report = clicked_point(result, 0.131, 84.0)
    ps = point_stability(m, m.defaults(**values))
    assert report.values == values and report.stability.stable == ps.stable
    np.testing.assert_allclose(report.stability.poles, ps.poles, rtol=1e-12)
    assert report.where == f"e = {values['e']:.6g} m, V = {values['V']:.6g} m/s"
    verdict = "stable" if ps.stable else "unstable (shimmy)"
    assert report.verdict_text.startswith(f"{verdict} — largest real part {ps.max_real:+.4g} 1/s")
    assert [c.result.unstable_intervals for c in report.critical] == \
        [c.result.unstable_intervals for c in critical_lines(result, values)]


def test_planes_are_those_the_model_has():
    assert [p.key for p in planes_of(get_model("1dof"))] == ["V-e", "V-Fz"]
    assert [p.key for p in planes_of(get_model("2dof"))] == ["V-e", "V-Fz"]


def test_compare_is_the_comparison_of_the_designs(tmp_path):
    m = get_model("1dof")
    p = m.defaults(e=0.1, V=100.0)
    settings = [ControllerSettings(k) for k in ("lqr", "place", "pid")]
    runs = RunSettings(psi0=0.1, t_end=0.5, moment_limit=2000.0)
    cmp = run(compare(m, p, settings, runs))
    expected = compare_controllers(m, p, settings, psi0=0.1, t_end=0.5, moment_limit=2000.0)
    assert cmp.merits == expected.merits and cmp.refused == {} and refused_texts(cmp) == []
    doc = comparison_document(cmp, runs)
    assert doc["model"] == "1dof" and doc["refused"] == {} and doc["moment_limit"] == 2000.0
    assert [r["kind"] for r in doc["controllers"]] == ["lqr", "place", "pid"]


def test_compare_leaves_out_pole_placement_where_a_mode_cannot_be_moved(tmp_path):
    m = stuck_model(tmp_path)
    p = m.defaults()
    cmp = run(compare(m, p, [ControllerSettings("place"), ControllerSettings("pid")],
                      RunSettings(t_end=0.2)))
    assert [r.design.kind for r in cmp.responses] == ["pid"]
    why = cmp.refused["place"]
    assert "cannot move the unstable mode(s) at 2 1/s" in why and "no pole set" in why
    assert refused_texts(cmp) == [f"pole placement is left out: {why}"]
    assert comparison_document(cmp, RunSettings(t_end=0.2))["refused"] == {"place": why}
    with pytest.raises(LageshInputError, match="not stabilisable"):
        design_controller(m, p, ControllerSettings("lqr"))  # LQR cannot either: it refuses


def test_the_application_layer_imports_no_qt_gui_or_cli():
    code = ("import sys; import lagesh.app.maps, lagesh.app.points, lagesh.app.compare; "
            "bad = [m for m in sys.modules if m.startswith(('PySide6', 'lagesh.gui', "
            "'lagesh.cli', 'matplotlib.pyplot'))]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    assert out.strip() == "[]"
