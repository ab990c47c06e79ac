"""The bistable region on the Stable Region map, and where it comes from."""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np

from lagesh.gui.tabs.stable_region import CUSTOM
from tests.gui.helpers import choose, custom_plane, open_model_copy

BAUTIN = Path(__file__).parents[1] / "unit" / "model_files" / "bautin_normal_form.toml"
_NAMES = itertools.count()


def open_bautin(window, dialogs, tmp_path) -> str:  # type: ignore[no-untyped-def]
    """File ▸ Open Model… on a copy of the Bautin normal form (a name of its own)."""
    return open_model_copy(window, dialogs, tmp_path, BAUTIN, "bautin-normal-form",
                           f"bautin-{next(_NAMES)}")


def test_a_model_without_any_thesis_parameter_works_on_every_tab(qtbot, window, dialogs, ui,
                                                                tmp_path):
    name = open_bautin(window, dialogs, tmp_path)  # mu, beta, w: no V, e, Fz, no input
    params = window.tab("parameters")
    window.tab_widget.setCurrentWidget(params)
    choose(params.model_field, name)
    assert window.session.model.name == name
    region = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(region)
    assert region.plane_field.keys() == [CUSTOM]
    assert {region.custom["x"].name, region.custom["y"].name} <= {"mu", "beta", "w"}
    result = ui.press(region, region.routh_button)
    assert result.model.name == name
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    ui.type_into(stab.form["t_end"], "0.5")
    assert ui.press(stab, stab.run_button).simulation.model.name == name
    study = window.tab("study")
    window.tab_widget.setCurrentWidget(study)
    assert ui.press(study, study.run_button).model.name == name
    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    choose(bif.sweep.choice, "mu")
    ui.type_into(bif.form["sweep_min"], "-0.5")
    ui.type_into(bif.form["sweep_max"], "0.2")
    cont = ui.press(bif, bif.continue_button)
    assert [h.criticality for h in cont.hopf] == ["subcritical"] and cont.bistable
    # No controller tab offers it: it has no actuator input.
    for key in ("controller_1dof", "controller_2dof"):
        assert not window.tab(key).model_field.offers(name)


def test_bistable_region_is_drawn_in_a_third_colour_over_the_map(qtbot, window, dialogs, ui,
                                                                 tmp_path):
    name = open_bautin(window, dialogs, tmp_path)
    region = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(region)
    choose(region.model_field, name)
    custom_plane(ui, region, ("beta", 0.2, 1.0, 31), ("mu", -0.3, 0.1, 31))
    assert not region.bistable_button.isEnabled()  # nothing to add it to yet
    ui.press(region, region.routh_button)
    assert region.bistable_button.isEnabled()
    result = ui.press(region, region.bistable_button)
    assert result.model.name == name and region.region is not None
    ax = region.plot.figure.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("stable, but a large disturbance shimmies") for t in labels)
    assert "fold of cycles (continued)" in labels
    # The region is the closed form's: -beta²/4 < mu < 0, up to the cells on the parabola.
    B, MU = np.meshgrid(np.linspace(0.2, 1, 31), np.linspace(-0.3, 0.1, 31))
    exact = (MU > -B**2 / 4) & (MU < 0)
    assert (region.region.mask == exact).mean() > 0.97
    assert "Bistable (stable, but a large disturbance shimmies)" in region.summary.text()
    ui.export(region.plot, tmp_path / "m.csv")
    rows = list(csv.DictReader((tmp_path / "m.csv").open()))
    assert sum(int(r["bistable"]) for r in rows) == int(region.region.mask.sum())
    # A new map drops the region (it belonged to the old one).
    ui.press(region, region.routh_button)
    assert region.region is None
    labels = [t.get_text() for t in region.plot.figure.axes[0].get_legend().get_texts()]
    assert not any(t.startswith("stable, but a large") for t in labels)
