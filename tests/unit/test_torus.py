"""Torus (Neimark–Sacker) bifurcations of cycles: located in one parameter, continued in two.

The constructed normal form (model_files/torus_normal_form.toml) has a cycle
psi² + y² = R² of period T = 2π/w = 0.1 s at every parameter whose transverse Floquet
multipliers are exactly exp(k (mu − nu²) T ± i b T), b = b0 + b1 nu: a torus on the parabola
mu = nu² with kappa = cos θ = cos(b T) along it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.dynamics.bistable import _kappa
from lagesh.analysis.dynamics.branch import BranchFollower, ContinuationSettings
from lagesh.analysis.dynamics.special_curves import CurveTracer, traced
from lagesh.analysis.progress import run
from lagesh.models import load_model_file

TORUS = Path(__file__).parent / "model_files" / "torus_normal_form.toml"
T, R, NU = 0.1, 0.1, 0.3
SETTINGS = ContinuationSettings(dense_cycles=0, max_points=40)


def _theta(nu: float, b0: float = 20.0, b1: float = 10.0) -> float:
    return (b0 + b1 * nu) * T


def _torus_point(m, params):
    fo = BranchFollower(m, params, "mu", -0.2, 0.5, SETTINGS)
    base = run(fo.follow_from(fo.correct_at(np.array([R, 0.0, 0.0]), T, 0.0), None))
    (sp,) = [s for s in base.special if s.kind == "torus"]
    return base, sp



@pytest.fixture(scope="module")
def model():
    return load_model_file(TORUS)


@pytest.fixture(scope="module")
def point(model):
    return _torus_point(model, model.defaults(nu=NU))


def test_the_torus_is_located_with_its_pair_on_the_unit_circle_at_the_angle_bt(point):
    base, sp = point
    assert sp.located and sp.value == pytest.approx(NU**2, abs=1e-8)
    pair = sp.multipliers[1:]
    assert np.max(np.abs(np.abs(pair) - 1.0)) < 1e-6
    assert _kappa(sp) == pytest.approx(math.cos(_theta(NU)), abs=1e-7)
    # stable before it, unstable after (the pair outside)
    assert all(c.stable for c in base.points if c.value < NU**2 - 1e-3)
    assert all(c.unstable_multipliers == 2 for c in base.points if c.value > NU**2 + 1e-3)


def test_the_torus_curve_is_the_parabola_with_kappa_cos_bt_along_it(model, point):
    _, sp = point
    tracer = CurveTracer(model, model.defaults(nu=NU), "nu", "mu", (-0.6, 0.6), (-0.2, 0.5),
                         "torus")
    curve = run(traced(tracer.trace(sp.x0, sp.period, sp.value, NU, 1e-3, _kappa(sp))))
    assert curve is not None and curve.kind == "torus"
    assert curve.ends == ("left the plane", "left the plane")
    assert curve.x.min() < -0.55 and curve.x.max() > 0.55
    assert np.max(np.abs(curve.y - curve.x**2)) < 1e-9
    assert np.max(np.abs(curve.kappa - np.cos(_theta(curve.x)))) < 1e-9
    assert np.max(np.abs(curve.period - T)) < 1e-9
    assert curve.as_dict()["kappa"] == curve.kappa.tolist()
    # One-parameter continuation at another nu locates its torus on the curve.
    _, other = _torus_point(model, model.defaults(nu=-0.4))
    y, period = tracer.at_x(curve, -0.4)
    assert period == pytest.approx(T, rel=1e-9)
    assert other.value == pytest.approx(y, abs=1e-7)
    assert y == pytest.approx(0.16, abs=1e-9)


def test_the_torus_curve_passes_the_1_2_resonance_where_the_angle_is_pi(model):
    """With b1 = 20 the angle b T reaches π at nu = π/2 − 1 (kappa = −1, both multipliers at
    −1) and goes on past it: the pair stays on the circle, at the angle 2π − b T, so the
    curve goes on with kappa = cos(b T) coming back up from −1."""
    params = model.defaults(nu=NU, b1=20.0)
    _, sp = _torus_point(model, params)
    tracer = CurveTracer(model, params, "nu", "mu", (-0.8, 0.8), (-0.2, 0.8), "torus")
    curve = run(traced(tracer.trace(sp.x0, sp.period, sp.value, NU, 1e-3, _kappa(sp))))
    assert curve is not None and curve.ends == ("left the plane", "left the plane")
    resonance = math.pi / 2 - 1
    assert curve.x.max() > resonance + 0.1
    assert np.all(np.abs(curve.kappa) < 1.0)
    assert np.max(np.abs(curve.kappa - np.cos(_theta(curve.x, b1=20.0)))) < 1e-8
    assert np.max(np.abs(curve.y - curve.x**2)) < 1e-9
