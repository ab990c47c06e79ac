"""``lagesh fit``: end to end on small synthetic records, the files it writes, bad input.

The records are made by LaGeSh's own nonlinear simulation (the model the fit fits) of the
1-DOF gear at known parameters, with Gaussian noise of a known σ (fixed seed); the fit
must find intervals that contain the true values. The core's statistics (coverage,
identifiability) are tested with the core; here the shell: options, the JSON document,
the figure, the residuals CSV, the project file, one-line refusals.
"""

import csv
import json

import numpy as np
import pytest

from lagesh.analysis.dynamics.simulation import simulate
from lagesh.cli.main import main
from lagesh.models import get_model
from lagesh.project import load_project

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TRUE = {"k_psi": 1.0e5, "c_psi": 50.0, "sigma": 0.3}
SPEEDS = (20.0, 40.0, 80.0)
NOISE = 2e-4  # rad
T_END = 0.3  # s: about 15 periods of the ~50 Hz yaw mode
STEP = 2  # every other sample of the simulation's 0.5 ms grid: 301 samples, 1 ms apart


def write_record(path, V, seed, psi0=0.05, t_end=T_END, noise=NOISE):
    m = get_model("1dof")
    sim = simulate(m, m.defaults(**TRUE, V=V), psi0=psi0, t_end=t_end, nonlinear=True)
    rng = np.random.default_rng(seed)
    t = sim.t[::STEP]
    psi = sim.state("psi")[::STEP] + rng.normal(0.0, noise, t.size)
    np.savetxt(path, np.column_stack([t, psi]), delimiter=",", header="t,psi", comments="",
               fmt="%.12g")
    return path


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    folder = tmp_path_factory.mktemp("records")
    return [write_record(folder / f"run_V{V:g}.csv", V, seed) for seed, V in
            enumerate(SPEEDS)]


def record_args(paths):
    out = []
    for path, V in zip(paths, SPEEDS):
        out += ["--record", str(path), "--at", f"V={V:g}"]
    return out


def run(capsys, *argv):
    """main(argv) → (exit status, stdout, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


FREE = ["--free", "k_psi,c_psi,sigma"]


@pytest.fixture(scope="module")
def fitted(records, tmp_path_factory):
    """One fit with every output: (JSON document, stdout lines, the output folder)."""
    import contextlib
    import io

    folder = tmp_path_factory.mktemp("out")
    out, err = io.StringIO(), io.StringIO()
    argv = ["fit", "--model", "1dof", *record_args(records), *FREE, "--json",
            "--png", str(folder / "fit.png"), "--csv", str(folder / "residuals.csv"),
            "--save-project", str(folder / "fitted.lagesh.json")]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    assert code == 0, err.getvalue()
    lines = out.getvalue().splitlines()
    assert len(lines) == 1  # one JSON object on stdout
    return json.loads(lines[0]), folder


def test_json_document_and_true_values_in_intervals(fitted):
    doc, _ = fitted
    for key in ("model", "free", "parameters", "correlation", "identifiable", "residual_rms",
                "records", "converged", "message"):
        assert key in doc, key
    assert doc["model"] == "1dof" and doc["free"] == ["k_psi", "c_psi", "sigma"]
    assert doc["converged"] is True
    for name, true in TRUE.items():
        p = doc["parameters"][name]
        assert set(p) >= {"value", "std_error", "ci95", "interval"}
        lo, hi = p["ci95"]
        assert lo < true < hi, (name, p)
        assert p["std_error"] > 0
        assert doc["identifiable"][name]["ok"] is True
    corr = np.array(doc["correlation"], dtype=float)
    assert corr.shape == (3, 3)
    np.testing.assert_allclose(np.diag(corr), 1.0, atol=1e-9)
    assert [r["name"] for r in doc["records"]] == [f"run_V{V:g}.csv" for V in SPEEDS]
    assert [r["at"] for r in doc["records"]] == [{"V": V} for V in SPEEDS]
    for r in doc["records"]:
        rms = doc["residual_rms"][r["name"]]
        assert 0.7 * NOISE < rms < 1.3 * NOISE  # the fit leaves the noise


def test_png_written(fitted):
    _, folder = fitted
    data = (folder / "fit.png").read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 20_000


def test_csv_residuals(fitted, records):
    _, folder = fitted
    with open(folder / "residuals.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["record", "signal", "t", "V", "measured", "fitted", "residual"]
    body = rows[1:]
    samples = sum(len(p.read_text().splitlines()) - 1 for p in records)
    assert len(body) == samples == 3 * 301  # every sample of every record (0.3 s at 1 ms)
    assert {r[0] for r in body} == {p.name for p in records}
    assert {r[1] for r in body} == {"psi"}
    x = np.array([[float(c) for c in r[2:]] for r in body])
    np.testing.assert_allclose(x[:, 2] - x[:, 3], x[:, 4], atol=1e-12)
    assert abs(np.std(x[:, 4]) / NOISE - 1) < 0.3


def test_save_project_round_trip(fitted):
    doc, folder = fitted
    project = load_project(folder / "fitted.lagesh.json")
    assert project.model == "1dof"
    values = project.parameters.scalar_dict()
    for name in TRUE:
        assert values[name] == pytest.approx(doc["parameters"][name]["value"], rel=1e-12)
    assert values["V"] == get_model("1dof").defaults().scalar_dict()["V"]  # --at is per record


def test_text_output(capsys, records):
    code, out, err = run(capsys, "fit", *record_args(records[:2]), *FREE, "--starts", "1")
    assert code == 0, err
    assert "converged" in out.splitlines()[0]
    for name in TRUE:
        assert name in out
    assert "identifiability:" in out and "residual rms:" in out
    assert "95 % interval" in out


def test_at_belongs_to_the_record_before_it(capsys, tmp_path):
    """Two --at after one record and one after the next: each record has its own point."""
    a = write_record(tmp_path / "a.csv", 30.0, 1)
    b = write_record(tmp_path / "b.csv", 60.0, 2)
    code, out, err = run(capsys, "fit", "--record", a, "--at", "V=30", "--at", "Fz=9000",
                         "--record", b, "--at", "V=60", "--free", "c_psi", "--starts", "0",
                         "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [r["at"] for r in doc["records"]] == [{"V": 30.0, "Fz": 9000.0}, {"V": 60.0}]


def one_line_error(capsys, *argv, says):
    code, out, err = run(capsys, *argv)
    assert code == 2, (out, err)
    assert out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert "error" in err
    for word in (says if isinstance(says, tuple) else (says,)):
        assert word in err, err
    return err


def test_unknown_free_name(capsys, records):
    one_line_error(capsys, "fit", *record_args(records[:1]), "--free", "k_psi,nonesuch",
                   says=("nonesuch", "k_psi"))


def test_at_before_any_record(capsys, records):
    one_line_error(capsys, "fit", "--at", "V=30", "--record", records[0], *FREE,
                   says=("--at", "--record"))


def test_bounds_lo_not_below_hi(capsys, records):
    one_line_error(capsys, "fit", *record_args(records[:1]), *FREE, "--bounds",
                   "c_psi=500:10", says=("c_psi", "LO"))


def test_bounds_of_a_fixed_parameter(capsys, records):
    one_line_error(capsys, "fit", *record_args(records[:1]), *FREE, "--bounds", "Iz=0.5:2",
                   says=("Iz", "not free"))


def test_missing_file(capsys, tmp_path):
    one_line_error(capsys, "fit", "--record", tmp_path / "absent.csv", "--at", "V=30", *FREE,
                   says="absent.csv")


def test_unsorted_times(capsys, records, tmp_path):
    rows = records[0].read_text().splitlines()
    rows[5], rows[6] = rows[6], rows[5]
    bad = tmp_path / "unsorted.csv"
    bad.write_text("\n".join(rows) + "\n")
    one_line_error(capsys, "fit", "--record", bad, "--at", "V=20", *FREE,
                   says=("unsorted.csv", "increasing"))


def test_no_data(capsys):
    one_line_error(capsys, "fit", *FREE, says="--record")


def test_free_also_an_operating_point(capsys, records):
    one_line_error(capsys, "fit", "--record", records[0], "--at", "V=20", "--free", "V,c_psi",
                   says=("V", "--at"))


def test_save_project_over_a_project_of_another_model(capsys, records, tmp_path):
    from lagesh.project import Project, save_project

    other = tmp_path / "other.lagesh.json"
    save_project(other, Project(get_model("2dof").defaults(), model="2dof"))
    before = other.read_text()
    one_line_error(capsys, "fit", *record_args(records[:1]), *FREE, "--save-project", other,
                   says=("2dof", "--save-project"))
    assert other.read_text() == before  # refused before any work, nothing written


# -- the fitted parameters' distribution (for robust: analysis.uncertainty.distributions) ----


def fit_document(se=(300.0, 2.0, 0.004), r=0.8):
    corr = [[1.0, r, 0.0], [r, 1.0, -0.3], [0.0, -0.3, 1.0]]
    return {"model": "1dof", "free": list(TRUE),
            "parameters": {n: {"value": v, "std_error": s, "ci95": [None, None],
                               "interval": "linearised"}
                           for (n, v), s in zip(TRUE.items(), se)},
            "correlation": corr}


def test_correlated_normal_reproduces_mean_and_covariance():
    from lagesh.analysis.uncertainty.distributions import correlated_normal_from_fit, sobol_points

    d = correlated_normal_from_fit(fit_document(), get_model("1dof"), "fit.json")
    x = d.values(sobol_points(3, 1 << 14, 7))
    assert x.shape == (1 << 14, 3)
    np.testing.assert_allclose(x.mean(axis=0), list(TRUE.values()), rtol=1e-4)
    np.testing.assert_allclose(x.std(axis=0), [300.0, 2.0, 0.004], rtol=0.02)
    np.testing.assert_allclose(np.corrcoef(x.T), fit_document()["correlation"], atol=0.02)


def test_correlated_normal_stays_inside_the_bounds():
    """sigma > 0: a normal reaching 0 is refused (the margin rule); within it, the samples
    stay positive even at the cube's far corner."""
    from lagesh.analysis.uncertainty.distributions import correlated_normal_from_fit
    from lagesh.errors import LageshInputError

    m = get_model("1dof")
    with pytest.raises(LageshInputError, match="sigma.*bound 0"):
        correlated_normal_from_fit(fit_document(se=(300.0, 2.0, 0.1)), m, "fit.json")
    d = correlated_normal_from_fit(fit_document(se=(300.0, 2.0, 0.07)), m, "fit.json")
    corner = d.values(np.array([[0.0, 0.0, 0.0], [1 - 2 ** -53] * 3]))
    assert np.all(corner[:, 2] > 0)


def test_correlated_normal_refuses_an_unidentified_parameter():
    from lagesh.analysis.uncertainty.distributions import correlated_normal_from_fit
    from lagesh.errors import LageshInputError

    doc = fit_document()
    doc["parameters"]["c_psi"]["std_error"] = None
    with pytest.raises(LageshInputError, match="c_psi has no standard error"):
        correlated_normal_from_fit(doc, get_model("1dof"), "fit.json")
    with pytest.raises(LageshInputError, match="2dof"):
        correlated_normal_from_fit(fit_document(), get_model("2dof"), "fit.json")
