"""Figures of merit against manual computations, and the three-way comparison."""

import numpy as np
import pytest

from lagesh.analysis.control import merit
from lagesh.analysis.control.designs import (
    DesignRefused,
    controlled_response,
    design_controller,
    design_lqr,
    placement_refusal,
)
from lagesh.analysis.control.merit import (
    compare_controllers,
    converges,
    figures_of_merit,
    settling_time,
)
from lagesh.analysis.control.settings import MARKET_MOMENT, ControllerSettings
from lagesh.analysis.dynamics.simulation import Simulation
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters, get_model
from lagesh.models.modelfile import parse_model_text

UNSTABLE = GearParameters(e=0.1325, V=120.0)


def test_settling_time_of_an_exponential():
    t = np.linspace(0, 1, 10001)
    a = 20.0
    ts = settling_time(t, 0.1 * np.exp(-a * t), 0.1)
    assert ts == pytest.approx(np.log(50.0) / a, abs=t[1])
    assert settling_time(t, 0.001 * np.ones_like(t), 0.1) == 0.0
    assert np.isnan(settling_time(t, 0.1 * np.exp(-t), 0.1))  # still outside at the end


def manual_settling(t, psi, psi0):
    """Walk back from the end to the last sample outside the 2 % band."""
    band = 0.02 * psi0
    k = len(t) - 1
    while k >= 0 and abs(psi[k]) <= band:
        k -= 1
    return t[k + 1]


def test_settling_time_of_the_lqr_response_matches_manual():
    resp = controlled_response(design_lqr(get_model("1dof"), UNSTABLE), t_end=0.5)
    m = figures_of_merit(resp)
    psi = resp.closed_loop.state("psi")
    assert m.settling_time == manual_settling(resp.closed_loop.t, psi, 0.1)
    # a decaying oscillation at the shimmy mode's decay rate sets roughly the same time
    sigma = -resp.design.closed_loop_poles[0].real
    assert m.settling_time == pytest.approx(np.log(50.0) / sigma, rel=0.3)


def test_damping_ratio_of_a_design():
    d = design_lqr(get_model("1dof"), UNSTABLE)
    m = figures_of_merit(controlled_response(d, t_end=0.3))
    p = d.closed_loop_poles[np.argmax(d.closed_loop_poles.imag)]
    assert m.damping_ratio == pytest.approx(-p.real / abs(p))
    assert m.shimmy_frequency == pytest.approx(p.imag / (2 * np.pi))


def _sim(psi, t):
    states = np.column_stack([psi, np.zeros_like(psi), np.zeros_like(psi)])
    return Simulation(get_model("1dof"), False, t, states, ("psi", "dpsi", "y1"))


def test_convergence_definition():
    t = np.linspace(0, 1, 2001)
    assert converges(_sim(0.1 * np.exp(-10 * t) * np.cos(300 * t), t))
    assert not converges(_sim(0.1 * np.exp(-1 * t) * np.cos(300 * t), t))  # still 3.7 % at the end
    assert not converges(_sim(0.1 * np.cos(300 * t) * (1 - 0.995 * (t < 0.5)), t))  # regrowing
    growing = 0.1 * np.where(t < 0.9, np.exp(-20 * t), 1e-3 * np.exp(20 * (t - 0.9)))
    assert not converges(_sim(growing, t))  # small (< 1 %) but growing over the last 10 %
    resting = 0.1 * np.where(t < 0.9, np.exp(-20 * t), 1e-5 * np.exp(20 * (t - 0.9)))
    assert converges(_sim(resting, t))  # below the 0.1 % floor: at rest


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_defaults_converge_on_the_nonlinear_plant(model):
    model = get_model(model)
    cmp = compare_controllers(model, UNSTABLE, t_end=1.0, nonlinear=True)
    assert all(m.converged for m in cmp.merits)


def test_compare_three_types_at_the_thesis_point():
    cmp = compare_controllers(get_model("1dof"), UNSTABLE, t_end=1.0)
    kinds = [m.kind for m in cmp.merits]
    assert kinds == ["lqr", "place", "pid"]
    for m in cmp.merits:
        assert m.closed_loop_stable and m.converged
        assert m.peak_moment < MARKET_MOMENT
        assert 0 < m.settling_time < 1.0 and 0 < m.damping_ratio < 1
    rows = cmp.table()
    assert rows[0]["gain"] == pytest.approx(design_lqr(get_model("1dof"), UNSTABLE).gain.tolist())
    assert all(np.isfinite(r["settling_time"]) for r in rows)
    assert not cmp.open_loop.diverged
    # an explicit selection and a shared actuator limit
    cmp = compare_controllers(get_model("2dof"), UNSTABLE, [ControllerSettings(kind="pid", kd=30.0)],
                              t_end=0.3, moment_limit=800.0)
    assert len(cmp.merits) == 1 and cmp.merits[0].moment_limit == 800.0
    assert cmp.merits[0].peak_moment <= 800.0


# --- the Compare rule: a type that cannot act on the plant is left out, with why -----

#: The 1-DOF gear with a fourth state w' = lam·w the actuator moment does not reach:
#: unstable for lam > 0, so no pole set can stabilise it.
STUCK_MODE_MODEL = """
[model]
name = "1dof-stuck"
states = ["psi", "dpsi", "y1", "w"]
input = "M"

[parameters]
k_psi = { default = 100000 }
c_psi = { default = 50 }
Iz = { default = 1, min = 0 }
K = { default = -270 }
Fz = { default = 9000 }
C_m_alpha = { default = -2 }
C_f_alpha = { default = 20 }
a = { default = 0.1 }
e = { default = 0.1325 }
V = { default = 120, min = 0 }
sigma = { default = 0.3, min = 0 }
lam = { default = 5 }

[equations]
psi = "dpsi"
dpsi = "(-k_psi*psi - c_psi*dpsi + K/V*dpsi + Fz*C_m_alpha*y1/sigma - e*C_f_alpha*Fz*y1/sigma + M)/Iz"
y1 = "-V/sigma*y1 + V*psi + (e - a)*dpsi"
w = "lam*w"
"""


def stuck_mode_model() -> GearModel:
    return GearModel(parse_model_text(STUCK_MODE_MODEL, "test: 1dof-stuck"))


def test_placement_is_left_out_where_an_unstable_mode_cannot_be_moved():
    model = stuck_mode_model()
    params = model.defaults()
    assert placement_refusal(model, params) == (
        "the actuator moment cannot move the unstable mode(s) at 5 1/s, so no pole set can "
        "stabilise this plant")
    assert placement_refusal(model, model.defaults(lam=-5.0)) is None  # a stable one stays
    cmp = compare_controllers(model, params, [ControllerSettings(kind="place"),
                                              ControllerSettings(kind="pid")], t_end=0.1)
    assert [m.kind for m in cmp.merits] == ["pid"]
    assert cmp.refused == {"place": placement_refusal(model, params)}
    with pytest.raises(LageshInputError, match="nothing to compare: pole placement is left "
                                               "out: the actuator moment cannot move"):
        compare_controllers(model, params, [ControllerSettings(kind="place")], t_end=0.1)


def test_a_normal_plant_refuses_no_type():
    model = get_model("1dof")
    assert placement_refusal(model, UNSTABLE) is None
    cmp = compare_controllers(model, UNSTABLE, t_end=0.1)
    assert [m.kind for m in cmp.merits] == ["lqr", "place", "pid"] and cmp.refused == {}


def test_each_controller_is_designed_once(monkeypatch):
    calls = []

    def counted(model, params, settings=None):
        calls.append(settings.kind)
        return design_controller(model, params, settings)

    monkeypatch.setattr(merit, "design_controller", counted)
    cmp = compare_controllers(get_model("1dof"), UNSTABLE, t_end=0.1)
    assert calls == ["lqr", "place", "pid"]
    assert [r.design.kind for r in cmp.responses] == calls


def test_a_design_refused_for_its_inputs_names_its_type():
    with pytest.raises(DesignRefused, match="exactly 3 poles") as info:
        compare_controllers(get_model("1dof"), UNSTABLE,
                            [ControllerSettings(kind="lqr"),
                             ControllerSettings(kind="place", poles=(-1.0, -2.0))], t_end=0.1)
    assert info.value.kind == "place"
