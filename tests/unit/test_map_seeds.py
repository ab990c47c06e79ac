"""Continuation seeded from an amplitude map's cycles (the map's line along the swept
parameter): the isola found from the map alone, and every map that does not fit refused."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from lagesh.analysis.dynamics.amplitude_map import amplitude_map
from lagesh.analysis.dynamics.continuation import DEFAULT_SEARCH, continuation
from lagesh.analysis.dynamics.map_seeds import iter_map_seeds, map_line
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import run
from lagesh.analysis.sweep import GridAxis
from lagesh.cli.dynamics import read_map_line
from lagesh.cli.main import main
from lagesh.errors import LageshInputError
from lagesh.models import get_model

#: The isola of the README (1dof-friction, e = 0.1325 m, Fz = 10 kN, M_f = 20 Nm): its folds as
#: the search finds them and AUTO-07p confirms (scripts/auto07p/isola.auto).
FOLDS = (70.023721, 148.016379)


@pytest.fixture(scope="module")
def isola_map():
    """A small map over M_f × V through the isola (its line M_f = 20 holds the band)."""
    m = get_model("1dof-friction")
    p = m.defaults(e=0.1325, Fz=10000.0, M_f=20.0)
    amap = amplitude_map(m, p, GridAxis("M_f", 18.0, 22.0, 3), GridAxis("V", 40.0, 180.0, 15),
                         SettleRule(psi0=0.2, t_max=8.0), workers=1)
    return m, p, amap.as_dict()


def test_the_isola_is_found_from_the_map_alone(isola_map):
    """No Hopf point, no search: the map's cycles along V at M_f = 20 seed the isola, its folds
    where the search and AUTO-07p have them."""
    m, p, data = isola_map
    line = map_line(data, m, p, "V", 1.0, 200.0)
    assert line.other == "M_f" and line.other_value == 20.0 == line.wanted
    assert len(line.values) >= 3 and all(FOLDS[0] < v < FOLDS[1] for v in line.values)
    without = continuation(m, p, "V", 1.0, 200.0, search=None)
    assert not without.bistable and not without.relevant_branches  # blind without seeds
    got = continuation(m, p, "V", 1.0, 200.0, search=None, seed_map=line)
    assert got.coverage is None and got.map_coverage is not None
    assert got.map_coverage.new_families == 1
    (isola,) = [b for b in got.relevant_branches if b.closed]
    folds = sorted(sp.value for sp in isola.special if sp.kind == "fold")
    np.testing.assert_allclose(folds, FOLDS, atol=1e-5)
    np.testing.assert_allclose(got.bistable, [FOLDS], atol=1e-5)
    text = got.map_coverage.text("V", "m/s")
    assert text.startswith("the amplitude map's line M_f = 20 (simulate): ")
    assert "1 family not born at a Hopf point followed" in text
    doc = got.as_dict()["map_search"]
    assert doc["amplitude_map"]["other"] == "M_f" and doc["runs"] == 2 * len(line.values)
    assert "psi0_max" not in doc  # the search's own ψ₀ do not apply


def test_with_the_search_the_map_seeds_merge(isola_map):
    m, p, data = isola_map
    line = map_line(data, m, p, "V", 1.0, 200.0)
    got = continuation(m, p, "V", 1.0, 200.0, search=DEFAULT_SEARCH, seed_map=line)
    assert got.coverage.new_families == 1  # the search found the isola first …
    assert got.map_coverage.new_families == 0  # … and every map seed lies on it
    assert got.map_coverage.merged >= 1
    assert len([b for b in got.relevant_branches if b.closed]) == 1


def test_a_line_between_grid_lines_and_a_line_without_cycles(isola_map):
    m, p, data = isola_map
    near = map_line(data, m, p.replace(M_f=20.6), "V", 1.0, 200.0)  # within half a step of 20
    assert near.other_value == 20.0 and near.wanted == 20.6
    assert "M_f = 20, its nearest to 20.6" in near.text()
    # Only speeds without a cycle in the range: nothing to run, said so.
    empty = map_line(data, m, p, "V", 150.0, 180.0)
    assert empty.values == () and empty.points == 4
    cov = run(iter_map_seeds(m, p, empty, DEFAULT_SEARCH))
    assert cov.runs == 0 and cov.text("V", "m/s").endswith(": nothing to seed")


def _broken(data, **change):
    out = copy.deepcopy(data)
    for k, v in change.items():
        if v is None:
            out.pop(k)
        else:
            out[k] = v
    return out


@pytest.mark.parametrize(("change", "says"), [
    ({"model": "1dof"}, "it is of model '1dof', the continuation of '1dof-friction'"),
    ({"status": None}, "its status, amplitude or psi0 is missing or malformed"),
    ({"status": [["limit cycle"]]}, "its arrays are not 15 × 3"),
    ({"x": {"name": "M_f", "values": ["a", 1, 2]}}, "its x values are not numbers"),
    ({"y": None}, "its 'y' axis is missing"),
    ({"fixed": None}, "its fixed values are missing"),
    ({"psi0": 0.9}, "its psi0 = 0.9 rad is not a disturbance"),
    ({"psi0": 10**400}, "its status, amplitude or psi0 is missing or malformed"),
    ({"x": {"name": "M_f", "values": [10**400, 1, 2]}}, "its x values are not numbers"),
    ({"x": {"name": "V", "values": [18.0, 20.0, 22.0]}}, "both its axes are V"),
    ({"fixed": {"Fz": 10000.0}}, "its fixed values lack C_f_alpha, C_m_alpha, Iz, K, a"),
    ({"psi0": "nan"}, "its psi0 = nan rad is not a disturbance"),
])
def test_a_malformed_map_is_refused(isola_map, change, says):
    m, p, data = isola_map
    with pytest.raises(LageshInputError, match="cannot seed from the amplitude map") as exc:
        map_line(_broken(data, **change), m, p, "V", 1.0, 200.0)
    assert says in str(exc.value)


def test_a_map_that_does_not_fit_is_refused(isola_map):
    m, p, data = isola_map
    cases = [
        (p.replace(Fz=9000.0), "V", "it was computed at Fz = 10000, the continuation is at Fz = 9000"),
        (p.replace(M_f=25.0), "V", "the continuation's M_f = 25 is not on its grid (M_f 18…22, 3 points)"),
        (p, "e", "its axes are M_f and V; the continuation sweeps e"),
    ]
    for params, name, says in cases:
        with pytest.raises(LageshInputError) as exc:
            map_line(data, m, params, name, 0.01, 0.3 if name == "e" else 200.0)
        assert says in str(exc.value)
    bogus = _broken(data, x={"name": "bogus", "values": [18.0, 20.0, 22.0]},
                    fixed={**data["fixed"], "M_f": 20.0})
    with pytest.raises(LageshInputError, match="its axis bogus is not a parameter of '1dof-friction'"):
        map_line(bogus, m, p, "V", 1.0, 200.0)
    bad = copy.deepcopy(data)
    bad["status"][0][0] = "exploded"
    with pytest.raises(LageshInputError, match="words other than verdicts"):
        map_line(bad, m, p, "V", 1.0, 200.0)


def test_the_command_seeds_from_a_map_file(isola_map, tmp_path, capsys):
    _, _, data = isola_map
    path = tmp_path / "map.json"
    path.write_text(json.dumps(data))
    args = ["continuation", "--model", "1dof-friction", "--set", "e=0.1325", "--set", "Fz=10000",
            "--set", "M_f=20", "--sweep", "V=1:200", "--no-search", "--seed-map", str(path)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "search by simulation: not done (--no-search)\n" in out
    assert "seeded from the amplitude map's line M_f = 20 (simulate)" in out
    assert "bistable (stable, but a large disturbance shimmies): V 70.0237–148.016 m/s" in out
    # the runs' length is --search-t-max's, with or without the search
    assert main(args[:-2] + ["--search-t-max", "2.5", "--seed-map", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["map_search"]["t_max"] == 2.5
    for bad, says in ((tmp_path / "none.json", "no such file"), (tmp_path, "a folder")):
        assert main(args[:-1] + [str(bad)]) == 2
        assert says in capsys.readouterr().err
    for text, says in (("{not json", "not valid JSON (line 1"),
                       ("[" * 100_000 + "]" * 100_000, "nested deeper than"),
                       ('{"x": ' + "9" * 5000 + "}", "holds an integer of 5,000 digits")):
        (tmp_path / "bad.json").write_text(text)
        assert main(args[:-1] + [str(tmp_path / "bad.json")]) == 2
        err = capsys.readouterr().err
        assert says in err and err.count("\n") == 1


def test_read_map_line_reads_what_amplitude_map_json_prints(isola_map, tmp_path, capsys):
    m, p, data = isola_map
    assert main(["amplitude-map", "--model", "1dof-friction", "--set", "e=0.1325", "--set",
                 "Fz=10000", "--x", "M_f=18:22:3", "--y", "V=40:180:15", "--psi0", "0.2",
                 "--t-max", "8", "--workers", "1", "--json"]) == 0
    (tmp_path / "m.json").write_text(capsys.readouterr().out)
    line = read_map_line(tmp_path / "m.json", m, p, "V", 1.0, 200.0)
    assert line == map_line(data, m, p, "V", 1.0, 200.0)
