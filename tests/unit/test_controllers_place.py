"""Pole placement against independent computations (Ackermann's formula by hand)."""

import numpy as np
import pytest

from lagesh.analysis.control.designs import (
    check_poles,
    default_poles,
    design_place,
    parse_poles,
    place_gain,
    uncontrollable_modes,
)
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices

UNSTABLE = GearParameters(e=0.1325, V=120.0)


def sorted_poles(p):
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, p.real))]


def ackermann(A, B, poles):
    """K = e_nᵀ·C⁻¹·φ(A), C = [B, AB, …, Aⁿ⁻¹B], φ the desired characteristic polynomial."""
    n = A.shape[0]
    C = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    phi = np.real(np.poly(poles))
    phiA = sum(c * np.linalg.matrix_power(A, n - k) for k, c in enumerate(phi))
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    return e_n @ np.linalg.solve(C, phiA)


@pytest.mark.parametrize(
    "poles",
    [
        (-50 + 300j, -50 - 300j, -400),
        (-100 + 350j, -100 - 350j, -450),
        (-200.0, -300.0, -500.0),
        (-30 + 100j, -30 - 100j, -800),
    ],
)
def test_1dof_gain_matches_ackermann(poles):
    d = design_place(get_model("1dof"), UNSTABLE, poles)
    A, B = state_matrices("1dof", UNSTABLE)
    k_ack = ackermann(A, B, poles)
    np.testing.assert_allclose(d.gain, k_ack, rtol=1e-7, atol=1e-9 * np.abs(k_ack).max())
    np.testing.assert_allclose(sorted_poles(d.closed_loop_poles), sorted_poles(poles),
                               rtol=1e-9, atol=1e-9 * 500)
    # and the achieved poles are those of A − BK built here
    np.testing.assert_allclose(sorted_poles(np.linalg.eigvals(A - B @ d.gain[None, :])),
                               sorted_poles(poles), rtol=1e-9, atol=1e-6)
    assert d.closed_loop_stable and not d.open_loop_stable


def test_2dof_achieved_poles_equal_requested():
    poles = (-20 + 100j, -20 - 100j, -60 + 350j, -60 - 350j, -450)
    d = design_place(get_model("2dof"), UNSTABLE, poles)
    np.testing.assert_allclose(sorted_poles(d.closed_loop_poles), sorted_poles(poles),
                               rtol=1e-8, atol=1e-6)
    A, B = state_matrices("2dof", UNSTABLE)
    np.testing.assert_allclose(d.gain, ackermann(A, B, poles), rtol=1e-5)


def test_repeated_poles_use_ackermann():
    d = design_place(get_model("1dof"), UNSTABLE, (-300.0, -300.0, -300.0))
    assert d.settings["method"] == "ackermann"
    np.testing.assert_allclose(d.closed_loop_poles, [-300, -300, -300], atol=0.5)
    A, B = state_matrices("1dof", UNSTABLE)
    np.testing.assert_allclose(d.gain, ackermann(A, B, [-300, -300, -300]), rtol=1e-6)


def test_default_poles_damp_the_shimmy_mode_only():
    poles = np.array(default_poles(get_model("1dof"), UNSTABLE, damping=0.15))
    ol = np.linalg.eigvals(state_matrices("1dof", UNSTABLE)[0])
    osc = poles[poles.imag > 0][0]
    np.testing.assert_allclose(-osc.real / abs(osc), 0.15, rtol=1e-12)
    np.testing.assert_allclose(abs(osc), abs(ol[np.argmax(ol.imag)]), rtol=1e-12)
    np.testing.assert_allclose(poles[poles.imag == 0].real, ol[np.abs(ol.imag) < 1e-9].real)
    d = design_place(get_model("1dof"), UNSTABLE)
    assert d.settings["default"] is True and d.closed_loop_stable


@pytest.mark.parametrize(
    ("poles", "message"),
    [
        ((-1.0, -2.0), "exactly 3 poles"),
        ((-1.0, -2.0, -3.0, -4.0), "exactly 3 poles"),
        ((-50 + 300j, -50 - 290j, -400), "conjugate pairs"),
        ((-50 + 300j, -40, -400), "conjugate pairs"),
        ((complex("nan"), -1, -2), "finite"),
    ],
)
def test_impossible_pole_sets(poles, message):
    with pytest.raises(LageshInputError, match=message):
        design_place(get_model("1dof"), UNSTABLE, poles)


def test_a_mode_the_input_cannot_move_must_be_kept_and_the_others_are_placed():
    # e − a = σ: the tyre's zero cancels its pole, the y1 mode cannot be moved
    p = GearParameters(e=0.4, a=0.1, sigma=0.3, V=120.0)
    A, B = state_matrices("1dof", p)
    modes = uncontrollable_modes(A, B)
    np.testing.assert_allclose(modes, [-120.0 / 0.3], rtol=1e-9)
    with pytest.raises(LageshInputError, match="keep them among the poles unchanged"):
        design_place(get_model("1dof"), p, (-50 + 300j, -50 - 300j, -300))
    d = design_place(get_model("1dof"), p, (-50 + 300j, -50 - 300j, -400))
    np.testing.assert_allclose(sorted(d.closed_loop_poles, key=lambda z: (z.real, z.imag)),
                               sorted([-400, -50 - 300j, -50 + 300j],
                                      key=lambda z: (z.real, z.imag)), rtol=1e-6)


def test_synthetic_uncontrollable_system():
    A = np.array([[1.0, 0.0, 0.0], [1.0, -2.0, 0.0], [0.0, 1.0, 0.5]])
    B = np.array([[0.0], [1.0], [0.0]])  # the first state is out of the input's reach
    with pytest.raises(LageshInputError, match="cannot move the mode"):
        place_gain(A, B, (-1.0, -3.0, -4.0))
    K, _ = place_gain(A, B, (1.0, -3.0, -4.0))  # kept where it is, the others placed
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - B @ K[None, :]).real),
                               [-4.0, -3.0, 1.0], atol=1e-8)


def test_dst7_keeps_its_fore_aft_mode_and_places_the_rest():
    m = get_model("dst7")
    p = m.defaults().replace(V=30.0)
    A, B = state_matrices("dst7", p)
    stuck = uncontrollable_modes(A, B)
    assert stuck.size == 2  # the fore-aft bending pair
    d = design_place(get_model("dst7"), p)  # the default set: weak modes damped to 0.15
    cl = np.asarray(d.closed_loop_poles)
    for z in stuck:
        assert np.min(np.abs(cl - z)) < 1e-6 * abs(z)
    moved = cl[np.abs(cl.imag) > 1e-9]
    damped = [-z.real / abs(z) for z in moved if np.min(np.abs(z - stuck)) > 1e-3]
    assert min(damped) == pytest.approx(0.15, rel=1e-6)
    assert all(z.real < 0 for z in cl)


def test_parse_poles():
    assert parse_poles("-50+300j,-50-300j,-400") == (-50 + 300j, -50 - 300j, -400 + 0j)
    assert parse_poles(" -1+2i , -1-2i ,-3") == (-1 + 2j, -1 - 2j, -3 + 0j)
    with pytest.raises(LageshInputError, match="a\\+bj"):
        parse_poles("-50+300k")
    with pytest.raises(LageshInputError, match="no poles"):
        parse_poles(" , ")


def test_check_poles_makes_pairs_exact():
    p = check_poles(3, (-1 + 2j, -1 - 2j * (1 + 1e-13), -5))
    upper, lower = p[p.imag > 0], p[p.imag < 0]
    assert upper.size == lower.size == 1
    assert upper[0] == np.conj(lower[0])
    assert p[p.imag == 0] == -5
