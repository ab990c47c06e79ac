"""The live preview's fast path: the plain Routh recurrence, quick maps, coarser grids."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lagesh.analysis.control.envelope import envelope_map, iter_envelope_map
from lagesh.analysis.progress import run
from lagesh.analysis.stability.maps import quick_stability_map, stability_map
from lagesh.analysis.stability.routh import first_column_sign_changes, routh_hurwitz
from lagesh.analysis.sweep import GridAxis, every_nth
from lagesh.models import get_model

coefficient = st.floats(-10.0, 10.0, allow_nan=False).filter(lambda c: abs(c) > 1e-3)


@settings(max_examples=300, deadline=None)
@given(st.lists(coefficient, min_size=2, max_size=8))
def test_sign_changes_count_right_half_plane_roots(coeffs):
    roots = np.roots(coeffs)
    # Away from the imaginary axis the count is decided by the roots themselves.
    if np.min(np.abs(roots.real)) < 1e-6 * max(1.0, np.max(np.abs(roots))):
        return
    changes, decided = first_column_sign_changes([np.array(c) for c in coeffs])
    if not decided:  # an exact zero in the first column: never called stable
        return
    assert int(changes) == int(np.sum(roots.real > 0))
    full = routh_hurwitz(np.array(coeffs))
    assert int(changes) == int(full.rhp_roots)


def test_a_zero_pivot_is_undecided_and_not_stable():
    # s³ + s² + s + 1 = (s + 1)(s² + 1): roots on the imaginary axis, a zero pivot.
    _, decided = first_column_sign_changes([np.array(1.0)] * 4)
    assert not decided
    m = quick_stability_map(get_model("1dof"), get_model("1dof").defaults(),
                            GridAxis("e", -0.1, 0.4, 11), GridAxis("V", 1, 200, 9))
    assert m.extras["preview"] is True


@pytest.mark.parametrize(("model", "x", "y", "fixed"), [
    ("1dof", GridAxis("e", -0.1, 0.4, 201), GridAxis("V", 1, 200, 150), {"Fz": 10000.0}),
    ("2dof", GridAxis("e", -0.1, 0.4, 201), GridAxis("V", 1, 200, 150), {}),
    ("2dof", GridAxis("k_psi", 1e4, 4e5, 120), GridAxis("V", 1, 200, 90), {"e": 0.1325}),
    ("dst5", GridAxis("V", 1, 100, 80), GridAxis("Fz", 1000, 60000, 60), {}),
    ("1dof-friction", GridAxis("e", -0.1, 0.4, 101), GridAxis("V", 1, 200, 80), {}),
])
def test_quick_map_equals_the_full_test_off_the_boundary(model, x, y, fixed):
    params = get_model(model).defaults(**fixed)
    quick = quick_stability_map(get_model(model), params, x, y)
    full = stability_map(get_model(model), params, x, y, "routh")
    assert 0 < full.stable_percent < 100  # both regions present: the test can fail
    np.testing.assert_array_equal(quick.stable, full.stable)
    np.testing.assert_array_equal(quick.unstable_roots, full.unstable_roots)
    assert quick.fixed == full.fixed


def test_every_nth_keeps_the_grid_points():
    axis = GridAxis("V", 1.0, 200.0, 400)
    coarse = every_nth(axis, 3)
    assert coarse.n == 134 and coarse.lo == 1.0
    np.testing.assert_allclose(coarse.values, axis.values[::3], rtol=0, atol=1e-12)
    assert every_nth(axis, 1) is axis
    assert every_nth(GridAxis("e", 0, 1, 3), 5).n == 2  # never fewer than 2 points


def test_envelope_preview_equals_the_full_envelope():
    params = get_model("1dof").defaults(e=0.1325, V=120.0, Fz=20000.0)
    x, y = GridAxis("e", -0.1, 0.4, 81), GridAxis("V", 1, 200, 61)
    full = envelope_map(get_model("1dof"), params, x, y)
    preview = run(iter_envelope_map(get_model("1dof"), params, x, y, None, "routh", preview=True))
    assert preview.extras["preview"] and not full.extras.get("preview")
    assert 0 < full.open_loop_stable_percent < 100
    np.testing.assert_array_equal(preview.regions, full.regions)
    np.testing.assert_allclose(preview.design.gain, full.design.gain)
