"""Uncertain parameters (lagesh.analysis.uncertainty): distributions, the robust sweep's
probability, confidence interval, worst case and Sobol' indices, and the probability map.

Reference answers come from independent paths: the deterministic critical speeds
(:func:`critical_values`) at the corners and inside of the parameter box, a brute-force
Monte Carlo with numpy's generator and one eigenvalue call per sample, and the
deterministic stability maps.
"""

import math

import numpy as np
import pytest

from lagesh.analysis.progress import run
from lagesh.analysis.stability.critical import critical_values
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.analysis.uncertainty.distributions import (
    NORMAL_MARGIN,
    check_samples,
    parse_distribution,
    parse_vary,
    sobol_points,
)
from lagesh.analysis.uncertainty.probability_map import iter_probability_map, probability_map
from lagesh.analysis.uncertainty.robust import iter_robust_sweep, robust_sweep, sample_matrices
from lagesh.analysis.uncertainty.verdicts import wilson_interval
from lagesh.analysis.uncertainty.worst_case import max_real_parts, taylor_shift
from lagesh.errors import LageshInputError
from lagesh.models import get_model, state_matrices

M1 = get_model("1dof")
P1 = M1.defaults(e=0.1325, Fz=10000.0)
SWEEP = GridAxis("V", 1.0, 200.0, 200)
K_RANGE, C_RANGE = (80000.0, 120000.0), (18.0, 22.0)  # pm:20 % and pm:10 % of 1e5 and 20


def varied(*texts, model=M1, params=P1):
    return [parse_vary(t, model, params) for t in texts]


@pytest.fixture(scope="module")
def done_when():
    """The issue's done-when case: k_psi ± 20 %, C_f_alpha ± 10 %, V 1…200 m/s."""
    return robust_sweep(M1, P1, SWEEP, varied("k_psi=pm:20%", "C_f_alpha=pm:10%"), 1024, 0)


def box_critical_intervals(k_range, c_range, n=7):
    """Unstable V-intervals of the deterministic model on an n × n grid of the box."""
    out = []
    for k in np.linspace(*k_range, n):
        for c in np.linspace(*c_range, n):
            cv = critical_values(get_model("1dof"), P1.replace(k_psi=k, C_f_alpha=c), "V", 1.0, 200.0)
            out.append(cv.unstable_intervals)
    return out


# --- distributions --------------------------------------------------------------------


def test_pm_is_uniform_about_the_current_value():
    d = parse_distribution("K", "pm:10%", M1, P1)  # K = -270: a negative value
    assert d.kind == "uniform"
    assert (d.low, d.high) == pytest.approx((-297.0, -243.0))
    u = np.array([0.0, 0.25, 0.5, 0.999])
    np.testing.assert_allclose(d.values(u), -297.0 + 54.0 * u)


def test_uniform_and_zero_width():
    d = parse_distribution("e", "uniform:0.1:0.2", M1, P1)
    np.testing.assert_allclose(d.values(np.array([0.0, 0.5])), [0.1, 0.15])
    for text in ("pm:0%", "uniform:0.1325:0.1325", "normal:0.1325:0"):
        z = parse_distribution("e", text, M1, P1)
        assert z.width == 0
        np.testing.assert_array_equal(z.values(np.linspace(0, 0.99, 7)), 0.1325)


def test_normal_by_inverse_cdf_and_truncated_at_the_bound():
    u = sobol_points(1, 1 << 14, 3)[:, 0]
    d = parse_distribution("K", "normal:-270:30", M1, P1)  # K unbounded: a plain normal
    x = d.values(u)
    assert np.mean(x) == pytest.approx(-270, abs=0.5)
    assert np.std(x) == pytest.approx(30, rel=0.01)
    # sigma > 0: mean 4.5 SD from the bound is accepted and never reaches it, even at u = 0.
    s = parse_distribution("sigma", "normal:0.3:0.0666", M1, P1)
    assert math.isfinite(s.low) and s.low == 0.0
    xs = s.values(np.concatenate([[0.0, 1e-300], u]))
    assert np.all(xs > 0) and np.all(np.isfinite(xs))
    assert np.median(xs) == pytest.approx(0.3, abs=0.002)


@pytest.mark.parametrize("name, text, match", [
    ("k_psi", "pm:-5%", "must be ≥ 0"),
    ("k_psi", "pm:5", "percent sign"),
    ("k_psi", "uniform:3:2", "LO must be ≤ HI"),
    ("k_psi", "uniform:1", "uniform:LO:HI"),
    ("k_psi", "normal:1:-1", "SD must be ≥ 0"),
    ("k_psi", "beta:1:2", "unknown distribution"),
    ("k_psi", "uniform:x:2", "not a number"),
    ("k_psi", "uniform:1:inf", "finite"),
    ("Iz", "pm:100%", "Iz = 0; allowed: a finite number > 0"),
    ("sigma", "uniform:0:1", "sigma = 0; allowed"),
    ("sigma", f"normal:0.3:{0.3 / (NORMAL_MARGIN - 0.1)}", "reaches sigma = 0 with probability"),
    ("V", "normal:-5:1", "mean -5 is not allowed"),
    ("c_psi", "pm:10%", None),  # fine
    ("k_delta", "pm:10%", "not a parameter of the 1dof model"),
])
def test_bad_distributions_are_refused(name, text, match):
    if match is None:
        parse_distribution(name, text, M1, P1)
        return
    with pytest.raises(LageshInputError, match=match):
        parse_distribution(name, text, M1, P1)


def test_pm_of_a_zero_value_is_refused():
    with pytest.raises(LageshInputError, match="no range"):
        parse_distribution("e", "pm:10%", M1, P1.replace(e=0.0))


@pytest.mark.parametrize("n", [0, 1, 3, 1000, (1 << 22) + 1])
def test_samples_must_be_a_power_of_two(n):
    with pytest.raises(LageshInputError, match="samples"):
        check_samples(n)
    assert check_samples(2) == 2 and check_samples(1024) == 1024


def test_varying_a_swept_parameter_or_twice_is_refused():
    with pytest.raises(LageshInputError, match="swept parameter"):
        robust_sweep(M1, P1, SWEEP, varied("V=pm:10%"), 64)
    with pytest.raises(LageshInputError, match="varied twice"):
        robust_sweep(M1, P1, SWEEP, varied("k_psi=pm:10%", "k_psi=pm:5%"), 64)
    with pytest.raises(LageshInputError, match="at least one"):
        robust_sweep(M1, P1, SWEEP, [], 64)


# --- the building blocks ------------------------------------------------------------


def test_wilson_interval_closed_form():
    # No successes in n: [0, z²/(n + z²)]; all: the mirror image.
    z2 = 1.959963984540054 ** 2
    np.testing.assert_allclose(wilson_interval(0, 2048), [0.0, z2 / (2048 + z2)], atol=1e-15)
    np.testing.assert_allclose(wilson_interval(2048, 2048), [2048 / (2048 + z2), 1.0],
                               atol=1e-15)
    lo, hi = wilson_interval(500, 1000)
    assert (lo + hi) / 2 == pytest.approx(0.5) and hi - lo == pytest.approx(0.0619, abs=2e-4)


def test_taylor_shift_moves_every_root():
    rng = np.random.default_rng(5)
    for degree in (3, 5, 7):
        roots = rng.normal(size=degree) + 1j * rng.normal(size=degree)
        roots = np.concatenate([roots[: degree // 2], np.conj(roots[: degree // 2]),
                                roots.real[degree // 2 * 2:]])
        coeffs = np.real(np.poly(roots))
        alpha = 0.37
        shifted = taylor_shift(list(coeffs), np.float64(alpha))
        np.testing.assert_allclose(np.sort_complex(np.roots(shifted)),
                                   np.sort_complex(roots - alpha), atol=1e-9)


# --- the done-when case: 0 where robustly stable, in between near the critical speeds ---


def test_done_when_probability_zero_where_robustly_stable(done_when):
    r = done_when
    intervals = box_critical_intervals(K_RANGE, C_RANGE)
    onset = min(iv[0][0] for iv in intervals if iv)  # the lowest onset over the box
    assert 40 < onset < 50
    robust = r.values < onset - 1.0
    assert robust.sum() > 30
    assert np.all(r.unstable[robust] == 0)
    assert np.all(r.probability[r.values > onset + 5] > 0)
    assert np.all(r.nominal_stable[robust])


def test_done_when_in_between_near_the_critical_speeds(done_when):
    r = done_when
    for c in r.critical.crossings:
        i = int(np.argmin(abs(r.values - c.value)))
        assert 0.1 < r.probability[i] < 0.9, (c.value, r.probability[i])
    assert [round(c.value, 2) for c in r.critical.crossings] == [63.12, 170.05]


def test_done_when_never_certain_because_one_corner_never_shimmies(done_when):
    # k_psi + 20 %, C_f_alpha − 10 % is stable at every V: P = 1 is correctly reached nowhere.
    corner = critical_values(get_model("1dof"), P1.replace(k_psi=120000.0, C_f_alpha=18.0), "V", 1, 200)
    assert corner.always_stable
    assert 0.98 < done_when.probability.max() < 1.0


def test_probability_one_deep_inside_a_robustly_unstable_interval():
    k_range, c_range = (95000.0, 105000.0), (19.6, 20.4)  # pm:5 %, pm:2 %
    r = robust_sweep(M1, P1, SWEEP, varied("k_psi=pm:5%", "C_f_alpha=pm:2%"), 512, 1)
    intervals = box_critical_intervals(k_range, c_range, 5)
    inside = (max(iv[0][0] for iv in intervals), min(iv[0][1] for iv in intervals))
    assert inside[1] - inside[0] > 50
    deep = (r.values > inside[0] + 1) & (r.values < inside[1] - 1)
    assert np.all(r.unstable[deep] == r.n_probability)
    np.testing.assert_allclose(r.confidence[deep, 1], 1.0)
    outside = (r.values < min(iv[0][0] for iv in intervals) - 1) | \
              (r.values > max(iv[0][1] for iv in intervals) + 1)
    assert np.all(r.unstable[outside] == 0)


def test_confidence_interval_shrinks_with_samples():
    v = GridAxis("V", 62.0, 66.0, 3)  # around the onset at 63.12 m/s
    widths = []
    for n in (256, 4096):
        r = robust_sweep(M1, P1, v, varied("k_psi=pm:20%", "C_f_alpha=pm:10%"), n, 0)
        conf = r.confidence
        assert np.all((conf[:, 0] <= r.probability) & (r.probability <= conf[:, 1]))
        widths.append(conf[:, 1] - conf[:, 0])
    assert np.all(widths[1] < 0.3 * widths[0])  # 1/√16 = 0.25 in theory


def test_probability_agrees_with_brute_force_monte_carlo():
    """numpy's generator, 20 000 samples, one eigenvalue call per sample (no Routh, no QMC)."""
    rng = np.random.default_rng(20240601)
    k = rng.uniform(*K_RANGE, 20000)
    c = rng.uniform(*C_RANGE, 20000)
    v = GridAxis("V", 60.0, 150.0, 2)
    r = robust_sweep(M1, P1, v, varied("k_psi=pm:20%", "C_f_alpha=pm:10%"), 4096, 7)
    for i, speed in enumerate(v.values):
        unstable = 0
        for kk, cc in zip(k, c):
            A, _ = state_matrices("1dof", P1.replace(V=speed, k_psi=kk, C_f_alpha=cc))
            unstable += np.linalg.eigvals(A).real.max() >= 0
        p_mc = unstable / k.size
        lo, hi = r.confidence[i]
        assert 0.05 < p_mc < 0.95
        assert lo <= p_mc <= hi, (speed, p_mc, r.probability[i], (lo, hi))
        assert abs(r.probability[i] - p_mc) < 3 * math.sqrt(p_mc * (1 - p_mc) / k.size) + 0.01


def test_wilson_interval_is_conservative_for_sobol_points():
    """Over 40 seeds the 95 % intervals of N = 256 cover a fine reference (2¹⁶ points) in
    at least 95 % of the cases: scrambled Sobol' points err less than independent ones."""
    v = GridAxis("V", 63.0, 64.0, 2)
    vs = varied("k_psi=pm:20%", "C_f_alpha=pm:10%")
    ref = robust_sweep(M1, P1, v, vs, 1 << 16, 999).probability[0]
    covered = 0
    errors = []
    for seed in range(40):
        r = robust_sweep(M1, P1, v, vs, 256, seed)
        lo, hi = r.confidence[0]
        covered += lo <= ref <= hi
        errors.append(r.probability[0] - ref)
    assert covered >= 38
    independent = math.sqrt(ref * (1 - ref) / 512)
    assert np.std(errors) < 0.5 * independent


def test_zero_width_reproduces_the_deterministic_answer():
    r = robust_sweep(M1, P1, SWEEP, varied("k_psi=pm:0%", "C_f_alpha=uniform:20:20",
                                           "sigma=normal:0.3:0"), 64, 0)
    np.testing.assert_array_equal(r.unstable == r.n_probability, ~r.nominal_stable)
    np.testing.assert_array_equal(r.unstable == 0, r.nominal_stable)
    np.testing.assert_allclose(r.worst_real, r.nominal_max_real, rtol=1e-9, atol=1e-9)
    assert np.all(np.isnan(r.first_order)) and np.all(np.isnan(r.total))  # undefined, not 0
    assert all(math.isnan(s.first_order) for s in r.sensitivity)


def test_worst_case_is_the_maximum_over_all_samples(done_when):
    r = done_when
    A, B = sample_matrices(r.varied, r.samples, r.seed)
    X = np.vstack([A, B])
    for i in (0, 7, 44, 63, 120, 199):
        grid = P1.replace(V=np.full(X.shape[0], r.values[i]), k_psi=X[:, 0], C_f_alpha=X[:, 1])
        alpha = max_real_parts(M1, grid)
        assert r.worst_real[i] == pytest.approx(alpha.max(), rel=1e-8, abs=1e-10)
        at = r.worst_sample(i)
        A1, _ = state_matrices("1dof", P1.replace(V=r.values[i], **at))
        assert np.linalg.eigvals(A1).real.max() == pytest.approx(r.worst_real[i], rel=1e-9)


# --- Sobol' indices --------------------------------------------------------------------


def test_one_parameter_dominates():
    r = robust_sweep(M1, P1, SWEEP, varied("C_f_alpha=pm:0.1%", "k_psi=pm:40%"), 1024, 0)
    first = {s.name: s for s in r.sensitivity}
    assert [s.name for s in r.sensitivity] == ["k_psi", "C_f_alpha"]
    assert first["k_psi"].first_order > 0.8
    assert first["k_psi"].total == pytest.approx(1.0, abs=0.1)
    assert abs(first["C_f_alpha"].first_order) < 0.03
    assert first["C_f_alpha"].total < 0.03
    assert first["k_psi"].first_order > 20 * abs(first["C_f_alpha"].first_order)
    # Per value: undefined (NaN) where every sample agrees, defined where they differ.
    p = r.probability
    varies = (p > 0) & (p < 1)
    assert varies.any() and (~varies).any()
    assert np.all(np.isnan(r.first_order[~varies])) and np.all(np.isfinite(r.first_order[varies]))


def test_sobol_indices_of_a_known_split():
    """Both parameters matter in the done-when case; the first-order indices sum to less
    than 1 and each total index exceeds its first-order one (the indicator's interactions)."""
    r = robust_sweep(M1, P1, SWEEP, varied("k_psi=pm:20%", "C_f_alpha=pm:10%"), 4096, 0)
    s = {x.name: x for x in r.sensitivity}
    assert sum(x.first_order for x in r.sensitivity) < 1.0
    for x in r.sensitivity:
        assert 0.1 < x.first_order < x.total <= 1.05
        assert 0 < x.first_order_ci < 0.1
    assert s["k_psi"].first_order > s["C_f_alpha"].first_order


# --- reproducibility, progress, other models ----------------------------------------------


def test_same_seed_same_result_other_seed_other_samples():
    vs = varied("k_psi=pm:20%", "C_f_alpha=pm:10%")
    a = robust_sweep(M1, P1, GridAxis("V", 40, 180, 15), vs, 256, 11)
    b = robust_sweep(M1, P1, GridAxis("V", 40, 180, 15), vs, 256, 11)
    c = robust_sweep(M1, P1, GridAxis("V", 40, 180, 15), vs, 256, 12)
    for field in ("unstable", "worst_real", "worst_parameters", "first_order", "total"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert a.sensitivity == b.sensitivity
    assert not np.array_equal(a.unstable, c.unstable)
    np.testing.assert_allclose(a.probability, c.probability, atol=0.1)


def test_progress_is_monotone_and_chunks_are_bounded(monkeypatch):
    from lagesh.analysis.uncertainty import verdicts

    monkeypatch.setattr(verdicts, "CHUNK_EVALUATIONS", 1 << 10)
    monkeypatch.setattr(verdicts, "ROW_BLOCK", 1 << 7)
    seen = []
    orig = verdicts.not_stable

    def spy(model, grid):
        seen.append(int(np.prod(grid.shape)))
        return orig(model, grid)

    monkeypatch.setattr(verdicts, "not_stable", spy)
    gen = iter_robust_sweep(M1, P1, GridAxis("V", 50, 150, 40), varied("k_psi=pm:20%"), 512, 0)
    fracs = []
    try:
        while True:
            fracs.append(next(gen))
    except StopIteration as stop:
        result = stop.value
    assert len(fracs) > 10 and fracs == sorted(fracs) and fracs[-1] == 1.0
    assert max(seen) <= 1 << 10
    full = robust_sweep(M1, P1, GridAxis("V", 50, 150, 40), varied("k_psi=pm:20%"), 512, 0)
    monkeypatch.undo()
    np.testing.assert_array_equal(result.unstable, full.unstable)
    np.testing.assert_allclose(result.first_order, full.first_order, equal_nan=True)


def test_two_dof_and_a_model_file_path_agree_with_eigenvalues():
    """The vectorised Routh verdicts against eigenvalues of the very same samples, on 2dof
    (closed form) and dst5 (exact Jacobian, no closed form)."""
    for name, V in (("2dof", (60.0, 100.0)), ("dst5", (9.0, 40.0))):
        m = get_model(name)
        p = m.defaults() if name == "dst5" else m.defaults(e=0.1325, Fz=10000.0)
        vs = varied("k_psi=pm:20%", "c_psi=pm:50%", model=m, params=p)
        r = robust_sweep(m, p, GridAxis("V", *V, 2), vs, 128, 3)
        A, B = sample_matrices(vs, 128, 3)
        X = np.vstack([A, B])
        for i, speed in enumerate(r.values):
            grid = p.replace(V=np.full(X.shape[0], speed), k_psi=X[:, 0], c_psi=X[:, 1])
            alpha = max_real_parts(m, grid)
            assert r.unstable[i] == np.count_nonzero(alpha >= 0), (name, speed)
            assert r.worst_real[i] == pytest.approx(alpha.max(), rel=1e-8)
            assert 0 < r.unstable[i] < X.shape[0]


# --- the probability map -------------------------------------------------------------


def test_probability_map_is_zero_or_one_far_from_the_boundary():
    x, y = GridAxis("e", -0.1, 0.4, 51), GridAxis("V", 1.0, 200.0, 40)
    vs = varied("k_psi=pm:10%")
    pm = probability_map(M1, P1, x, y, vs, 64, 0)
    # The deterministic map at 21 values of k_psi across the box, and each point's neighbours.
    maps = np.array([stability_map(get_model("1dof"), P1.replace(k_psi=k), x, y).stable
                     for k in np.linspace(90000.0, 110000.0, 21)])
    pad = np.pad(maps, ((0, 0), (1, 1), (1, 1)), mode="edge")
    hood = np.stack([pad[:, 1 + di:pad.shape[1] - 1 + di, 1 + dj:pad.shape[2] - 1 + dj]
                     for di in (-1, 0, 1) for dj in (-1, 0, 1)])
    always_stable, never_stable = hood.all(axis=(0, 1)), (~hood).all(axis=(0, 1))
    assert always_stable.sum() > 1000 and never_stable.sum() > 50
    assert np.all(pm.probability[always_stable] == 0)
    assert np.all(pm.probability[never_stable] == 1)
    det = pm.deterministic.stable
    assert np.all(det[always_stable]) and not np.any(det[never_stable])
    between = (pm.probability > 0) & (pm.probability < 1)
    assert between.any() and not np.any(between & (always_stable | never_stable))
    assert pm.shares()[0] == pytest.approx(100 * np.mean(pm.probability == 0))


def test_probability_map_checks_and_progress():
    x, y = GridAxis("e", -0.1, 0.4, 11), GridAxis("V", 1.0, 200.0, 10)
    with pytest.raises(LageshInputError, match="axis of the map"):
        probability_map(M1, P1, x, y, varied("e=pm:10%"), 64)
    fracs = []
    gen = iter_probability_map(M1, P1, x, y, varied("k_psi=pm:10%"), 64, 0)
    try:
        while True:
            fracs.append(next(gen))
    except StopIteration as stop:
        pm = stop.value
    assert fracs == sorted(fracs) and fracs[-1] == 1.0
    assert pm.probability.shape == (10, 11)
    again = run(iter_probability_map(M1, P1, x, y, varied("k_psi=pm:10%"), 64, 0))
    np.testing.assert_array_equal(pm.unstable, again.unstable)


# --- parameters from a fit: a correlated group ------------------------------------------

FIT_MEAN = {"k_psi": 1.0e5, "c_psi": 50.0, "sigma": 0.3}
FIT_SE = (3000.0, 2.0, 0.01)
FIT_CORR = [[1.0, 0.8, 0.0], [0.8, 1.0, -0.3], [0.0, -0.3, 1.0]]


def fit_group(corr=FIT_CORR):
    from lagesh.analysis.uncertainty.distributions import correlated_normal_from_fit

    doc = {"model": "1dof", "free": list(FIT_MEAN), "correlation": corr,
           "parameters": {n: {"value": v, "std_error": s} for (n, v), s in
                          zip(FIT_MEAN.items(), FIT_SE)}}
    return correlated_normal_from_fit(doc, M1, "fit.json")


def test_fitted_group_samples_reproduce_the_fit_in_the_robust_matrices():
    """Saltelli's A and B themselves (what the sweep evaluates): the fitted columns have the
    fit's means, SDs and correlation; the independent parameter is uncorrelated with them, and
    A with B."""
    inputs = [*varied("e=pm:10%"), fit_group()]
    N = 1 << 14
    A, B = sample_matrices(inputs, N, 3)
    assert A.shape == B.shape == (N, 4)
    for X in (A, B):
        fitted = X[:, 1:]
        np.testing.assert_allclose(fitted.mean(axis=0), list(FIT_MEAN.values()), rtol=2e-4)
        np.testing.assert_allclose(fitted.std(axis=0), FIT_SE, rtol=0.01)
        np.testing.assert_allclose(np.corrcoef(fitted.T), FIT_CORR, atol=0.01)
        r = np.corrcoef(X.T)[0, 1:]
        assert np.all(abs(r) < 0.02)
        assert X[:, 0].min() >= 0.1325 * 0.9 and X[:, 0].max() <= 0.1325 * 1.1
    cross = np.corrcoef(A.T, B.T)[:4, 4:]
    assert np.all(abs(cross) < 0.02)


def test_fitted_group_is_one_input_of_the_sensitivity():
    """The group's columns are swapped together (AB_g): with the group the only input, f(AB_g)
    = f(B), so its first-order and total indices estimate 1; with --vary
    beside it there are two inputs, the group named NAME+NAME+NAME; the worst sample names
    every parameter."""
    sweep = GridAxis("V", 40.0, 160.0, 7)
    P = M1.defaults(**FIT_MEAN)
    alone = robust_sweep(M1, P, sweep, [fit_group()], 4096, 0)
    assert alone.evaluations == 4096 * 3 * 7
    assert [s.name for s in alone.sensitivity] == ["k_psi+c_psi+sigma"]
    assert alone.probability.max() > 0
    s = alone.sensitivity[0]
    assert abs(s.first_order - 1.0) < s.first_order_ci  # an estimate of 1, to its own noise
    assert s.total == pytest.approx(1.0, abs=0.05)
    both = robust_sweep(M1, P, sweep, [*varied("e=pm:10%", params=P), fit_group()], 256, 0)
    assert sorted(s.name for s in both.sensitivity) == ["e", "k_psi+c_psi+sigma"]
    assert both.first_order.shape == (7, 2) and both.worst_parameters.shape == (7, 4)
    assert both.parameter_names == ("e", "k_psi", "c_psi", "sigma")
    i = int(both.probability.argmax())
    assert set(both.worst_sample(i)) == {"e", "k_psi", "c_psi", "sigma"}
    d = both.as_dict()
    assert d["vary"][1]["kind"] == "correlated normal"
    assert set(d["worst_case"]["parameters"][i]) == {"e", "k_psi", "c_psi", "sigma"}
    assert "one input" in d["sensitivity_method"]


def test_fitted_group_overlapping_vary_or_sweep_is_refused():
    with pytest.raises(LageshInputError, match="k_psi is varied twice"):
        robust_sweep(M1, P1, SWEEP, [*varied("k_psi=pm:5%"), fit_group()], 4, 0)
    with pytest.raises(LageshInputError, match="sigma is the swept parameter"):
        robust_sweep(M1, P1, GridAxis("sigma", 0.2, 0.4, 3), [fit_group()], 4, 0)


def test_correlation_not_positive_definite_or_not_a_correlation_is_refused():
    with pytest.raises(LageshInputError, match="not positive semi-definite"):
        fit_group([[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]])
    with pytest.raises(LageshInputError, match="no correlation matrix"):
        fit_group([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
