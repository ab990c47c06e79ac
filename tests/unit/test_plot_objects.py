"""Every draw function returns a Plot holding exactly what it drew: its Axes, the lines with
the result's data, the image of the result's values, the legend with its texts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.table import Table

from lagesh.analysis.control.designs import controlled_response, design_lqr
from lagesh.analysis.control.envelope import envelope_map
from lagesh.analysis.control.merit import compare_controllers, figures_of_merit
from lagesh.analysis.dynamics.amplitude_map import amplitude_map
from lagesh.analysis.dynamics.continuation import continuation
from lagesh.analysis.dynamics.limit_cycle import bifurcation, limit_cycle
from lagesh.analysis.dynamics.simulation import simulate
from lagesh.analysis.integration.verdict import LIMIT_CYCLE, SettleRule
from lagesh.analysis.stability.boundary import map_boundary
from lagesh.analysis.stability.maps import quick_stability_map, stability_map
from lagesh.analysis.stability.mode_tracks import mode_tracks
from lagesh.analysis.stability.study import StudyAxis, parameter_study
from lagesh.analysis.sweep import GridAxis
from lagesh.analysis.uncertainty.distributions import parse_vary
from lagesh.analysis.uncertainty.probability_map import probability_map
from lagesh.analysis.uncertainty.robust import robust_sweep
from lagesh.models import GearParameters, get_model
from lagesh.plotting import Plot
from lagesh.plotting.amplitude import draw_amplitude_map
from lagesh.plotting.continuation import draw_continuation, draw_cycle
from lagesh.plotting.control import (
    draw_actuator_moment,
    draw_comparison_figure,
    draw_comparison_moments,
    draw_comparison_responses,
    draw_controlled_response,
    draw_controller_figure,
    draw_envelope,
    draw_merit_table,
    draw_moment,
    draw_poles,
    merit_rows,
    show_envelope_preview,
)
from lagesh.plotting.dynamics import (
    draw_bifurcation,
    draw_limit_cycle,
    draw_time_history,
    update_time_history,
)
from lagesh.plotting.figures import new_figure
from lagesh.plotting.maps import (
    _MAP_RGBA,
    draw_boundaries,
    draw_stability_map,
    draw_study,
    map_codes,
    show_preview,
)
from lagesh.plotting.modes import (
    draw_damping,
    draw_frequency,
    draw_mode_sweep,
    draw_root_locus,
    redraw_mode_sweep,
)
from lagesh.plotting.uncertainty import (
    draw_probability,
    draw_probability_map,
    draw_robust_sweep,
    draw_sensitivity,
    draw_worst_case,
)

ONE, TWO = get_model("1dof"), get_model("2dof")


def valued(obj):
    """``obj`` with every ``model`` field a GearModel (transitional: results that still hold
    a model's name get the model itself, which plotting reads units and titles from)."""
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        if isinstance(obj, list | tuple) and any(dataclasses.is_dataclass(o) for o in obj):
            return type(obj)(valued(o) for o in obj)
        return obj
    changes = {}
    for f in dataclasses.fields(obj):
        if f.init:
            v = getattr(obj, f.name)
            new = get_model(v) if f.name == "model" and isinstance(v, str) else valued(v)
            if new is not v:
                changes[f.name] = new
    return dataclasses.replace(obj, **changes) if changes else obj


def axes_of(fig: Figure):
    return fig.add_subplot()


def texts(legend):
    return [t.get_text() for t in legend.get_texts()]


def xy(line):
    return tuple(np.asarray(d, dtype=float) for d in line.get_data())


def check_on(plot: Plot):
    """What a Plot holds is on its Axes (or is the figure's legend)."""
    assert isinstance(plot, Plot)
    for a in (*plot.lines, *plot.artists, *plot.images):
        assert a.axes in plot.axes or any(a in ax.child_axes for ax in plot.axes)
    for g in plot.legends:
        assert g in plot.figure.legends or any(g is ax.get_legend() for ax in plot.axes)


# --- maps -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def stability():
    m = valued(stability_map(ONE, GearParameters(Fz=10000.0), GridAxis("e", -0.1, 0.4, 41),
                             GridAxis("V", 1, 200, 30)))
    return m, valued(map_boundary(m, resolution=80))


def test_a_map_plot_holds_its_image_of_the_codes_and_its_legend(stability):
    m, boundary = stability
    fig = new_figure()
    ax = axes_of(fig)
    plot = draw_stability_map(ax, m)
    check_on(plot)
    assert plot.figure is fig and plot.axes == (ax,) and plot.ax is ax
    assert plot.images == (plot.image,) and plot.image is ax.images[0]
    np.testing.assert_array_equal(plot.image.get_array(), map_codes(m))
    assert plot.legend is ax.get_legend()
    assert texts(plot.legend) == ["stable", "unstable (shimmy)"]
    assert plot.lines == () and plot.colorbar is None
    curves = draw_boundaries(ax, boundary)
    check_on(curves)
    expected = [c for kind in ("hopf", "divergence") for bordering in (True, False)
                for c in boundary.select(kind, bordering)]
    assert len(curves.lines) == len(expected) > 0
    for line, c in zip(curves.lines, expected):
        np.testing.assert_array_equal(xy(line)[0], c.x)
        np.testing.assert_array_equal(xy(line)[1], c.y)
    # The boundaries' Plot holds the merged legend (the map's entries kept), not the old one.
    assert curves.legend is ax.get_legend() and curves.legend is not plot.legend
    assert texts(curves.legend)[:2] == ["stable", "unstable (shimmy)"]
    assert any(t.startswith("Hopf boundary (exact)") for t in texts(curves.legend))
    assert curves.image is None


def test_a_preview_shows_its_codes_in_the_plot_image(stability):
    m, _ = stability
    fig = new_figure()
    plot = draw_stability_map(axes_of(fig), m)
    preview = valued(quick_stability_map(ONE, GearParameters(Fz=12000.0),
                                         GridAxis("e", -0.1, 0.4, 21), GridAxis("V", 1, 200, 15)))
    changed = show_preview(plot, preview, "Fz", first=True)
    assert changed == [plot.image, fig._suptitle]
    np.testing.assert_array_equal(plot.image.get_array(), _MAP_RGBA[map_codes(preview, None, True)])
    assert fig._suptitle.get_text().startswith("Fz = 12000 N: stable")


def test_a_study_plot_holds_one_image_per_map_in_table_order():
    s = valued(parameter_study(ONE, GearParameters(Fz=10000.0), GridAxis("e", -0.1, 0.4, 11),
                               GridAxis("V", 1, 200, 10), StudyAxis("k_psi", (1e5, 5e4))))
    fig = new_figure(8, 8)
    plot = draw_study(fig, s)
    check_on(plot)
    assert len(plot.axes) == 2 and len(plot.images) == 2
    for ax, image, m in zip(plot.axes, plot.images, [row[0] for row in s.maps]):
        assert image.axes is ax
        np.testing.assert_array_equal(image.get_array(), m.stable.astype(np.uint8))
    assert plot.legends == tuple(fig.legends)
    assert texts(plot.legend) == ["stable", "unstable (shimmy)"]


# --- motion over time -------------------------------------------------------------


def test_a_time_history_plot_holds_one_line_per_state_with_the_simulated_data():
    sim = valued(simulate(TWO, GearParameters(e=0.1325, V=100.0), psi0=0.05, t_end=0.3))
    fig = new_figure(8, 7)
    plot = draw_time_history(fig, sim, "verdict")
    check_on(plot)
    names = ["psi", "delta", "y1"]
    assert len(plot.axes) == len(plot.lines) == 3
    for ax, line, name in zip(plot.axes, plot.lines, names):
        assert line.axes is ax
        np.testing.assert_array_equal(xy(line)[0], sim.t)
        np.testing.assert_array_equal(xy(line)[1], sim.state(name))
    other = valued(simulate(TWO, GearParameters(e=0.14, V=100.0), psi0=0.05, t_end=0.3))
    assert update_time_history(plot, other, "other")
    np.testing.assert_array_equal(xy(plot.lines[0])[1], other.state("psi"))


@pytest.fixture(scope="module")
def sweep_of_cycles():
    return valued(bifurcation(ONE, GearParameters(e=0.1325), GridAxis("V", 70, 130, 3),
                              SettleRule(psi0=0.05, t_max=3.0), workers=1))


def test_a_bifurcation_plot_holds_its_points_and_legend(sweep_of_cycles):
    b = sweep_of_cycles
    ax = axes_of(new_figure())
    plot = draw_bifurcation(ax, b)
    check_on(plot)
    assert plot.legend is ax.get_legend()
    assert "decays to rest" in texts(plot.legend)
    decayed = [ln for ln in plot.lines if ln.get_label() == "decays to rest"]
    (line,) = decayed
    np.testing.assert_array_equal(xy(line)[0], b.values[b.status == "decayed"])
    assert [ln.get_linestyle() for ln in plot.lines].count("--") == 2  # the Hopf speeds


def test_a_limit_cycle_plot_holds_both_panels_data():
    r = valued(limit_cycle(ONE, GearParameters(e=0.1325, V=100.0), SettleRule(t_max=2.0)))
    plot = draw_limit_cycle(new_figure(), r)
    check_on(plot)
    a1, a2 = plot.axes
    np.testing.assert_array_equal(xy(plot.lines[0])[1], r.window_amplitudes)
    (last,) = [ln for ln in plot.lines if ln.axes is a2]
    np.testing.assert_array_equal(xy(last)[1], r.psi_last)
    assert plot.legends == (a1.get_legend(),)


@pytest.fixture(scope="module")
def continued():
    return valued(continuation(ONE, GearParameters(e=0.1325), "V", 80.0, 130.0))


def test_a_continuation_plot_holds_its_branches_and_only_its_own_layers(continued,
                                                                        sweep_of_cycles):
    c = continued
    ax = axes_of(new_figure(9, 5.5))
    plot = draw_continuation(ax, c)
    check_on(plot)
    assert any(ln.get_label() == "stable cycles (continuation)" for ln in plot.lines) or \
        any(ln.get_label() == "unstable cycles (continuation)" for ln in plot.lines)
    assert plot.legend is ax.get_legend()
    assert texts(plot.legend) == [str(h.get_label()) for h in plot.legend.legend_handles]
    ax = axes_of(new_figure(9, 5.5))
    sweep = draw_bifurcation(ax, sweep_of_cycles)
    over = draw_continuation(ax, c, over_simulation=True)
    assert not set(map(id, sweep.lines)) & set(map(id, over.lines))
    assert set(map(id, sweep.lines)) | set(map(id, over.lines)) == set(map(id, ax.lines))


def test_a_cycle_plot_holds_the_orbit_and_its_multipliers(continued):
    branch = next(iter(continued.relevant_branches))
    orbit = continued.orbit(branch.points[2])
    plot = draw_cycle(new_figure(9, 5), orbit, "V", "m/s")
    check_on(plot)
    a1, a2 = plot.axes
    assert plot.lines[0].axes is a1
    np.testing.assert_array_equal(xy(plot.lines[0])[1], orbit.states[orbit.yaw])
    assert plot.legends == (a2.get_legend(),)
    assert texts(plot.legend)[0] == "trivial (≈ 1)"


def test_an_amplitude_map_plot_holds_its_degrees_image_and_colour_bar():
    r = valued(amplitude_map(ONE, GearParameters(), GridAxis("e", 0.05, 0.3, 5),
                             GridAxis("V", 40, 200, 4), SettleRule(psi0=0.05, t_max=2.0),
                             workers=1))
    fig = new_figure(9, 6.5)
    ax = axes_of(fig)
    plot = draw_amplitude_map(ax, r)
    check_on(plot)
    assert len(plot.images) == 2 and plot.image is ax.images[1]
    degrees = np.degrees(np.where(r.code == LIMIT_CYCLE, r.amplitude, np.nan))
    np.testing.assert_array_equal(np.ma.filled(plot.image.get_array(), np.nan), degrees)
    assert plot.colorbar is not None and plot.colorbar.ax in fig.axes
    assert plot.colorbar.ax not in plot.axes
    assert "(°)" in plot.colorbar.ax.get_ylabel()
    assert plot.legend is ax.get_legend()


# --- modes ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def modes():
    values = GridAxis("V", 1, 200, 40).values
    return (valued(mode_tracks(TWO, GearParameters(e=0.1325, Fz=10000.0), "V", values)),
            valued(mode_tracks(TWO, GearParameters(e=0.14, Fz=10000.0), "V", values)))


def test_the_mode_panels_hold_each_track(modes):
    r, _ = modes
    plot = draw_damping(axes_of(new_figure()), r)
    check_on(plot)
    named = {ln.get_label(): ln for ln in plot.lines}
    for t in r.tracks:
        if t.name in named:
            np.testing.assert_array_equal(
                xy(named[t.name])[1], np.where(t.oscillatory, t.damping_ratio, np.nan))
    assert plot.legend is plot.ax.get_legend()
    plot = draw_frequency(axes_of(new_figure()), r)
    check_on(plot)
    assert plot.legends == ()
    plot = draw_root_locus(axes_of(new_figure()), r)
    check_on(plot)
    scatters = [a for a in plot.artists if isinstance(a, PathCollection)]
    assert len(scatters) == sum(bool(np.any(t.exists)) for t in r.tracks)


def test_the_mode_sweep_plot_holds_three_panels_the_figure_legend_and_colour_bar(modes):
    r, other = modes
    fig = new_figure(13, 7.5)
    plot = draw_mode_sweep(fig, r)
    check_on(plot)
    damping, frequency, locus = plot.axes
    assert plot.legends == tuple(fig.legends)
    assert texts(plot.legend)[:2] == ["yaw", "lateral"]
    assert plot.colorbar is not None and "V (m/s)" in plot.colorbar.ax.get_ylabel()
    assert plot.colorbar.mappable.axes is locus and "Hz" in frequency.get_ylabel()
    assert {ln.get_label() for ln in plot.lines if ln.axes is damping} >= {"yaw", "lateral"}
    again = redraw_mode_sweep(plot, other)
    check_on(again)
    assert again.axes == plot.axes and again.colorbar is plot.colorbar
    assert again.legend is plot.legend
    assert all(ln.axes is not None for ln in again.lines)
    assert not set(map(id, again.lines)) & set(map(id, plot.lines))


# --- control ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def response():
    design = design_lqr(TWO, GearParameters(e=0.1325, V=100.0))
    resp = valued(controlled_response(design, psi0=0.05, t_end=0.4, moment_limit=300.0))
    return resp, figures_of_merit(resp)


def test_the_controller_panels_hold_the_responses_poles_and_moments(response):
    resp, merit = response
    plot = draw_controlled_response(axes_of(new_figure()), resp)
    check_on(plot)
    without, with_ = plot.lines
    np.testing.assert_array_equal(xy(without)[1], resp.open_loop.yaw)
    np.testing.assert_array_equal(xy(with_)[1], resp.closed_loop.yaw)
    assert texts(plot.legend) == ["without controller", "with controller"]
    plot = draw_poles(axes_of(new_figure()), resp.design)
    check_on(plot)
    open_, closed = [a for a in plot.artists if isinstance(a, PathCollection)]
    np.testing.assert_array_equal(open_.get_offsets()[:, 0], resp.design.open_loop_poles.real)
    np.testing.assert_array_equal(closed.get_offsets()[:, 1], resp.design.closed_loop_poles.imag)
    for draw in (lambda ax: draw_moment(ax, resp), lambda ax: draw_actuator_moment(ax, resp)):
        plot = draw(axes_of(new_figure()))
        check_on(plot)
        moment = [ln for ln in plot.lines if ln.get_label() in ("actuator moment",
                                                               "delivered moment")]
        np.testing.assert_array_equal(xy(moment[0])[1], resp.moment)
    plot = draw_controller_figure(new_figure(8, 11), resp, merit)
    check_on(plot)
    assert len(plot.axes) == 3 and len(plot.legends) == 3
    assert plot.legend is plot.axes[0].get_legend()


@pytest.fixture(scope="module")
def comparison():
    return valued(compare_controllers(TWO, GearParameters(e=0.1325, V=100.0), psi0=0.05,
                                      t_end=0.4))


def test_the_comparison_plots_hold_each_controller(comparison):
    cmp = comparison
    plot = draw_comparison_responses(axes_of(new_figure()), cmp)
    check_on(plot)
    assert len(plot.lines) == 1 + len(cmp.responses)
    for line, resp in zip(plot.lines[1:], cmp.responses):
        np.testing.assert_array_equal(xy(line)[1], resp.closed_loop.yaw)
    assert texts(plot.legend) == ["without controller", *(r.design.label for r in cmp.responses)]
    plot = draw_comparison_moments(axes_of(new_figure()), cmp)
    check_on(plot)
    for line, resp in zip(plot.lines, cmp.responses):
        np.testing.assert_array_equal(xy(line)[1], resp.moment)
    plot = draw_merit_table(axes_of(new_figure()), cmp)
    check_on(plot)
    (table,) = plot.artists
    assert isinstance(table, Table)
    header, rows = merit_rows(cmp)
    cells = table.get_celld()
    assert [cells[0, c].get_text().get_text() for c in range(len(header))] == header
    assert [cells[1, c].get_text().get_text() for c in range(len(header))] == rows[0]
    plot = draw_comparison_figure(new_figure(8, 11), cmp)
    check_on(plot)
    assert len(plot.axes) == 3 and any(isinstance(a, Table) for a in plot.artists)


def test_an_envelope_plot_holds_its_regions_image(response):
    params = GearParameters(e=0.1325, V=100.0)
    env = valued(envelope_map(TWO, params, GridAxis("e", -0.1, 0.4, 21),
                              GridAxis("V", 1, 200, 15)))
    fig = new_figure(8, 6.5)
    plot = draw_envelope(axes_of(fig), env)
    check_on(plot)
    np.testing.assert_array_equal(plot.image.get_array(), env.regions)
    assert len(texts(plot.legend)) >= 4
    changed = show_envelope_preview(plot, env, "Fz", first=True)
    assert changed[0] is plot.image and changed[-1] is fig._suptitle


# --- uncertainty ------------------------------------------------------------------


@pytest.fixture(scope="module")
def robust():
    p = GearParameters(e=0.1325, Fz=10000.0)
    vary = [parse_vary("k_psi=pm:20%", ONE, p)]
    return valued(robust_sweep(ONE, p, GridAxis("V", 1, 200, 12), vary, 32, 1))


def test_the_robust_panels_hold_the_probability_and_the_worst_case(robust):
    r = robust
    plot = draw_probability(axes_of(new_figure()), r)
    check_on(plot)
    (line,) = [ln for ln in plot.lines if ln.get_label().startswith("probability")]
    np.testing.assert_array_equal(xy(line)[1], r.probability)
    plot = draw_worst_case(axes_of(new_figure()), r)
    check_on(plot)
    (worst,) = [ln for ln in plot.lines if ln.get_label() == "worst sample"]
    np.testing.assert_array_equal(xy(worst)[1], r.worst_real)
    plot = draw_sensitivity(axes_of(new_figure()), r)
    check_on(plot)
    plot = draw_robust_sweep(new_figure(13, 7.5), r)
    check_on(plot)
    assert len(plot.axes) == 3 and plot.legends == tuple(plot.figure.legends)
    assert "probability" in " ".join(texts(plot.legend))


def test_a_probability_map_plot_holds_its_image_and_colour_bar():
    p = GearParameters(Fz=10000.0)
    r = valued(probability_map(ONE, p, GridAxis("e", -0.1, 0.4, 9), GridAxis("V", 1, 200, 7),
                               [parse_vary("k_psi=pm:20%", ONE, p)], 16, 1))
    fig = new_figure(9, 6.5)
    plot = draw_probability_map(axes_of(fig), r, valued(map_boundary(r.deterministic)))
    check_on(plot)
    np.testing.assert_array_equal(plot.image.get_array(), r.probability)
    assert plot.colorbar is not None and "probability" in plot.colorbar.ax.get_ylabel()

