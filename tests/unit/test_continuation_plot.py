"""A continued branch is drawn from its Hopf point (zero amplitude), along the normal
form's square root to the first cycle computed, not cut off at that cycle."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from lagesh.analysis.dynamics.continuation import continuation
from lagesh.models import load_model_file
from lagesh.plotting.continuation import draw_continuation

HOPF = Path(__file__).parent / "model_files" / "hopf_normal_form.toml"


@pytest.fixture(scope="module")
def normal_form():
    m = load_model_file(HOPF)
    r = continuation(m, m.defaults().replace(l1=-1.0), "mu", -1.0, 1.0)
    # (transitional: a result that still holds the model's name is given the model)
    return dataclasses.replace(r, model=m) if isinstance(r.model, str) else r


def test_the_branch_is_drawn_from_its_hopf_point_as_the_normal_form(normal_form):
    r = normal_form
    (branch,) = [b for b in r.branches if b.points]
    first = branch.points[0]
    assert first.amplitude > 0 and abs(first.value - branch.hopf.value) < 0.02 * 2.0
    ax = Figure().add_subplot()
    draw_continuation(ax, r)
    cycles = [ln for ln in ax.lines if ln.get_label() == "stable cycles (continuation)"]
    assert cycles
    v, a = (np.asarray(d, dtype=float) for d in cycles[0].get_data())
    # It starts on the Hopf point at zero amplitude and passes through the first cycle.
    assert v[0] == pytest.approx(branch.hopf.value, abs=1e-12) and a[0] == 0.0
    assert np.any(np.isclose(v, first.value) & np.isclose(a, first.amplitude))
    # Between them it follows the normal form: amplitude = sqrt(mu) for l1 = -1
    # (mu the distance from the Hopf point), to the first cycle's accuracy.
    inside = (v > branch.hopf.value) & (v < first.value)
    assert inside.sum() >= 10
    exact = np.sqrt(v[inside] - branch.hopf.value)
    np.testing.assert_allclose(a[inside], exact, rtol=0.02)
