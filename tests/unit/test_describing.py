"""Describing functions (issue 21, item 3): the numeric first harmonic against closed forms,
and the predicted limit cycles against continuation for 1dof, 1dof-friction (M_f = 5 Nm) and
torsional freeplay (ψ_fp = 0.5°), with the measured differences as tolerances.

The continuation references are cycles of ``lagesh continuation --model M --set e=0.1325
--set Fz=10000 [...] --sweep V=1:200 --no-search --json`` (value, amplitude max ψ − ψ_eq,
period), quoted here so that this file does not re-run continuation (tests/unit/
test_continuation*.py check continuation itself)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.dynamics.describing import (
    DescribingSettings,
    describing_matrix,
    first_harmonic,
    model_arguments,
)
from lagesh.analysis.dynamics.describing_sweep import describing
from lagesh.cli.main import main
from lagesh.errors import LageshInputError
from lagesh.models import get_model, load_model_file

OPERATING = {"e": 0.1325, "Fz": 10000}
PSI_FP = math.radians(0.5)  # 0.0087266 rad


def _saturation(r: np.ndarray) -> np.ndarray:
    """Describing-function gain of a unit saturation at δ/a = r (≤ 1 for a ≥ δ)."""
    r = np.minimum(r, 1.0)
    return (2 / np.pi) * (np.arcsin(r) + r * np.sqrt(1 - r ** 2))


@pytest.fixture(scope="module")
def element_model(tmp_path_factory: pytest.TempPathFactory):
    """One state pair with one nonlinear element each (switched on by its coefficient)."""
    path = tmp_path_factory.mktemp("df") / "df-elements.toml"
    path.write_text(
        '[model]\nname = "df-elements"\ntitle = "test"\nstates = ["psi", "dpsi"]\ninput = "M"\n'
        "[parameters]\n"
        'ks = { default = 0, unit = "1", description = "saturating spring" }\n'
        'kd = { default = 0, unit = "1", description = "dead-band spring" }\n'
        'd = { default = 0.1, unit = "rad", description = "limit / half dead band" }\n'
        'mf = { default = 0, unit = "1", description = "Coulomb friction" }\n'
        'w = { default = 1e-6, unit = "1/s", description = "friction smoothing" }\n'
        "[equations]\n"
        'psi = "dpsi"\n'
        'dpsi = "-ks*clip(psi, -d, d) - kd*(psi - clip(psi, -d, d)) - mf*tanh(dpsi/w) + M"\n')
    return load_model_file(path)


def _harmonic(model, params, X, samples=256):
    x_eq = np.zeros((len(X), 2))
    return first_harmonic(model, model_arguments(model, params, 1), x_eq,
                          np.asarray(X, dtype=complex), samples)


def test_saturation_and_dead_band_match_their_closed_forms(element_model):
    a = np.geomspace(0.01, 2.0, 40)
    X = np.stack([a, np.zeros_like(a)], -1)
    sat = _harmonic(element_model, element_model.defaults(ks=1.0), X)[:, 1]
    dead = _harmonic(element_model, element_model.defaults(kd=1.0), X)[:, 1]
    exact = _saturation(0.1 / a)
    # the gain is real (a single-valued element) and the closed form to the trapezoid's error
    assert np.max(abs(sat.imag)) < 1e-12 and np.max(abs(dead.imag)) < 1e-12
    np.testing.assert_allclose(-sat.real / a, exact, rtol=2e-4, atol=1e-12)
    np.testing.assert_allclose(-dead.real / a, 1 - exact, rtol=2e-3, atol=2e-5)
    # below the dead band nothing; inside the limit the spring is linear
    assert np.all(abs(dead[a < 0.1]) < 1e-14)
    np.testing.assert_allclose(-sat.real[a < 0.1] / a[a < 0.1], 1.0, rtol=1e-12)


def test_coulomb_friction_and_describing_matrix(element_model):
    b = np.array([0.5, 1.0, 4.0])  # rate amplitudes (rad/s)
    X = np.stack([np.zeros_like(b), 1j * b], -1)  # ψ' leads by 90°
    F1 = _harmonic(element_model, element_model.defaults(mf=1.0), X, samples=4096)[:, 1]
    np.testing.assert_allclose(F1 / (1j * b), -4 / (np.pi * b), rtol=2e-3)  # 4 M_f/(π b)
    A0 = np.array([[0.0, 1.0], [-3.0, -0.2]])
    N = describing_matrix(np.broadcast_to(A0, (3, 2, 2)), X, np.stack([X[:, 1], F1], -1))
    np.testing.assert_allclose(np.einsum("kij,kj->ki", N, X)[:, 1], F1, rtol=1e-12)


def test_linear_model_has_amplitude_independent_eigenvalue():
    """No nonlinearity active: λ(a) is the linear eigenvalue at every amplitude, no cycle."""
    model = get_model("1dof")
    params = model.defaults(**OPERATING)
    s = DescribingSettings(amplitude_lo=1e-6, amplitude_hi=1e-4, amplitudes=6)
    r = describing(model, params, "V", np.array([50.0, 100.0]), s)
    lam = r.eigenvalues
    np.testing.assert_allclose(lam.real, np.broadcast_to(lam.real[:, :1], lam.shape), atol=1e-4)
    assert not r.cycles
    assert "decays" in r.points[0].none_reason and "grow" in r.points[1].none_reason
    assert "1e-06–0.0001 rad" in r.points[1].none_reason


def _differences(result, refs):
    """(amplitude %, frequency %) of the predicted cycle of the same stability, per ref."""
    out = []
    for point, (v, amp, period, stable) in zip(result.points, refs):
        assert point.value == v
        same = [c for c in point.cycles if c.stable == stable]
        assert same, f"no {'stable' if stable else 'unstable'} cycle predicted at V = {v}"
        c = min(same, key=lambda c: abs(c.amplitude - amp))
        out.append((100 * (c.amplitude - amp) / amp, 100 * (c.frequency_hz * period - 1)))
    return np.array(out)


def _run(name, refs, **changes):
    model = get_model(name)
    return describing(model, model.defaults(**OPERATING, **changes), "V",
                      np.array([r[0] for r in refs]))


ONE_DOF = [  # supercritical: one branch of stable cycles from 63.12 to 170.05 m/s
    (64.70657953289184, 0.04675101854910459, 0.018395490589793017, True),
    (74.67512401976214, 0.10403855654361593, 0.0182866598228145, True),
    (102.96737318345333, 0.11770044693210029, 0.017949238387291427, True),
    (143.76535535715925, 0.07548373050214206, 0.017454309112317337, True),
    (163.58167196101058, 0.03688337412460685, 0.01722117076015042, True),
]


def test_one_dof_against_continuation():
    d = _differences(_run("1dof", ONE_DOF), ONE_DOF)
    assert np.all(abs(d[:, 0]) < 0.2), d  # measured ≤ 0.082 % (first harmonic vs max ψ)
    assert np.all(abs(d[:, 1]) < 0.005), d  # measured ≤ 0.0004 %


FRICTION = [  # M_f = 5: subcritical Hopf points, unstable and stable cycles, two folds
    (72.36712202309445, 0.005767633460383104, 0.018238982825886776, False),
    (98.43027669727769, 0.11800144708590254, 0.017999757740276172, True),
    (127.51394988867493, 0.0944105828342369, 0.017642940786893373, True),
    (141.70201493481562, 0.004145272657804814, 0.017350233529525357, False),
]


def test_friction_against_continuation_cycles_folds_and_hopf_points():
    d = _differences(_run("1dof-friction", FRICTION, M_f=5), FRICTION)
    assert np.all(abs(d[:, 0]) < 0.2), d  # measured ≤ 0.082 %
    assert np.all(abs(d[:, 1]) < 0.005), d  # measured ≤ 0.0006 %
    model = get_model("1dof-friction")
    r = describing(model, model.defaults(**OPERATING, M_f=5), "V",
                   np.array([60.0, 70.0, 80.0, 90.0, 120.0, 130.0, 155.0, 165.0]))
    assert [len(p.cycles) for p in r.points] == [0, 2, 2, 1, 1, 2, 2, 0]
    (v1, a1), (v2, a2) = r.folds()
    assert v1 == pytest.approx(65.537536932835, rel=2e-5)  # continuation's: 3e-6, 8e-6 off
    assert v2 == pytest.approx(161.50185757939474, rel=2e-5)
    assert a1 == pytest.approx(0.03260134754862873, rel=5e-3)  # 0.17 %, 0.16 % off
    assert a2 == pytest.approx(0.024340216038632116, rel=5e-3)
    h1, h2 = r.hopf
    assert h1 == pytest.approx(84.69376193619512, rel=1e-8)
    assert h2 == pytest.approx(124.4952774929299, rel=1e-8)


FREEPLAY = [  # ψ_fp = 0.5°, M_f = 0: the equilibrium shimmies from 5.23 to 225.6 m/s
    (7.646468896471605, 0.009955506697552357, 0.0584195624112909, True),
    (30.797957980174886, 0.022142389280559796, 0.025367870787875817, True),
    (66.01310843680993, 0.11985151494314086, 0.019185092609494178, True),
    (168.55162959461558, 0.059809783853648914, 0.018510747134265565, True),
    (204.17414150592538, 0.01882562992378143, 0.021881260155978757, True),
]


def test_freeplay_against_continuation():
    d = _differences(_run("1dof-friction", FREEPLAY, psi_fp=PSI_FP), FREEPLAY)
    # one harmonic of a dead-band motion: measured ≤ 1.1 % amplitude, ≤ 0.73 % frequency
    assert np.all(abs(d[:, 0]) < 1.5), d
    assert np.all(abs(d[:, 1]) < 1.0), d
    assert abs(d[2, 0]) < 0.5 and abs(d[2, 1]) < 0.05  # large cycles: nearly one harmonic


# -- the CLI ------------------------------------------------------------------------------
def test_cli_text_json_csv(tmp_path: Path, capsys):
    args = ["describing", "--model", "1dof", "--set", "e=0.1325", "--set", "Fz=10000",
            "--sweep", "V=60:100:3", "--amplitudes", "0.001:0.3:40"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "Hopf) at V = 63.1214" in out and "stable" in out and "decays" in out
    csv_path = tmp_path / "d.csv"
    assert main([*args, "--json", "--csv", str(csv_path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["amplitude_range"] == [0.001, 0.3] and len(doc["points"]) == 3
    assert doc["points"][0]["cycles"] == [] and doc["points"][1]["cycles"][0]["stable"]
    assert csv_path.read_text().startswith("V,linear_real,amplitude_rad")


@pytest.mark.parametrize("extra, message", [
    (["--sweep", "V=1:200"], "NAME=MIN:MAX:N"),
    (["--sweep", "nope=1:2:3"], "nope"),
    (["--amplitudes", "0.1:0.01:10"], "0 < LO < HI"),
    (["--amplitudes", "abc"], "LO:HI:N"),
    (["--amplitudes", "0.001:0.1:2"], "4 to 2000"),
    (["--samples", "3"], "16 to 4096"),
    (["--sweep", "V=-5:10:4"], "V range starts"),
])
def test_cli_bad_input_is_one_line_exit_2(extra, message, capsys):
    assert main(["describing", "--model", "1dof", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_settings_refuse_bad_ranges():
    with pytest.raises(LageshInputError):
        DescribingSettings(amplitude_lo=0.0)


def test_the_isola_of_friction_20_is_predicted_with_its_folds():
    """M_f = 20 Nm: no Hopf point, an isola bistable between folds at 70.023721 and
    148.016379 m/s (continuation and AUTO-07p agree, README): the describing function,
    which does not start at a Hopf point, finds it."""
    model = get_model("1dof-friction")
    r = describing(model, model.defaults(**OPERATING, M_f=20), "V",
                   np.array([65.0, 75.0, 145.0, 150.0]))
    assert not r.hopf and [len(p.cycles) for p in r.points] == [0, 2, 2, 0]
    (v1, a1), (v2, a2) = r.folds()
    assert v1 == pytest.approx(70.023721, rel=1e-4)  # measured +0.0025 %
    assert v2 == pytest.approx(148.016379, rel=1e-4)  # measured -0.0026 %
    assert a1 == pytest.approx(0.05027, rel=5e-3) and a2 == pytest.approx(0.03935, rel=5e-3)


def test_no_oscillatory_mode_is_said_and_never_a_cycle():
    """1dof, Fz = 19 kN, e = −0.3 m: at V ≈ 252–258 m/s the linearisation has real
    eigenvalues only — there is no oscillation to follow, and the sweep says so."""
    model = get_model("1dof")
    params = model.defaults(Fz=19000.0, e=-0.3)
    V = np.array([240.0, 255.0, 270.0])
    r = describing(model, params, "V", V)
    A, _ = model.state_matrices(params.replace(V=V))
    real_only = ~(np.linalg.eigvals(A).imag > 1e-9).any(-1)
    assert real_only.tolist() == [False, True, False]
    assert not r.points[1].cycles and "no oscillatory mode" in r.points[1].none_reason
    assert "no oscillatory mode" not in r.points[0].none_reason
