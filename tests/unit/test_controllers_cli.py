"""CLI: lqr/place/pid/compare and map --controller on the defaults and on bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from lagesh.analysis.control.settings import MARKET_MOMENT
from lagesh.cli.main import main

POINT = ["--set", "e=0.1325", "--set", "V=120"]


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def run_json(argv, capsys):
    code, out, err = run([*argv, "--json"], capsys)
    assert code == 0, err
    assert err == ""
    return json.loads(out)


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_place_defaults(model, capsys):
    doc = run_json(["place", "--model", model, *POINT], capsys)
    n = 3 if model == "1dof" else 5
    assert len(doc["gain"]) == n and len(doc["closed_loop_poles"]) == n
    assert doc["closed_loop_stable"] is True
    req = sorted(map(tuple, doc["requested_poles"]))
    got = sorted(map(tuple, doc["closed_loop_poles"]))
    np.testing.assert_allclose(got, req, rtol=1e-8, atol=1e-6)
    assert 0 < doc["peak_moment"] < MARKET_MOMENT
    assert doc["moment_limit"] is None and doc["limit_reached"] is False


def test_place_explicit_poles(capsys):
    doc = run_json(["place", "--poles=-50+300j,-50-300j,-400", *POINT], capsys)
    got = sorted(map(tuple, doc["closed_loop_poles"]))
    np.testing.assert_allclose(got, [(-400, 0), (-50, -300), (-50, 300)], atol=1e-6)
    code, out, _ = run(["place", "--poles=-50+300j,-50-300j,-400", *POINT], capsys)
    assert code == 0 and "closed-loop poles" in out and "requested poles" in out


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_pid_defaults(model, capsys):
    doc = run_json(["pid", "--model", model, *POINT], capsys)
    n = 3 if model == "1dof" else 5
    assert doc["closed_loop_stable"] is True
    assert len(doc["closed_loop_poles"]) == n + 2
    assert doc["gain_states"][-2:] == ["int_psi", "psi_f"]
    assert doc["kp"] == 2000 and doc["tf"] == 1e-3
    assert doc["converged"] is True and doc["peak_moment"] < MARKET_MOMENT


def test_pid_options_and_text(capsys):
    doc = run_json(["pid", "--kp", "0", "--ki", "0", "--kd", "80", "--tf", "5e-4", *POINT], capsys)
    assert doc["kd"] == 80 and doc["closed_loop_stable"] is True
    code, out, _ = run(["pid", *POINT], capsys)
    assert code == 0 and "PID" in out and "settling time" in out


def test_lqr_keeps_its_keys_and_gains_limits(capsys):
    doc = run_json(["lqr", *POINT], capsys)
    for key in ("gain", "open_loop_poles", "closed_loop_poles", "closed_loop_stable", "peak_moment",
                "Q", "R", "open_loop_stable", "peak_time"):
        assert key in doc
    free = doc["peak_moment"]
    doc = run_json(["lqr", *POINT, "--moment-limit", "1500", "--nonlinear"], capsys)
    assert doc["peak_moment"] == pytest.approx(1500.0)
    assert doc["limit_reached"] is True and doc["nonlinear"] is True
    assert doc["converged"] is True and doc["commanded_peak_moment"] > 1500.0
    doc = run_json(["lqr", *POINT, "--rate-limit", "5e5"], capsys)
    assert doc["rate_limit_reached"] is True and doc["peak_rate"] <= 5e5 * (1 + 1e-6)
    doc = run_json(["lqr", *POINT, "--moment-limit", str(2 * free)], capsys)
    assert doc["limit_reached"] is False


def test_compare(capsys):
    doc = run_json(["compare", *POINT], capsys)
    rows = doc["controllers"]
    assert [r["kind"] for r in rows] == ["lqr", "place", "pid"]
    assert all(r["closed_loop_stable"] and r["converged"] for r in rows)
    code, out, _ = run(["compare", *POINT], capsys)
    assert code == 0
    lines = out.strip().splitlines()
    assert "settling" in lines[1] and len(lines) == 5
    assert lines[2].startswith("LQR") and lines[4].startswith("PID")


@pytest.mark.parametrize("controller", ["lqr", "place", "pid", "scheduled-lqr"])
def test_map_with_controller(controller, capsys):
    argv = ["map", "--x", "Fz=0:50000:21", "--y", "V=1:200:11", *POINT, "--controller", controller]
    doc = run_json(argv, capsys)
    assert doc["controller"] == controller and doc["n_points"] == 231
    assert 0 <= doc["open_loop_stable_percent"] < doc["stable_percent"] <= 100
    assert sum(doc["regions_percent"].values()) == pytest.approx(100.0)
    plain = run_json(["map", "--x", "Fz=0:50000:21", "--y", "V=1:200:11", *POINT], capsys)
    assert plain["stable_percent"] == pytest.approx(doc["open_loop_stable_percent"])
    if controller == "scheduled-lqr":
        assert doc["gain"] is None and doc["not_designable_points"] == 0
    else:
        assert doc["closed_loop_stable_at_base"] is True and doc["base"] == {"Fz": 9000.0, "V": 120.0}


def test_map_with_controller_options_csv_png(tmp_path, capsys):
    csv, png = tmp_path / "env.csv", tmp_path / "env.png"
    argv = ["map", "--x", "Fz=0:50000:11", "--y", "V=1:200:6", *POINT, "--controller", "pid",
            "--kd", "80", "--csv", str(csv), "--png", str(png)]
    code, out, err = run(argv, capsys)
    assert code == 0, err
    assert "stable with the controller" in out
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape == (66, 5)
    assert png.stat().st_size > 10000


@pytest.mark.parametrize("cmd", [["lqr"], ["place"], ["pid"], ["compare"]])
def test_png(cmd, tmp_path, capsys):
    png = tmp_path / "out.png"
    code, _, err = run([*cmd, *POINT, "--png", str(png), "--moment-limit", "2000"], capsys)
    assert code == 0, err
    assert png.stat().st_size > 10000


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["place", "--poles=-1,-2"], "exactly 3 poles"),
        (["place", "--poles=-50+300j,-40,-400"], "conjugate"),
        (["place", "--poles=-50+300k,-50-300j,-400"], "a+bj"),
        (["place", "--poles=-50+300j,-50-300j,-300", "--set", "e=0.4"], "keep them among"),
        (["lqr", "--q", "1,2"], "Q needs 3"),
        (["lqr", "--r", "0"], "R = 0"),
        (["lqr", "--r", "-1"], "R = -1"),
        (["lqr", "--moment-limit", "-5"], "moment limit -5"),
        (["pid", "--moment-limit", "0"], "moment limit 0"),
        (["place", "--rate-limit", "-1"], "rate limit -1"),
        (["pid", "--tf", "0"], "tf = 0"),
        (["pid", "--kd", "nan"], "kd"),
        (["compare", "--r", "0"], "R = 0"),
        (["map", "--x", "Fz=0:50000:300", "--y", "V=1:200:300", "--controller", "scheduled-lqr"],
         "at most"),
        (["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--controller", "lqr", "--q", "1"],
         "Q needs 3"),
        (["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--controller", "place", "--poles=-1"],
         "exactly 3"),
    ],
)
def test_bad_input_one_line_exit_2(argv, needle, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert needle in err


def test_bad_controller_choice(capsys):
    code, _, err = run(["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--controller", "hinf"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "invalid choice" in err


def test_subprocess_no_traceback():
    for argv in (["place", "--poles=-1,-2,-3+1j"], ["lqr", "--moment-limit", "-1"]):
        p = subprocess.run([sys.executable, "-m", "lagesh", *argv], capture_output=True,
                           text=True, check=False, timeout=120)
        assert p.returncode == 2
        assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
