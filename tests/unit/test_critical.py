"""Critical values against independent computations: dense eigenvalue sweeps and bisection."""

import math

import numpy as np
import pytest

from lagesh.analysis.stability import crossing_search, pencil
from lagesh.analysis.stability.criteria import crossing_criteria
from lagesh.analysis.stability.critical import critical_values, describe_unstable_intervals
from lagesh.analysis.stability.crossing_search import axis_roots
from lagesh.analysis.stability.routh import hurwitz_determinants, normalise
from lagesh.analysis.sweep import parse_range
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, characteristic_coefficients, get_model, state_matrices


def max_real(model, params, name, values):
    A, _ = state_matrices(model, params.replace(**{name: values}))
    return np.linalg.eigvals(A).real.max(axis=-1)


def eigen_crossings(model, params, name, lo, hi, n=20001):
    """Sign changes of max Re(eig) on a dense grid, refined by bisection."""
    t = np.linspace(lo, hi, n)
    g = max_real(model, params, name, t)
    i = np.nonzero(np.sign(g[1:]) != np.sign(g[:-1]))[0]
    a, b = t[i], t[i + 1]
    ga = g[i]
    for _ in range(80):
        m = 0.5 * (a + b)
        gm = max_real(model, params, name, m)
        left = np.sign(gm) == np.sign(ga)
        a, ga, b = np.where(left, m, a), np.where(left, gm, ga), np.where(left, b, m)
    return 0.5 * (a + b)


CASES = [
    ("1dof", {"e": 0.1325}, "V", 1.0, 200.0),
    ("2dof", {"e": 0.1325}, "V", 1.0, 200.0),
    ("1dof", {"Fz": 10000.0}, "e", -0.1, 0.4),
    ("2dof", {"Fz": 10000.0, "V": 62.0}, "e", -0.1, 0.4),
    ("1dof", {}, "Fz", 0.0, 50000.0),
    ("2dof", {}, "Fz", 0.0, 50000.0),
    ("1dof", {"Fz": 50000.0}, "e", -1.0, 0.4),
    ("1dof", {"Fz": 20000.0, "k_psi": 25000.0}, "V", 1.0, 200.0),
]


@pytest.mark.parametrize(("model", "fixed", "name", "lo", "hi"), CASES)
def test_crossings_match_dense_eigenvalue_sweep(model, fixed, name, lo, hi):
    params = GearParameters(**fixed)
    r = critical_values(get_model(model), params, name, lo, hi)
    expected = eigen_crossings(model, params, name, lo, hi)
    got = np.array([c.value for c in r.crossings])
    assert got.size == expected.size > 0
    # 1e-6 relative is the requirement; the exact criterion does far better.
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * (hi - lo))
    for c in r.crossings:
        g = max_real(model, params, name, np.array([c.value - 1e-6 * (hi - lo),
                                                    c.value + 1e-6 * (hi - lo)]))
        assert (g[0] < 0) == (c.direction == "destabilising")
        assert (g[1] < 0) == (c.direction == "stabilising")
        if c.kind == "hopf":
            A, _ = state_matrices(model, params.replace(**{name: c.value}))
            ev = np.linalg.eigvals(A)
            pair = ev[np.argmin(np.abs(ev.real))]
            assert c.frequency_hz == pytest.approx(abs(pair.imag) / (2 * np.pi), rel=1e-7)
        else:
            assert math.isnan(c.frequency_hz)


def test_published_point_pair_brackets_a_destabilising_crossing():
    # DESIGN.md §3: e = 0.1325 m is stable at 85 m/s and unstable at 120 m/s.
    r = critical_values(get_model("1dof"), GearParameters(k_psi=100000.0, e=0.1325), "V", 1, 200)
    inside = [c for c in r.crossings if 85 < c.value < 120]
    assert [c.direction for c in inside] == ["destabilising"]
    assert inside[0].kind == "hopf"
    assert 40 < inside[0].frequency_hz < 70
    (iv,) = r.unstable_intervals
    assert iv[0] < 120 < iv[1] and iv[0] > 85
    assert r.stable_at_lo and r.stable_at_hi


def test_intervals_reaching_the_range_ends_end_there():
    r = critical_values(get_model("1dof"), GearParameters(e=0.1325), "V", 100, 110)
    assert r.crossings == () and r.unstable_intervals == ((100.0, 110.0),)
    r = critical_values(get_model("1dof"), GearParameters(), "Fz", 0, 50000)
    (c,) = r.crossings
    assert r.unstable_intervals == ((c.value, 50000.0),)
    r = critical_values(get_model("1dof"), GearParameters(Fz=50000.0), "e", -1, 0.4)
    div = [c for c in r.crossings if c.kind == "divergence"]
    assert len(div) == 1 and div[0].value == pytest.approx(-0.2, abs=1e-12)  # (C_m − k/Fz)/C_f
    assert r.unstable_intervals[0] == (-1.0, div[0].value)


def test_criteria_are_the_hurwitz_determinants():
    rng = np.random.default_rng(7)
    params = GearParameters(e=rng.uniform(-0.1, 0.4, 500), V=rng.uniform(1, 200, 500),
                            Fz=rng.uniform(0, 50000, 500))
    for model in ("1dof", "2dof"):
        c = characteristic_coefficients(get_model(model), params)
        crit = crossing_criteria(get_model(model), params)
        H = hurwitz_determinants(c)
        n = c.shape[-1] - 1
        np.testing.assert_allclose(crit.hopf, H[..., n - 2], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(crit.divergence, normalise(c)[..., n], rtol=1e-12)


def test_close_pair_and_tangency_are_handled():
    t = np.linspace(0.0, 1.0, 101)
    roots, touch = axis_roots(lambda x: (x - 0.3141) ** 2 - 1e-8, t, 1e-14)
    np.testing.assert_allclose(roots, [0.3141 - 1e-4, 0.3141 + 1e-4], atol=1e-12)
    roots, touch = axis_roots(lambda x: (x - 0.3141) ** 2, t, 1e-14)
    assert roots.size == 0 and touch == pytest.approx([0.3141], abs=1e-6)


def test_grazing_the_bottom_of_the_shimmy_island():
    # Just above the island's lowest speed the e-sweep crosses twice, very close together.
    params = GearParameters(Fz=10000.0)
    t = np.linspace(60, 66, 6001)
    lows = [critical_values(get_model("1dof"), params.replace(V=v), "e", -0.1, 0.4).unstable_intervals
            for v in t[::500]]
    v_first = t[::500][[bool(iv) for iv in lows].index(True)]
    r = critical_values(get_model("1dof"), params.replace(V=v_first), "e", -0.1, 0.4)
    expected = eigen_crossings("1dof", params.replace(V=v_first), "e", -0.1, 0.4, n=200001)
    assert len(r.crossings) == len(expected) == 2
    np.testing.assert_allclose([c.value for c in r.crossings], expected, rtol=0, atol=1e-9)
    r = critical_values(get_model("1dof"), params.replace(V=55.0), "e", -0.1, 0.4)
    assert r.crossings == () and r.always_stable


def test_sentences():
    r = critical_values(get_model("1dof"), GearParameters(e=0.1325), "V", 1, 200)
    s = describe_unstable_intervals(r)
    assert s.startswith("Shimmies between V = 87.67 and 120.7 m/s (55.1–56.4 Hz)")
    assert s.endswith("stable elsewhere in 1–200 m/s.")
    assert describe_unstable_intervals(critical_values(get_model("1dof"), GearParameters(), "V", 1, 200)) \
        == "Stable for all V from 1 to 200 m/s."
    s = describe_unstable_intervals(critical_values(get_model("1dof"), GearParameters(), "Fz", 0, 50000))
    assert s.startswith("Shimmies from Fz = 10102 N upwards")
    s = describe_unstable_intervals(critical_values(get_model("1dof"), GearParameters(Fz=50000.0), "e", -1, 0.4))
    assert s.startswith("Diverges up to e = -0.2000 m and shimmies between e = -0.07860 and")


@pytest.mark.parametrize(("text", "match"), [
    ("V=0:200", "starts at 0; allowed: a finite number > 0"), ("V=200:1", "MIN < MAX"),
    ("Q=1:2", "not a parameter of the 1dof model"), ("V=1:200:5", "NAME=MIN:MAX"),
    ("V=a:b", "numbers"), ("V=1:inf", "finite"),
])
def test_bad_ranges(text, match):
    with pytest.raises(LageshInputError, match=match):
        parse_range(text, get_model("1dof"))


# --- the exact search: every crossing, however wide the range ----------------------


def test_a_narrow_shimmy_band_in_a_huge_range_is_found():
    result = critical_values(get_model("1dof"), GearParameters(), "e", -1e4, 1e4)
    assert result.method == "exact"
    hopf = [c.value for c in result.crossings if c.kind == "hopf"]
    assert len(hopf) == 2 and 0.10 < hopf[0] < 0.11 and 0.15 < hopf[1] < 0.16
    narrow = critical_values(get_model("1dof"), GearParameters(), "e", 0.0, 0.3)
    np.testing.assert_allclose(hopf, [c.value for c in narrow.crossings if c.kind == "hopf"],
                               rtol=1e-9)


@pytest.mark.parametrize(("model", "name", "lo", "hi"), [
    ("1dof", "V", 1.0, 200.0), ("1dof", "e", -0.1, 0.4), ("2dof", "V", 1.0, 200.0),
    ("2dof", "Fz", 0.0, 50000.0), ("2dof", "k_psi", 1e4, 3e5), ("1dof", "Iz", 0.2, 5.0),
])
def test_exact_and_sampled_searches_agree(monkeypatch, model, name, lo, hi):
    params = GearParameters(e=0.1325, Fz=10000.0)
    exact = critical_values(get_model(model), params, name, lo, hi)
    assert exact.method == "exact"
    monkeypatch.setattr(crossing_search, "fit_laurent", lambda *_a: None)
    sampled = critical_values(get_model(model), params, name, lo, hi)
    assert sampled.method == "sampled" and sampled.resolution > 0
    assert [c.kind for c in exact.crossings] == [c.kind for c in sampled.crossings]
    np.testing.assert_allclose([c.value for c in exact.crossings],
                               [c.value for c in sampled.crossings], rtol=1e-8, atol=1e-9)


def test_a_sampled_search_refuses_a_range_it_cannot_resolve(monkeypatch):
    monkeypatch.setattr(crossing_search, "fit_laurent", lambda *_a: None)
    with pytest.raises(LageshInputError, match="too wide to search.*split the range"):
        critical_values(get_model("1dof"), GearParameters(), "e", -1e4, 1e4)


def test_bialternate_product_has_the_pair_sums_as_eigenvalues():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    lam = np.linalg.eigvals(A)
    sums = np.array([lam[i] + lam[j] for i in range(5) for j in range(i + 1, 5)])
    got = np.linalg.eigvals(pencil.bialternate(A))
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(sums), atol=1e-10)


def test_laurent_fit_accepts_polynomial_and_refuses_other_dependence():
    A0, A1, Am = (np.random.default_rng(k).standard_normal((3, 3)) for k in range(3))
    fitted = pencil.fit_laurent(lambda p: A0 + p[:, None, None] * A1
                                + Am / p[:, None, None], 1.0, 200.0)
    assert fitted is not None and (fitted.low, fitted.high) == (-1, 1)
    np.testing.assert_allclose(fitted(np.array([3.0]))[0], A0 + 3 * A1 + Am / 3, rtol=1e-12)
    assert pencil.fit_laurent(lambda p: A0 * np.sin(p)[:, None, None], 0.1, 3.0) is None


@pytest.mark.parametrize(("model", "fixed", "name", "lo", "hi"), CASES + [
    ("1dof-friction", {"e": 0.1325, "Fz": 10000.0, "M_f": 5.0}, "V", 1.0, 200.0),
    ("dst7", {"phi": 0.2456, "Fz": 60000.0}, "V", 5.0, 98.6),
])
def test_within_a_wider_search_equals_the_range_s_own(model, fixed, name, lo, hi):
    """The stability changes of [lo, hi] taken from a search over a range around it (as the
    continuation does) are those of [lo, hi]'s own search: the same crossings to 1e-10 of the
    range, the same verdicts at the ends, stretches and their kinds."""
    from lagesh.analysis.stability.critical import within

    m = get_model(model)
    params = m.defaults(**fixed)
    span = hi - lo
    for a, b in ((lo, hi), (lo + 0.3 * span, hi - 0.1 * span), (lo + 0.05 * span, lo + 0.5 * span)):
        wide = critical_values(m, params, name, lo - 0.25 * span if lo - 0.25 * span > 0 or lo <= 0
                               else lo, hi + 0.25 * span)
        got = within(wide, params, a, b)
        own = critical_values(m, params, name, a, b)
        assert got is not None and own.method == "exact"
        assert [c.kind for c in got.crossings] == [c.kind for c in own.crossings]
        np.testing.assert_allclose([c.value for c in got.crossings],
                                   [c.value for c in own.crossings], rtol=0, atol=1e-10 * span)
        assert (got.stable_at_lo, got.stable_at_hi) == (own.stable_at_lo, own.stable_at_hi)
        assert len(got.unstable_intervals) == len(own.unstable_intervals)
        np.testing.assert_allclose(np.ravel(got.unstable_intervals),
                                   np.ravel(own.unstable_intervals), rtol=0, atol=1e-10 * span)
        assert got.interval_kinds == own.interval_kinds
        assert describe_unstable_intervals(got) == describe_unstable_intervals(own)
    # not inside the wider range, or a sampled search: the range's own search is needed
    assert within(wide, params, lo - span, hi) is None


def test_within_refuses_a_sampled_search():
    from dataclasses import replace

    from lagesh.analysis.stability.critical import within

    m = get_model("1dof")
    params = GearParameters(e=0.1325)
    wide = critical_values(m, params, "V", 1.0, 200.0)
    assert within(wide, params, 10.0, 100.0) is not None
    assert within(replace(wide, method="sampled"), params, 10.0, 100.0) is None
