"""Time simulation against scipy's integrator and against the linear theory."""

import numpy as np
import pytest
import scipy.integrate

from lagesh.analysis.dynamics.simulation import MAX_T_END, simulate
from lagesh.errors import LageshInputError
from lagesh.models import STATE_NAMES, GearParameters, get_model, state_matrices

MODELS = ["1dof", "2dof"]
STABLE = GearParameters()  # DESIGN.md defaults: max Re ≈ −2.5 1/s
THESIS_UNSTABLE = GearParameters(e=0.1325, V=120.0)  # 1-DOF: max Re ≈ +0.02 1/s
GROWING = GearParameters(e=0.16, V=150.0, Fz=12000.0)  # max Re ≈ +5.3 (1-DOF), +4.2 (2-DOF)
VIOLENT = GearParameters(e=0.2, V=120.0, Fz=40000.0)  # max Re ≈ +45 1/s


def reference(model, params, x0, t):
    A, _ = state_matrices(model, params)
    sol = scipy.integrate.solve_ivp(lambda _, x: A @ x, (t[0], t[-1]), x0, t_eval=t,
                                    method="DOP853", rtol=1e-11, atol=1e-13)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("params", [STABLE, THESIS_UNSTABLE, GROWING], ids=["stable", "thesis", "growing"])
def test_linear_run_matches_solve_ivp(model, params):
    sim = simulate(get_model(model), params, psi0=0.1, t_end=0.5)
    assert not sim.diverged and not sim.nonlinear
    assert sim.state_names == STATE_NAMES[model]
    assert sim.t[0] == 0.0 and sim.t[-1] == pytest.approx(0.5)
    np.testing.assert_allclose(np.diff(sim.t), sim.t[1] - sim.t[0], rtol=1e-9)
    x0 = np.zeros(len(STATE_NAMES[model]))
    x0[0] = 0.1
    np.testing.assert_array_equal(sim.states[0], x0)
    ref = reference(model, params, x0, sim.t)
    scale = np.abs(ref).max(axis=0)  # per state: ψ' is ~400 × ψ
    np.testing.assert_allclose(sim.states, ref, rtol=0, atol=1e-7 * scale.max())
    for i in range(x0.size):
        np.testing.assert_allclose(sim.states[:, i], ref[:, i], rtol=0, atol=1e-7 * max(scale[i], 1e-12))


@pytest.mark.parametrize("model", MODELS)
def test_arbitrary_initial_state(model):
    n = len(STATE_NAMES[model])
    x0 = np.linspace(0.01, 0.02, n)
    sim = simulate(get_model(model), STABLE, x0=x0, t_end=0.1)
    ref = reference(model, STABLE, x0, sim.t)
    np.testing.assert_allclose(sim.states, ref, rtol=0, atol=1e-7 * np.abs(ref).max())


@pytest.mark.parametrize("model", MODELS)
def test_unstable_linear_run_grows_like_the_leading_eigenvalue(model):
    A, _ = state_matrices(model, GROWING)
    lam = np.linalg.eigvals(A)
    lead = lam[np.argmax(lam.real)]
    assert lead.real > 1.0
    sim = simulate(get_model(model), GROWING, psi0=0.01, t_end=1.0)
    assert not sim.diverged
    psi = np.abs(sim.state("psi"))
    period = 2 * np.pi / abs(lead.imag)

    def envelope(t0):
        w = (sim.t >= t0) & (sim.t < t0 + 2 * period)
        return psi[w].max()

    # after the fast modes have died out, the amplitude follows exp(Re λ·t)
    t1, t2 = 0.3, 0.9
    growth = envelope(t2) / envelope(t1)
    assert growth == pytest.approx(np.exp(lead.real * (t2 - t1)), rel=0.05)
    assert envelope(t2) > 5 * envelope(t1)


@pytest.mark.parametrize("model", MODELS)
def test_stable_linear_run_decays(model):
    sim = simulate(get_model(model), STABLE, psi0=0.1, t_end=1.0)
    psi = np.abs(sim.state("psi"))
    assert psi[sim.t > 0.9].max() < 0.2 * 0.1


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("params", [STABLE, THESIS_UNSTABLE, VIOLENT], ids=["stable", "thesis", "violent"])
def test_small_amplitude_nonlinear_run_tracks_the_linear_one(model, params):
    psi0 = 1e-4  # slip angles ~1e-4 rad, far inside δ_lim = 5°
    t_end = 0.1
    lin = simulate(get_model(model), params, psi0=psi0, t_end=t_end)
    nl = simulate(get_model(model), params, psi0=psi0, t_end=t_end, nonlinear=True)
    assert nl.nonlinear and not nl.diverged
    np.testing.assert_array_equal(lin.t, nl.t)
    scale = np.abs(lin.states).max(axis=0)
    for i in range(scale.size):
        np.testing.assert_allclose(nl.states[:, i], lin.states[:, i], rtol=0, atol=1e-3 * scale[i])


def test_unstable_nonlinear_run_settles_on_a_limit_cycle():
    # DESIGN.md §4: linear grows without bound, nonlinear saturates
    lin = simulate(get_model("1dof"), VIOLENT, psi0=0.1, t_end=0.4)
    assert lin.diverged and lin.t[-1] < 0.4
    nl = simulate(get_model("1dof"), VIOLENT, psi0=0.1, t_end=0.4, nonlinear=True)
    assert not nl.diverged and nl.t[-1] == pytest.approx(0.4)
    psi = np.abs(nl.state("psi"))
    early = psi[(nl.t > 0.2) & (nl.t < 0.3)].max()
    late = psi[nl.t >= 0.3].max()
    assert late == pytest.approx(early, rel=0.02)
    assert 0.05 < late < np.pi / 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"psi0": 2.0}, "psi0"), ({"psi0": float("nan")}, "psi0"), ({"t_end": 0.0}, "t_end"),
     ({"t_end": -1.0}, "t_end"), ({"t_end": MAX_T_END * 2}, "t_end"),
     ({"x0": [0.1, 0.0]}, "initial state"), ({"x0": [0.1, 0.0, float("inf")]}, "initial state")],
)
def test_bad_runs_are_refused(kwargs, match):
    with pytest.raises(LageshInputError, match=match):
        simulate(get_model("1dof"), STABLE, **kwargs)


def test_simulation_needs_a_single_point():
    with pytest.raises(LageshInputError, match="scalar"):
        simulate(get_model("1dof"), GearParameters(V=np.array([10.0, 20.0])))
