"""Period doubling: the doubled branch in one parameter, the curve in two.

The constructed normal form (model_files/pd_normal_form.toml) has a cycle psi² + y² = R²
of period T = 2π/w = 0.1 s at every parameter whose transverse Floquet multipliers are
exactly −exp(k (mu − nu²) T) and −exp(−k beta T): it period-doubles on mu = nu² (the
multiplier −1), and, since theta' = w exactly, every cycle of the doubled branch has period
exactly 2T. The period-2 branch doubles again (a cascade; not in closed form): that point is
checked against a monodromy matrix computed independently — central differences of the flow
integrated by scipy's DOP853, not the variational equations the continuation uses.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lagesh.analysis.dynamics.branch import BranchFollower, ContinuationSettings
from lagesh.analysis.dynamics.period_doubling import doubling_gap, iter_doubled_branches
from lagesh.analysis.dynamics.special_curves import CurveTracer, traced
from lagesh.analysis.progress import run
from lagesh.models import load_model_file

PD = Path(__file__).parent / "model_files" / "pd_normal_form.toml"
T = 0.1  # 2π/w
R = 0.1
NU = 0.3
SETTINGS = ContinuationSettings(dense_cycles=0, max_points=60, max_doublings=1)


def _line(m, nu: float, lo: float = -0.2, hi: float = 0.7):
    """The period-1 branch through its cycle at mu = 0 and its period-2 branch, at nu."""
    fo = BranchFollower(m, m.defaults(nu=nu), "mu", lo, hi, SETTINGS)
    seed = fo.correct_at(np.array([R, 0.0, 0.0]), T, 0.0)
    base = run(fo.follow_from(seed, None))
    doubled = run(iter_doubled_branches(fo, [base], [base]))
    return fo, base, doubled


@pytest.fixture(scope="module")
def model():
    return load_model_file(PD)


@pytest.fixture(scope="module")
def line(model):
    return _line(model, NU)


def _flow(m, params):
    from lagesh.analysis.dynamics.shooting import Flow

    return Flow(m, params, "mu")


def _phi(flow, x0, t, mu):
    sol = solve_ivp(lambda _t, x: flow.rhs(x, mu), (0.0, t), x0, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    return sol.y[:, -1]


def _monodromy(flow, x0, t, mu, h=1e-6):
    """∂φ(t)/∂x₀ by central differences of an independent integration."""
    n = x0.size
    M = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        M[:, j] = (_phi(flow, x0 + e, t, mu) - _phi(flow, x0 - e, t, mu)) / (2 * h)
    return M


def test_the_period_doubling_is_located_on_the_parabola_with_a_multiplier_at_minus_one(line):
    _, base, _ = line
    (sp,) = [s for s in base.special if s.kind == "period-doubling"]
    assert sp.located
    assert sp.value == pytest.approx(NU**2, abs=1e-8)
    assert float(np.min(np.abs(sp.multipliers + 1.0))) < 1e-6
    assert sp.period == pytest.approx(T, rel=1e-9)


def test_the_doubled_branch_has_twice_the_period_and_is_a_fixed_point_of_the_doubled_map(
        model, line):
    _, base, doubled = line
    (b,) = doubled
    assert b.multiple == 2 and b.doubled_from is not None
    assert b.label("mu") == f"period-2 branch from the period doubling at mu = {b.start:.6g}"
    assert b.start == pytest.approx(NU**2, abs=1e-8)
    assert len(b.points) > 10
    # Born at the period doubling: its first cycle there, with twice the period.
    assert b.points[0].value == pytest.approx(NU**2, abs=1e-3)
    assert doubling_gap(b) < 1e-9
    assert max(abs(c.period - 2 * T) for c in b.points) < 1e-9  # theta' = w exactly
    # It exists past the doubling only, where it is stable and the period-1 cycle is not.
    inside = [c for c in b.points if c.value < 0.45]
    assert min(c.value for c in b.points) > NU**2 - 1e-6
    assert all(c.stable for c in inside)
    assert all(not c.stable for c in base.points if c.value > NU**2 + 1e-3)
    # Independently: a fixed point of φ(2T) but not of φ(T) (it is no period-1 cycle).
    flow = _flow(model, model.defaults(nu=NU))
    c = min(b.points, key=lambda c: abs(c.value - 0.3))
    assert np.max(np.abs(_phi(flow, c.x0, c.period, c.value) - c.x0)) < 1e-7
    assert np.max(np.abs(_phi(flow, c.x0, c.period / 2, c.value) - c.x0)) > 1e-3
    # Its amplitude grows from the period-1 cycle's, R, at the doubling.
    assert b.points[0].amplitude == pytest.approx(R, abs=2e-3)
    assert c.amplitude > b.points[0].amplitude


def test_the_cascade_next_doubling_is_located_with_its_own_multiplier_at_minus_one(model, line):
    _, _, (b,) = line
    (sp,) = [s for s in b.special if s.kind == "period-doubling"]
    assert sp.located and NU**2 + 0.05 < sp.value < 0.7
    assert sp.period == pytest.approx(2 * T, rel=1e-8)
    flow = _flow(model, model.defaults(nu=NU))
    mu = np.linalg.eigvals(_monodromy(flow, sp.x0, sp.period, sp.value))
    assert float(np.min(np.abs(mu + 1.0))) < 1e-5  # (differences: to their accuracy)


def test_a_branch_switch_is_not_repeated_at_a_point_already_followed(line):
    fo, base, doubled = line
    assert run(iter_doubled_branches(fo, [base], [base, *doubled])) == []


def test_the_period_doubling_curve_is_the_parabola_and_holds_the_points_of_other_lines(
        model, line):
    _, base, _ = line
    (sp,) = [s for s in base.special if s.kind == "period-doubling"]
    tracer = CurveTracer(model, model.defaults(nu=NU), "nu", "mu", (-0.6, 0.6), (-0.2, 0.7),
                         "period-doubling")
    curve = run(traced(tracer.trace(sp.x0, sp.period, sp.value, NU, 1e-3)))
    assert curve is not None and curve.kind == "period-doubling" and not curve.closed
    assert curve.ends == ("left the plane", "left the plane")
    assert curve.x.min() < -0.55 and curve.x.max() > 0.55
    assert np.max(np.abs(curve.y - curve.x**2)) < 1e-9
    assert np.max(np.abs(curve.period - T)) < 1e-9
    # Independently: a multiplier at −1 of a monodromy from differences, at three points.
    for i in (0, curve.x.size // 3, curve.x.size - 1):
        if not -0.6 <= curve.x[i] <= 0.6:
            continue
        flow = _flow(model, model.defaults(nu=float(curve.x[i])))
        fo = BranchFollower(model, model.defaults(nu=float(curve.x[i])), "mu", -1, 1,
                            SETTINGS)
        st = fo.correct_at(np.array([R, 0.0, 0.0]), T, float(curve.y[i]))
        mu = np.linalg.eigvals(_monodromy(flow, st.x0, st.T, st.p))
        assert float(np.min(np.abs(mu + 1.0))) < 1e-6


def test_the_second_doubling_curve_holds_the_cascade_points_of_other_lines(model, line):
    """The period-4 doubling (not in closed form) continued in two parameters from nu = 0.3
    passes through the point one-parameter continuation locates at nu = 0.1 and nu = 0.5."""
    _, _, (b2,) = line
    (sp,) = [s for s in b2.special if s.kind == "period-doubling"]
    tracer = CurveTracer(model, model.defaults(nu=NU), "nu", "mu", (-0.1, 0.6), (-0.2, 1.0),
                         "period-doubling")
    curve = run(traced(tracer.trace(sp.x0, sp.period, sp.value, NU, 1e-3)))
    assert curve is not None
    assert np.max(np.abs(curve.period - 2 * T)) < 1e-9
    order = np.argsort(curve.x)
    for nu in (0.1, 0.5):
        _, _, (other,) = _line(model, nu, -0.2, 1.0)
        (at,) = [s for s in other.special if s.kind == "period-doubling"]
        on_curve = float(np.interp(nu, curve.x[order], curve.y[order]))
        # (linear interpolation between curve points: its error is the curve's curvature)
        assert at.value == pytest.approx(on_curve, abs=2e-3)
        # The curve's own point at nu (Newton from its nearest): to the location tolerance.
        y, period = tracer.at_x(curve, nu)
        assert at.value == pytest.approx(y, abs=1e-6)
        assert period == pytest.approx(2 * T, rel=1e-9)



def test_no_doubling_with_max_doublings_zero(model):
    s = ContinuationSettings(dense_cycles=0, max_points=30, max_doublings=0)
    fo = BranchFollower(model, model.defaults(nu=NU), "mu", -0.2, 0.4, s)
    base = run(fo.follow_from(fo.correct_at(np.array([R, 0.0, 0.0]), T, 0.0), None))
    assert any(sp.kind == "period-doubling" for sp in base.special)
    assert run(iter_doubled_branches(fo, [base], [base])) == []
    assert math.isfinite(base.points[0].period)
