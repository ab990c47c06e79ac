"""The critical, study and bifurcation commands, and the boundary on map, from the CLI."""

import json

import pytest

from lagesh.cli.main import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_critical_on_defaults(capsys):
    code, out, err = run(capsys, "critical")
    assert code == 0 and err == ""
    assert "Stable for all V from 1 to 200 m/s." in out


def test_critical_json(capsys):
    code, out, _ = run(capsys, "critical", "--model", "2dof", "--set", "e=0.1325", "--json")
    doc = json.loads(out)
    assert code == 0
    assert doc["sweep"] == {"name": "V", "min": 1.0, "max": 200.0, "unit": "m/s"}
    assert [c["direction"] for c in doc["crossings"]] == ["destabilising", "stabilising"]
    assert all(c["kind"] == "hopf" and 50 < c["frequency_hz"] < 60 for c in doc["crossings"])
    (iv,) = doc["unstable_intervals"]
    assert iv == [doc["crossings"][0]["value"], doc["crossings"][1]["value"]]
    assert doc["summary"].startswith("Shimmies between V = ")


def test_critical_words(capsys):
    code, out, _ = run(capsys, "critical", "--set", "e=0.1325")
    assert code == 0
    assert "Shimmies between V = 87.67 and 120.7 m/s" in out
    assert "destabilising" in out and "stabilising" in out


def test_map_draws_and_summarises_the_boundary(capsys, tmp_path):
    png = tmp_path / "map.png"
    code, out, _ = run(capsys, "map", "--x", "e=-0.1:0.4:101", "--y", "V=1:200:80", "--set",
                       "Fz=10000", "--json", "--png", str(png))
    doc = json.loads(out)
    assert code == 0 and png.stat().st_size > 10000
    assert doc["boundary"]["points"]["hopf"] > 100 and doc["boundary"]["points"]["divergence"] == 0


def test_study_on_defaults(capsys, tmp_path):
    csv, png = tmp_path / "s.csv", tmp_path / "s.png"
    code, out, _ = run(capsys, "study", "--set", "Fz=10000", "--json", "--csv", str(csv),
                       "--png", str(png))
    doc = json.loads(out)
    assert code == 0
    assert doc["rows"] == {"name": "k_psi", "values": [100000.0, 75000.0, 50000.0, 25000.0]}
    for got, ref in zip((r[0] for r in doc["stable_percent"]), (87.09, 76.48, 65.38, 54.47)):
        assert abs(got - ref) <= 0.2
    assert len(doc["row_change_percent"]) == 3
    assert csv.read_text().splitlines()[0] == "k_psi,stable_percent,row_change_percent,row_change_points"
    assert png.stat().st_size > 10000


def test_study_table(capsys):
    code, out, _ = run(capsys, "study", "--x", "e=-0.1:0.4:51", "--y", "V=1:200:40",
                       "--rows", "k_psi=100000,50000", "--cols", "Fz=5000,10000")
    assert code == 0
    assert "Fz = 5000" in out and "Fz = 10000" in out and "%)" in out


def test_bifurcation_on_defaults(capsys, tmp_path):
    csv, png = tmp_path / "b.csv", tmp_path / "b.png"
    code, out, _ = run(capsys, "bifurcation", "--csv", str(csv), "--png", str(png))
    assert code == 0
    assert "50 decayed" in out and "Stable for all V" in out
    lines = csv.read_text().splitlines()
    assert lines[0] == "V,status,amplitude_rad,frequency_hz,last_amplitude_rad,t_run,linear_stable"
    assert len(lines) == 51 and png.stat().st_size > 10000


def test_bifurcation_json(capsys):
    code, out, _ = run(capsys, "bifurcation", "--set", "e=0.1325", "--sweep", "V=100:110:2",
                       "--psi0", "0.05", "--workers", "1", "--json")
    doc = json.loads(out)
    assert code == 0
    assert [p["status"] for p in doc["points"]] == ["limit cycle", "limit cycle"]
    assert all(0.01 < p["amplitude_rad"] < 0.1 for p in doc["points"])
    assert doc["linear_unstable_intervals"] and doc["counts"]["limit cycle"] == 2


@pytest.mark.parametrize("argv", [
    ["critical", "--sweep", "V=0:200"],
    ["critical", "--sweep", "V=1:200:5"],
    ["critical", "--sweep", "nope=1:2"],
    ["critical", "--set", "Iz=0"],
    ["study", "--rows", "k_psi="],
    ["study", "--rows", "e=0.1,0.2"],
    ["study", "--x", "e=-0.1:0.4"],
    ["study", "--method", "magic"],
    ["bifurcation", "--sweep", "V=1:200"],
    ["bifurcation", "--psi0", "3"],
    ["bifurcation", "--workers", "0"],
    ["bifurcation", "--tolerance", "x"],
    ["bifurcation", "--sweep", "V=1:2:2", "--png", "/nonexistent/dir/b.png"],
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
