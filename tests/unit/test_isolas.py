"""Cycles not born at a Hopf point: found by simulation, corrected, followed both ways, merged.

The constructed isola (model_files/isola_normal_form.toml) has its folds at mu = ±1 with
ψ amplitude s/√2 = 0.1/√2 and period 2π/w = 0.2 s in closed form; the origin is stable at
every mu, so without the search nothing would be reported. 1dof-friction with M_f = 20 Nm
is the issue's case: a band of speeds where the stable gear shimmies after a bump.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.dynamics.bistable import iter_bistable_region
from lagesh.analysis.dynamics.continuation import _bistable, continuation
from lagesh.analysis.dynamics.limit_cycle import limit_cycle
from lagesh.analysis.dynamics.seeds import SeedSearch
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import run
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.cli.main import main
from lagesh.errors import LageshInputError
from lagesh.models import get_model, load_model_file

ISOLA = Path(__file__).parent / "model_files" / "isola_normal_form.toml"
POINT = {"e": 0.1325, "Fz": 10000.0}


@pytest.fixture(scope="module")
def constructed():
    m = load_model_file(ISOLA)
    return continuation(m, m.defaults(), "mu", -2.0, 2.0)


@pytest.fixture(scope="module")
def friction20():
    m = get_model("1dof-friction")
    return continuation(m, m.defaults().replace(**POINT, M_f=20.0), "V", 1.0, 200.0)


def seeded(result):
    return [b for b in result.branches if b.hopf is None]


# --- the constructed isola: every number in closed form --------------------------------


def test_constructed_isola_is_found_with_its_folds_at_the_closed_form_values(constructed):
    r = constructed
    assert r.hopf == () and r.critical.unstable_intervals == ()
    (b,) = seeded(r)
    assert b.closed and b.end == "closed on itself (an isola)" and b.origin is not None
    folds = sorted((sp for sp in b.special if sp.kind == "fold"), key=lambda sp: sp.value)
    assert [sp.value for sp in folds] == pytest.approx([-1.0, 1.0], abs=1e-8)
    assert all(sp.located for sp in folds)
    for sp in folds:
        assert sp.amplitude == pytest.approx(0.1 / math.sqrt(2), rel=1e-5)
        assert sp.period == pytest.approx(0.2, rel=1e-9)
    assert np.allclose(r.bistable, [(-1.0, 1.0)], atol=1e-8)


def test_constructed_isola_cycles_have_the_closed_form_radius_and_stability(constructed):
    (b,) = seeded(constructed)
    assert {c.stable for c in b.points} == {True, False}
    for c in b.points:
        bb = 2.0 - c.value ** 2
        root = math.sqrt(max(bb * bb - 1.0, 0.0))
        rho = (bb + root) / 2 if c.stable else (bb - root) / 2
        if root > 1e-2:  # (away from the folds, where the two roots meet)
            assert c.amplitude == pytest.approx(0.1 * math.sqrt(rho), rel=1e-5)
        assert c.period == pytest.approx(0.2, rel=1e-9)
        assert -1.0 - 1e-9 <= c.value <= 1.0 + 1e-9


def test_constructed_isola_coverage_states_what_was_searched(constructed):
    cov = constructed.coverage
    assert cov is not None and cov.new_families == 1 and cov.failed == 0
    assert cov.merged >= 1  # the seeds at the other values lie on the isola already followed
    assert len(cov.values) == 8 and cov.runs == 24
    doc = constructed.as_dict()
    json.dumps(doc)
    assert doc["search"]["other_attractor_found"] is True
    assert doc["search"]["psi0_max"] == SeedSearch().psi0_max
    (isola,) = [b for b in doc["branches"] if b["from_hopf"] is None]
    assert isola["isola"] is True and isola["seed"]["value"] in doc["search"]["values"]


def test_without_the_search_the_isola_is_missed_and_the_result_says_so():
    m = load_model_file(ISOLA)
    r = continuation(m, m.defaults(), "mu", -2.0, 2.0, search=None)
    assert r.branches == () and r.bistable == () and r.coverage is None
    assert r.as_dict()["search"] is None


def test_search_settings_are_checked():
    for bad in ({"values": 0}, {"psi0_max": 1.0}, {"amplitudes": 0}, {"t_max": 0.1}):
        with pytest.raises(LageshInputError):
            SeedSearch(**bad)
    assert list(SeedSearch(psi0_max=0.4, amplitudes=3).psi0s) == [0.1, 0.2, 0.4]


def test_with_the_search_the_bistable_map_traces_where_the_isola_is_born():
    # The folds lie on mu² = c - 1 (a = 1/4): the isola is born at c = 1, mu = 0.
    m = load_model_file(ISOLA)
    p = m.defaults()
    x, y = GridAxis("c", 0.5, 3.0, 26), GridAxis("mu", -2.0, 2.0, 41)
    sm = stability_map(m, p, x, y, "routh")
    region = run(iter_bistable_region(m, p, sm, lines=3, workers=1,
                                      search=SeedSearch(values=4, amplitudes=2)))
    (curve,) = region.curves  # one curve through the birth point, both folds on it
    np.testing.assert_allclose(curve.y ** 2, curve.x - 1.0, atol=1e-9)
    np.testing.assert_allclose(curve.amplitude, 0.1 / math.sqrt(2), rtol=1e-8)
    assert curve.x.min() < 1.01 and curve.y.min() < -1.4 and curve.y.max() > 1.4
    C, MU = np.meshgrid(x.values, y.values)
    assert (region.mask == (MU ** 2 < C - 1)).mean() > 0.97  # cells on the curve may differ
    assert not region.undetermined.any()
    # Without the search the lines see no fold: the map finds nothing.
    assert run(iter_bistable_region(m, p, sm, lines=3, workers=1)).curves == ()


# --- the case: 1dof-friction, M_f = 20 Nm ------------------------------------------


def test_friction_isola_makes_a_band_of_speeds_bistable(friction20):
    r = friction20
    assert r.critical.unstable_intervals == ()  # stable at every speed, and yet:
    (b,) = seeded(r)
    assert b.closed
    folds = sorted(sp.value for sp in b.special if sp.kind == "fold")
    assert len(folds) == 2
    # Where the folds are (the README's numbers; long simulations bracket them, below).
    assert folds == pytest.approx([70.0237, 148.016], abs=2e-3)
    assert np.allclose(r.bistable, [tuple(folds)], atol=1e-9)
    for sp in b.special:  # a fold of cycles: a second multiplier at 1
        assert np.sort(np.abs(sp.multipliers - 1.0))[1] < 1e-4


@pytest.mark.parametrize("V, shimmies", [(80.0, True), (140.0, True), (60.0, False),
                                         (160.0, False)])
def test_friction_isola_band_against_simulation(friction20, V, shimmies):
    m = get_model("1dof-friction")
    p = m.defaults().replace(**POINT, M_f=20.0, V=V)
    big = limit_cycle(m, p, SettleRule(psi0=0.2, tolerance=1e-4))
    assert (big.status == "limit cycle") is shimmies
    if shimmies:
        (c,) = [c for c in friction20.cycles_at(V) if c.stable]
        assert big.amplitude == pytest.approx(c.amplitude, rel=2e-3)
        assert 1.0 / big.frequency_hz == pytest.approx(c.period, rel=2e-3)
        assert limit_cycle(m, p, SettleRule(psi0=0.002)).status == "decayed"  # a nudge dies
    else:
        assert big.status == "decayed"


# --- cases without one still report none -------------------------------------------------


def test_plain_one_dof_reports_no_other_attractor():
    m = get_model("1dof")
    r = continuation(m, m.defaults(), "V", 1.0, 200.0)
    assert r.coverage is not None and r.coverage.new_families == 0 and r.coverage.failed == 0
    assert seeded(r) == [] and r.bistable == ()
    assert "no other attractor found" in r.coverage.text("V", "m/s")


def test_two_dof_friction_search_adds_nothing_to_the_hopf_branches():
    m = get_model("2dof-friction")
    r = continuation(m, m.defaults().replace(**POINT, M_f=5.0), "V", 1.0, 300.0)
    assert r.coverage is not None and r.coverage.new_families == 0
    assert seeded(r) == []
    assert r.bistable == _bistable(r.critical, [b for b in r.branches if b.hopf is not None])


# --- the command ---------------------------------------------------------------------------


def test_cli_reports_the_isola_and_the_coverage(capsys):
    code = main(["continuation", "--model", str(ISOLA), "--sweep", "mu=-2:2"])
    out = capsys.readouterr().out
    assert code == 0
    assert "isola (no Hopf point)" in out and "closed on itself (an isola)" in out
    assert "search by simulation: searched psi0 up to 0.4 rad" in out
    assert "bistable (stable, but a large disturbance shimmies): mu -1–1" in out
    code = main(["continuation", "--model", str(ISOLA), "--sweep", "mu=-2:2", "--no-search"])
    out = capsys.readouterr().out
    assert code == 0 and "not done (--no-search)" in out and "bistable: nowhere" in out


def test_isola_is_drawn_closed_and_written_to_csv(constructed, tmp_path):
    from lagesh.export import write_continuation_csv
    from lagesh.plotting.continuation import draw_continuation
    from lagesh.plotting.figures import new_figure, save_figure

    fig = new_figure(6, 4)
    ax = fig.add_subplot()
    draw_continuation(ax, constructed)
    xs = np.concatenate([ln.get_xdata() for ln in ax.lines if len(ln.get_xdata()) > 2])
    # (the cycles drawn reach the folds, marked at ±1, to within a continuation step)
    assert -1.0 - 1e-9 <= xs.min() < -0.99 and 0.99 < xs.max() <= 1.0 + 1e-9
    save_figure(fig, tmp_path / "isola.png")
    assert (tmp_path / "isola.png").stat().st_size > 5_000
    write_continuation_csv(tmp_path / "isola.csv", constructed)
    rows = (tmp_path / "isola.csv").read_text().splitlines()
    # (no Hopf point, no period doubling, period 1)
    assert rows[1].startswith(",,1,cycle,") and sum(",fold," in r for r in rows) == 2


def test_the_cli_search_defaults_are_the_core_defaults():
    from lagesh.analysis.dynamics.continuation import DEFAULT_SEARCH
    from lagesh.cli import dynamics as cli

    d = DEFAULT_SEARCH
    assert (cli.SEARCH_VALUES, cli.SEARCH_PSI0, cli.SEARCH_AMPLITUDES, cli.SEARCH_T_MAX) == \
        (d.values, d.psi0_max, d.amplitudes, d.t_max)


def test_bistable_search_is_refused_without_bistable(capsys):
    code = main(["map", "--model", str(ISOLA), "--x", "c=0.5:3:5", "--y", "mu=-2:2:5",
                 "--bistable-search"])
    err = capsys.readouterr().err
    assert code == 2 and "--bistable-search" in err and len(err.strip().splitlines()) == 1


def test_an_isola_seeded_next_to_its_fold_closes_after_one_round():
    """1dof-friction at Fz = 11 kN, M_f = 20 Nm: the search's seed (V = 63.19 m/s) lies near the
    lower fold, where the amplitude changes fastest along the branch — the straight line over
    the step that comes back round misses the seed's amplitude by more than 1 %, and the branch
    used to go round twice (four folds). Checked by Newton at the seed's speed, it closes after
    one round: each fold once."""
    m = get_model("1dof-friction")
    p = m.defaults(e=0.1325, Fz=11000.0, M_f=20.0)
    got = continuation(m, p, "V", 1.0, 200.0)
    (isola,) = [b for b in got.relevant_branches if b.closed]
    folds = sorted(sp.value for sp in isola.special if sp.kind == "fold")
    assert len(folds) == 2
    np.testing.assert_allclose(folds, [56.8637, 184.779], atol=1e-3)
    np.testing.assert_allclose(got.bistable, [folds], atol=1e-9)
    # one round: the speeds the branch passes are covered once each side (stable above the
    # folds' line, unstable below), so no speed is crossed more than twice
    values = np.array([c.value for c in isola.points])
    crossings = np.count_nonzero(np.diff(np.sign(values - 120.0)) != 0)
    assert crossings == 2
