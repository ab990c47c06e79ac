"""LQR: closed-form cases, the Riccati equation, and the thesis's claim (DESIGN.md §5)."""

import control as ct
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from lagesh.analysis.control.designs import controlled_response, design_lqr, lqr_gain
from lagesh.analysis.control.settings import DEFAULT_Q, DEFAULT_R, MARKET_MOMENT
from lagesh.analysis.stability.verdict import point_stability
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices

SCALAR_CASES = [(-2.0, 1.0, 1.0, 1.0), (0.0, 0.5, 10.0, 0.1), (3.0, 2.0, 1.0, 0.025), (1.0, 1.0, 100.0, 1.0)]


def scalar_riccati(a, b, q, r):
    """x' = a x + b u, cost ∫ q x² + r u²: 2aP − P²b²/r + q = 0, P > 0."""
    P = r * (a + np.sqrt(a * a + b * b * q / r)) / (b * b)
    return P, b * P / r


@pytest.mark.parametrize(("a", "b", "q", "r"), SCALAR_CASES)
def test_scalar_lqr_closed_form(a, b, q, r):
    P, K = scalar_riccati(a, b, q, r)
    # the solver semantics lagesh relies on: python-control with scipy's solver
    K_ct, S_ct, E_ct = ct.lqr(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]),
                              method="scipy")
    assert float(S_ct[0, 0]) == pytest.approx(P, rel=1e-10)
    assert float(K_ct[0, 0]) == pytest.approx(K, rel=1e-10)
    assert complex(E_ct[0]).real == pytest.approx(-np.sqrt(a * a + b * b * q / r), rel=1e-10)
    # and lagesh's wrapper of it
    assert lqr_gain([[a]], [[b]], [q], r) == pytest.approx([K], rel=1e-10)


@pytest.mark.parametrize(("q1", "q2", "r"), [(1.0, 1.0, 1.0), (100.0, 300.0, 0.025), (4.0, 0.0, 2.0)])
def test_double_integrator_closed_form(q1, q2, r):
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    p2 = np.sqrt(q1 * r)
    p3 = np.sqrt(r * (q2 + 2 * p2))
    p1 = p2 * p3 / r
    P = np.array([[p1, p2], [p2, p3]])
    K = np.array([p2, p3]) / r
    K_ct, S_ct, _ = ct.lqr(A, B, np.diag([q1, q2]), np.array([[r]]), method="scipy")
    np.testing.assert_allclose(S_ct, P, rtol=1e-10)
    np.testing.assert_allclose(np.asarray(K_ct).ravel(), K, rtol=1e-10)
    np.testing.assert_allclose(lqr_gain(A, B, [q1, q2], r), K, rtol=1e-10)


POINTS = {
    "1dof": [GearParameters(), GearParameters(e=0.1325, V=120.0),
             GearParameters(e=0.1325, V=120.0, Fz=10000.0), GearParameters(e=0.2, V=120.0, Fz=40000.0)],
    "2dof": [GearParameters(), GearParameters(e=0.1325, V=120.0, Fz=10000.0),
             GearParameters(e=0.16, V=150.0, Fz=12000.0), GearParameters(e=0.2, V=120.0, Fz=40000.0)],
}
CASES = [(m, p) for m, ps in POINTS.items() for p in ps]


@pytest.mark.parametrize(("model", "params"), CASES)
def test_design_solves_the_riccati_equation(model, params):
    A, B = state_matrices(model, params)
    Q = np.diag(DEFAULT_Q[model])
    R = np.array([[DEFAULT_R]])
    d = design_lqr(get_model(model), params)
    assert d.settings == {"Q": list(DEFAULT_Q[model]), "R": DEFAULT_R}
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    residual = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
    size = np.abs(A.T @ P).max() + np.abs(Q).max()
    assert np.abs(residual).max() <= 1e-8 * size
    np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-10 * np.abs(P).max())
    assert np.all(np.linalg.eigvalsh((P + P.T) / 2) > 0)
    np.testing.assert_allclose(d.gain, (np.linalg.solve(R, B.T @ P)).ravel(), rtol=1e-6)
    Acl = A - B @ d.gain[None, :]
    cl = np.linalg.eigvals(Acl)
    assert np.all(cl.real < 0)
    assert d.closed_loop_stable
    np.testing.assert_allclose(np.sort_complex(d.closed_loop_poles), np.sort_complex(cl), rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(d.open_loop_poles), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-9)
    assert d.open_loop_stable is point_stability(get_model(model), params).stable


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_lqr_cost_is_the_riccati_value(model):
    # optimality, independently of the solver: J(x0) = x0ᵀ P x0 along the closed loop
    params = POINTS[model][1]
    A, B = state_matrices(model, params)
    d = design_lqr(get_model(model), params)
    Q = np.diag(DEFAULT_Q[model])
    x0 = np.zeros(A.shape[0])
    x0[0] = 0.1
    Acl = A - B @ d.gain[None, :]

    def rhs(_, w):
        x = w[:-1]
        u = -d.gain @ x
        return np.concatenate([Acl @ x, [x @ Q @ x + DEFAULT_R * u * u]])

    sol = scipy.integrate.solve_ivp(rhs, (0.0, 2.0), np.concatenate([x0, [0.0]]), method="DOP853",
                                    rtol=1e-10, atol=1e-14)
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[DEFAULT_R]]))
    assert sol.y[-1, -1] == pytest.approx(x0 @ P @ x0, rel=1e-5)


@pytest.mark.parametrize(
    ("model", "params"),
    [("1dof", GearParameters(e=0.1325, V=120.0)),  # DESIGN.md §3's unstable point
     ("1dof", GearParameters(e=0.1325, V=120.0, Fz=10000.0)),  # on the reference map
     ("1dof", GearParameters(e=0.1325, V=150.0, Fz=10000.0)),
     ("2dof", GearParameters(e=0.1325, V=120.0, Fz=10000.0)),
     ("2dof", GearParameters(e=0.1325, V=150.0, Fz=10000.0))],
)
def test_thesis_claim_stable_loop_within_market_moment(model, params):
    assert not point_stability(get_model(model), params).stable
    d = design_lqr(get_model(model), params)
    assert d.closed_loop_stable
    resp = controlled_response(d, psi0=0.1, t_end=1.0)
    assert 0 < resp.peak_moment < MARKET_MOMENT
    # the controlled run decays, the free one does not
    psi = np.abs(resp.closed_loop.state("psi"))
    assert psi[resp.closed_loop.t > 0.5].max() < 1e-3 * 0.1
    free = np.abs(resp.open_loop.state("psi"))
    assert free[resp.open_loop.t > 0.9].max() > 0.05
    # the moment history is −K·x of the controlled run, and its peak is that history's
    x = resp.closed_loop.states
    np.testing.assert_allclose(resp.moment, -(x @ d.gain), rtol=1e-12, atol=1e-9)
    assert resp.peak_moment == pytest.approx(np.abs(x @ d.gain).max())
    assert resp.peak_moment == pytest.approx(abs(resp.moment[resp.peak_index]))


def test_closed_loop_response_is_exact():
    # the controlled run against an independent matrix-exponential propagation
    params = GearParameters(e=0.1325, V=120.0)
    d = design_lqr(get_model("1dof"), params)
    resp = controlled_response(d, psi0=0.1, t_end=0.2)
    A, B = state_matrices("1dof", params)
    t = resp.closed_loop.t
    Acl = A - B @ d.gain[None, :]
    ref = np.array([scipy.linalg.expm(Acl * tk) @ np.array([0.1, 0.0, 0.0]) for tk in t[::50]])
    np.testing.assert_allclose(resp.closed_loop.states[::50], ref, rtol=0, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize(
    ("q", "r", "match"),
    [([1.0, 2.0], None, "Q needs 3"), ([1.0, -1.0, 1.0], None, "Q"), (None, 0.0, "R"),
     (None, -1.0, "R"), (None, float("nan"), "R"), ([1.0, float("inf"), 1.0], None, "Q")],
)
def test_bad_weights_are_refused(q, r, match):
    with pytest.raises(LageshInputError, match=match):
        design_lqr(get_model("1dof"), GearParameters(), q, r)


def test_lqr_needs_a_single_point():
    with pytest.raises(LageshInputError, match="one operating point"):
        design_lqr(get_model("1dof"), GearParameters(V=np.array([10.0, 20.0])))
