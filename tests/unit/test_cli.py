"""The ``lagesh`` command line: every command on the defaults, and bad input.

Most runs go through ``lagesh.cli.main.main`` in-process (an uncaught
exception would fail the test, so "no traceback" is checked too); a few go
through ``python -m lagesh`` to check the real entry point.
"""

import csv
import io
import json
import subprocess
import sys

import numpy as np
import pytest

from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.cli.main import main
from lagesh.models import GearParameters, get_model, state_matrices
from lagesh.project import Project, save_project

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
STATES = {"1dof": ["psi", "dpsi", "y1"], "2dof": ["psi", "dpsi", "delta", "ddelta", "y1"]}


def run(capsys, *argv):
    """Run main(argv) → (exit status, stdout, stderr)."""
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    assert err == ""
    lines = out.splitlines()
    assert len(lines) == 1  # one JSON object on stdout
    return json.loads(lines[0])


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def assert_png(path):
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 10_000  # a real figure, not an empty canvas


# --- map -------------------------------------------------------------------------


def test_issue_reference_command():
    # issue 2's "done when": through the real entry point
    cmd = [sys.executable, "-m", "lagesh", "map", "--model", "1dof", "--x", "e=-0.1:0.4:501",
           "--y", "V=1:200:400", "--set", "Fz=10000", "--json"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert abs(doc["stable_percent"] - 87.09) <= 0.2
    assert doc["n_points"] == 501 * 400
    assert doc["method"] == "routh"


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize("method", ["routh", "eigen"])
def test_map_json(capsys, model, method):
    doc = run_json(capsys, "map", "--model", model, "--x", "e=-0.1:0.4:41", "--y", "V=1:200:31",
                   "--method", method)
    assert doc["method"] == method
    assert doc["n_points"] == 41 * 31
    expected = stability_map(get_model(model), GearParameters(), GridAxis("e", -0.1, 0.4, 41),
                             GridAxis("V", 1.0, 200.0, 31), method)
    assert doc["stable_percent"] == pytest.approx(expected.stable_percent, abs=1e-12)
    assert 0.0 < doc["stable_percent"] < 100.0


def test_map_defaults_and_text_output(capsys):
    code, out, err = run(capsys, "map", "--x", "Fz=0:50000:21", "--y", "V=1:200:21")
    assert code == 0 and err == ""
    assert "%" in out and "441" in out


def test_map_csv_and_png(capsys, tmp_path):
    csv_path, png_path = tmp_path / "map.csv", tmp_path / "map.png"
    doc = run_json(capsys, "map", "--model", "2dof", "--x", "e=-0.1:0.4:21", "--y", "V=1:200:11",
                   "--method", "eigen", "--set", "Fz=10000", "--csv", str(csv_path), "--png", str(png_path))
    header, data = read_csv(csv_path)
    assert header[:4] == ["e", "V", "stable", "unstable_roots"]
    assert data.shape[0] == 21 * 11
    assert set(np.unique(data[:, 2])) <= {0.0, 1.0}
    assert 100 * data[:, 2].mean() == pytest.approx(doc["stable_percent"])
    np.testing.assert_allclose(np.unique(data[:, 0]), np.linspace(-0.1, 0.4, 21))
    np.testing.assert_allclose(np.unique(data[:, 1]), np.linspace(1.0, 200.0, 11))
    assert np.all((data[:, 2] == 1) == (data[:, 3] == 0))
    assert_png(png_path)


# --- poles -----------------------------------------------------------------------


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_poles_json_on_the_defaults(capsys, model):
    doc = run_json(capsys, "poles", "--model", model)
    poles = np.array([complex(re, im) for re, im in doc["poles"]])
    A, _ = state_matrices(model, GearParameters())
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(A)), rtol=1e-12)
    assert all(len(p) == 2 for p in doc["poles"])
    assert doc["max_real"] == pytest.approx(poles.real.max())
    assert doc["stable"] is True and doc["max_real"] < 0


def test_poles_thesis_points(capsys):
    for V, stable in [("120", False), ("85", True)]:
        doc = run_json(capsys, "poles", "--set", "e=0.1325", "--set", f"V={V}")
        assert doc["stable"] is stable
        assert (doc["max_real"] < 0) is stable


def test_poles_text_output(capsys):
    code, out, err = run(capsys, "poles")
    assert code == 0 and err == "" and "stable" in out


def test_params_file_and_set_precedence(capsys, tmp_path):
    path = tmp_path / "gear.lagesh.json"
    save_project(path, Project(GearParameters(e=0.1325, V=120.0)))
    doc = run_json(capsys, "poles", "--params", str(path))
    assert doc["stable"] is False  # the file's unstable point
    doc = run_json(capsys, "poles", "--params", str(path), "--set", "V=85")
    assert doc["stable"] is True  # --set wins over the file


# --- simulate --------------------------------------------------------------------


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize("nonlinear", [False, True])
def test_simulate_csv(capsys, tmp_path, model, nonlinear):
    path = tmp_path / "run.csv"
    args = ["simulate", "--model", model, "--t-end", "0.2", "--csv", str(path)]
    doc = run_json(capsys, *args, *(["--nonlinear"] if nonlinear else []))
    header, data = read_csv(path)
    assert header == ["t", *STATES[model]]
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(0.2)
    assert data[0, 1] == pytest.approx(0.1)  # psi0 default
    np.testing.assert_array_equal(data[0, 2:], 0.0)
    assert np.all(np.diff(data[:, 0]) > 0)
    assert doc["nonlinear"] is nonlinear
    assert doc["n_samples"] == data.shape[0]
    assert doc["max_abs_psi"] == pytest.approx(np.abs(data[:, 1]).max(), rel=1e-9)
    assert doc["psi0"] == 0.1


def test_simulate_options_and_png(capsys, tmp_path):
    png = tmp_path / "run.png"
    doc = run_json(capsys, "simulate", "--psi0", "0.05", "--t-end", "0.3", "--set", "e=0.1325",
                   "--set", "V=120", "--png", str(png))
    assert doc["psi0"] == 0.05 and doc["t_end"] == pytest.approx(0.3)
    assert doc["linear_stable"] is False
    assert_png(png)


# --- lqr -------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_lqr_json_on_the_defaults(capsys, model):
    doc = run_json(capsys, "lqr", "--model", model)
    n = len(STATES[model])
    for key in ("gain", "open_loop_poles", "closed_loop_poles", "closed_loop_stable", "peak_moment"):
        assert key in doc
    assert len(doc["gain"]) == n
    assert len(doc["closed_loop_poles"]) == n and len(doc["open_loop_poles"]) == n
    assert doc["closed_loop_stable"] is True
    assert all(re < 0 for re, _ in doc["closed_loop_poles"])
    assert 0 < doc["peak_moment"] < 3500


def test_lqr_thesis_point_weights_and_png(capsys, tmp_path):
    png = tmp_path / "lqr.png"
    doc = run_json(capsys, "lqr", "--set", "e=0.1325", "--set", "V=120", "--png", str(png))
    assert doc["open_loop_stable"] is False and doc["closed_loop_stable"] is True
    assert doc["peak_moment"] < 3500
    assert_png(png)
    heavier = run_json(capsys, "lqr", "--set", "e=0.1325", "--set", "V=120", "--q", "100,300,100",
                       "--r", "0.25")
    # a ten times dearer moment gives a smaller gain and a smaller peak
    assert heavier["peak_moment"] < doc["peak_moment"]
    assert abs(heavier["gain"][1]) < abs(doc["gain"][1])


# --- bad input -------------------------------------------------------------------

BAD = {
    "bad value": ["poles", "--set", "Iz=0"],
    "negative speed": ["simulate", "--set", "V=-3"],
    "not a number": ["poles", "--set", "V=fast"],
    "not finite": ["poles", "--set", "k_psi=inf"],
    "bad name": ["poles", "--set", "speed=3"],
    "bad axis name": ["map", "--x", "speed=0:1:5", "--y", "V=1:200:5"],
    "reversed range": ["map", "--x", "e=0.4:-0.1:10", "--y", "V=1:200:10"],
    "zero speed range": ["map", "--x", "e=-0.1:0.4:10", "--y", "V=0:200:10"],
    "one point": ["map", "--x", "e=-0.1:0.4:1", "--y", "V=1:200:10"],
    "malformed range": ["map", "--x", "e=-0.1:0.4", "--y", "V=1:200:10"],
    "same axis twice": ["map", "--x", "V=1:100:10", "--y", "V=1:200:10"],
    "too large grid": ["map", "--x", "e=-0.1:0.4:10000", "--y", "V=1:200:10000"],
    "bad option": ["map", "--x", "e=0:1:5", "--y", "V=1:2:5", "--bogus"],
    "bad model": ["poles", "--model", "3dof"],
    "bad method": ["map", "--x", "e=0:1:5", "--y", "V=1:2:5", "--method", "newton"],
    "missing axis": ["map", "--x", "e=0:1:5"],
    "unknown command": ["frobnicate"],
    "bad float option": ["simulate", "--t-end", "soon"],
    "bad run time": ["simulate", "--t-end", "0"],
    "bad angle": ["simulate", "--psi0", "3"],
    "bad Q length": ["lqr", "--q", "1,2"],
    "bad Q": ["lqr", "--q", "1,x,3"],
    "bad R": ["lqr", "--r", "0"],
    "missing params file": ["poles", "--params", "/nonexistent/gear.lagesh.json"],
    "csv into missing folder": ["simulate", "--csv", "/nonexistent/dir/run.csv"],
    "png into missing folder": ["simulate", "--t-end", "0.05", "--png", "/nonexistent/dir/run.png"],
    "unknown figure format": ["simulate", "--t-end", "0.05", "--png", "run.gif"],
    "2-DOF parameter set on the 1-DOF model": ["poles", "--set", "k_delta=1"],
    "map axis the model does not use": ["map", "--x", "lg=1:3:5", "--y", "V=1:200:5"],
    "sweep the model does not use": ["critical", "--sweep", "Ix=100:900"],
    "study rows the model does not use": ["study", "--x", "e=0:0.3:5", "--y", "V=1:200:5",
                                          "--rows", "c_delta=100,300"],
    "controller options without --controller": ["map", "--q", "1,2,3", "--x", "e=0:0.3:5",
                                                "--y", "V=1:200:5"],
    "PID options for an LQR envelope": ["map", "--controller", "lqr", "--kp", "5",
                                        "--x", "e=0:0.3:5", "--y", "V=1:200:5"],
    "a speed that overflows the matrix": ["poles", "--set", "V=1e-300"],
    "a run too short to judge": ["bifurcation", "--t-max", "0.8", "--sweep", "V=80:90:2"],
    "csv into a folder without files": ["simulate", "--csv", "/proc/version"],
    "csv onto a device": ["simulate", "--csv", "/dev/null"],
    "project file that is a device": ["poles", "--params", "/dev/zero"],
}

#: What the one line must say (the option or value the user can change).
BAD_SAYS = {
    "controller options without --controller": "--q applies to a closed-loop map only",
    "PID options for an LQR envelope": "--kp does not apply to --controller lqr",
    "a speed that overflows the matrix": "V = 1e-300 m/s",
    "a run too short to judge": "t_max = 0.8 s; allowed: 1.75",
    "csv into a folder without files": "does not accept new files",
    "csv onto a device": "not a regular file",
    "project file that is a device": "not a regular file",
}


def assert_one_line_error(code, out, err):
    assert code == 2
    assert "Traceback" not in err and "Traceback" not in out
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].strip()
    assert err.endswith("\n")


@pytest.mark.parametrize("name", list(BAD))
def test_bad_input_exits_2_with_one_line(capsys, name):
    code, out, err = run(capsys, *BAD[name])
    assert_one_line_error(code, out, err)
    assert out == ""
    assert BAD_SAYS.get(name, "") in err


@pytest.mark.parametrize(
    ("content", "what"),
    [("{not json", "json"), (json.dumps({"format": "other", "version": 1}), "format"),
     (json.dumps({"format": "lagesh-project", "version": 99, "parameters": {}}), "version"),
     (json.dumps({"format": "lagesh-project", "version": 1, "parameters": {"V": 0}}), "V")],
)
def test_corrupt_params_file(capsys, tmp_path, content, what):
    path = tmp_path / "bad.lagesh.json"
    path.write_text(content, encoding="utf-8")
    code, out, err = run(capsys, "poles", "--params", str(path))
    assert_one_line_error(code, out, err)
    assert str(path) in err
    assert what.lower() in err.lower()


def test_messages_name_the_problem(capsys):
    _, _, err = run(capsys, "poles", "--set", "Iz=0")
    assert "Iz" in err and "> 0" in err
    _, _, err = run(capsys, "poles", "--set", "speed=3")
    assert "speed" in err and "k_psi" in err  # the allowed names
    _, _, err = run(capsys, *BAD["too large grid"])
    assert "100,000,000" in err and "allowed" in err


def test_bad_input_through_the_entry_point():
    proc = subprocess.run([sys.executable, "-m", "lagesh", "map", "--x", "e=0.4:-0.1:10",
                           "--y", "V=1:200:10"], capture_output=True, text=True, timeout=120,
                          check=False)
    assert_one_line_error(proc.returncode, proc.stdout, proc.stderr)


@pytest.mark.parametrize(("option", "target", "what"), [
    ("--png", "map.bmp", "unknown figure format"),
    ("--png", "no_such_folder/map.png", "does not exist"),
    ("--csv", "no_such_folder/map.csv", "does not exist"),
])
def test_unwritable_outputs_refused_before_any_work(capsys, tmp_path, monkeypatch, option, target,
                                                    what):
    def must_not_run(*_args, **_kwargs):
        raise AssertionError("the map was computed although its output cannot be written")

    monkeypatch.setattr("lagesh.analysis.stability.maps.stability_map", must_not_run)
    rc = main(["map", "--x", "e=-0.1:0.4:11", "--y", "V=1:200:11",
               option, str(tmp_path / target)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and what in err and option in err


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_long_work_shows_its_progress_on_a_terminal_only(monkeypatch):
    from lagesh.cli import common

    def slow():
        for k in range(1, 6):
            yield k / 5
        return "done"

    clock = iter(range(100))
    monkeypatch.setattr(common.time, "monotonic", lambda: float(next(clock)))
    term = FakeTerminal()
    assert common.drive(slow(), "work", term) == "done"
    shown = term.getvalue()
    assert "work… 100 %" in shown and shown.endswith("\r\033[K")
    pipe = io.StringIO()  # not a terminal: nothing
    clock = iter(range(100))
    assert common.drive(slow(), "work", pipe) == "done" and pipe.getvalue() == ""
