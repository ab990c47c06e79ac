"""Limit cycles by continuation: Hopf criticality, branches, their bifurcations, bistability."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.dynamics.bistable import iter_bistable_region
from lagesh.analysis.dynamics.continuation import (
    FLOQUET_BAND,
    ContinuationSettings,
    continuation,
)
from lagesh.analysis.dynamics.limit_cycle import limit_cycle
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import run
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import get_model, load_model_file

HERE = Path(__file__).parent / "model_files"
HOPF = HERE / "hopf_normal_form.toml"
BAUTIN = HERE / "bautin_normal_form.toml"
POINT = {"e": 0.1325, "Fz": 10000.0}  # the issue's operating point, V over 1…200 m/s


@pytest.fixture(scope="module")
def one_dof():
    m = get_model("1dof")
    return continuation(get_model("1dof"), m.defaults().replace(**POINT), "V", 1.0, 200.0)


@pytest.fixture(scope="module")
def friction():
    """1-DOF with 2 Nm of Coulomb friction: subcritical Hopf points and folds of cycles."""
    m = get_model("1dof-friction")
    return continuation(m, m.defaults().replace(**POINT, M_f=2.0), "V", 1.0, 200.0)


def drawn(result):
    return [b for b in result.branches if b.repeats is None]


# --- systems with a closed-form answer ----------------------------------------------


@pytest.mark.parametrize("l1", [-1.0, -0.3, 1.0])
def test_hopf_normal_form_cycles_have_the_closed_form_radius_and_period(l1):
    m = load_model_file(HOPF)
    r = continuation(m, m.defaults().replace(l1=l1), "mu", -1.0, 1.0)
    (h,) = r.hopf
    assert abs(h.value) < 1e-9 and h.frequency_hz == pytest.approx(1.0, rel=1e-9)
    # Kuznetsov's l1 with |q| = 1 and <p, q> = 1: the cubic coefficient times 2/ω.
    assert h.lyapunov_coefficient == pytest.approx(2 * l1 / (2 * math.pi), rel=1e-6)
    assert h.criticality == ("supercritical" if l1 < 0 else "subcritical")
    assert h.cycle_side == (1 if l1 < 0 else -1)
    (b,) = r.branches
    inside = [c for c in b.points if r.in_range(c.value)]
    assert len(inside) >= 10
    for c in inside:
        assert c.amplitude == pytest.approx(math.sqrt(-c.value / l1), rel=1e-4)
        assert c.period == pytest.approx(1.0, rel=1e-8)
        assert c.stable == (l1 < 0)
        assert c.trivial_error < 1e-6
    assert b.special == ()
    assert r.bistable == ()


@pytest.mark.parametrize("beta", [1.0, 0.6])
def test_bautin_normal_form_fold_is_where_the_closed_form_puts_it(beta):
    m = load_model_file(BAUTIN)
    r = continuation(m, m.defaults().replace(beta=beta), "mu", -0.5, 0.2)
    (h,) = r.hopf
    assert h.criticality == "subcritical" and h.cycle_side == -1
    (b,) = r.branches
    (fold,) = b.special
    assert fold.kind == "fold" and fold.located
    assert fold.value == pytest.approx(-beta**2 / 4, abs=1e-7)
    assert fold.amplitude == pytest.approx(math.sqrt(beta / 2), rel=1e-5)
    # A non-trivial multiplier at 1 besides the trivial one: the fold's.
    assert np.sort(np.abs(fold.multipliers - 1.0))[1] < 1e-5
    # Unstable before the fold, stable after it: the big cycles r² = (β + √(β² + 4μ))/2.
    before, after = b.points[:fold.after + 1], b.points[fold.after + 1:]
    assert not any(c.stable for c in before) and all(c.stable for c in after)
    for c in after:
        big = math.sqrt((beta + math.sqrt(beta**2 + 4 * c.value)) / 2)
        assert c.amplitude == pytest.approx(big, rel=1e-4)
    (bi,) = r.bistable
    assert bi[0] == pytest.approx(-beta**2 / 4, abs=1e-7) and bi[1] == pytest.approx(0, abs=1e-9)


def test_bautin_bistable_region_follows_the_fold_parabola():
    m = load_model_file(BAUTIN)
    p = m.defaults()
    x, y = GridAxis("beta", 0.2, 1.0, 41), GridAxis("mu", -0.3, 0.1, 41)
    sm = stability_map(m, p, x, y, "routh")
    region = run(iter_bistable_region(m, p, sm, lines=3, workers=1))
    (curve,) = region.curves
    np.testing.assert_allclose(curve.y, -curve.x**2 / 4, atol=1e-8)
    np.testing.assert_allclose(curve.amplitude, np.sqrt(curve.x / 2), rtol=1e-6)
    assert curve.x.min() <= 0.2 and curve.x.max() >= 1.0  # across the whole plane
    B, MU = np.meshgrid(x.values, y.values)
    exact = (MU > -B**2 / 4) & (MU < 0)
    assert (region.mask == exact).mean() > 0.98  # cells on the parabola may differ
    assert not region.undetermined.any()


# --- the thesis's gear at e = 0.1325 m, Fz = 10 kN -----------------------------------


def test_one_dof_has_two_supercritical_hopf_points_and_one_stable_branch(one_dof):
    assert [h.criticality for h in one_dof.hopf] == ["supercritical", "supercritical"]
    lo, hi = one_dof.critical.unstable_intervals[0]
    assert [h.value for h in one_dof.hopf] == pytest.approx([lo, hi], rel=1e-9)
    assert [h.cycle_side for h in one_dof.hopf] == [1, -1]  # into the shimmy range
    (b,) = drawn(one_dof)
    assert all(c.stable for c in b.points)
    assert b.end.startswith("shrank to the Hopf point")
    assert one_dof.bistable == ()
    assert all(lo - 1e-6 <= c.value <= hi + 1e-6 for c in b.points)


def test_period_at_each_hopf_point_is_two_pi_over_omega(one_dof):
    for b in one_dof.branches:  # one from each Hopf point
        near = [c for c in b.points if abs(c.value - b.hopf.value) < 10.0]
        c0, c1 = sorted(near, key=lambda c: c.amplitude)[:2]
        # The period is even in the amplitude: extrapolate T(A²) to A = 0.
        T0 = c0.period - c0.amplitude**2 * (c1.period - c0.period) / (
            c1.amplitude**2 - c0.amplitude**2)
        assert T0 * b.hopf.frequency_hz == pytest.approx(1.0, rel=1e-5)
    assert one_dof.branches[0].points[0].period * one_dof.hopf[0].frequency_hz == \
        pytest.approx(1.0, rel=1e-5)  # the first cycle, 1 mrad off the Hopf point


def test_small_cycles_grow_like_the_square_root_on_the_predicted_side(one_dof, friction):
    for result in (one_dof, friction):
        for b in drawn(result):
            h = b.hopf
            small = list(itertools.takewhile(lambda c: c.amplitude < 0.012, b.points))[:3]
            assert len(small) >= 2
            for c in small:
                assert (c.value - h.value) * h.cycle_side > 0
            # Closest to the Hopf point the normal form is exact.
            assert small[0].amplitude == pytest.approx(h.predicted_amplitude(small[0].value),
                                                       rel=0.03)
    # For the smooth 1-DOF gear, within 1 % over amplitudes up to 0.012 rad.
    b = drawn(one_dof)[0]
    start = list(itertools.takewhile(lambda c: c.amplitude < 0.012, b.points))
    assert len(start) >= 2
    for c in start:
        assert c.amplitude == pytest.approx(b.hopf.predicted_amplitude(c.value), rel=0.01)


@pytest.mark.parametrize("model, extra", [("1dof", {}), ("1dof-friction", {"M_f": 2.0}),
                                          ("2dof", {})])
def test_stable_cycles_agree_with_long_simulations(model, extra):
    m = get_model(model)
    p = m.defaults().replace(**POINT, **extra)
    r = continuation(m, p, "V", 1.0, 200.0)
    stable = [c for b in drawn(r) for c in b.points if c.stable and c.amplitude > 0.03]
    for c in (stable[len(stable) // 4], stable[3 * len(stable) // 4]):
        lc = limit_cycle(m, p.replace(V=c.value), SettleRule(psi0=0.1))
        assert lc.status == "limit cycle"
        assert lc.amplitude == pytest.approx(c.amplitude, rel=0.005)
        assert 1.0 / lc.frequency_hz == pytest.approx(c.period, rel=0.005)


def test_friction_folds_are_turning_points_with_a_multiplier_at_one(friction):
    assert [h.criticality for h in friction.hopf] == ["subcritical", "subcritical"]
    (b,) = drawn(friction)
    folds = [sp for sp in b.special if sp.kind == "fold"]
    assert len(folds) == 2 and all(sp.located for sp in folds)
    values = np.array([c.value for c in b.points])
    lo_fold, hi_fold = sorted(sp.value for sp in folds)
    # p turns back at a fold: no cycle of the branch lies beyond it.
    assert values.min() >= lo_fold - 1e-9 and values.max() <= hi_fold + 1e-9
    for sp in folds:
        assert np.sort(np.abs(sp.multipliers - 1.0))[1] < 1e-4
        k = sp.after
        assert b.points[k].stable != b.points[k + 1].stable
    h_lo, h_hi = (h.value for h in friction.hopf)
    assert np.allclose(friction.bistable, [(lo_fold, h_lo), (h_hi, hi_fold)], rtol=0, atol=1e-9)


def test_inside_the_bistable_stretch_a_bump_starts_shimmy_that_a_nudge_does_not(friction):
    m = get_model("1dof-friction")
    (lo, hi), _ = friction.bistable
    (b,) = drawn(friction)
    inside = [c for c in b.points if c.stable and lo < c.value < hi]
    assert inside
    c = inside[len(inside) // 2]
    p = m.defaults().replace(**POINT, M_f=2.0, V=c.value)
    assert get_model("1dof-friction").linearise(p).found  # the equilibrium is there …
    assert continuation(m, p, "V", c.value, c.value * 1.0001).critical.stable_at_lo  # … stable
    big = limit_cycle(m, p, SettleRule(psi0=0.1, tolerance=1e-4))
    assert big.status == "limit cycle"
    assert big.amplitude == pytest.approx(c.amplitude, rel=0.005)
    small = limit_cycle(m, p, SettleRule(psi0=0.002))
    assert small.status == "decayed"


def test_orbit_is_periodic_and_has_the_branch_amplitude(one_dof):
    b = drawn(one_dof)[0]
    c = b.points[len(b.points) // 2]
    orbit = one_dof.orbit(c)
    np.testing.assert_allclose(orbit.states[:, -1], orbit.states[:, 0], atol=1e-7)
    assert orbit.t[-1] == pytest.approx(c.period)
    assert orbit.states[orbit.yaw].max() == pytest.approx(c.amplitude, rel=1e-3)
    assert np.abs(c.multipliers[1:]).max() < 1 - FLOQUET_BAND


@pytest.mark.slow
def test_dst7_issue_case_every_hopf_point_has_a_branch():
    m = get_model("dst7")
    r = continuation(m, m.defaults().replace(phi=0.2456), "V", 0.5, 98.6)
    assert len(r.hopf) == 3
    for h, b in zip(r.hopf, r.branches):
        assert b.hopf is h and b.points
        near = min(b.points, key=lambda c: abs(c.value - h.value))
        assert near.period * h.frequency_hz == pytest.approx(1.0, rel=1e-3)
    assert all(c.trivial_error < 1e-5 for b in r.branches for c in b.points)


# --- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, words", [
    ({"max_points": 1}, "max_points"),
    ({"step": 2.0}, "steps"),
    ({"start_amplitude": 0.0}, "amplitudes"),
])
def test_bad_settings_are_refused(kwargs, words):
    with pytest.raises(LageshInputError, match=words):
        ContinuationSettings(**kwargs)


def test_bad_sweeps_are_refused():
    p = get_model("1dof").defaults()
    with pytest.raises(LageshInputError):
        continuation(get_model("1dof"), p, "V", 200.0, 1.0)
    with pytest.raises(LageshInputError):
        continuation(get_model("1dof"), p, "no_such", 1.0, 2.0)
    with pytest.raises(LageshInputError, match="scalars"):
        continuation(get_model("1dof"), p.replace(e=np.array([0.1, 0.2])), "V", 1.0, 200.0)


def test_cycles_at_a_value_are_exact_and_every_crossing_is_found(friction):
    (lo, hi), _ = friction.bistable
    V = 0.5 * (lo + hi)
    small, big = sorted(friction.cycles_at(V), key=lambda c: c.amplitude)
    assert small.value == big.value == V
    assert not small.stable and big.stable  # the threshold a disturbance must pass, the shimmy
    assert small.amplitude < 0.03 < big.amplitude
    assert friction.cycles_at(30.0) == ()  # no cycle at all below the fold
    m = load_model_file(HOPF)
    r = continuation(m, m.defaults(), "mu", -1.0, 1.0)
    (c,) = r.cycles_at(0.37)
    assert c.amplitude == pytest.approx(math.sqrt(0.37), rel=1e-6)
