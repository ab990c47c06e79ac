"""Nonlinear limit cycles: bounded and settled where the linear model is unstable, decay where
it is stable, small near the Hopf point; the sweep runs in worker processes."""

import math
import pickle

import numpy as np
import pytest

from lagesh.analysis.dynamics.limit_cycle import bifurcation, iter_bifurcation, limit_cycle
from lagesh.analysis.integration.verdict import SettleRule, judge
from lagesh.analysis.stability.critical import critical_values
from lagesh.analysis.stability.verdict import point_stability
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, nonlinear_rhs, scalar_rhs

UNSTABLE = GearParameters(e=0.1325, V=100.0)


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_scalar_rhs_is_the_vectorised_rhs(model):
    """The float path solve_ivp uses evaluates the same equations as the numpy path."""
    rng = np.random.default_rng(3)
    p = GearParameters(e=0.1325, V=97.0)
    f, g = scalar_rhs(model, p), nonlinear_rhs(model, p)
    n = 3 if model == "1dof" else 5
    scale = np.array([0.3, 40.0, 0.05] if n == 3 else [0.3, 40.0, 0.01, 1.0, 0.05])
    states = rng.normal(size=(300, n)) * scale  # spans both tyre saturations
    moments = rng.normal(size=300) * 500.0
    for x, m in zip(states, moments):
        np.testing.assert_allclose(f(0.0, x, m), g(0.0, x, m), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(g(0.0, states.T, moments), np.array(
        [f(0.0, x, m) for x, m in zip(states, moments)]).T, rtol=1e-12, atol=1e-9)


def test_unstable_point_settles_on_a_bounded_cycle():
    lin = point_stability(get_model("1dof"), UNSTABLE)
    assert not lin.stable
    big = limit_cycle(get_model("1dof"), UNSTABLE)
    assert big.status == "limit cycle" and big.settled
    assert 0.01 < big.amplitude < 0.1  # bounded by the saturating tyre
    assert big.frequency_hz == pytest.approx(lin.shimmy_frequency, rel=0.02)
    # Approached from below, the same cycle (within the settle tolerances).
    small = limit_cycle(get_model("1dof"), UNSTABLE, SettleRule(psi0=0.01))
    assert small.status == "limit cycle"
    assert small.amplitude == pytest.approx(big.amplitude, rel=3 * big.rule.tolerance)
    assert small.window_amplitudes[0] < small.amplitude < big.window_amplitudes[0]


def test_stable_point_decays():
    r = limit_cycle(get_model("1dof"), GearParameters(e=0.1325, V=80.0))
    assert r.status == "decayed" and r.amplitude == 0.0 and math.isnan(r.frequency_hz)
    assert r.linear_stable
    r = limit_cycle(get_model("2dof"), GearParameters(e=0.05, V=100.0))
    assert r.status == "decayed"


def test_amplitude_is_small_near_the_hopf_point():
    v_hopf = critical_values(get_model("1dof"), UNSTABLE, "V", 1, 200).crossings[0].value
    near = limit_cycle(get_model("1dof"), UNSTABLE.replace(V=v_hopf + 1.5), SettleRule(psi0=0.02, t_max=60))
    far = limit_cycle(get_model("1dof"), UNSTABLE, SettleRule(psi0=0.05))
    assert near.status == far.status == "limit cycle"
    assert near.amplitude < 0.6 * far.amplitude
    # Supercritical Hopf: amplitude² grows like the linear growth rate.
    ratio = near.amplitude**2 / far.amplitude**2
    assert ratio == pytest.approx(near.linear_max_real / far.linear_max_real, rel=0.35)


def test_a_transient_is_not_a_cycle():
    r = limit_cycle(get_model("1dof"), UNSTABLE.replace(V=88.5), SettleRule(t_max=2.0))
    assert r.status == "not settled" and not r.settled and math.isnan(r.amplitude)
    assert r.last_amplitude > 0


def test_judge_rules():
    rule = SettleRule(window=0.25, tolerance=5e-3)
    k = np.arange(12)
    assert judge(np.full(12, 0.03), rule, 0.1, False) == "limit cycle"
    # Slow approach (q = 0.98 per window): each change is < tol, but much more is still to come.
    slow = 0.03 + 0.01 * 0.98**k
    assert np.all(np.abs(np.diff(slow[-4:])) / slow[-3:] < rule.tolerance)
    assert judge(slow, rule, 0.1, False) is None
    fast = 0.03 + 0.01 * 0.3**k
    assert judge(fast, rule, 0.1, False) == "limit cycle"
    # Decay at the linear rate of a stable point, and a decay to nothing.
    decay = 0.02 * np.exp(-0.3 * rule.window * k)
    assert judge(decay, rule, -0.3, True) == "decayed"
    assert judge(decay, rule, -0.1, True) is None
    assert judge(np.array([1e-6]), rule, -0.3, True) == "decayed"


def test_sweep_in_workers_matches_in_process_and_marks_the_linear_changes():
    sweep = GridAxis("V", 70.0, 130.0, 3)
    rule = SettleRule(psi0=0.05)
    par = bifurcation(get_model("1dof"), GearParameters(e=0.1325), sweep, rule, workers=2)
    seq = bifurcation(get_model("1dof"), GearParameters(e=0.1325), sweep, rule, workers=1)
    assert list(par.status) == list(seq.status) == ["decayed", "limit cycle", "decayed"]
    np.testing.assert_array_equal(par.amplitude, seq.amplitude)
    assert [c.direction for c in par.critical.crossings] == ["destabilising", "stabilising"]
    assert par.counts() == {"limit cycle": 1, "decayed": 2, "not settled": 0, "diverged": 0}
    d = par.as_dict()
    assert len(d["points"]) == 3 and d["points"][1]["status"] == "limit cycle"
    assert pickle.loads(pickle.dumps(par.points[1])).amplitude == par.points[1].amplitude


def test_sweep_can_be_cancelled_between_points():
    gen = iter_bifurcation(get_model("1dof"), GearParameters(e=0.1325), GridAxis("V", 60, 130, 8),
                           SettleRule(psi0=0.05), workers=2)
    first = next(gen)
    assert 0 < first <= 1
    gen.close()  # shuts the pool down and cancels the points not started


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"psi0": 2.0}, "psi0"), ({"t_max": 0.1}, "t_max"), ({"tolerance": 0.0}, "tolerance"),
    ({"window": 100.0}, "window"),
])
def test_bad_rules(kwargs, match):
    with pytest.raises(LageshInputError, match=match):
        SettleRule(**kwargs)


def test_bad_sweeps():
    with pytest.raises(LageshInputError, match="workers"):
        bifurcation(get_model("1dof"), GearParameters(), GridAxis("V", 1, 2, 2), workers=0)
    with pytest.raises(LageshInputError, match="at most"):
        bifurcation(get_model("1dof"), GearParameters(), GridAxis("V", 1, 2, 5000))
