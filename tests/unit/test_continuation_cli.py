"""The continuation command and map --bistable, from the CLI."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from lagesh.analysis.dynamics.continuation import ContinuationSettings
from lagesh.cli.dynamics import DEFAULT_MAX_POINTS
from lagesh.cli.main import main

BAUTIN = str(Path(__file__).parent / "model_files" / "bautin_normal_form.toml")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_cli_default_is_the_core_default():
    assert DEFAULT_MAX_POINTS == ContinuationSettings().max_points


def test_continuation_json_has_the_issue_fields(capsys, tmp_path):
    png, table = tmp_path / "c.png", tmp_path / "c.csv"
    code, out, err = run(capsys, "continuation", "--model", "1dof-friction", "--set", "e=0.1325",
                         "--set", "Fz=10000", "--set", "M_f=2", "--json", "--png", str(png),
                         "--csv", str(table))
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert [h["criticality"] for h in doc["hopf"]] == ["subcritical", "subcritical"]
    for h in doc["hopf"]:
        assert set(h) >= {"value", "frequency_hz", "criticality", "lyapunov_coefficient"}
        assert h["lyapunov_coefficient"] > 0 and 50 < h["frequency_hz"] < 60
    assert [b["from_hopf"] for b in doc["branches"]] == [h["value"] for h in doc["hopf"]]
    first = doc["branches"][0]
    assert {"value", "amplitude", "period", "stable"} <= set(first["points"][0])
    kinds = {s["kind"] for s in first["special"]}
    assert kinds == {"fold"}
    folds = sorted(s["value"] for s in first["special"])
    assert [iv[0] for iv in doc["bistable"]][:1] == pytest.approx(folds[:1])
    assert doc["bistable"][0][1] == pytest.approx(doc["hopf"][0]["value"])
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(table.open()))
    assert {r["kind"] for r in rows} == {"cycle", "fold"}
    assert sum(r["kind"] == "cycle" for r in rows) == len(first["points"])


def test_continuation_words(capsys):
    code, out, _ = run(capsys, "continuation", "--model", BAUTIN, "--sweep", "mu=-0.5:0.2")
    assert code == 0
    assert "Hopf at mu = 0" in out and "subcritical" in out
    assert "fold at mu = -0.25 1/s" in out
    assert "bistable (stable, but a large disturbance shimmies): mu -0.25–0 1/s" in out


def test_map_bistable_region_is_drawn_and_counted(capsys, tmp_path):
    png, table = tmp_path / "m.png", tmp_path / "m.csv"
    code, out, _ = run(capsys, "map", "--model", BAUTIN, "--x", "beta=0.2:1:21",
                       "--y", "mu=-0.3:0.1:21", "--bistable", "--bistable-lines", "3",
                       "--workers", "1", "--json", "--png", str(png), "--csv", str(table))
    assert code == 0
    doc = json.loads(out)
    share = doc["bistable"]["percent"]
    rows = list(csv.DictReader(table.open()))
    marked = sum(int(r["bistable"]) for r in rows)
    assert marked == round(share / 100 * len(rows)) and 5 < share < 40
    assert all(r["stable"] == "1" for r in rows if r["bistable"] == "1")
    assert doc["bistable"]["fold_curves"][0]["points"] > 5
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("argv", [
    ["continuation", "--sweep", "V=200:1"],
    ["continuation", "--sweep", "V=1:200:50"],
    ["continuation", "--sweep", "nope=1:2"],
    ["continuation", "--max-points", "1"],
    ["continuation", "--png", "/nonexistent/dir/c.png"],
    ["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--bistable-lines", "5"],
    ["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--bistable", "--bistable-lines", "1"],
    ["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--bistable", "--workers", "0"],
    ["map", "--x", "e=0:0.3:5", "--y", "V=1:200:5", "--bistable", "--controller", "lqr"],
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "error" in err
    assert "Traceback" not in err
