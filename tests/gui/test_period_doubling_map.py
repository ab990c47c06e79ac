"""Period-doubling and torus curves continued in two parameters, drawn on the Stable Region
map with the bistable region (the same drawing as ``lagesh map --bistable``)."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.dynamics.branch import BranchFollower, ContinuationSettings
from lagesh.analysis.dynamics.special_curves import CurveTracer, traced
from lagesh.analysis.progress import run
from tests.gui.helpers import choose, custom_plane, open_model_copy

PD = Path(__file__).parents[1] / "unit" / "model_files" / "pd_normal_form.toml"
_NAMES = itertools.count()


def _open_pd(window, dialogs, tmp_path) -> str:  # type: ignore[no-untyped-def]
    return open_model_copy(window, dialogs, tmp_path, PD, "pd-normal-form", f"pd-{next(_NAMES)}")


def _pd_curve(model):  # type: ignore[no-untyped-def]
    params = model.defaults(nu=0.3)
    fo = BranchFollower(model, params, "mu", -0.2, 0.7,
                        ContinuationSettings(dense_cycles=0, max_points=40))
    base = run(fo.follow_from(fo.correct_at(np.array([0.1, 0.0, 0.0]), 0.1, 0.0), None))
    (sp,) = [s for s in base.special if s.kind == "period-doubling"]
    return run(traced(CurveTracer(model, params, "nu", "mu", (-0.6, 0.6), (-0.2, 0.7),
                                  "period-doubling").trace(sp.x0, sp.period, sp.value, 0.3,
                                                           1e-3)))


def test_period_doubling_curves_are_drawn_on_the_map_with_their_legend(qtbot, window, dialogs,
                                                                       ui, tmp_path):
    name = _open_pd(window, dialogs, tmp_path)
    region_tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(region_tab)
    choose(region_tab.model_field, name)
    custom_plane(ui, region_tab, ("nu", -0.6, 0.6, 25), ("mu", -0.2, 0.7, 31))
    result = ui.press(region_tab, region_tab.routh_button)
    ui.press(region_tab, region_tab.bistable_button)  # no Hopf point: the lines find no cycle
    region = region_tab.region
    assert region is not None and region.special_curves == ()
    curve = _pd_curve(result.model)
    assert curve is not None
    region_tab.show_map(result, region_tab.boundary, dataclasses.replace(
        region, special_curves=(curve,)))
    ax = region_tab.plot.figure.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "period doubling of cycles (continued)" in labels
    assert "torus (Neimark–Sacker) of cycles (continued)" not in labels
    drawn = [ln for ln in ax.get_lines() if np.array_equal(ln.get_xdata(), curve.x)]
    assert len(drawn) == 1 and np.array_equal(drawn[0].get_ydata(), curve.y)
    assert "1 period-doubling curve(s)" in region_tab.summary.text()
    region_tab.plot.figure.savefig(tmp_path / "map.png")


@pytest.mark.slow
def test_the_bifurcation_tab_shows_the_period_doubled_branches(qtbot, window, dialogs, ui,
                                                               tmp_path):
    name = _open_pd(window, dialogs, tmp_path)
    params = window.tab("parameters")
    window.tab_widget.setCurrentWidget(params)
    choose(params.model_field, name)
    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    choose(bif.sweep.choice, "mu")
    ui.type_into(bif.form["sweep_min"], "-0.5")
    ui.type_into(bif.form["sweep_max"], "0.7")
    cont = ui.press(bif, bif.continue_button)
    doubled = [b for b in cont.relevant_branches if b.doubled_from is not None]
    assert [b.multiple for b in doubled][:2] == [2, 4]
    assert abs(doubled[0].start) < 1e-8  # (nu = 0: the doubling at mu = nu² = 0)
    assert "period-2 branch from the period doubling at" in bif.summary.text()
    assert "period-4 branch from the period doubling at" in bif.summary.text()
    texts = [t.get_text() for t in bif.plot.figure.axes[0].texts]
    assert "period ×2" in texts and "period ×4" in texts
    bif.plot.figure.savefig(tmp_path / "bifurcation.png")
