"""The period-doubled branches and the period-doubling curves through the CLI: `lagesh
continuation` (text, JSON) and `lagesh map --bistable` (text, JSON, figure), on the
constructed normal form (model_files/pd_normal_form.toml: period doubling on mu = nu², the
period-2 branch doubling again on mu = nu² + 0.40949 — the model depends on mu − nu² only)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from lagesh.cli.main import main

PD = str(Path(__file__).parent / "model_files" / "pd_normal_form.toml")

pytestmark = pytest.mark.slow


def test_continuation_reports_the_doubled_branches_in_text_json_and_csv(capsys, tmp_path):
    args = ["continuation", "--model", PD, "--set", "nu=0.3", "--sweep", "mu=-0.5:0.7",
            "--search-values", "1", "--search-amplitudes", "1"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "period-2 branch from the period doubling at mu = 0.09:" in out
    assert "period-4 branch from the period doubling at mu = 0.4994" in out
    table = tmp_path / "c.csv"
    assert main([*args, "--json", "--csv", str(table)]) == 0
    doc = json.loads(capsys.readouterr().out)
    doubled = [b for b in doc["branches"] if "period_multiple" in b]
    assert [b["period_multiple"] for b in doubled][:2] == [2, 4]
    assert doubled[0]["from_period_doubling"] == pytest.approx(0.09, abs=1e-8)
    assert all(p["period"] == pytest.approx(0.2, abs=1e-9) for p in doubled[0]["points"])
    (sp,) = doubled[0]["special"]
    assert sp["kind"] == "period-doubling"
    assert doubled[1]["from_period_doubling"] == pytest.approx(sp["value"], abs=1e-12)
    rows = list(csv.DictReader(table.open()))
    assert {r["period_multiple"] for r in rows} >= {"1", "2", "4"}
    two = [r for r in rows if r["period_multiple"] == "2"]
    assert all(float(r["from_period_doubling"]) == pytest.approx(0.09, abs=1e-8) for r in two)
    assert sum(r["kind"] == "cycle" for r in two) == len(doubled[0]["points"])
    assert all(r["from_period_doubling"] == "" for r in rows if r["period_multiple"] == "1")


def test_map_bistable_continues_and_draws_each_period_doubling_curve_once(capsys, tmp_path):
    png = tmp_path / "map.png"
    args = ["map", "--model", PD, "--x", "nu=-0.6:0.6:25", "--y", "mu=-0.5:0.8:27",
            "--bistable", "--bistable-lines", "2", "--bistable-search", "--workers", "1"]
    assert main([*args, "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.count("period-doubling curve of cycles, continued") == 3
    assert png.stat().st_size > 10_000
    assert main([*args, "--json"]) == 0
    curves = json.loads(capsys.readouterr().out)["bistable"]["period_doubling_curves"]
    periods = sorted(round(c["period"][0], 6) for c in curves)
    assert periods == [0.1, 0.2, 0.4]
    for c in curves:
        x, y = np.array(c["x"]), np.array(c["y"])
        shift = {0.1: 0.0, 0.2: 0.40949}[round(c["period"][0], 6)] \
            if round(c["period"][0], 6) < 0.3 else None
        if shift is not None:  # on its parabola (the period-2 one: to the location tolerance)
            assert np.max(np.abs(y - x**2 - shift)) < (1e-9 if shift == 0 else 1e-5)
        assert c["ends"] == ["left the plane", "left the plane"]
