"""Nonlinear amplitude maps: the batched integrator against solve_ivp, its verdicts against
limit_cycle's point by point, the map's independence of its chunking, and the command."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate

from lagesh.analysis.dynamics import batched_parallel
from lagesh.analysis.dynamics.amplitude_map import (
    MAX_AMPLITUDE_MAP_POINTS,
    amplitude_map,
    iter_amplitude_map,
)
from lagesh.analysis.dynamics.batched_parallel import parallel_limit_cycles
from lagesh.analysis.dynamics.limit_cycle import limit_cycle
from lagesh.analysis.integration.amplitude import peak_amplitude, peak_amplitudes
from lagesh.analysis.integration.batched import (
    PointSet,
    batched_limit_cycles,
    iter_advance,
    start_points,
)
from lagesh.analysis.integration.dopri import BatchIntegrator
from lagesh.analysis.integration.settings import BATCHED
from lagesh.analysis.integration.verdict import (
    DIVERGED,
    LIMIT_CYCLE,
    NOT_SETTLED,
    VERDICTS,
    SettleRule,
    judge,
    judge_rows,
)
from lagesh.analysis.sweep import GridAxis
from lagesh.cli import dynamics as cli_dynamics
from lagesh.cli.main import main
from lagesh.errors import LageshInputError
from lagesh.models import get_model, load_model_file

MODEL_FILES = Path(__file__).parent / "model_files"

#: Short runs keep the suite fast; every point below reaches its verdict within them
#: (or is meant not to).
SHORT = SettleRule(t_max=4.0)


def _point(params, i):
    return {k: (float(np.asarray(v).reshape(-1)[i]) if np.ndim(v) else v)
            for k, v in params.as_dict().items()}


@pytest.mark.parametrize(("model", "values"), [
    ("1dof", {"Fz": 10000.0, "e": [0.1325, 0.05, 0.2], "V": [100.0, 100.0, 150.0]}),
    ("dst7", {"V": [30.0, 60.0]}),  # its equilibrium is not the origin
])
def test_batched_trajectories_match_solve_ivp(model, values):
    """ψ at every sample time of four windows, and the state at their end, as DOP853 at
    tolerances a thousand times tighter has them."""
    m = get_model(model)
    params = m.defaults(**{k: np.asarray(v) if isinstance(v, list) else v
                           for k, v in values.items()})
    rule = SettleRule()
    pts = start_points(m, params, rule)
    start = pts.y.copy()
    integ = BatchIntegrator(m, rule, BATCHED)
    windows = [integ.window(pts, np.arange(pts.size), k * rule.window)[0] for k in range(4)]
    samples = np.concatenate([windows[0]] + [w[:, 1:] for w in windows[1:]], axis=1)
    t = np.linspace(0.0, 4 * rule.window, samples.shape[1])
    for i in range(pts.size):
        f = m.scalar_rhs(m.defaults(**_point(params, i)))
        ref = scipy.integrate.solve_ivp(lambda tt, x, f=f: f(tt, x, 0.0), (0.0, t[-1]),
                                        start[:, i], method="DOP853", rtol=1e-12, atol=1e-14,
                                        t_eval=t)
        psi = ref.y[integ.yaw] - pts.psi_eq[i]
        scale = np.abs(psi).max()
        np.testing.assert_allclose(samples[i], psi, rtol=0, atol=5e-6 * scale)
        np.testing.assert_allclose(pts.y[:, i], ref.y[:, -1], rtol=0,
                                   atol=1e-6 * np.abs(ref.y[:, -1]).max())


#: Operating points of the thesis's 1-DOF gear (Fz = 10 kN): cycles inside the unstable
#: region (one that takes a while), decays outside, and a slow decay near the Hopf boundary
#: that has not settled in SHORT's 4 s.
SAMPLED = [(0.1325, 100.0), (0.1325, 120.0), (0.12, 92.0), (0.15, 110.0), (0.1325, 85.0),
           (0.1, 150.0), (0.19, 55.0), (0.2, 150.0), (0.25, 100.0), (0.05, 100.0)]


def test_verdicts_and_amplitudes_match_limit_cycle():
    m = get_model("1dof")
    e = np.array([p[0] for p in SAMPLED])
    V = np.array([p[1] for p in SAMPLED])
    batch = batched_limit_cycles(m, m.defaults(Fz=10000.0, e=e, V=V), SHORT)
    seen = set()
    for i, (ei, vi) in enumerate(SAMPLED):
        one = limit_cycle(m, m.defaults(Fz=10000.0, e=ei, V=vi), SHORT)
        assert batch.status[i] == one.status, (ei, vi)
        seen.add(one.status)
        assert batch.t_run[i] == one.t_run
        assert batch.linear_stable[i] == one.linear_stable
        assert batch.last_amplitude[i] == pytest.approx(one.last_amplitude, rel=1e-3)
        if one.status == "limit cycle":
            assert batch.amplitude[i] == pytest.approx(one.amplitude, rel=0.01)
            assert batch.frequency_hz[i] == pytest.approx(one.frequency_hz, rel=1e-3)
        elif one.status == "decayed":
            assert batch.amplitude[i] == 0.0
        else:
            assert math.isnan(batch.amplitude[i])
    assert seen == {"limit cycle", "decayed", "not settled"}


def test_linear_stability_decides_far_from_the_boundary():
    """Where the linear model is stable the motion decays; deep in its unstable region it
    settles on a cycle bounded by the saturating tyre."""
    m = get_model("1dof")
    result = amplitude_map(m, m.defaults(Fz=10000.0), GridAxis("e", 0.0, 0.3, 7),
                           GridAxis("V", 10.0, 190.0, 5), SHORT, workers=1)
    lin = result.cycles.linear_stable
    far = np.ones_like(lin)
    far[1:-1, 1:-1] = False
    assert np.all(result.status[lin & far] == "decayed")
    assert not lin[2, 3] and result.status[2, 3] == "limit cycle"  # e = 0.15 m, V = 100 m/s
    assert 0.01 < result.amplitude[2, 3] < 0.2
    decayed = result.status == "decayed"
    assert np.all(result.amplitude[decayed] == 0.0)


def test_the_map_does_not_depend_on_its_chunking():
    m = get_model("1dof")
    x, y = GridAxis("e", 0.04, 0.16, 4), GridAxis("V", 60.0, 130.0, 5)
    p = m.defaults(Fz=10000.0)
    one = amplitude_map(m, p, x, y, SHORT, workers=1, chunks=1)
    many = amplitude_map(m, p, x, y, SHORT, workers=2, chunks=3)
    direct = batched_limit_cycles(m, p.replace(e=x.values[None, :], V=y.values[:, None]), SHORT)
    for name in ("code", "amplitude", "frequency_hz", "last_amplitude", "t_run", "steps"):
        a = getattr(one.cycles, name)
        np.testing.assert_array_equal(a, getattr(many.cycles, name), err_msg=name)
        np.testing.assert_array_equal(a, getattr(direct, name), err_msg=name)
    assert len(set(one.status.ravel())) >= 2


def test_any_batch_on_worker_processes_gives_the_batch_result(monkeypatch):
    """The general batch (2-D, as an uncertainty run would draw it) on two processes, in
    three pieces and then — every phase split, however few points run on — in pieces
    again, equals the batch run in this process."""
    monkeypatch.setattr(batched_parallel, "POINTS_PER_PIECE", 1)
    monkeypatch.setattr(batched_parallel, "FIRST_PHASE_WINDOWS", 0)
    m = get_model("1dof")
    p = m.defaults(Fz=10000.0, e=0.1325, V=np.array([[66.0], [95.0], [160.0]]),
                   c_psi=np.array([50.0, 80.0]))
    here = batched_limit_cycles(m, p, SHORT)
    there = parallel_limit_cycles(m, p, SHORT, workers=2, chunks=3)
    assert here.shape == there.shape == (3, 2)
    assert here.counts()["not settled"] == 2  # (still running when the pieces are dealt again)
    for name in ("code", "amplitude", "frequency_hz", "last_amplitude", "t_run", "steps"):
        np.testing.assert_array_equal(getattr(here, name), getattr(there, name), err_msg=name)


def test_resumed_points_give_the_same_result():
    """Points carried on in other sets (split, then gathered) end as in one run."""
    m = get_model("1dof")
    p = m.defaults(Fz=10000.0, e=np.array([0.1325, 0.05, 0.057, 0.2]),
                   V=np.array([100.0, 100.0, 100.0, 150.0]))
    whole = batched_limit_cycles(m, p, SHORT)
    pts = start_points(m, p, SHORT)
    for _ in iter_advance(m, pts, SHORT, until=5):
        pass
    parts = [pts.take(np.array([2, 0])), pts.take(np.array([3, 1]))]
    for part in parts:
        for _ in iter_advance(m, part, SHORT, until=9):
            pass
    pts = PointSet.concat(parts)
    for _ in iter_advance(m, pts, SHORT):
        pass
    order = np.argsort(pts.index)
    np.testing.assert_array_equal(pts.code[order], whole.code)
    np.testing.assert_array_equal(pts.amplitude[order], whole.amplitude)
    np.testing.assert_array_equal(pts.steps[order], whole.steps)


def test_window_amplitudes_and_verdicts_are_limit_cycles():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 0.25, 501)
    psi = (rng.uniform(1e-6, 0.1, (300, 1)) * np.exp(-rng.uniform(0, 4, (300, 1)) * t)
           * np.sin(2 * np.pi * rng.uniform(40, 70, (300, 1)) * t + rng.uniform(0, 6, (300, 1))))
    psi[0] = 0.0
    psi[1] = np.linspace(-0.1, 0.2, 501)  # no interior extreme
    psi[2, ::2] = 0.03  # a zig-zag: an extreme at every sample
    np.testing.assert_array_equal(peak_amplitudes(psi), [peak_amplitude(r) for r in psi])
    rule = SettleRule()
    k = np.arange(8)
    histories = [np.full(8, 0.03), 0.03 + 0.01 * 0.3**k, 0.03 + 0.01 * 0.98**k,
                 0.02 * np.exp(-0.3 * rule.window * k), np.r_[np.full(7, 0.01), 1e-6],
                 0.03 * (1 + 1e-4 * (-1.0) ** k)]
    for judged in (1, 3, 4, 8):
        amps = np.array([h[:judged] for h in histories])
        recent = np.full((len(histories), 4), np.nan)
        keep = min(4, judged)
        recent[:, 4 - keep:] = amps[:, judged - keep:]
        for rate, stable in ((-0.3, True), (0.1, False)):
            got = judge_rows(recent, judged, rule, np.full(len(histories), rate),
                             np.full(len(histories), stable))
            assert got == [judge(a, rule, rate, stable) for a in amps]


def test_not_settled_and_diverged_points_have_no_amplitude():
    m = get_model("1dof")
    # A negative spring of 10⁵ Nm/rad: ψ runs away at ≈ 316 1/s (limit_cycle would follow
    # it far beyond π/2); e = 0.1325 m, V = 88.5 m/s: a slow transient, not settled in 2 s.
    p = m.defaults(k_psi=np.array([-1e5, 1e5]), e=0.1325, V=np.array([50.0, 88.5]))
    r = batched_limit_cycles(m, p, SettleRule(t_max=2.0))
    assert list(r.code) == [DIVERGED, NOT_SETTLED]
    assert np.all(np.isnan(r.amplitude)) and np.all(np.isnan(r.frequency_hz))
    assert r.t_run[0] == SettleRule().window  # judged at the end of its first window
    assert r.last_amplitude[0] > math.pi / 2 and r.last_amplitude[1] > 0
    assert r.counts() == {"limit cycle": 0, "decayed": 0, "not settled": 1, "diverged": 1}


def test_a_model_file_with_friction_keeps_a_large_cycle_below_the_hopf_speed():
    """1dof-friction with M_f = 2 Nm: stable at V = 67 m/s (below the Hopf speed, 69.06
    m/s at e = 0.13 m), yet started large it settles on a cycle; at 63 m/s a small start
    decays. Same verdicts and amplitudes as limit_cycle."""
    m = get_model("1dof-friction")
    for V, psi0, verdict in ((67.0, 0.1, "limit cycle"), (63.0, 0.005, "decayed")):
        p = m.defaults(M_f=2.0, Fz=10000.0, e=0.13, V=V)
        rule = SettleRule(psi0=psi0, t_max=6.0)
        r = batched_limit_cycles(m, p, rule)
        one = limit_cycle(m, p, rule)
        assert r.status[()] == one.status == verdict
        assert r.linear_stable[()] and one.linear_stable
        assert float(r.amplitude) == pytest.approx(one.amplitude, rel=0.01)
        assert float(r.t_run) == one.t_run


def test_a_yaw_without_a_rate_state_and_the_hopf_normal_form():
    """The Hopf normal form (ψ has no rate state: ψ'' comes from the equations): cycles of
    radius √(−μ/l1) at ω/2π, as limit_cycle finds them."""
    m = load_model_file(MODEL_FILES / "hopf_normal_form.toml")
    p = m.defaults(mu=np.array([5.0, 2.0, -3.0]), w=2 * np.pi * 10, l1=-100.0)
    r = batched_limit_cycles(m, p, SHORT)
    assert list(r.status) == ["limit cycle", "limit cycle", "decayed"]
    np.testing.assert_allclose(r.amplitude[:2], np.sqrt([0.05, 0.02]), rtol=5e-3)
    np.testing.assert_allclose(r.frequency_hz[:2], 10.0, rtol=1e-6)
    for i, mu in enumerate((5.0, 2.0)):
        one = limit_cycle(m, m.defaults(mu=mu, w=2 * np.pi * 10, l1=-100.0), SHORT)
        assert r.amplitude[i] == pytest.approx(one.amplitude, rel=1e-4)


def test_points_without_an_equilibrium_are_not_simulated(tmp_path):
    """ψ'' = −c·ψ' + b + ψ² rests only for b < 0 (at ψ* = −√−b from the file's guess)."""
    path = tmp_path / "no_rest.toml"
    path.write_text("""[model]
name = "no-rest-test"
title = "rests only for b < 0"
states = ["psi", "dpsi"]

[parameters]
b = { default = 1, unit = "1/s²", description = "constant forcing" }
c = { default = 2, unit = "1/s", description = "damping" }

[equations]
psi = "dpsi"
dpsi = "-c*dpsi + b + psi**2"

[equilibrium]
psi = -0.9
""")
    m = load_model_file(path)
    r = batched_limit_cycles(m, m.defaults(b=np.array([1.0, -1.0])), SHORT)
    assert list(r.status) == ["no equilibrium", limit_cycle(m, m.defaults(b=-1.0),
                                                            SHORT).status]
    assert r.t_run[0] == 0 and r.steps[0] == 0 and math.isnan(r.amplitude[0])
    assert r.counts()["no equilibrium"] == 1
    one = limit_cycle(m, m.defaults(b=-1.0), SHORT)
    assert r.last_amplitude[1] == pytest.approx(one.last_amplitude, rel=1e-4)


def test_cancel_stops_the_worker_processes():
    m = get_model("1dof")
    gen = iter_amplitude_map(m, m.defaults(), GridAxis("e", 0.0, 0.3, 6),
                             GridAxis("V", 1.0, 200.0, 8), SHORT, workers=2)
    assert 0 <= next(gen) <= 1
    gen.close()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"x": GridAxis("e", 0, 0.3, 600), "y": GridAxis("V", 1, 200, 600)}, "at most 250,000"),
    ({"x": GridAxis("V", 1, 200, 3)}, "different parameters"),
    ({"x": GridAxis("k_delta", 1, 2, 3)}, "k_delta"),
    ({"workers": 0}, "workers"),
    ({"chunks": 0}, "chunks"),
])
def test_bad_map_requests(kwargs, match):
    args = {"x": GridAxis("e", 0, 0.3, 3), "y": GridAxis("V", 1, 200, 3), "workers": 1} | kwargs
    chunks = args.pop("chunks", None)
    with pytest.raises(LageshInputError, match=match):
        amplitude_map(get_model("1dof"), get_model("1dof").defaults(), args["x"], args["y"], SHORT,
                      workers=args["workers"], chunks=chunks)


def test_the_cli_cap_is_the_core_cap():
    assert cli_dynamics.MAX_AMPLITUDE_MAP_POINTS == MAX_AMPLITUDE_MAP_POINTS


@pytest.mark.parametrize(("argv", "match"), [
    (["--x", "e=0:0.3", "--y", "V=1:200:3"], "NAME=MIN:MAX:N"),
    (["--x", "e=0:0.3:3", "--y", "V=1:200:3", "--workers", "0"], "workers"),
    (["--x", "e=0:0.3:3", "--y", "V=1:200:3", "--psi0", "2"], "psi0"),
    (["--x", "e=0:0.3:3", "--y", "V=1:200:3", "--t-max", "1"], "t_max"),
    (["--x", "e=0:0.3:1000", "--y", "V=1:200:1000"], "at most 250,000"),
    (["--x", "e=0:0.3:3", "--y", "e=0:0.3:3"], "different parameters"),
    (["--x", "k_delta=1:2:3", "--y", "V=1:200:3"], "k_delta"),
    (["--x", "e=0:0.3:3", "--y", "V=0:200:3"], "V"),
    (["--x", "e=0:0.3:3", "--y", "V=1:200:3", "--png", "/no/such/dir/a.png"], "does not exist"),
])
def test_cli_bad_input_exits_2_with_one_line(capsys, argv, match):
    assert main(["amplitude-map", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("lagesh amplitude-map: error:")
    assert match in err


def test_cli_outputs(tmp_path, capsys):
    png, csv = tmp_path / "amp.png", tmp_path / "amp.csv"
    argv = ["amplitude-map", "--set", "Fz=10000", "--x", "e=0.05:0.15:3", "--y", "V=60:120:2",
            "--t-max", "2", "--workers", "1"]
    assert main([*argv, "--json", "--png", str(png), "--csv", str(csv)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["model"] == "1dof" and doc["x"]["name"] == "e" and len(doc["x"]["values"]) == 3
    assert doc["y"]["values"] == [60.0, 120.0] and doc["fixed"]["Fz"] == 10000.0
    assert np.shape(doc["amplitude"]) == np.shape(doc["status"]) == (2, 3)
    assert np.shape(doc["frequency_hz"]) == (2, 3)
    for amp, status in zip(np.ravel(doc["amplitude"]), np.ravel(doc["status"])):
        assert status in VERDICTS
        assert (amp is None) == (status not in ("limit cycle", "decayed"))
        assert status != "decayed" or amp == 0.0
    assert "not settled" in np.ravel(doc["status"])  # e = 0.05 m, V = 120 m/s, in 2 s
    assert sum(doc["counts"].values()) == 6
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = csv.read_text().splitlines()
    assert lines[0].split(",")[:4] == ["e", "V", "status", "amplitude_rad"]
    assert len(lines) == 7
    for line, status, amp in zip(lines[1:], np.ravel(doc["status"]), np.ravel(doc["amplitude"])):
        cells = line.split(",")
        assert cells[2] == status
        assert (cells[3] == "") == (amp is None)
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith("1-DOF (yaw, 3rd order), nonlinear tyre, amplitude map")
    assert "limit-cycle amplitude of psi" in text and " deg" in text


def test_help_does_not_load_the_integrators():
    code = ("import sys; from lagesh.cli.main import build_parser; build_parser(); "
            "print(any(m.startswith(('lagesh.analysis.integration.batched', 'scipy.integrate', "
            "'sympy')) for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert LIMIT_CYCLE == 0


def test_the_picture_marks_every_verdict_and_never_colours_a_point_without_a_cycle(tmp_path):
    from lagesh.analysis.dynamics.amplitude_map import AmplitudeMap
    from lagesh.analysis.integration.batched import BatchedCycles
    from lagesh.plotting.amplitude import draw_amplitude_map
    from lagesh.plotting.figures import new_figure, save_figure

    code = np.array([[0, 0, 1], [2, 3, 4]], dtype=np.int8)
    amp = np.where(code == 0, 0.05, np.where(code == 1, 0.0, np.nan))
    amp[0, 1] = 0.02
    nan = np.full(code.shape, np.nan)
    stable = np.array([[False, True, True], [True, False, True]])
    cycles = BatchedCycles(get_model("1dof"), SHORT, code, amp, np.where(code == 0, 55.0, np.nan), nan,
                           np.full(code.shape, 2.0), stable, nan, np.zeros(code.shape, int))
    result = AmplitudeMap(get_model("1dof"), GridAxis("e", 0.0, 0.2, 3), GridAxis("V", 50.0, 150.0, 2),
                          {"Fz": 9000.0}, SHORT, cycles, 1.0)
    fig = new_figure(9, 6.5)
    ax = fig.add_subplot()
    image = draw_amplitude_map(ax, result).images[0]
    degrees = image.get_array()
    assert np.ma.getmaskarray(degrees).tolist() == (code != 0).tolist()
    assert degrees[0, 0] == pytest.approx(math.degrees(0.05))
    assert image.get_extent() == pytest.approx([-0.05, 0.25, 0.0, 200.0])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for part in ("decays to rest (1)", "not settled by 4 s (1)", "diverged", "(1)",
                 "no equilibrium found (1)", "a large disturbance shimmies (1)"):
        assert any(part in label for label in labels), part
    assert "(°)" in fig.axes[-1].get_ylabel()  # the colour bar
    assert "e (m)" in ax.get_xlabel() and "V (m/s)" in ax.get_ylabel()
    assert "Fz = 9000 N" in ax.get_title()
    save_figure(fig, tmp_path / "a.png")
