"""Bifurcation tab: the amplitude map over a plane, as `lagesh amplitude-map`."""

from __future__ import annotations

import numpy as np

from lagesh.analysis.dynamics.amplitude_map import amplitude_map
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.sweep import GridAxis
from lagesh.models import get_model


def test_amplitude_map_equals_the_core_and_marks_every_verdict(qtbot, window, ui):
    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    bif.point.set_values({"Fz": 10000.0})  # the thesis's load: a wide shimmy region
    for axis, (lo, hi, n) in ((bif.amp_x, (0.05, 0.25, 12)), (bif.amp_y, (60.0, 180.0, 10))):
        axis.min.set_value(lo)
        axis.max.set_value(hi)
        axis.n.set_value(n)
    bif.t_max_field.set_value(10.0)
    result = ui.press(bif, bif.amplitude_button, timeout=300_000)
    assert bif.view == "amplitude"
    params = window.session.parameters("1dof").replace(Fz=10000.0)
    expected = amplitude_map(get_model("1dof"), params, GridAxis("e", 0.05, 0.25, 12),
                             GridAxis("V", 60.0, 180.0, 10), SettleRule(t_max=10.0), workers=1)
    np.testing.assert_array_equal(result.code, expected.code)
    np.testing.assert_array_equal(result.amplitude, expected.amplitude)
    counts = result.counts()
    assert counts.get("limit cycle", 0) > 0 and counts.get("decayed", 0) > 0
    assert np.all(np.isnan(result.amplitude[result.status == "not settled"]))
    ax = bif.plot.figure.axes[0]
    assert "(m/s)" in ax.get_ylabel() and "(m)" in ax.get_xlabel()
    assert "limit cycle" in bif.summary.text()
    # Only the plane's inputs matter to it: a sweep field does not make it out of date.
    bif.sweep.n.set_value(11)
    assert not bif.check_stale()
    bif.amp_x.n.set_value(13)
    assert bif.check_stale()


def test_the_track_method_is_offered_and_equals_the_core(qtbot, window, ui):
    """Method ▸ track: the same map as the core's track_map (its points tracked by shooting,
    the rest simulated), said so in the summary."""
    from lagesh.analysis.dynamics.amplitude_track import track_map

    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    bif.point.set_values({"Fz": 19000.0})
    for axis, (lo, hi, n) in ((bif.amp_x, (0.0, 0.3, 9)), (bif.amp_y, (20.0, 200.0, 8))):
        axis.min.set_value(lo)
        axis.max.set_value(hi)
        axis.n.set_value(n)
    bif.t_max_field.set_value(8.0)
    bif.amp_method.set_value("track")
    result = ui.press(bif, bif.amplitude_button, timeout=300_000)
    assert result.method == "track" and result.notes["tracked"] > 0
    params = window.session.parameters("1dof").replace(Fz=19000.0)
    expected = track_map(get_model("1dof"), params, GridAxis("e", 0.0, 0.3, 9),
                         GridAxis("V", 20.0, 200.0, 8), SettleRule(t_max=8.0), workers=1)
    np.testing.assert_array_equal(result.code, expected.code)
    np.testing.assert_array_equal(result.amplitude, expected.amplitude)
    assert "by tracking cycles" in bif.summary.text()
    assert f"{result.notes['tracked']:,} points tracked" in bif.summary.text()
    # The method is one of the map's inputs: changing it makes the shown map out of date.
    bif.amp_method.set_value("simulate")
    assert bif.check_stale()
