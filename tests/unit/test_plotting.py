"""The beyond-the-thesis figures draw on a plain Figure (no pyplot) with the expected legends."""

import numpy as np

from lagesh.analysis.dynamics.limit_cycle import bifurcation, limit_cycle
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.stability.boundary import map_boundary
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.stability.study import StudyAxis, parameter_study
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearParameters, get_model
from lagesh.plotting.dynamics import draw_bifurcation, draw_limit_cycle
from lagesh.plotting.figures import new_figure
from lagesh.plotting.maps import draw_boundaries, draw_stability_map, draw_study
from tests.unit.test_plot_objects import valued


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_boundaries_join_the_map_legend():
    m = valued(stability_map(get_model("2dof"), GearParameters(e=0.1325, Fz=10000.0),
                             GridAxis("c_delta", -20000, 300, 60), GridAxis("V", 1, 200, 50)))
    fig = new_figure()
    ax = fig.add_subplot()
    draw_stability_map(ax, m)
    draw_boundaries(ax, valued(map_boundary(m, resolution=120)))
    texts = legend_texts(ax)
    assert texts[:2] == ["stable", "unstable (shimmy)"]
    assert any(t.startswith("Hopf boundary (exact)") for t in texts)
    assert any(t.startswith("Hopf crossing of a further mode") for t in texts)
    fig.canvas.draw()


def test_study_grid():
    s = valued(parameter_study(get_model("1dof"), GearParameters(Fz=10000.0),
                               GridAxis("e", -0.1, 0.4, 21), GridAxis("V", 1, 200, 20),
                               StudyAxis("k_psi", (1e5, 7.5e4, 5e4))))
    fig = new_figure(8, 8)
    axes = draw_study(fig, s).axes
    assert len(axes) == 3
    assert "stable" in axes[0].get_title() and "vs k_psi = 100000" in axes[1].get_title()
    fig.canvas.draw()


def test_bifurcation_and_limit_cycle_figures():
    b = valued(bifurcation(get_model("1dof"), GearParameters(e=0.1325), GridAxis("V", 70, 130, 3),
                           SettleRule(psi0=0.05, t_max=3.0), workers=1))
    fig = new_figure()
    ax = fig.add_subplot()
    draw_bifurcation(ax, b)
    texts = legend_texts(ax)
    assert "linear stability change (exact)" in texts and "decays to rest" in texts
    assert len([ln for ln in ax.lines if ln.get_linestyle() == "--"]) == 2  # two Hopf speeds
    fig.canvas.draw()
    r = valued(limit_cycle(get_model("1dof"), GearParameters(e=0.1325, V=100.0),
                           SettleRule(t_max=2.0)))
    fig = new_figure()
    a1, a2 = draw_limit_cycle(fig, r).axes
    assert "not settled" in a1.get_title()
    assert np.array_equal(a2.lines[0].get_ydata(), r.psi_last)
    fig.canvas.draw()
