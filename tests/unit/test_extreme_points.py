"""Extreme operating points and ranges: one verdict, defined by the eigenvalues.

Every case runs through ``lagesh.cli.main.main`` as a user would, and its answer
is checked against an independent computation (eigenvalues of the state matrix,
bisection, closed forms, or eigenvalues known by construction) — or it must be a
one-line refusal with exit status 2.
"""

import json
import math
import re
from itertools import pairwise

import numpy as np
import pytest

from lagesh.analysis.stability import critical, crossing_search
from lagesh.cli.main import main
from lagesh.models import GearParameters, state_matrices
from tests.support.constructed import E_REF, V_REF, constructed_model

P1 = GearParameters()  # the 1-DOF defaults: k_psi 1e5, Fz 9000, C_m −2, C_f 20, e 0.05


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0 and err == "", err
    return json.loads(out)


def eigen_max_real(model, params, name, values):
    A, _ = state_matrices(model, params.replace(**{name: np.asarray(values, dtype=float)}))
    return np.linalg.eigvals(A).real.max(axis=-1)


def eigen_crossings(model, params, name, grid):
    """Sign changes of max Re λ on ``grid``, bisected to the last bit."""
    g = eigen_max_real(model, params, name, grid)
    i = np.flatnonzero(np.sign(g[1:]) != np.sign(g[:-1]))
    a, b, ga = grid[i], grid[i + 1], g[i]
    for _ in range(100):
        m = 0.5 * (a + b)
        gm = eigen_max_real(model, params, name, m)
        left = np.sign(gm) == np.sign(ga)
        a, ga, b = np.where(left, m, a), np.where(left, gm, ga), np.where(left, b, m)
    return 0.5 * (a + b)


def assert_one_line_refusal(code, out, err, *fragments):
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in lines[0], lines[0]


# --- one operating point --------------------------------------------------------------


def test_a_huge_caster_length_is_stable_not_unstable(capsys):
    # Eigenvalues −0.001 and −193 ± 7.7e7j: a band relative to the largest |λ| called it
    # unstable; each root against its own rounding error is clearly in the left half-plane.
    assert np.all(np.linalg.eigvals(state_matrices("1dof", P1.replace(e=1e5))[0]).real < 0)
    code, out, err = run(capsys, "poles", "--set", "e=1e5")
    assert code == 0 and err == ""
    assert out.startswith("1dof: stable (largest real part -0.00100001 1/s)")
    assert "unstable" not in out.splitlines()[0]
    doc = run_json(capsys, "poles", "--set", "e=1e5")
    assert doc["verdict"] == "stable" and doc["stable"] is True and doc["max_real"] < 0
    # Routh–Hurwitz's array has an entry its tolerance calls zero here: it is not shown
    # as an equally valid verdict but as not used, with the reason.
    assert doc["routh_stable"] is None and "eigenvalues decide" in doc["routh_reason"]
    assert "Routh–Hurwitz not used here" in out


@pytest.mark.parametrize("V", [1e-4, 1e-6])
def test_a_crawling_speed_is_stable_and_the_methods_agree_or_say_who_decides(capsys, V):
    A = state_matrices("1dof", P1.replace(V=V))[0]
    assert np.all(np.linalg.eigvals(A).real < 0)
    doc = run_json(capsys, "poles", "--set", f"V={V}")
    assert doc["verdict"] == "stable" and doc["stable"] is True
    assert doc["max_real"] == pytest.approx(-4.4468e-4 * V / 1e-4, rel=1e-3)
    # the smallest root's error bound is far below its distance from the axis
    k = int(np.argmax([re for re, _ in doc["poles"]]))
    assert doc["pole_error_bounds"][k] < 1e-3 * abs(doc["max_real"])
    assert doc["routh_stable"] is True or (doc["routh_stable"] is None and doc["routh_reason"])
    assert doc["decided_by"] == "eigenvalues"


def test_a_point_on_the_axis_is_marginal_never_unstable(capsys):
    doc = run_json(capsys, "critical", "--set", "e=0.1325")
    v = doc["crossings"][0]["value"]  # the Hopf speed, refined to ~1e-13 of the range
    code, out, _ = run(capsys, "poles", "--set", "e=0.1325", "--set", f"V={v!r}")
    assert code == 0
    assert out.startswith("1dof: marginal (2 roots within rounding error of the imaginary axis")
    doc = run_json(capsys, "poles", "--set", "e=0.1325", "--set", f"V={v!r}")
    assert doc["verdict"] == "marginal" and doc["stable"] is False
    assert abs(doc["max_real"]) <= max(doc["pole_error_bounds"][:2])
    assert doc["routh_stable"] is None and "no test can decide" in doc["routh_reason"]
    # just either side the verdict is decided again, and it is the eigenvalues'
    for dv, verdict in ((-1e-3, "stable"), (1e-3, "unstable")):
        doc = run_json(capsys, "poles", "--set", "e=0.1325", "--set", f"V={v + dv!r}")
        assert doc["verdict"] == verdict
        assert (eigen_max_real("1dof", P1.replace(e=0.1325), "V", [v + dv])[0] < 0) \
            == (verdict == "stable")


def test_an_order_above_eight_is_decided_by_eigenvalues_only(capsys):
    A = np.diag(np.full(9, -1.0)) + np.diag(np.ones(8), 1)  # a 9-fold root: κ huge
    from lagesh.analysis.stability.spectra import eigen_bounds, eigen_verdicts
    from lagesh.analysis.stability.trust import point_trust_note

    w, err = eigen_bounds(A)
    unstable, _ = eigen_verdicts(w, err)
    assert unstable == 0  # the perturbation theory of a Jordan block: not "unstable"
    note = point_trust_note(np.poly(np.full(9, -1.0)), w, err)
    assert note is not None and "9 states" in note


# --- the critical search over wide ranges -----------------------------------------------


def test_a_speed_range_from_a_crawl_gives_the_same_answer(capsys):
    sentences = []
    for lo in ("1e-6", "1e-4", "1"):
        doc = run_json(capsys, "critical", "--sweep", f"V={lo}:200")
        assert doc["search"]["method"] == "exact"
        assert doc["unstable_intervals"] == [] and doc["crossings"] == []
        sentences.append(doc["summary"].split(" from ")[0])
    assert sentences == ["Stable for all V"] * 3
    # what the eigenvalues say along the way
    v = np.geomspace(1e-6, 200, 2001)
    assert np.all(eigen_max_real("1dof", P1, "V", v) < 0)
    assert all(run_json(capsys, "poles", "--set", f"V={x}")["verdict"] == "stable"
               for x in ("1e-6", "1e-3", "0.3", "50", "200"))


def test_the_published_shimmy_band_from_a_crawl(capsys):
    code, out, err = run(capsys, "critical", "--set", "e=0.1325", "--sweep", "V=1e-6:200")
    assert code == 0 and err == ""
    assert "Shimmies between V = 87.67 and 120.7 m/s" in out.splitlines()[0]
    doc = run_json(capsys, "critical", "--set", "e=0.1325", "--sweep", "V=1e-6:200")
    (iv,) = doc["unstable_intervals"]
    expected = eigen_crossings("1dof", P1.replace(e=0.1325), "V", np.linspace(1e-6, 200, 4001))
    np.testing.assert_allclose(iv, expected, rtol=1e-9)
    assert doc["stable_at_min"] is True and doc["stable_at_max"] is True


def test_modes_from_a_crawl_agree_with_the_eigenvalues(capsys):
    code, out, err = run(capsys, "modes", "--sweep", "V=1e-6:1:200")
    assert code == 0 and err == ""
    assert "Stable for all V from 1e-06 to 1 m/s." in out.splitlines()
    assert np.all(eigen_max_real("1dof", P1, "V", np.linspace(1e-6, 1, 200)) < 0)


@pytest.mark.parametrize("half", ["1e5", "1e6"])
def test_a_caster_range_of_kilometres_finds_all_three_crossings(capsys, half):
    doc = run_json(capsys, "critical", "--sweep", f"e=-{half}:{half}")
    kinds = [c["kind"] for c in doc["crossings"]]
    values = [c["value"] for c in doc["crossings"]]
    assert kinds == ["divergence", "hopf", "hopf"]
    # the divergence: c_n = 0 at e = (C_m − k_psi/Fz)/C_f
    assert values[0] == pytest.approx((-2.0 - 100000.0 / 9000.0) / 20.0, rel=1e-9)
    expected = eigen_crossings("1dof", P1, "e", np.linspace(0.0, 0.3, 3001))
    np.testing.assert_allclose(values[1:], expected, rtol=1e-9)
    assert doc["unstable_intervals"] == [[-float(half), values[0]], values[1:]]
    # poles at points between and beyond the crossings say the same
    for e in (-float(half), -1000.0, -1.0, -0.6, 0.05, 0.13, 0.2, 10.0, 1000.0, 1e4,
              float(half)):
        inside = any(a <= e <= b for a, b in doc["unstable_intervals"])
        p = run_json(capsys, "poles", "--set", f"e={e}")
        assert p["verdict"] == ("unstable" if inside else "stable"), e
        assert bool(eigen_max_real("1dof", P1, "e", [e])[0] > 0) is inside


def test_a_range_beyond_double_precision_is_refused_naming_the_trusted_range(capsys):
    code, out, err = run(capsys, "critical", "--sweep", "V=1:1e300")
    assert_one_line_refusal(code, out, err, "V = 1…1e+300 m/s", "beyond what double precision",
                            "can be trusted over V = 1…")
    hi = float(re.search(r"trusted over V = 1…(\S+) m/s", err).group(1))
    assert 1e6 < hi < 1e300
    # beyond it the eigenvalues themselves are lost: poles says marginal, not a verdict
    doc = run_json(capsys, "poles", "--set", "V=1e100")
    assert doc["verdict"] == "marginal"
    # and the range it names is searched (every decade on its own scale) and agrees
    doc = run_json(capsys, "critical", "--sweep", f"V=1:{hi!r}")
    assert doc["unstable_intervals"] == [] and doc["search"]["pieces"] > 5
    v = np.geomspace(1, hi, 3000)
    assert np.all(eigen_max_real("1dof", P1, "V", v) < 0)


def test_a_range_down_to_a_standstill_is_refused_below_what_can_be_analysed(capsys):
    code, out, err = run(capsys, "critical", "--sweep", "V=1e-200:1")
    assert_one_line_refusal(code, out, err, "V = 1e-200…1 m/s", "can be trusted over V = ")


# --- gear-sized models: crossings known by construction -----------------------------------


@pytest.fixture(scope="module")
def model20(tmp_path_factory):
    cm = constructed_model(20)
    return cm, cm.write(tmp_path_factory.mktemp("constructed"))


def known_crossings(cm, e, lo, hi):
    """Each mode's σ_k(V, e) = 0, and the stretches where some σ_k > 0."""
    v = V_REF * (cm.zeta - cm.beta * e / E_REF) / cm.alpha
    v = np.sort(v[(v > lo) & (v < hi)])
    edges = np.concatenate([[lo], v, [hi]])
    mids = 0.5 * (edges[:-1] + edges[1:])
    unstable = ~cm.stable(mids, e)
    intervals = []
    for (a, b), u in zip(pairwise(edges), unstable):
        if u and intervals and intervals[-1][1] == a:
            intervals[-1][1] = b
        elif u:
            intervals.append([a, b])
    return v, intervals


def check_against_construction(doc, cm, e):
    expected, intervals = known_crossings(cm, e, 0.0, 200.0)
    assert expected.size >= 2  # the test means something: several modes cross
    got = sorted(c["value"] for c in doc["crossings"] + doc["other_crossings"])
    np.testing.assert_allclose(got, expected, rtol=1e-6)
    assert all(c["kind"] == "hopf" for c in doc["crossings"] + doc["other_crossings"])
    assert len(doc["unstable_intervals"]) == len(intervals)
    np.testing.assert_allclose(np.ravel(doc["unstable_intervals"]), np.ravel(intervals),
                               rtol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("e", [0.1, -0.25])
def test_a_20_state_gear_crossings_are_the_constructed_ones(capsys, model20, e):
    cm, path = model20
    doc = run_json(capsys, "critical", "--model", str(path), "--set", f"e={e}",
                   "--sweep", "V=0:200")
    assert doc["search"]["method"] == "exact"
    check_against_construction(doc, cm, e)
    code, out, _ = run(capsys, "critical", "--model", str(path), "--set", f"e={e}",
                       "--sweep", "V=0:200")
    assert code == 0
    _, intervals = known_crossings(cm, e, 0.0, 200.0)
    first = out.splitlines()[0]
    for a, b in intervals:  # the printed verdict names the same stretches
        ends = [x for x in (a, b) if 0.0 < x < 200.0]
        assert all(critical._fmt(x) in first for x in ends), first


@pytest.mark.slow
def test_a_20_state_gear_point_is_judged_by_its_eigenvalues(capsys, model20):
    cm, path = model20
    for V, e in ((50.0, 0.1), (160.0, 0.1), (0.0, -0.25)):
        doc = run_json(capsys, "poles", "--model", str(path), "--set", f"V={V}",
                       "--set", f"e={e}")
        assert doc["stable"] is bool(cm.stable(V, e))
        np.testing.assert_allclose(np.sort([re for re, _ in doc["poles"]]),
                                   np.sort(np.repeat(cm.real_parts(V, e), 2)), atol=1e-8)
        assert doc["routh_stable"] is None and "20 states" in doc["routh_reason"]


@pytest.mark.slow
def test_a_search_too_large_to_solve_exactly_is_sampled_and_says_so(capsys, model20,
                                                                      monkeypatch):
    cm, path = model20
    monkeypatch.setattr(crossing_search, "EXACT_BUDGET", 1e3)  # as for 40 states: too costly
    doc = run_json(capsys, "critical", "--model", str(path), "--set", "e=0.1",
                   "--sweep", "V=0:200")
    assert doc["search"]["method"] == "sampled"
    assert doc["search"]["resolution"] == pytest.approx(0.05, rel=1e-6)  # 1e-3 of 50 m/s
    assert "bialternate product of 20 states" in doc["search"]["why_sampled"]
    check_against_construction(doc, cm, 0.1)
    code, out, _ = run(capsys, "critical", "--model", str(path), "--set", "e=0.1",
                       "--sweep", "V=0:200")
    assert code == 0 and "sampled search" in out and "0.05 m/s" in out


def test_critical_frequencies_are_those_of_the_eigenvalues(capsys):
    doc = run_json(capsys, "critical", "--sweep", "e=-1e6:1e6")
    for c in doc["crossings"]:
        A = state_matrices("1dof", P1.replace(e=c["value"]))[0]
        ev = np.linalg.eigvals(A)
        pair = ev[np.argmin(np.abs(ev.real))]
        if c["kind"] == "hopf":
            assert c["frequency_hz"] == pytest.approx(abs(pair.imag) / (2 * math.pi), rel=1e-7)
        else:
            assert c["frequency_hz"] is None and abs(pair.imag) == 0


SYMMETRIC = """[model]
name = "knob"
title = "a root p: divergence exactly at p = 0"
states = ["x", "y"]

[parameters]
p = { default = 0.05, unit = "m", description = "knob" }

[equations]
x = "p*x + y"
y = "-y"
"""


def test_a_crossing_exactly_on_a_piece_boundary_and_at_an_end(capsys, tmp_path):
    path = tmp_path / "knob.toml"
    path.write_text(SYMMETRIC)
    doc = run_json(capsys, "critical", "--model", str(path), "--sweep", "p=-1e6:1e6")
    (c,) = doc["crossings"]
    assert c["kind"] == "divergence" and abs(c["value"]) < 1e-12
    assert doc["unstable_intervals"] == [[c["value"], 1e6]]
    # the crossing at the range's end: marginal there, a root p > 0 beyond it
    doc = run_json(capsys, "critical", "--model", str(path), "--sweep", "p=0:1")
    assert doc["stable_at_min"] is False and doc["unstable_intervals"] == [[0.0, 1.0]]
    assert doc["summary"].startswith("Diverges for all p")
    assert run_json(capsys, "poles", "--model", str(path), "--set", "p=0")["verdict"] \
        == "marginal"


@pytest.mark.parametrize("n", [20, 40])
def test_each_eigenvalue_s_error_bound_is_tight_on_gear_sized_matrices(n):
    # κ(T) = 1000: modes 1–60 Hz seen through a badly scaled similarity. Every point's
    # verdict is the true one off a 1e-6 band, and no bound reaches 1e-7 of its root.
    from lagesh.analysis.stability.verdict import eigen_bounds, eigen_verdicts

    cm = constructed_model(n, kappa=1000.0)
    rng = np.random.default_rng(n)
    V, e = rng.uniform(0, 200, 400), rng.uniform(-0.3, 0.3, 400)
    w, err = eigen_bounds(cm.A0 + V[:, None, None] * cm.A1 + e[:, None, None] * cm.A2)
    unstable, marginal = eigen_verdicts(w, err)
    truth = cm.stable(V, e)
    off = ~cm.near_boundary(V, e, 1e-6)
    assert np.array_equal(((unstable == 0) & (marginal == 0))[off], truth[off])
    assert truth[off].any() and (~truth[off]).any()
    assert np.all(err < 1e-7 * np.abs(w))
    # and the bound is a bound: the known eigenvalues are within it
    known = np.sort_complex(cm.eigenvalues(V, e))
    order = np.argsort(w, axis=1)  # sort_complex order, to pair them up
    np.testing.assert_array_less(np.abs(np.take_along_axis(w, order, 1) - known),
                                 np.take_along_axis(err, order, 1))


@pytest.mark.slow
def test_a_20_state_gear_over_kilometres_of_caster_finds_every_mode_crossing(capsys, model20):
    cm, path = model20
    V = 50.0
    doc = run_json(capsys, "critical", "--model", str(path), "--set", f"V={V}",
                   "--sweep", "e=-9e5:9e5")
    assert doc["search"]["method"] == "exact" and doc["search"]["pieces"] > 10
    expected = np.sort(E_REF * (cm.zeta - cm.alpha * V / V_REF) / cm.beta)
    got = sorted(c["value"] for c in doc["crossings"] + doc["other_crossings"])
    np.testing.assert_allclose(got, expected, rtol=1e-6)  # a pair 1 mm apart among them
    mids = 0.5 * (np.concatenate([[-9e5], expected]) + np.concatenate([expected, [9e5]]))
    for m in mids:
        inside = any(a <= m <= b for a, b in doc["unstable_intervals"])
        assert inside is not bool(cm.stable(V, m))
