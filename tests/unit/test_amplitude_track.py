"""Amplitude maps by tracking cycles (method "track") against the simulation map, the
Floquet verdict, and the command's --method."""

import json

import numpy as np
import pytest

from lagesh.analysis.dynamics.amplitude_map import amplitude_map
from lagesh.analysis.dynamics.amplitude_track import (
    confidently_stable,
    iter_map,
    largest_nontrivial,
    track_map,
)
from lagesh.analysis.integration.verdict import LIMIT_CYCLE, SettleRule
from lagesh.analysis.progress import run
from lagesh.analysis.sweep import GridAxis
from lagesh.cli.main import main
from lagesh.errors import LageshInputError
from lagesh.models import get_model

#: Both maps under the same, shorter rule (the comparison needs only the same rule).
RULE = SettleRule(t_max=8.0)
#: Tracked amplitudes against the simulation's: the simulation stops once its window amplitude
#: is within the rule's tolerance of settling, so near a Hopf point (a slowly attracting small
#: cycle) the two differ by up to about that tolerance (measured: 4.5e-3 at one point of 108,
#: median ~1e-5).
AMPLITUDE_RTOL = RULE.tolerance


@pytest.mark.parametrize("Fz", [19000.0, 9000.0])
def test_track_map_equals_simulation_map(Fz):
    """12 × 12 on 1dof: every verdict equal but 'not settled' ↔ a tracked cycle; amplitudes
    within AMPLITUDE_RTOL; at 19 kN most cycles come from tracking, not simulation."""
    m = get_model("1dof")
    p = m.defaults(Fz=Fz)
    x, y = GridAxis("e", 0.0, 0.3, 12), GridAxis("V", 1.0, 200.0, 12)
    sim = amplitude_map(m, p, x, y, RULE, workers=1)
    tr = track_map(m, p, x, y, RULE, workers=1)
    assert tr.method == "track" and sim.method == "simulate"
    # The one allowed difference: a cycle tracked (stable, the equilibrium unstable) where the
    # simulation had not settled by t_max (a slowly attracting cycle near the Hopf point).
    differ = tr.status != sim.status
    assert np.all((sim.status[differ] == "not settled") & (tr.status[differ] == "limit cycle"))
    assert not np.any(tr.cycles.linear_stable[differ])
    assert differ.sum() <= 3
    both = (sim.code == LIMIT_CYCLE) & (tr.code == LIMIT_CYCLE)
    np.testing.assert_allclose(tr.amplitude[both], sim.amplitude[both], rtol=AMPLITUDE_RTOL)
    np.testing.assert_allclose(tr.frequency_hz[both], sim.frequency_hz[both], rtol=1e-2)
    tracked = (tr.code == LIMIT_CYCLE) & (tr.cycles.t_run == 0)
    if Fz == 19000.0:
        assert tracked.sum() > 0.5 * both.sum()
    assert tr.as_dict()["method"] == "track"
    assert tr.notes["tracked"] + tr.notes["simulated"] == tr.n_points


def test_floquet_verdict():
    """The trivial multiplier (closest to 1) is left out; its distance from 1 widens the
    margin; unknown multipliers are not stable."""
    mult = np.array([[1.0, 0.5, 1e-3], [1.0 + 1e-8, 0.9995, 0.1], [1.1, 0.5, 0.1],
                     [np.nan, 0.1, 0.1], [1.0, 1.2, 0.1]], dtype=complex)
    mu, err = largest_nontrivial(mult)
    np.testing.assert_allclose(mu[:3], [0.5, 0.9995, 0.5])
    assert err[2] == pytest.approx(0.1)
    np.testing.assert_array_equal(confidently_stable(mult), [True, False, True, False, False])


def test_unknown_method_refused():
    m = get_model("1dof")
    x, y = GridAxis("e", 0.0, 0.3, 2), GridAxis("V", 1.0, 200.0, 2)
    with pytest.raises(LageshInputError, match="method"):
        run(iter_map("guess", m, m.defaults(), x, y))


def test_command_method_track_json(capsys):
    assert main(["amplitude-map", "--model", "1dof", "--set", "Fz=19000", "--x", "e=0:0.2:3",
                 "--y", "V=150:200:2", "--method", "track", "--workers", "1", "--t-max", "4",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "track"
    assert out["track"]["tracked"] + out["track"]["simulated"] == 6
    assert set(np.ravel(out["status"])) <= {"limit cycle", "decayed", "not settled", "diverged"}


def test_lagrange_weights_reproduce_polynomials():
    """Through K nodes the weights give every polynomial of degree < K exactly (absent nodes
    weigh nothing); one node: its value."""
    from lagesh.analysis.dynamics.amplitude_track import lagrange_weights

    nodes = np.array([[4, 0, 8, 12], [4, 0, -1, -1], [9, -1, -1, -1], [3, -1, 7, -1]])
    at = np.array([5.0, 6.0, 11.0, 4.0])
    w = lagrange_weights(nodes, at)
    assert np.all(w[nodes < 0] == 0.0)
    cubic = lambda c: 0.5 - 2.0 * c + 0.25 * c**2 - 0.01 * c**3
    line = lambda c: 3.0 + 0.7 * c
    np.testing.assert_allclose((w[0] * cubic(nodes[0])).sum(), cubic(5.0), rtol=1e-12)
    np.testing.assert_allclose((w[1] * line(nodes[1])).sum(), line(6.0), rtol=1e-12)  # extrapolated
    np.testing.assert_allclose(w[2], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose((w[3] * line(nodes[3])).sum(), line(4.0), rtol=1e-12)
    # a cubic's value is not a line's: two nodes do not reproduce it
    two = lagrange_weights(nodes[1:2], at[1:2])
    assert abs((two[0] * cubic(nodes[1])).sum() - cubic(6.0)) > 1e-3


def test_row_nodes_are_the_nearest_cells_within_reach():
    from lagesh.analysis.dynamics.amplitude_track import row_nodes

    have = np.zeros((2, 20), dtype=bool)
    have[0, [0, 4, 8, 12, 19]] = True
    have[1, [2]] = True
    r = np.array([0, 0, 0, 1, 1])
    c = np.array([5, 1, 16, 10, 2])
    got = row_nodes(have, r, c, 8)
    np.testing.assert_array_equal(got, [[4, 0, 8, 12],    # two each side
                                        [0, -1, 4, 8],    # the row's start: one to the left
                                        [12, 8, 19, -1],  # the right end
                                        [2, -1, -1, -1],  # one only, 8 away
                                        [-1, -1, -1, -1]])  # itself is not its own node
    assert np.all(row_nodes(have, r, c, 3)[0] == [4, -1, 8, -1])


def test_a_bad_prediction_falls_back_on_the_nearest_cycle():
    """Newton from a prediction far off the cycle (a corrupted node) fails; the retry from the
    nearest tracked cycle converges to the same cycle as a plain warm start."""
    from lagesh.analysis.dynamics.amplitude_shooting import STEPS_PER_PERIOD, CycleShooter
    from lagesh.analysis.dynamics.amplitude_track import _correct_predicted, _seed
    from lagesh.analysis.integration.settings import BATCHED

    m = get_model("1dof")
    p = m.defaults(Fz=19000.0, e=0.1)
    Vs = np.array([100.0, 102.0, 104.0])
    args = [Vs if nm == "V" else float(v) for nm, v in
            p.as_dict(list(m.parameter_names)).items()]
    shooter = CycleShooter(m, RULE, BATCHED, STEPS_PER_PERIOD)
    grid = m.bind(p.replace(V=Vs))
    seeded = _seed(m, grid, np.array([0, 1]), RULE, BATCHED, shooter, args)
    assert all(s is not None for s in seeded)  # simulated from psi0 and corrected
    X0 = np.full((m.n_states, 3), np.nan)
    TT = np.full(3, np.nan)
    for k, (xs, T) in enumerate(seeded):
        X0[:, k], TT[k] = xs, T
    pts = np.array([2])
    target = np.array([2])
    good = _correct_predicted(shooter, X0, TT, np.array([[1, 0]]), np.array([[1, 0]]), target,
                              pts, args)
    assert good[2][0]
    TT[0] = 10.0 * TT[1]  # a wild node: the line through it predicts a negative period
    calls = []
    plain = shooter.correct
    shooter.correct = lambda *a: calls.append(plain(*a)[2].copy()) or plain(*a)
    bad = _correct_predicted(shooter, X0, TT, np.array([[1, 0]]), np.array([[1, 0]]), target,
                             pts, args)
    assert [c.tolist() for c in calls] == [[False], [True]]  # the prediction failed, the retry not
    assert bad[2][0]
    np.testing.assert_allclose(bad[1], good[1], rtol=1e-8)
