"""Actuator limits in simulation: saturation, slew rate, flags, convergence."""

import numpy as np
import pytest
import scipy.integrate

from lagesh.analysis.control.designs import (
    controlled_response,
    design_lqr,
    design_pid,
    design_place,
)
from lagesh.analysis.control.merit import figures_of_merit
from lagesh.analysis.dynamics.simulation import Actuator, simulate
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices

UNSTABLE = GearParameters(e=0.1325, V=120.0)
#: strongly unstable (max Re ≈ +45 1/s): a weak actuator cannot hold it
VIOLENT = GearParameters(e=0.2, V=120.0, Fz=40000.0)


@pytest.mark.parametrize("nonlinear", [False, True])
@pytest.mark.parametrize("design", [design_lqr, design_place, design_pid])
def test_moment_never_exceeds_the_limit(design, nonlinear):
    d = design(get_model("1dof"), UNSTABLE)
    free = controlled_response(d, t_end=0.3, nonlinear=nonlinear)
    limit = 0.5 * free.peak_moment
    resp = controlled_response(d, t_end=0.3, nonlinear=nonlinear, moment_limit=limit)
    assert np.all(np.abs(resp.moment) <= limit)
    assert resp.peak_moment == pytest.approx(limit)
    assert resp.limit_reached
    assert np.abs(resp.commanded_moment).max() > limit
    roomy = controlled_response(d, t_end=0.3, nonlinear=nonlinear, moment_limit=2 * free.peak_moment)
    assert not roomy.limit_reached
    np.testing.assert_allclose(roomy.moment, free.moment, atol=1e-3 * free.peak_moment)


def test_saturated_linear_run_matches_solve_ivp():
    d = design_lqr(get_model("1dof"), UNSTABLE)
    limit = 800.0
    resp = controlled_response(d, t_end=0.2, moment_limit=limit)
    A, B = state_matrices("1dof", UNSTABLE)
    k = d.gain

    def rhs(t, x):
        return A @ x + B[:, 0] * np.clip(-(k @ x), -limit, limit)

    t = resp.closed_loop.t
    sol = scipy.integrate.solve_ivp(rhs, (0, t[-1]), [0.1, 0, 0], t_eval=t, method="LSODA",
                                    rtol=1e-10, atol=1e-12, max_step=2e-4)
    np.testing.assert_allclose(resp.closed_loop.states, sol.y.T, atol=1e-6 * np.abs(sol.y).max())


@pytest.mark.parametrize("nonlinear", [False, True])
def test_rate_limit_is_respected(nonlinear):
    d = design_lqr(get_model("1dof"), UNSTABLE)
    rate = 3e5  # Nm/s — well below what the unconstrained loop asks for
    resp = controlled_response(d, t_end=0.3, nonlinear=nonlinear, rate_limit=rate, moment_limit=2500.0)
    m, t = resp.moment, resp.closed_loop.t
    assert m[0] == 0.0  # the actuator starts at rest
    assert np.max(np.abs(np.diff(m) / np.diff(t))) <= rate * (1 + 1e-6)
    assert np.all(np.abs(m) <= 2500.0 + 1e-9)
    assert resp.rate_limit_reached
    assert resp.peak_rate <= rate * (1 + 1e-6)
    fast = controlled_response(d, t_end=0.3, nonlinear=nonlinear, rate_limit=1e9)
    assert not fast.rate_limit_reached


def test_rate_limited_actuator_matches_solve_ivp():
    d = design_lqr(get_model("1dof"), UNSTABLE)
    act = Actuator(moment_limit=2000.0, rate_limit=4e5, time_constant=5e-4)
    resp = controlled_response(d, t_end=0.15, actuator=act)
    A, B = state_matrices("1dof", UNSTABLE)

    def rhs(t, w):
        x, m = w[:3], w[3]
        target = np.clip(-(d.gain @ x), -2000.0, 2000.0)
        dm = np.clip((target - m) / 5e-4, -4e5, 4e5)
        return np.concatenate([A @ x + B[:, 0] * m, [dm]])

    t = resp.closed_loop.t
    sol = scipy.integrate.solve_ivp(rhs, (0, t[-1]), [0.1, 0, 0, 0], t_eval=t, method="LSODA",
                                    rtol=1e-10, atol=1e-10, max_step=1e-4)
    np.testing.assert_allclose(resp.moment, sol.y[3], atol=2e-3 * np.abs(sol.y[3]).max())
    np.testing.assert_allclose(resp.closed_loop.state("psi"), sol.y[0], atol=2e-5)


def test_convergence_with_and_without_enough_moment():
    d = design_lqr(get_model("1dof"), UNSTABLE)
    ok = figures_of_merit(controlled_response(d, t_end=1.0, moment_limit=500.0))
    assert ok.limit_reached and ok.converged
    d = design_lqr(get_model("1dof"), VIOLENT)
    assert figures_of_merit(controlled_response(d, t_end=1.0)).converged
    weak = figures_of_merit(controlled_response(d, t_end=1.0, moment_limit=2000.0))
    assert weak.limit_reached and not weak.converged
    cycle = figures_of_merit(controlled_response(d, t_end=1.0, moment_limit=100.0, nonlinear=True))
    assert not cycle.converged  # settles on a limit cycle instead


@pytest.mark.parametrize("kw", [{"moment_limit": -5.0}, {"moment_limit": 0.0},
                                {"rate_limit": -1.0}, {"moment_limit": float("nan")}])
def test_bad_limits(kw):
    d = design_lqr(get_model("1dof"), UNSTABLE)
    with pytest.raises(LageshInputError, match="allowed: a finite value > 0"):
        controlled_response(d, **kw)


def test_bad_actuator_time_constant_and_mixed_arguments():
    with pytest.raises(LageshInputError, match="time constant"):
        Actuator(rate_limit=1e5, time_constant=0.0)
    d = design_lqr(get_model("1dof"), UNSTABLE)
    with pytest.raises(LageshInputError, match="not both"):
        controlled_response(d, moment_limit=100.0, actuator=Actuator())
    with pytest.raises(LageshInputError, match="not both"):
        simulate(get_model("1dof"), UNSTABLE, gain=d.gain, feedback=d.feedback)


def test_old_call_style_still_works():
    d = design_lqr(get_model("1dof"), UNSTABLE)
    sim = simulate(get_model("1dof"), UNSTABLE, gain=d.gain, moment_limit=1000.0, t_end=0.1)
    assert sim.moment is not None and np.abs(sim.moment).max() <= 1000.0
    resp = controlled_response(d, t_end=0.1)
    assert resp.design is d and resp.peak_moment > 0 and 0 <= resp.peak_time <= 0.1
    assert resp.moment[resp.peak_index] in (resp.peak_moment, -resp.peak_moment)
