"""Bifurcation tab: the describing-function overlay, alone and against continuation."""

from __future__ import annotations

import pytest


@pytest.fixture
def bif(window):
    tab = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def _point(ui, tab, n: int) -> None:  # type: ignore[no-untyped-def]
    for key, text in (("e", "0.1325"), ("Fz", "10000"), ("sweep_min", "60"),
                      ("sweep_max", "180"), ("sweep_n", str(n))):
        ui.type_into(tab.form[key], text)


def _labels(tab) -> list[str]:  # type: ignore[no-untyped-def]
    (ax,) = [a for a in tab.plot.figure.axes if a.get_xlabel()]
    return [ln.get_label() for ln in ax.lines]


def test_describing_alone_then_over_continuation_with_the_difference(qtbot, bif, ui):
    _point(ui, bif, 7)
    described = ui.press(bif, bif.describing.button)
    assert len(described.cycles) == 5  # V = 80 … 160 (the Hopf points are 63.1, 170.05)
    assert all(c.stable for c in described.cycles)
    assert "stable cycles (describing function)" in _labels(bif)
    text = bif.summary.text()
    assert "Describing function" in text and "run Continue branches" in text
    ui.press(bif, bif.continue_button)
    ui.press(bif, bif.describing.button)
    labels = _labels(bif)
    assert "stable cycles (continuation)" in labels
    assert "stable cycles (describing function)" in labels
    comparison = bif.describing.described.comparison
    assert comparison is not None and comparison.matched >= 5
    assert comparison.max_amplitude_pct < 0.2  # measured 0.08 %
    assert "Against continuation:" in bif.summary.text()
    assert "amplitude differs by at most" in bif.summary.text()


def test_describing_map_over_the_amplitude_plane_equals_the_core(qtbot, bif, ui, window):
    import numpy as np

    from lagesh.analysis.dynamics.describing_map import describing_map
    from lagesh.analysis.sweep import GridAxis
    from lagesh.models import get_model

    bif.point.set_values({"Fz": 10000.0})
    for axis, (lo, hi, n) in ((bif.amp_x, (0.1, 0.16, 3)), (bif.amp_y, (50.0, 170.0, 4))):
        axis.min.set_value(lo)
        axis.max.set_value(hi)
        axis.n.set_value(n)
    result = ui.press(bif, bif.describing.map_button, timeout=120_000)
    assert bif.view == "amplitude" and bif.describing.map is result
    params = window.session.parameters("1dof").replace(Fz=10000.0)
    expected = describing_map(get_model("1dof"), params, GridAxis("e", 0.1, 0.16, 3),
                              GridAxis("V", 50.0, 170.0, 4))
    np.testing.assert_array_equal(result.code, expected.code)
    np.testing.assert_allclose(result.amplitude, expected.amplitude, rtol=1e-12)
    assert np.isfinite(result.amplitude).sum() >= 4  # cycles at V = 90, 130 m/s
    ax = bif.plot.figure.axes[0]
    assert "(m/s)" in ax.get_ylabel() and "(m)" in ax.get_xlabel()
    text = bif.summary.text()
    assert "Describing function" in text and "no bistable point" in text
    # Only the plane's inputs matter to it: a sweep field does not make it out of date.
    bif.sweep.n.set_value(11)
    assert not bif.check_stale()
    bif.amp_x.n.set_value(4)
    assert bif.check_stale()
