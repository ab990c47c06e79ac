"""lagesh modes: every mode against a swept parameter, from the command line."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from lagesh.cli.main import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def eigenvalue_count(mode: dict) -> np.ndarray:
    """2 where the JSON mode is a pair (frequency > 0), 1 where a real pole, 0 where absent."""
    f = np.array([np.nan if x is None else x for x in mode["frequency_hz"]])
    return np.where(np.isnan(f), 0, np.where(f > 0, 2, 1))


def test_json_tracks_all_five_eigenvalues_of_the_2dof_model(capsys):
    code, out, err = run(capsys, "modes", "--model", "2dof", "--sweep", "V=1:200:400", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert (doc["model"], doc["parameter"], doc["unit"]) == ("2dof", "V", "m/s")
    assert doc["values"] == pytest.approx(np.linspace(1, 200, 400).tolist(), rel=1e-15)
    assert doc["n_eigenvalues"] == 5
    assert [m["name"] for m in doc["modes"]] == ["lateral", "yaw", "tyre"]
    for m in doc["modes"]:
        for key in ("frequency_hz", "damping_ratio", "real"):
            assert len(m[key]) == 400 and None not in m[key]
    assert np.all(sum(eigenvalue_count(m) for m in doc["modes"]) == 5)
    assert doc["stability_changes"] == [] and doc["ambiguous"] == []
    assert doc["summary"] == "Stable for all V from 1 to 200 m/s."


def test_json_stability_changes_name_the_yaw_mode(capsys):
    code, out, _ = run(capsys, "modes", "--model", "1dof", "--set", "Fz=10000", "--set",
                       "e=0.1325", "--sweep", "V=1:200:400", "--json")
    doc = json.loads(out)
    assert code == 0
    changes = doc["stability_changes"]
    assert [(c["kind"], c["mode"], c["direction"]) for c in changes] == [
        ("hopf", "yaw", "destabilising"), ("hopf", "yaw", "stabilising")]
    assert [c["value"] for c in changes] == pytest.approx([63.1213721, 170.050215], rel=1e-8)
    assert all(50 < c["frequency_hz"] < 60 for c in changes)
    yaw = next(m for m in doc["modes"] if m["name"] == "yaw")
    assert min(yaw["damping_ratio"]) < 0


def test_text_output_agrees_with_lagesh_critical(capsys):
    args = ["--model", "1dof", "--set", "Fz=10000", "--set", "e=0.1325"]
    code, out, err = run(capsys, "modes", *args, "--sweep", "V=1:200:400")
    assert code == 0 and err == ""
    _, critical, _ = run(capsys, "critical", *args, "--sweep", "V=1:200")
    lines = out.splitlines()
    assert lines[0].startswith("1-DOF (yaw, 3rd order), V from 1 to 200 m/s (400 values): "
                               "2 modes for all 3 eigenvalues")
    assert lines[1].split() == ["mode", "frequency", "(Hz)", "least", "damping", "ratio"]
    assert lines[2].split()[:2] == ["yaw", "44.80–58.84"] and "-0.0077" in lines[2]
    assert lines[3].split()[:3] == ["tyre", "real", "pole"]
    sentence = critical.splitlines()[0].split(": ", 1)[1]
    assert lines[4] == sentence
    for mine, theirs in zip(lines[5:], critical.splitlines()[1:], strict=True):
        assert mine.startswith(theirs) and mine.endswith("  yaw")


def test_csv_has_one_row_per_value_and_columns_per_mode(capsys, tmp_path):
    path = tmp_path / "modes.csv"
    code, _, _ = run(capsys, "modes", "--model", "2dof", "--sweep", "V=1:200:50", "--csv",
                     str(path))
    assert code == 0
    rows = list(csv.reader(path.open(encoding="utf-8")))
    assert rows[0] == ["V"] + [f"{m}_{q}" for m in ("lateral", "yaw", "tyre")
                               for q in ("frequency_hz", "damping_ratio", "real")]
    assert len(rows) == 51
    table = np.array(rows[1:], dtype=float)
    assert table[:, 0] == pytest.approx(np.linspace(1, 200, 50))
    assert np.all(table[:, 7] == 0) and np.all(table[:, 8] == 1)  # the tyre: a real pole
    assert np.all((table[:, 4] > 40) & (table[:, 4] < 60))  # the yaw frequency


def test_png_is_written(capsys, tmp_path):
    path = tmp_path / "modes.png"
    code, _, _ = run(capsys, "modes", "--model", "2dof", "--set", "e=0.1325", "--sweep",
                     "V=1:200:100", "--png", str(path))
    assert code == 0
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000


def test_a_model_file(capsys):
    code, out, _ = run(capsys, "modes", "--model", "tests/unit/model_files/design_1dof.toml",
                       "--sweep", "V=1:200:100", "--set", "e=0.1325", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["model"] == "somieski-1dof"
    assert [m["name"] for m in doc["modes"]] == ["yaw", "tyre"]
    assert [c["mode"] for c in doc["stability_changes"]] == ["yaw", "yaw"]


@pytest.mark.parametrize(("argv", "says"), [
    (["--sweep", "speed=1:200:10"], "speed"),
    (["--sweep", "V=1:200:1"], "N ≥ 2"),
    (["--sweep", "V=1:200"], "NAME=MIN:MAX:N"),
    (["--sweep", "V=200:1:10"], "MIN < MAX"),
    (["--sweep", "V=0:200:10"], "V range starts at 0"),
    (["--sweep", "Ix=100:900:10"], "Ix is not a parameter of the 1dof model"),
    (["--sweep", "V=1:200:1000000"], "at most 20000"),
    (["--set", "Iz=0"], "Iz = 0"),
    (["--png", "modes.gif"], "unknown figure format"),
    (["--csv", "/nonexistent/dir/modes.csv"], "does not exist"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, says):
    code, out, err = run(capsys, "modes", *argv)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("lagesh modes: error: ")
    assert says in err and "Traceback" not in err
