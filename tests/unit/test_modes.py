"""Modes are named by what moves in them (participation factors), not by their damping rank."""

from __future__ import annotations

import numpy as np
import pytest

from lagesh.analysis.control.designs import controlled_response, design_lqr, design_pid
from lagesh.analysis.control.merit import closed_loop_modes, compare_controllers, figures_of_merit
from lagesh.analysis.stability.modes import identify_modes, least_damped_oscillatory, mode_of
from lagesh.analysis.stability.verdict import point_stability
from lagesh.models import COORDINATES, STATE_NAMES, GearParameters, get_model, state_matrices

POINT = GearParameters(e=0.1325, V=120.0)


def two_oscillators(w1, z1, w2, z2, coupling=0.0):
    """x = [q1, q1', q2, q2']: two (weakly coupled) oscillators with known modes."""
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1, 0], A[1, 1] = -w1**2, -2 * z1 * w1
    A[3, 2], A[3, 3] = -w2**2, -2 * z2 * w2
    A[1, 2] = A[3, 0] = coupling
    return A


def test_each_oscillator_names_its_own_mode_whatever_the_damping_order():
    A = two_oscillators(300.0, 0.2, 100.0, 0.05, coupling=50.0)
    modes = identify_modes(A, {"psi": "dpsi", "delta": "ddelta"}, ("psi", "dpsi", "delta", "ddelta"))
    yaw, lateral = mode_of(modes, "psi"), mode_of(modes, "delta")
    assert yaw.frequency_hz == pytest.approx(300 * np.sqrt(1 - 0.04) / (2 * np.pi), rel=1e-3)
    assert lateral.frequency_hz == pytest.approx(100 * np.sqrt(1 - 0.0025) / (2 * np.pi), rel=1e-3)
    assert least_damped_oscillatory(modes) is lateral  # the least damped is not the yaw mode
    assert yaw.participation > 0.9 and lateral.participation > 0.9
    assert yaw.name == "yaw" and lateral.name == "lateral"


def test_participation_does_not_depend_on_the_units_of_a_state():
    A = two_oscillators(300.0, 0.2, 100.0, 0.05, coupling=50.0)
    D = np.diag([1.0, 1.0, 1e-4, 1e-4])  # δ in units 10⁴ times smaller
    modes = identify_modes(np.linalg.solve(D, A @ D), {"psi": "dpsi", "delta": "ddelta"},
                           ("psi", "dpsi", "delta", "ddelta"))
    assert mode_of(modes, "psi").frequency_hz > mode_of(modes, "delta").frequency_hz


def test_thesis_models_have_a_yaw_shimmy_mode_and_a_tyre_pole():
    ps = point_stability(get_model("2dof"), POINT)
    names = [m.name for m in ps.modes]
    assert sorted(names) == ["lateral", "tyre", "yaw"]
    assert 50 < ps.shimmy.frequency_hz < 60 and ps.shimmy.coordinate == "psi"
    assert 10 < mode_of(ps.modes, "delta").frequency_hz < 20


def test_2dof_lqr_compares_the_yaw_mode_and_names_the_lateral_one():
    cmp = compare_controllers(get_model("2dof"), POINT, t_end=0.3)
    for m in cmp.merits:
        assert 50 < m.shimmy_frequency < 62, (m.label, m.shimmy_frequency)
    lqr = cmp.merits[0]
    assert lqr.least_damped_mode == "lateral" and lqr.least_damped_frequency < 20
    assert lqr.damping_ratio > lqr.least_damped_ratio


def test_pid_controller_states_form_their_own_group():
    d = design_pid(get_model("1dof"), POINT)
    modes = closed_loop_modes(d)
    assert {m.name for m in modes} >= {"yaw", "controller"}
    A, _ = state_matrices("1dof", POINT)
    open_yaw = mode_of(identify_modes(A, COORDINATES["1dof"], STATE_NAMES["1dof"]))
    assert mode_of(modes).damping_ratio > open_yaw.damping_ratio  # the PID damps shimmy


def test_figures_of_merit_take_the_yaw_mode():
    resp = controlled_response(design_lqr(get_model("2dof"), POINT), t_end=0.2)
    m = figures_of_merit(resp)
    yaw = mode_of(closed_loop_modes(resp.design))
    assert m.damping_ratio == yaw.damping_ratio and m.shimmy_frequency == yaw.frequency_hz
