"""A gear-sized model file (20 states) in the window: Routh–Hurwitz refused with its reason,
the eigenvalue map right at every point off the boundary, the live preview named as it is."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from lagesh.analysis.stability.maps import quick_stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.gui.tabs.stable_region import preview_method_text
from lagesh.models import get_model
from tests.gui.test_models import open_model
from tests.support.constructed import constructed_model

_NAMES = itertools.count()


@pytest.fixture
def gear20(tmp_path):
    cm = constructed_model(20, seed=0, name=f"gui-constructed20-{next(_NAMES)}")
    return cm, cm.write(tmp_path)


def test_a_20_state_model_maps_by_eigenvalues_and_refuses_routh(qtbot, window, dialogs, ui,
                                                                 gear20):
    cm, path = gear20
    open_model(window, dialogs, path)
    region = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(region)
    region.model_field.set_value(cm.name)
    for key, value in (("V_min", 0.0), ("V_max", 200.0), ("V_n", 60),
                       ("e_min", -0.3), ("e_max", 0.3), ("e_n", 50)):
        region.form[key].set_value(value)
    ui.click(region.routh_button)
    qtbot.waitUntil(lambda: "not trustworthy" in region.message.text(), timeout=60_000)
    assert "20-state" in region.message.text() and "eigen" in region.message.text()
    result = ui.press(region, region.eigen_button)
    assert result.method == "eigen" and region.message.text() == ""
    x, y = result.x.name, result.y.name
    grid = {x: result.x_values[None, :], y: result.y_values[:, None]}
    V, e = np.broadcast_arrays(grid["V"], grid["e"])
    known, near = cm.stable(V, e), cm.near_boundary(V, e, 1e-3)
    assert 0 < known.mean() < 1
    assert np.array_equal(result.stable[~near], known[~near])


def test_the_preview_of_a_large_model_says_it_is_by_eigenvalues(gear20):
    _, path = gear20
    m = get_model(path)
    preview = quick_stability_map(m, m.defaults(), GridAxis("e", -0.3, 0.3, 40),
                                  GridAxis("V", 0.0, 200.0, 40))
    text = preview_method_text(preview)
    assert preview.method == "eigen" and text.startswith("eigenvalues")
    assert "Routh" in text  # the note says why Routh–Hurwitz was not used
    one = quick_stability_map(get_model("1dof"), get_model("1dof").defaults(), GridAxis("e", -0.1, 0.4, 20),
                              GridAxis("V", 1.0, 200.0, 20))
    assert preview_method_text(one) == "Routh–Hurwitz recurrence"
