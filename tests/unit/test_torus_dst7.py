"""A real gear's tori: dst7 (rake 0.2456 rad) at Fz = 150 kN.

There the torsional (10 Hz) and the lateral (11.8 Hz) modes are both unstable over a band of
speeds, and each mode's branch of cycles loses or gains stability through a torus
(Neimark–Sacker) bifurcation — the double-Hopf scenario Thota, Krauskopf & Lowenberg describe
for nose gears. Continued in (Fz, V), each torus curve must pass through the torus that
one-parameter continuation locates at another Fz, and end where its cycle shrinks onto the
equilibrium at the point where the two Hopf curves cross (a double-Hopf point: at that Fz
the two Hopf speeds coincide).
"""

from __future__ import annotations

import numpy as np
import pytest

from lagesh.analysis.dynamics.bistable import _kappa
from lagesh.analysis.dynamics.continuation import continuation
from lagesh.analysis.dynamics.special_curves import CurveTracer
from lagesh.analysis.stability.critical import critical_values
from lagesh.models import get_model

pytestmark = pytest.mark.slow


def _tori(m, fz: float):
    p = m.defaults(phi=0.2456, Fz=fz)
    r = continuation(m, p, "V", 0.5, 30.0, search=None)
    return p, [(b, sp) for b in r.relevant_branches for sp in b.special if sp.kind == "torus"]


def _trace(tracer, sp, fz):
    work = tracer.trace(sp.x0, sp.period, sp.value, fz, 1e-3, _kappa(sp))
    while True:
        try:
            next(work)
        except StopIteration as stop:
            return stop.value


def test_dst7_torus_curves_hold_the_line_points_and_meet_at_the_double_hopf_point():
    m = get_model("dst7")
    p, tori = _tori(m, 150000.0)
    assert len(tori) == 2
    for _, sp in tori:
        assert sp.located
        mu = sp.multipliers[1:]
        pair = mu[np.abs(mu.imag) > 1e-6]
        assert np.min(np.abs(np.abs(pair) - 1.0)) < 1e-6
        assert -1 < _kappa(sp) < 1
    tracer = CurveTracer(m, p, "Fz", "V", (100000.0, 200000.0), (0.5, 30.0), "torus")
    curves = [_trace(tracer, sp, 150000.0) for _, sp in tori]
    ends = []
    for c in curves:
        assert c is not None and c.kind == "torus"
        assert "left the plane" in c.ends
        assert any(e.startswith("met the Hopf curve") for e in c.ends)
        k = 0 if c.amplitude[0] < c.amplitude[-1] else -1
        assert c.amplitude[k] < 0.01
        ends.append((float(c.x[k]), float(c.y[k])))
        assert np.all(np.abs(c.kappa) < 1)
    # Both end at the same point: where the two Hopf speeds coincide.
    (f1, v1), (f2, v2) = ends
    assert abs(f1 - f2) < 1e-3 * f1 and abs(v1 - v2) < 1e-3 * v1
    crit = critical_values(m, m.defaults(phi=0.2456, Fz=f2), "V", 5.0, 15.0)
    hopf = sorted(c.value for c in (*crit.crossings, *crit.mode_crossings))
    assert len(hopf) == 2 and hopf[1] - hopf[0] < 0.01 and abs(hopf[0] - v2) < 0.01
    # The torsional branch's torus at Fz = 165 kN, by continuation along V, is on its curve.
    # (There the lateral mode's Hopf point has left the speeds searched: one torus.)
    _, ((_, at),) = _tori(m, 165000.0)
    (c10,) = [c for c in curves if abs(c.period[0] - at.period) < 0.05 * at.period]
    v, period = tracer.at_x(c10, 165000.0)
    assert at.value == pytest.approx(v, abs=1e-6)
    assert at.period == pytest.approx(period, rel=1e-7)
