"""Envelope maps: fixed gain over a plane vs per-point eigenvalues; gain-scheduled LQR."""

import numpy as np
import pytest

from lagesh.analysis.control.designs import design_controller, design_lqr
from lagesh.analysis.control.envelope import (
    REGION_LABELS,
    closed_loop_method,
    closed_loop_polynomials,
    envelope_map,
    iter_controller_envelope,
    iter_envelope_map,
    scheduled_map,
)
from lagesh.analysis.control.settings import MAX_SCHEDULED_POINTS, ControllerSettings
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.stability.trust import ROUTH_MAX_STATES
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices
from lagesh.models.charpoly import balance, characteristic_polynomials, faddeev_leverrier

BASE = GearParameters(e=0.1325, V=120.0)
FZ = GridAxis("Fz", 0.0, 50000.0, 21)
V = GridAxis("V", 1.0, 200.0, 17)


def per_point_closed_loop(design, model, params, x, y):
    """Closed-loop matrix at every point, built here from A, B and the design's law."""
    n = design.n_plant
    out = {}
    for i, yv in enumerate(y.values):
        for j, xv in enumerate(x.values):
            A, B = state_matrices(model, params.replace(**{x.name: xv, y.name: yv}))
            if design.kind == "pid":
                s = design.settings
                kp, ki, kd, tf = s["kp"], s["ki"], s["kd"], s["tf"]
                M = np.zeros((n + 2, n + 2))
                # M = −(kp ψ + ki q + kd (ψ − ψf)/tf), q' = ψ, ψf' = (ψ − ψf)/tf
                row = np.zeros(n + 2)
                row[0] = kp + kd / tf
                row[n] = ki
                row[n + 1] = -kd / tf
                M[:n, :n] = A
                M[:n] -= B @ row[None, :]
                M[n, 0] = 1.0
                M[n + 1, 0] = 1.0 / tf
                M[n + 1, n + 1] = -1.0 / tf
            else:
                M = A - B @ design.gain[None, :]
            out[i, j] = M
    return out


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize("kind", ["lqr", "place", "pid"])
@pytest.mark.parametrize("method", ["routh", "eigen"])
def test_fixed_gain_map_matches_per_point_eigenvalues(model, kind, method):
    model = get_model(model)
    result = envelope_map(model, BASE, FZ, V, ControllerSettings(kind=kind), method)
    design = design_controller(model, BASE, ControllerSettings(kind=kind))
    np.testing.assert_allclose(result.design.gain, design.gain)
    mats = per_point_closed_loop(design, model, BASE, FZ, V)
    checked = 0
    for (i, j), M in mats.items():
        ev = np.linalg.eigvals(M)
        margin = np.max(ev.real)
        if abs(margin) < 1e-6 * np.max(np.abs(ev)):
            continue  # on the boundary: either verdict is right
        assert result.closed_loop.stable[i, j] == (margin < 0), (i, j, margin)
        checked += 1
    assert checked > 0.95 * len(mats)
    # the open-loop half is the ordinary stability map
    ol = stability_map(model, BASE, FZ, V, method)
    np.testing.assert_array_equal(result.open_loop.stable, ol.stable)
    assert result.open_loop_stable_percent == ol.stable_percent


def test_shares_and_regions():
    r = envelope_map(get_model("1dof"), BASE, GridAxis("Fz", 0, 50000, 51), GridAxis("V", 1, 200, 41))
    shares = r.region_percent()
    assert set(shares) == set(REGION_LABELS)
    assert sum(shares.values()) == pytest.approx(100.0)
    assert r.stable_percent == pytest.approx(100.0 * r.closed_loop.stable.mean())
    assert r.stable_percent == pytest.approx(shares[2] + shares[3])
    assert r.open_loop_stable_percent == pytest.approx(shares[1] + shares[3])
    # a fixed LQR helps most of the plane but not everywhere (high Fz)
    assert r.open_loop_stable_percent < r.stable_percent < 100.0


def test_base_point_region_is_closed_loop_stable():
    x = GridAxis("e", 0.0, 0.265, 21)  # 0.1325 is the middle point
    y = GridAxis("V", 40.0, 200.0, 17)  # 120 is the middle point
    for kind in ("lqr", "place", "pid"):
        r = envelope_map(get_model("1dof"), BASE, x, y, ControllerSettings(kind=kind))
        assert r.base == {"e": 0.1325, "V": 120.0} and r.base_in_grid
        i, j = 8, 10
        assert x.values[j] == pytest.approx(0.1325) and y.values[i] == pytest.approx(120.0)
        assert not r.open_loop.stable[i, j]  # the thesis's unstable point
        assert r.closed_loop.stable[i - 1 : i + 2, j - 1 : j + 2].all()


def test_progress_generator():
    gen = iter_envelope_map(get_model("2dof"), BASE, FZ, V, ControllerSettings(kind="pid"), "eigen")
    fractions = []
    while True:
        try:
            fractions.append(next(gen))
        except StopIteration as stop:
            result = stop.value
            break
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)
    assert result.closed_loop.max_real is not None


def test_faddeev_leverrier_matches_numpy():
    rng = np.random.default_rng(5)
    for n in (3, 5, 7):
        M = rng.normal(size=(40, n, n)) * 10.0 ** rng.integers(-1, 3, size=(40, n, n))
        coeffs, adj = faddeev_leverrier(M)
        ref = np.array([np.poly(m) for m in M])
        np.testing.assert_allclose(coeffs, ref, rtol=1e-7, atol=1e-10 * np.abs(ref).max())
        np.testing.assert_allclose(characteristic_polynomials(M), coeffs)
        # adj(sI − M)·(sI − M) = det(sI − M)·I at a test point s
        s0 = 0.3 + 1.7j
        adj_s = sum(adj[:, k] * s0 ** (n - 1 - k) for k in range(n))
        lhs = adj_s @ (s0 * np.eye(n) - M)
        det = np.polyval(coeffs.T, s0)
        np.testing.assert_allclose(lhs, det[:, None, None] * np.eye(n),
                                   atol=1e-8 * np.abs(det).max())
    Mb = balance(M)  # a similarity: same eigenvalues
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Mb[0])),
                               np.sort_complex(np.linalg.eigvals(M[0])), rtol=1e-8)


RANDOM = np.random.default_rng(11)
GRID = BASE.replace(e=RANDOM.uniform(-0.1, 0.4, 30), V=RANDOM.uniform(1, 200, 30),
                    Fz=RANDOM.uniform(0, 5e4, 30), k_psi=RANDOM.uniform(1e4, 2e5, 30))


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize(
    "settings",
    [ControllerSettings(kind="lqr"), ControllerSettings(kind="place"),
     ControllerSettings(kind="pid"), ControllerSettings(kind="pid", tf=1e-5, ki=1e5)],
)
def test_closed_loop_polynomials(model, settings):
    model = get_model(model)
    d = design_controller(model, BASE, settings)
    M = d.closed_loop_matrices(GRID)
    A, B = state_matrices(model, GRID)
    got = closed_loop_polynomials(d.feedback, A, B)
    ref = np.array([np.poly(m) for m in M])
    np.testing.assert_allclose(got, ref, rtol=1e-9)
    # and their roots are the closed-loop eigenvalues
    for k in range(0, 30, 7):
        np.testing.assert_allclose(np.sort_complex(np.roots(got[k])),
                                   np.sort_complex(np.linalg.eigvals(M[k])), rtol=1e-6)


def test_closed_loop_polynomials_exact():
    sympy = pytest.importorskip("sympy")
    d = design_controller(get_model("2dof"), BASE, ControllerSettings(kind="pid", tf=1e-5, ki=1e5))
    M = d.closed_loop_matrices(GRID)
    A, B = state_matrices("2dof", GRID)
    got = closed_loop_polynomials(d.feedback, A, B)
    for k in range(0, 30, 5):
        S = sympy.Matrix(7, 7, [sympy.Rational(float(v)) for v in M[k].ravel()])
        exact = np.array([float(c) for c in S.charpoly().all_coeffs()])
        np.testing.assert_allclose(got[k], exact, rtol=1e-12)


def test_scheduled_lqr_is_stable_wherever_designable():
    x, y = GridAxis("Fz", 0.0, 50000.0, 11), GridAxis("V", 1.0, 200.0, 9)
    r = scheduled_map(get_model("1dof"), BASE, x, y)
    assert r.kind == "scheduled-lqr" and r.design is None
    designable = ~r.not_designable
    assert designable.all()  # the 1-DOF plant is stabilisable everywhere
    assert r.closed_loop.stable[designable].all()
    assert r.stable_percent == 100.0
    # spot check one point against a separate design
    d = design_lqr(get_model("1dof"), BASE.replace(Fz=x.values[7], V=y.values[3]))
    assert d.closed_loop_stable
    np.testing.assert_allclose(r.closed_loop.max_real[3, 7], d.closed_loop_poles.real.max(),
                               rtol=1e-8)
    # the fixed gain is worse than the scheduled one here
    fixed = envelope_map(get_model("1dof"), BASE, x, y)
    assert fixed.stable_percent < r.stable_percent


def test_scheduled_grid_is_capped():
    n = int(np.sqrt(MAX_SCHEDULED_POINTS)) + 2
    with pytest.raises(LageshInputError, match="at most"):
        scheduled_map(get_model("1dof"), BASE, GridAxis("Fz", 0, 5e4, n), GridAxis("V", 1, 200, n))


def test_selector_entry_point():
    gen = iter_controller_envelope(get_model("1dof"), BASE, FZ, V, "scheduled-lqr")
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            assert stop.value.kind == "scheduled-lqr"
            break
    with pytest.raises(LageshInputError, match="allowed"):
        next(iter_controller_envelope(get_model("1dof"), BASE, FZ, V, "h-infinity"))


def test_bad_envelope_requests():
    with pytest.raises(LageshInputError, match="different"):
        envelope_map(get_model("1dof"), BASE, V, V)
    with pytest.raises(LageshInputError, match="Q needs 3"):
        envelope_map(get_model("1dof"), BASE, FZ, V, ControllerSettings(q=(1.0, 2.0)))
    with pytest.raises(LageshInputError, match="R ="):
        scheduled_map(get_model("1dof"), BASE, FZ, V, r=0.0)
    with pytest.raises(LageshInputError, match="conjugate"):
        envelope_map(get_model("1dof"), BASE, FZ, V, ControllerSettings(kind="place",
                                                               poles=(-1 + 1j, -2, -3)))


def test_the_closed_loop_is_judged_by_routh_only_where_the_trust_rule_allows():
    one = get_model("1dof")
    assert closed_loop_method(one, BASE, FZ, V, "routh", 5) == "routh"
    assert closed_loop_method(one, BASE, FZ, V, "routh", ROUTH_MAX_STATES + 1) == "eigen"
    assert closed_loop_method(one, BASE, FZ, V, "eigen", 5) == "eigen"
    assert closed_loop_method(one, BASE, FZ, V, "routh", 5, preview=True) == "routh"
