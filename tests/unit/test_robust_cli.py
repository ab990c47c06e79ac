"""``lagesh robust`` and ``lagesh map … --vary``: the issue's done-when command, files, bad input."""

import csv
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from lagesh.cli.main import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv):
    """main(argv) → (exit status, stdout, stderr)."""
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
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000


DONE_WHEN = ["robust", "--model", "1dof", "--set", "e=0.1325", "--set", "Fz=10000",
             "--vary", "k_psi=pm:20%", "--vary", "C_f_alpha=pm:10%", "--sweep", "V=1:200:200"]


@pytest.fixture(scope="module")
def done_when_json():
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([*DONE_WHEN, "--json"]) == 0
    lines = out.getvalue().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_done_when_json(done_when_json):
    d = done_when_json
    for key in ("values", "probability_unstable", "confidence", "sensitivity", "worst_case",
                "deterministic", "samples", "seed"):
        assert key in d
    v = np.array(d["values"])
    p = np.array(d["probability_unstable"])
    conf = np.array(d["confidence"])
    assert v.shape == p.shape == (200,) and conf.shape == (200, 2)
    assert np.all((conf[:, 0] <= p) & (p <= conf[:, 1]))
    # 0 where robustly stable (below every onset in the box, ≈ 44 m/s) …
    assert np.all(p[v <= 42] == 0)
    # … in between at the deterministic critical speeds …
    crossings = [c["value"] for c in d["deterministic"]["critical"]]
    assert crossings == pytest.approx([63.1214, 170.0502], abs=1e-3)
    for c in crossings:
        assert 0.1 < p[np.argmin(abs(v - c))] < 0.9
    # … and the ranking, with the index named.
    assert [s["name"] for s in d["sensitivity"]] == ["k_psi", "C_f_alpha"]
    assert all(set(s) >= {"name", "index"} for s in d["sensitivity"])
    assert "first-order" in d["sensitivity_method"] and "Wilson" in d["confidence_method"]
    assert d["samples"] == 1024 and d["samples_per_probability"] == 2048


def test_done_when_text(capsys):
    code, out, err = run(capsys, *DONE_WHEN)
    assert code == 0 and err == ""
    assert "Sobol' first-order index" in out and "Wilson" in out
    assert "Shimmies between V = 63.12 and 170.1 m/s" in out
    assert "P = 0 at V 1–44 m/s; 0 < P < 1 at V 45–200 m/s" in out
    ranking = [ln.split()[0] for ln in out.splitlines() if "total" in ln and "±" in ln]
    assert ranking == ["k_psi", "C_f_alpha"]
    rows = [ln for ln in out.splitlines() if ln.strip().startswith(("1 ", "200 "))]
    assert len(rows) == 2 and "stable" in rows[0]


def test_confidence_shrinks_with_samples(capsys):
    near = ["robust", "--set", "e=0.1325", "--set", "Fz=10000", "--vary", "k_psi=pm:20%",
            "--vary", "C_f_alpha=pm:10%", "--sweep", "V=63:64:2"]
    widths = []
    for n in ("256", "4096"):
        d = run_json(capsys, *near, "--samples", n)
        lo, hi = d["confidence"][0]
        assert 0.2 < d["probability_unstable"][0] < 0.8
        widths.append(hi - lo)
    assert widths[1] < 0.3 * widths[0]


def test_same_seed_same_output(capsys):
    args = ["robust", "--set", "e=0.1325", "--vary", "k_psi=pm:20%", "--sweep", "V=50:150:11",
            "--samples", "128"]
    a = run_json(capsys, *args, "--seed", "5")
    b = run_json(capsys, *args, "--seed", "5")
    c = run_json(capsys, *args, "--seed", "6")
    assert a == b
    assert a["probability_unstable"] != c["probability_unstable"]


def test_csv_and_png(capsys, tmp_path):
    csv_path, png_path = tmp_path / "r.csv", tmp_path / "r.png"
    code, _, err = run(capsys, *DONE_WHEN, "--samples", "256", "--csv", str(csv_path),
                         "--png", str(png_path))
    assert code == 0, err
    header, rows = read_csv(csv_path)
    assert header[:4] == ["V", "probability_unstable", "ci_low", "ci_high"]
    assert {"worst_max_real", "worst_k_psi", "first_order_k_psi", "total_C_f_alpha",
            "deterministic_stable"} <= set(header)
    assert rows.shape == (200, len(header))
    np.testing.assert_allclose(rows[:, 0], np.linspace(1, 200, 200))
    assert_png(png_path)


def test_default_sweep_and_a_model_file(capsys):
    code, _, err = run(capsys, "robust", "--model", "1dof", "--vary", "k_psi=pm:1%",
                       "--samples", "4", "--json")
    assert code == 0, err
    code, _, err = run(capsys, "robust", "--model", "tests/unit/model_files/design_1dof.toml",
                       "--vary", "k_psi=pm:1%", "--samples", "4", "--sweep", "e=0:0.2:3",
                       "--json")
    assert code == 0, err


@pytest.mark.parametrize("argv, message", [
    (["--vary", "foo=pm:10%"], "foo is not a parameter of the 1dof model"),
    (["--vary", "k_psi=pm10%"], "unknown distribution"),
    (["--vary", "k_psi=uniform:1"], "write uniform:LO:HI"),
    (["--vary", "k_psi=pm:-20%"], "percentage must be ≥ 0"),
    (["--vary", "k_psi=pm:20%", "--samples", "1"], "samples = 1; allowed"),
    (["--vary", "k_psi=pm:20%", "--samples", "100"], "not a power of 2"),
    (["--vary", "k_psi=pm:20%", "--samples", "x"], "invalid int value"),
    (["--vary", "V=pm:10%"], "V is the swept parameter"),
    (["--vary", "e=pm:10%", "--sweep", "e=0:0.2:5"], "e is the swept parameter"),
    (["--vary", "Iz=uniform:0:2"], "Iz = 0; allowed: a finite number > 0"),
    (["--vary", "sigma=normal:0.3:0.2"], "reaches sigma = 0 with probability"),
    (["--vary", "V=pm:10%", "--sweep", "e=0:0.2:5", "--set", "V=10"], None),  # fine
    (["--vary", "k_psi=pm:20%", "--sweep", "V=0:100:5"], "V range starts at 0"),
    (["--vary", "k_psi=pm:20%", "--sweep", "V=1:100"], "NAME=MIN:MAX:N"),
    (["--vary", "k_psi=pm:20%", "--vary", "k_psi=pm:5%"], "varied twice"),
    (["--vary", "k_psi=pm:20%", "--seed", "-3"], "seed = -3"),
    ([], "required: --vary"),
    (["--vary", "k_psi=pm:20%", "--png", "x.bmp"], "unknown figure format"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, "robust", "--samples", "2", *argv) if "--samples" not in argv \
        else run(capsys, "robust", *argv)
    if message is None:
        assert code == 0, err
        return
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("lagesh robust: error: ")
    assert message in err
    assert "Traceback" not in err


def test_robust_help_imports_no_scipy_stats():
    code = textwrap.dedent("""
        import contextlib, io, sys
        from lagesh.cli.main import main
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                main(["robust", "--help"])
            except SystemExit:
                pass
        print(sorted(m for m in sys.modules if m.startswith(("scipy.stats", "matplotlib",
                                                             "lagesh.analysis.uncertainty"))))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


# --- map --vary ------------------------------------------------------------------------------

MAP = ["map", "--x", "e=-0.1:0.4:26", "--y", "V=1:200:20", "--set", "Fz=10000"]


def test_map_vary_json_agrees_with_the_deterministic_map_far_from_the_boundary(capsys):
    d = run_json(capsys, *MAP, "--vary", "k_psi=pm:10%", "--samples", "64")
    p = np.array(d["probability_unstable"])
    assert p.shape == (20, 26)
    assert np.all((p >= 0) & (p <= 1))
    # Points far from the boundary of every k_psi in the box: 0 (stable) and 1 (shimmy).
    e = np.linspace(-0.1, 0.4, 26)
    V = np.linspace(1, 200, 20)
    far_stable = (abs(e[None, :] - 0.13) > 0.15) | (V[:, None] < 40)
    assert np.all(p[far_stable] == 0)
    deep = (abs(e[None, :] - 0.13) < 0.02) & (abs(V[:, None] - 110) < 20)
    assert deep.sum() >= 4 and np.all(p[deep] == 1)
    det = run_json(capsys, *MAP)
    assert d["deterministic_stable_percent"] == pytest.approx(det["stable_percent"])
    assert d["boundary"]["curves"]["hopf"] >= 1
    zero, between, one = (d["percent_points"][k] for k in ("probability_0", "between",
                                                              "probability_1"))
    assert zero + between + one == pytest.approx(100)
    assert 0 < between < 30


def test_map_vary_csv_png_and_text(capsys, tmp_path):
    csv_path, png_path = tmp_path / "m.csv", tmp_path / "m.png"
    code, out, err = run(capsys, *MAP, "--vary", "k_psi=pm:10%", "--vary", "c_psi=pm:50%",
                         "--samples", "32", "--csv", str(csv_path), "--png", str(png_path))
    assert code == 0, err
    assert "probability map" in out and "P(shimmy) = 0 at" in out
    header, rows = read_csv(csv_path)
    assert header == ["e", "V", "probability_unstable", "ci_low", "ci_high", "unstable_samples",
                      "deterministic_stable"]
    assert rows.shape == (26 * 20, 7)
    np.testing.assert_allclose(rows[:, 2], rows[:, 5] / 32)
    assert_png(png_path)


@pytest.mark.parametrize("argv, message", [
    (["--vary", "e=pm:10%"], "e is an axis of the map"),
    (["--vary", "V=pm:10%"], "V is an axis of the map"),
    (["--samples", "64"], "apply to --vary only"),
    (["--vary", "k_psi=pm:10%", "--method", "eigen"], "drop --method eigen"),
    (["--vary", "k_psi=pm:10%", "--controller", "lqr"], "drop --vary or --controller"),
    (["--vary", "k_psi=pm:10%", "--bistable"], "--bistable is not computed with --vary"),
    (["--vary", "k_psi=pm:10%", "--samples", "48"], "not a power of 2"),
    (["--vary", "k_psi=normal"], "write normal:MEAN:SD"),
])
def test_map_vary_bad_input(capsys, argv, message):
    code, out, err = run(capsys, *MAP, *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err, err


# --- --vary-from-fit ------------------------------------------------------------------

def write_fit(path, **change):
    """A small ``lagesh fit --json`` document, by hand: known values, SDs and correlation."""
    doc = {"model": "1dof", "free": ["k_psi", "c_psi", "sigma"], "converged": True,
           "parameters": {
               "k_psi": {"value": 1.0e5, "std_error": 3000.0, "ci95": [94120.0, 105880.0],
                         "interval": "linearised"},
               "c_psi": {"value": 50.0, "std_error": 2.0, "ci95": [46.1, 53.9],
                         "interval": "linearised"},
               "sigma": {"value": 0.3, "std_error": 0.01, "ci95": [0.28, 0.32],
                         "interval": "linearised"}},
           "correlation": [[1.0, 0.8, 0.0], [0.8, 1.0, -0.3], [0.0, -0.3, 1.0]],
           "identifiable": {n: {"ok": True, "reason": ""} for n in ("k_psi", "c_psi", "sigma")}}
    doc.update(change)
    path.write_text(json.dumps(doc), encoding="utf-8")
    return str(path)


FIT_RUN = ["robust", "--model", "1dof", "--sweep", "V=20:160:8"]


def test_vary_from_fit_gives_a_probability_curve(capsys, tmp_path):
    fit = write_fit(tmp_path / "fit.json")
    d = run_json(capsys, *FIT_RUN, "--vary-from-fit", fit)
    p = np.array(d["probability_unstable"])
    conf = np.array(d["confidence"])
    assert d["values"] == pytest.approx(np.linspace(20, 160, 8))
    assert p.shape == (8,) and np.all((conf[:, 0] <= p) & (p <= conf[:, 1]))
    assert p[0] == 0 and 0 < p.max() < 0.1  # the fitted gear is stable, with a small risk
    assert d["deterministic"]["stable"] == [True] * 8  # at the fit's values
    assert d["nominal"] == {"k_psi": 1.0e5, "c_psi": 50.0, "sigma": 0.3}
    assert d["vary"][0]["kind"] == "correlated normal"
    assert [s["name"] for s in d["sensitivity"]] == ["k_psi+c_psi+sigma"]
    assert d["evaluations"] == 1024 * 3 * 8


def test_vary_from_fit_with_vary_text_and_csv(capsys, tmp_path):
    fit = write_fit(tmp_path / "fit.json")
    csv_path = tmp_path / "r.csv"
    code, out, err = run(capsys, *FIT_RUN, "--vary-from-fit", fit, "--vary", "e=pm:10%",
                         "--samples", "64", "--csv", str(csv_path))
    assert code == 0, err
    assert "correlated normal" in out and "k_psi+c_psi+sigma" in out and "one input" in out
    header, rows = read_csv(csv_path)
    assert rows.shape == (8, len(header))
    for name in ("worst_e", "worst_k_psi", "worst_c_psi", "worst_sigma",
                 "first_order_k_psi+c_psi+sigma", "total_e"):
        assert name in header


@pytest.mark.parametrize("change, extra, message", [
    ({"model": "2dof"}, [], "a fit of the 2dof model, not 1dof"),
    ({"parameters": {"k_psi": {"value": 1e5, "std_error": None},
                     "c_psi": {"value": 50.0, "std_error": 2.0},
                     "sigma": {"value": 0.3, "std_error": 0.01}}}, [],
     "k_psi has no standard error"),
    ({"correlation": [[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]]}, [],
     "not positive semi-definite"),
    ({"correlation": [[1.0, 0.5], [0.5, 1.0]]}, [], "finite 3 × 3 matrix"),
    ({}, ["--vary", "c_psi=pm:5%"], "c_psi is varied twice"),
    ({}, ["--set", "sigma=0.4"], "sigma is fitted in"),
])
def test_bad_fit_files_exit_2_with_one_line(capsys, tmp_path, change, extra, message):
    fit = write_fit(tmp_path / "fit.json", **change)
    code, out, err = run(capsys, *FIT_RUN, "--vary-from-fit", fit, *extra, "--samples", "4")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err


def test_unreadable_fit_file_and_no_uncertain_parameter(capsys, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    for argv, message in ((["--vary-from-fit", str(bad)], "not JSON"),
                          (["--vary-from-fit", str(tmp_path / "none.json")], "cannot be read"),
                          ([], "--vary NAME=DIST")):
        code, _, err = run(capsys, *FIT_RUN, *argv, "--samples", "4")
        assert code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
