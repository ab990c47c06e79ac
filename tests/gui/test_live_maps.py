"""Live maps: a parameter moved on the Stable Region tab's slider, the map following it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lagesh.analysis.control.envelope import envelope_map
from lagesh.analysis.dynamics.simulation import simulate
from lagesh.analysis.stability.critical import critical_values
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.gui.live import LOG_FACTOR, slider_range
from lagesh.models import get_model
from lagesh.plotting.figures import fixed_caption


@pytest.fixture
def region(window):
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    for key, value in (("e_n", 101), ("V_n", 80)):
        tab.form[key].set_value(value)
    return tab


def drag_to(qtbot, region, u: float) -> None:
    """Hold the slider at position ``u`` and let the frame be drawn."""
    region.live.set_position(u, held=True)
    qtbot.waitUntil(lambda: not region.loop.pending, timeout=10_000)


def release(qtbot, region, u: float):  # type: ignore[no-untyped-def]
    with qtbot.waitSignal(region.resultShown, timeout=60_000) as blocker:
        region.live.set_position(u, held=False)
    return blocker.args[0]


def test_slider_ranges_log_for_stiffness_linear_for_signed_values():
    m = get_model("1dof")
    k = slider_range(m.spec("k_psi"), 100000.0)
    assert k.log and (k.lo, k.hi) == pytest.approx((100000 / LOG_FACTOR, 100000 * LOG_FACTOR))
    assert k.value(0.5) == pytest.approx(100000.0)  # the middle of a log range: the value
    assert k.value(k.position(31234.5)) == pytest.approx(31234.5)
    e = slider_range(m.spec("e"), 0.1)
    assert not e.log and (e.lo, e.hi) == pytest.approx((0.0, 0.2))
    neg = slider_range(m.spec("K"), -270.0)  # a negative value cannot be on a log scale
    assert not neg.log and neg.lo < -270 < neg.hi
    sigma = slider_range(m.spec("sigma"), 0.3)  # must be > 0: stays inside its bound
    assert sigma.log and sigma.lo > 0


def test_dragging_k_psi_redraws_the_map_in_place(qtbot, region, ui):
    ui.press(region, region.routh_button)
    assert region.live.name == "k_psi"  # the first fixed parameter of the 1dof model
    ax = region.plot.figure.axes[0]
    image = region._image
    assert ax.lines  # the exact boundary
    drag_to(qtbot, region, 0.2)
    k = region.live.value()
    assert k == pytest.approx(100000 * LOG_FACTOR ** (2 * 0.2 - 1), rel=1e-9)
    preview = region.result
    assert preview.extras.get("preview") and preview.fixed["k_psi"] == k
    expected = stability_map(get_model("1dof"), get_model("1dof").defaults(k_psi=k),
                             GridAxis("e", -0.1, 0.4, 101), GridAxis("V", 1, 200, 80))
    np.testing.assert_array_equal(preview.stable, expected.stable)
    assert 0 < preview.stable_percent < 100
    # The same figure, axes and image: new pixels and title, no new artist per frame.
    assert region.plot.figure.axes == [ax] and list(ax.images) == [image] and region._image is image
    assert not ax.lines  # the exact boundary of the other k_psi went
    headline = region.plot.figure._suptitle.get_text()  # the only text redrawn per frame
    assert headline.startswith(f"k_psi = {k:.6g} Nm/rad: stable {preview.stable_percent:.2f} %")
    assert "preview while k_psi moves" in ax.get_title() and "k_psi" not in \
        ax.get_title().split("\n", 1)[1]  # the caption: what stays fixed
    assert fixed_caption({"Fz": 9000.0}, get_model("1dof")) in ax.get_title()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "stability boundary (preview, from the grid)" in legend
    assert "Preview while k_psi" in region.summary.text()
    drag_to(qtbot, region, 0.3)
    assert region._image is image and region.result.fixed["k_psi"] > k
    assert not region.stale_note.isVisible() and not region.check_stale()


def test_moves_supersede_and_release_draws_the_exact_map(qtbot, region, ui):
    ui.press(region, region.routh_button)
    drag_to(qtbot, region, 0.4)
    frames = region.loop.frames
    for u in (0.41, 0.42, 0.43, 0.44):  # faster than frames can be drawn: one frame only
        region.live.set_position(u, held=True)
    qtbot.waitUntil(lambda: not region.loop.pending)
    assert region.loop.frames == frames + 1
    assert region.result.fixed["k_psi"] == pytest.approx(region.live.range.value(0.44))
    exact = release(qtbot, region, 0.44)
    assert not exact.extras.get("preview") and region.boundary is not None
    assert exact.fixed["k_psi"] == region.live.value()
    ax = region.plot.figure.axes[0]
    assert ax.lines and "preview" not in ax.get_title()  # the exact boundary is back
    # The Parameters tab is untouched: the moved value is this tab's own.
    assert region.session.value("k_psi") == 100000.0
    assert "k_psi" in region.live.overrides()


def test_a_move_cancels_the_exact_map_of_an_older_value(qtbot, region, ui):
    ui.press(region, region.routh_button)
    drag_to(qtbot, region, 0.7)
    region.live.set_position(0.7, held=False)  # release: the exact map starts...
    assert region.runner.busy
    drag_to(qtbot, region, 0.1)  # ...and a new drag supersedes it
    qtbot.wait(300)
    assert region.result.extras.get("preview")  # the older exact map never landed
    assert region.result.fixed["k_psi"] == pytest.approx(region.live.range.value(0.1))


def test_the_critical_speed_sentence_follows_the_slider(qtbot, region, ui):
    ui.press(region, region.routh_button)
    ui.click_data_point(region, 0.1325, 120.0)
    before = region.critical_label.text()
    drag_to(qtbot, region, 0.05)
    k = region.live.value()
    after = region.critical_label.text()
    assert after != before
    e = region.picked.values["e"]
    expected = critical_values(get_model("1dof"), get_model("1dof").defaults(k_psi=k, e=e, V=1.0),
                               "V", 1.0, 200.0)
    lo = expected.unstable_intervals[0][0]
    assert f"{lo:.4g}"[:4] in after  # the new onset speed is in the sentence
    assert region.critical[0].result.crossings == expected.crossings


def test_back_to_the_parameters_tab_value(qtbot, window, region, ui):
    ui.press(region, region.routh_button)
    drag_to(qtbot, region, 0.9)
    with qtbot.waitSignal(region.resultShown, timeout=60_000):
        region.live.reset_button.click()
    assert region.result.fixed["k_psi"] == 100000.0 and not region.live.overrides()
    # A value not moved here follows the Parameters tab.
    ui.type_into(window.tab("parameters").fields["k_psi"], "80000")
    assert region.live.value() == 80000.0
    assert region.live.range.value(0.5) == pytest.approx(80000.0)


def test_offers_the_models_fixed_parameters_not_the_axes(region):
    offered = region.live.choice.keys
    assert "e" not in offered() and "V" not in offered()
    assert offered()[0] == "k_psi"
    region.model_field.set_value("2dof")
    assert "k_delta" in offered() and "e" not in offered()
    region.plane_field.set_value("V-Fz")
    assert "e" in offered() and "Fz" not in offered()


def test_a_slow_frame_coarsens_the_next_to_fit_its_budget(qtbot, region, ui):
    ui.press(region, region.routh_button)
    region.budget.cost_per_point = 4 * region.budget.budget_s / (101 * 80)  # 4× too slow
    drag_to(qtbot, region, 0.6)
    assert region.result.n_points < 101 * 80 / 3  # every 2nd point in each direction
    assert region.result.x.n == 51 and region.result.y.n == 40
    assert region.result.x.lo == -0.1 and math.isclose(region.result.y.lo, 1.0)
    assert "every 2nd point in each direction" in region.summary.text()


def test_envelope_follows_a_moved_load_and_rests_exactly(qtbot, window, ui):
    ctrl = window.tab("controller_1dof")
    window.tab_widget.setCurrentWidget(ctrl)
    ui.press(ctrl, ctrl.envelope_button)
    plane = ctrl.envelope_inputs.plane
    offered = ctrl.live.choice.keys()
    assert plane.x not in offered and "Fz" in offered
    ctrl.live.choice.set_value("Fz")
    image = ctrl._env_image
    ctrl.live.set_position(0.8, held=True)
    qtbot.waitUntil(lambda: not ctrl.loop.pending)
    fz = ctrl.form.value("Fz")  # the operating point's own field holds the moved load
    assert fz == pytest.approx(ctrl.live.value(), rel=1e-5) and fz > 9000
    preview = ctrl.envelope
    assert preview.extras.get("preview") and preview.fixed["Fz"] == fz
    assert ctrl._env_image is image  # redrawn in place
    params = get_model("1dof").defaults(e=0.1325, V=120.0, Fz=fz)
    exact = envelope_map(get_model("1dof"), params, preview.x, preview.y)
    np.testing.assert_array_equal(preview.regions, exact.regions)
    assert f"Fz = {fz:.6g} N" in ctrl.plot.figure._suptitle.get_text()
    with qtbot.waitSignal(ctrl.resultShown, timeout=60_000):
        ctrl.live.set_position(0.8, held=False)
    assert not ctrl.envelope.extras.get("preview") and ctrl.envelope.fixed["Fz"] == fz
    assert not ctrl.check_stale()


def test_a_linear_run_follows_the_slider(qtbot, window, ui):
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    ui.press(stab, stab.run_button)
    axes = list(stab.plot.figure.axes)
    stab.live.choice.set_value("k_psi")
    stab.live.set_position(0.1, held=True)
    qtbot.waitUntil(lambda: not stab.loop.pending)
    k = stab.live.value()
    run = stab.last_run
    assert run.stability.model.name == "1dof" and stab.plot.figure.axes == axes  # drawn in place
    point = stab.point.values()  # e, V, Fz of this tab
    base = window.session.parameters("1dof").replace(**point)
    assert base.k_psi == 100000.0  # the Parameters tab keeps its own value
    expected = simulate(get_model("1dof"), base.replace(k_psi=k), psi0=0.1, t_end=1.0)
    np.testing.assert_allclose(run.simulation.state("psi"), expected.state("psi"), atol=1e-12)
    line = axes[0].lines[0]
    np.testing.assert_array_equal(line.get_ydata(), run.simulation.state("psi"))
    assert f"k_psi = {k:.6g} Nm/rad" in axes[0].get_title()
    assert not stab.check_stale()
    # A moved operating-point value is written into its field.
    stab.live.choice.set_value("V")
    stab.live.set_position(0.9, held=True)
    qtbot.waitUntil(lambda: not stab.loop.pending)
    assert stab.form.value("V") == pytest.approx(stab.live.value(), rel=1e-5)
    v = stab.form.value("V")
    expected = simulate(get_model("1dof"), base.replace(k_psi=k, V=v), psi0=0.1, t_end=1.0)
    np.testing.assert_allclose(stab.last_run.simulation.state("psi"), expected.state("psi"),
                               atol=1e-12)


def test_a_nonlinear_run_waits_for_the_slider_to_rest(qtbot, window, ui):
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    stab.kind_field.set_value("nonlinear")
    stab.form["t_end"].set_value(0.2)
    first = ui.press(stab, stab.run_button)
    stab.live.choice.set_value("k_psi")
    stab.live.set_position(0.3, held=True)
    qtbot.waitUntil(lambda: not stab.loop.pending)
    assert stab.last_run is first and "recomputed when the slider comes to rest" in \
        stab.summary.text()
    with qtbot.waitSignal(stab.resultShown, timeout=120_000) as blocker:
        stab.live.set_position(0.3, held=False)
    done = blocker.args[0]
    assert done is not first and done.simulation.nonlinear and not stab.check_stale()
    k = stab.live.value()
    assert stab.result_inputs()["parameter k_psi"][1] == f"{k:.10g} Nm/rad"
    params = window.session.parameters("1dof").replace(**stab.point.values(), k_psi=k)
    expected = simulate(get_model("1dof"), params, psi0=0.1, t_end=0.2, nonlinear=True)
    np.testing.assert_allclose(done.simulation.state("psi")[-1], expected.state("psi")[-1],
                               atol=1e-9)


def test_modes_view_tracks_the_modes_and_follows_the_slider(qtbot, window, ui):
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    stab.model_field.set_value("2dof")
    stab.point.set_values({"e": 0.1325, "Fz": 10000.0})
    result = ui.press(stab, stab.modes_button)
    assert stab.view == "modes" and result.name == "V" and result.values.size == 400
    assert [t.name for t in result.tracks] == ["yaw", "lateral", "tyre"]
    params = window.session.parameters("2dof").replace(e=0.1325, Fz=10000.0)
    cv = critical_values(get_model("2dof"), params, "V", 1.0, 200.0)
    assert [c.value for c in result.changes] == pytest.approx([c.value for c in cv.crossings])
    damping, frequency, locus = stab._mode_panels.axes
    assert "damping ratio" in damping.get_ylabel() and "Hz" in frequency.get_ylabel()
    assert "Re λ" in locus.get_xlabel()
    assert "Shimmies between V = 61.19 and 156.9 m/s" in stab.summary.text()
    offered = stab.live.choice.keys()
    assert "V" not in offered  # the swept parameter is not offered to move
    # The modes follow a moved stiffness, in the same panels.
    stab.live.choice.set_value("k_psi")
    stab.live.set_position(0.3, held=True)
    qtbot.waitUntil(lambda: not stab.loop.pending)
    k = stab.live.value()
    moved = stab.modes
    assert moved is not result and moved.fixed["k_psi"] == pytest.approx(k)
    assert list(stab._mode_panels.axes) == [damping, frequency, locus]
    cv = critical_values(get_model("2dof"), params.replace(k_psi=k), "V", 1.0, 200.0)
    assert [c.value for c in moved.changes] == pytest.approx([c.value for c in cv.crossings])
    assert not stab.check_stale()
    # A time-history input does not make the modes out of date; a modes input does.
    stab.form["t_end"].set_value(2.0)
    assert not stab.check_stale()
    stab.modes_axis.n.set_value(300)
    assert stab.check_stale()
