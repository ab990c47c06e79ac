"""PID on the yaw angle: augmented closed loop against transfer functions and solve_ivp."""

import control as ct
import numpy as np
import pytest
import scipy.integrate

from lagesh.analysis.control.designs import controlled_response, design_pid
from lagesh.analysis.control.settings import DEFAULT_PID
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, nonlinear_rhs, state_matrices

UNSTABLE = GearParameters(e=0.1325, V=120.0)


def sorted_poles(p):
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, p.real))]


def pid_tf(kp, ki, kd, tf):
    """kp + ki/s + kd·s/(tf·s + 1) as one transfer function (no integrator if ki = 0)."""
    if ki == 0:
        return ct.tf([kp * tf + kd, kp], [tf, 1.0])
    return ct.tf([kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0])


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize(
    "gains",
    [dict(DEFAULT_PID), {"kp": 0.0, "ki": 0.0, "kd": 40.0, "tf": 5e-4},
     {"kp": 10000.0, "ki": 50000.0, "kd": 80.0, "tf": 2e-3}],
)
def test_poles_match_python_control_feedback(model, gains):
    model = get_model(model)
    d = design_pid(model, UNSTABLE, **gains)
    A, B = state_matrices(model, UNSTABLE)
    C = np.zeros((1, A.shape[0]))
    C[0, 0] = 1.0
    plant = ct.ss(A, B, C, 0.0)  # ψ/M
    loop = ct.feedback(plant, ct.tf2ss(pid_tf(**gains)))  # M = −C(s)·ψ
    ref = sorted_poles(ct.poles(loop))
    assert ref.size == A.shape[0] + (2 if gains["ki"] else 1)
    np.testing.assert_allclose(sorted_poles(d.closed_loop_poles), ref, rtol=1e-7, atol=1e-6)


def test_1dof_poles_match_hand_derived_polynomial():
    """χ_cl = χ_ol·s·(tf·s + 1) + ((kp·tf + kd)s² + (kp + ki·tf)s + ki)·(s − ayy)/Iz."""
    p = UNSTABLE
    kp, ki, kd, tf = 3000.0, 2000.0, 60.0, 1e-3
    a10 = -p.k_psi / p.Iz
    a11 = -p.c_psi / p.Iz + p.K / (p.V * p.Iz)
    a1y = p.Fz * (p.C_m_alpha - p.e * p.C_f_alpha) / (p.Iz * p.sigma)
    ayy = -p.V / p.sigma
    chi_ol = np.polysub(np.polymul([1, -a11, -a10], [1, -ayy]), a1y * np.array([p.e - p.a, p.V]))
    chi_cl = np.polyadd(np.polymul(chi_ol, [tf, 1.0, 0.0]),
                        np.polymul([kp * tf + kd, kp + ki * tf, ki], [1 / p.Iz, -ayy / p.Iz]))
    d = design_pid(get_model("1dof"), p, kp=kp, ki=ki, kd=kd, tf=tf)
    np.testing.assert_allclose(sorted_poles(d.closed_loop_poles), sorted_poles(np.roots(chi_cl)),
                               rtol=1e-8, atol=1e-6)


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_defaults_stabilise_the_thesis_point(model):
    d = design_pid(get_model(model), UNSTABLE)
    assert d.closed_loop_stable
    assert d.closed_loop_poles.size == (5 if model == "1dof" else 7)
    resp = controlled_response(d, t_end=1.0)
    assert abs(resp.closed_loop.state("psi")[-200:]).max() < 1e-3
    assert resp.peak_moment < 3500.0
    assert not design_pid(get_model("1dof"), UNSTABLE, kp=0, ki=0, kd=0).closed_loop_stable


def _pid_rhs(A, B, kp, ki, kd, tf, f=None):
    def rhs(t, w):
        x, q, psi_f = w[:-2], w[-2], w[-1]
        psi = x[0]
        m = -(kp * psi + ki * q + kd * (psi - psi_f) / tf)
        dx = A @ x + B[:, 0] * m if f is None else f(t, x, m)
        return np.concatenate([dx, [psi, (psi - psi_f) / tf]])
    return rhs


@pytest.mark.parametrize("nonlinear", [False, True])
def test_simulation_matches_solve_ivp(nonlinear):
    g = dict(DEFAULT_PID)
    d = design_pid(get_model("1dof"), UNSTABLE, **g)
    resp = controlled_response(d, psi0=0.05, t_end=0.3, nonlinear=nonlinear)
    A, B = state_matrices("1dof", UNSTABLE)
    f = nonlinear_rhs("1dof", UNSTABLE) if nonlinear else None
    t = resp.closed_loop.t
    w0 = np.array([0.05, 0.0, 0.0, 0.0, 0.05])  # the filter starts on ψ0
    sol = scipy.integrate.solve_ivp(_pid_rhs(A, B, f=f, **g), (0, t[-1]), w0, t_eval=t,
                                    method="Radau", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(resp.closed_loop.state("psi"), sol.y[0], atol=2e-7)
    np.testing.assert_allclose(resp.closed_loop.state("psi_f"), sol.y[4], atol=2e-7)
    m_ref = -(g["kp"] * sol.y[0] + g["ki"] * sol.y[3] + g["kd"] * (sol.y[0] - sol.y[4]) / g["tf"])
    np.testing.assert_allclose(resp.moment, m_ref, atol=2e-2)


def test_zero_gains_drop_their_states():
    pd = design_pid(get_model("1dof"), UNSTABLE, kp=0.0, ki=0.0, kd=80.0)
    assert pd.controller_state_names == ("psi_f",) and pd.closed_loop_poles.size == 4
    assert pd.closed_loop_stable
    pi = design_pid(get_model("1dof"), UNSTABLE, kp=100.0, ki=10.0, kd=0.0)
    assert pi.controller_state_names == ("int_psi",)
    p = design_pid(get_model("1dof"), UNSTABLE, kp=100.0, ki=0.0, kd=0.0)
    assert p.controller_state_names == () and p.gain.tolist() == [100.0, 0.0, 0.0]
    resp = controlled_response(p, t_end=0.05)
    np.testing.assert_allclose(resp.moment, -100.0 * resp.closed_loop.state("psi"))


def test_no_derivative_kick_at_start():
    d = design_pid(get_model("1dof"), UNSTABLE)
    resp = controlled_response(d, psi0=0.1, t_end=0.1)
    np.testing.assert_allclose(resp.moment[0], -DEFAULT_PID["kp"] * 0.1)


@pytest.mark.parametrize(
    ("kw", "message"),
    [({"tf": 0.0}, "tf"), ({"tf": -1e-3}, "tf"), ({"tf": 5.0}, "tf"),
     ({"kd": float("nan")}, "kd"), ({"kp": float("inf")}, "kp")],
)
def test_bad_pid_settings(kw, message):
    with pytest.raises(LageshInputError, match=message):
        design_pid(get_model("1dof"), UNSTABLE, **kw)
