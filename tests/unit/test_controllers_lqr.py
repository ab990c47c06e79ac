"""LQR under the generalised interface: closed forms, bad requests, old callers."""

import numpy as np
import pytest

from lagesh.analysis.control.designs import (
    check_stabilisable,
    design_controller,
    design_lqr,
    lqr_gain,
)
from lagesh.analysis.control.settings import ControllerSettings
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices

UNSTABLE = GearParameters(e=0.1325, V=120.0)


def test_scalar_lqr_closed_form():
    """x' = a·x + b·u, J = ∫ q·x² + r·u²: P = r(a + √(a² + b²q/r))/b², K = bP/r."""
    a, b, q, r = 2.0, 3.0, 5.0, 0.7
    P = r * (a + np.sqrt(a * a + b * b * q / r)) / (b * b)
    np.testing.assert_allclose(lqr_gain([[a]], [[b]], [q], r), [b * P / r], rtol=1e-12)


def test_unstabilisable_plant():
    A = np.diag([1.0, -2.0])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(LageshInputError, match="not stabilisable"):
        lqr_gain(A, B, [1.0, 1.0], 1.0)
    with pytest.raises(LageshInputError, match="not stabilisable"):
        check_stabilisable(A, B)
    check_stabilisable(np.diag([-1.0, 2.0]), np.array([[0.0], [1.0]]))  # the unstable mode is reachable


def test_uncontrollable_but_stable_mode_is_fine():
    p = GearParameters(e=0.4, a=0.1, sigma=0.3, V=120.0)  # y1 mode uncontrollable, but stable
    d = design_lqr(get_model("1dof"), p)
    assert d.closed_loop_stable


@pytest.mark.parametrize(
    ("q", "r", "message"),
    [((1.0, 2.0), None, "Q needs 3"), ((1, 2, 3, 4), None, "Q needs 3"),
     ((1.0, -2.0, 3.0), None, "≥ 0"), (None, 0.0, "R = 0"), (None, -1.0, "R = -1"),
     (None, float("inf"), "R = inf")],
)
def test_bad_weights(q, r, message):
    with pytest.raises(LageshInputError, match=message):
        design_lqr(get_model("1dof"), UNSTABLE, q, r)


def test_design_interface_is_uniform():
    for kind in ("lqr", "place", "pid"):
        d = design_controller(get_model("2dof"), UNSTABLE, ControllerSettings(kind=kind))
        A, _ = state_matrices("2dof", UNSTABLE)
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(d.closed_loop_matrix)),
                                   np.sort_complex(d.closed_loop_poles), rtol=1e-10)
        np.testing.assert_allclose(np.sort_complex(d.open_loop_poles),
                                   np.sort_complex(np.linalg.eigvals(A)), rtol=1e-12)
        assert d.gain.size == len(d.state_names)
        assert d.closed_loop_stable and d.model.name == "2dof" and d.kind == kind
    with pytest.raises(LageshInputError, match="allowed: lqr, place, pid"):
        ControllerSettings(kind="hinf")
    with pytest.raises(LageshInputError, match="one operating point"):
        design_lqr(get_model("1dof"), UNSTABLE.replace(V=np.array([100.0, 120.0])))
