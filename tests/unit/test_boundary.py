"""Exact stability boundaries against an independent computation: eigenvalue bisection."""

import numpy as np
import pytest

from lagesh.analysis.stability.boundary import map_boundary, stability_boundary
from lagesh.analysis.stability.criteria import crossing_criteria
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices

E_AXIS = GridAxis("e", -0.1, 0.4, 2)
V_AXIS = GridAxis("V", 1.0, 200.0, 2)
FZ_AXIS = GridAxis("Fz", 0.0, 50000.0, 2)


def max_real(model, params, **values):
    A, _ = state_matrices(model, params.replace(**values))
    return np.linalg.eigvals(A).real.max(axis=-1)


def eigen_root(model, params, name, other, lo, hi, iters=80):
    """Bisection on the largest real part of eig(A) along one line (vectorised over lines)."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    glo = max_real(model, params, **{name: lo}, **other)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        gm = max_real(model, params, **{name: mid}, **other)
        left = np.sign(gm) == np.sign(glo)
        lo, glo = np.where(left, mid, lo), np.where(left, gm, glo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def check_against_eigen(model, params, xa, ya, boundary, rel=1e-9, min_points=100):
    """Every stability-boundary point is where max Re(eig) crosses 0 along a line through it."""
    pts = boundary.points(borders_stable=True)
    assert len(pts) > min_points
    x, y = pts[:, 0], pts[:, 1]
    hx, hy = 1e-4 * (xa.hi - xa.lo), 1e-4 * (ya.hi - ya.lo)
    gxl = max_real(model, params, **{xa.name: np.clip(x - hx, xa.lo, xa.hi), ya.name: y})
    gxh = max_real(model, params, **{xa.name: np.clip(x + hx, xa.lo, xa.hi), ya.name: y})
    gyl = max_real(model, params, **{xa.name: x, ya.name: np.clip(y - hy, ya.lo, ya.hi)})
    gyh = max_real(model, params, **{xa.name: x, ya.name: np.clip(y + hy, ya.lo, ya.hi)})
    along_x = gxl * gxh < 0
    along_y = ~along_x & (gyl * gyh < 0)
    assert np.count_nonzero(along_x | along_y) >= 0.95 * len(pts)
    xr = eigen_root(model, params, xa.name, {ya.name: y[along_x]},
                    np.clip(x[along_x] - hx, xa.lo, xa.hi), np.clip(x[along_x] + hx, xa.lo, xa.hi))
    yr = eigen_root(model, params, ya.name, {xa.name: x[along_y]},
                    np.clip(y[along_y] - hy, ya.lo, ya.hi), np.clip(y[along_y] + hy, ya.lo, ya.hi))
    np.testing.assert_allclose(xr, x[along_x], rtol=0, atol=rel * (xa.hi - xa.lo))
    np.testing.assert_allclose(yr, y[along_y], rtol=0, atol=rel * (ya.hi - ya.lo))


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize(("xa", "fixed"), [(E_AXIS, {"Fz": 10000.0}), (FZ_AXIS, {})])
def test_boundary_points_match_eigenvalue_bisection(model, xa, fixed):
    params = GearParameters(**fixed)
    b = stability_boundary(get_model(model), params, xa, V_AXIS)
    check_against_eigen(model, params, xa, V_AXIS, b)


def test_precision_does_not_depend_on_resolution():
    params = GearParameters(Fz=10000.0)
    for res in (24, 400):
        b = stability_boundary(get_model("1dof"), params, E_AXIS, V_AXIS, resolution=res)
        assert b.resolution == res
        check_against_eigen("1dof", params, E_AXIS, V_AXIS, b, min_points=20)


def test_hopf_frequency_is_the_crossing_pair():
    params = GearParameters(Fz=10000.0)
    b = stability_boundary(get_model("2dof"), params, E_AXIS, V_AXIS, resolution=60)
    (curve,) = b.select("hopf", True)
    A, _ = state_matrices("2dof", params.replace(e=curve.x, V=curve.y))
    ev = np.linalg.eigvals(A)
    nearest = np.take_along_axis(ev, np.argmin(np.abs(ev.real), axis=-1)[:, None], axis=-1)[:, 0]
    np.testing.assert_allclose(curve.frequency_hz, np.abs(nearest.imag) / (2 * np.pi), rtol=1e-7)
    assert curve.closed  # the e–V shimmy region is an island


def test_divergence_curve_matches_closed_form():
    # 1-DOF: c3 ∝ k_psi − Fz·(C_m_alpha − e·C_f_alpha), so c3 = 0 on e = (C_m − k_psi/Fz)/C_f.
    params = GearParameters()
    xa = GridAxis("e", -1.0, 0.4, 2)
    b = stability_boundary(get_model("1dof"), params, xa, FZ_AXIS)
    div = b.points("divergence", True)
    assert len(div) > 50
    e_exact = (params.C_m_alpha - params.k_psi / div[:, 1]) / params.C_f_alpha
    np.testing.assert_allclose(div[:, 0], e_exact, rtol=0, atol=1e-10)
    assert b.counts()["hopf"] > 50
    check_against_eigen("1dof", params, xa, FZ_AXIS, b)


def test_boundary_separates_the_map():
    params = GearParameters(Fz=10000.0)
    m = stability_map(get_model("1dof"), params, GridAxis("e", -0.1, 0.4, 201), GridAxis("V", 1, 200, 160))
    b = map_boundary(m)
    assert b.x_name == "e" and b.y_name == "V" and b.fixed == m.fixed
    # Along every map row, the stable/unstable switches sit next to boundary points.
    pts = b.points("hopf", True)
    crit = crossing_criteria(get_model("1dof"), params.replace(e=pts[:, 0], V=pts[:, 1]))
    assert np.all(np.abs(crit.hopf) < 1e-9)
    assert np.all(crit.omega2 > 0)
    dx = m.x_values[1] - m.x_values[0]
    for i in range(0, m.y.n, 7):
        sw = np.nonzero(m.stable[i, 1:] != m.stable[i, :-1])[0]
        for j in sw:
            xm = 0.5 * (m.x_values[j] + m.x_values[j + 1])
            near = pts[np.abs(pts[:, 1] - m.y_values[i]) < 2 * (200 - 1) / 159]
            assert np.min(np.abs(near[:, 0] - xm)) < 2 * dx


def test_summary_and_bad_input():
    b = stability_boundary(get_model("1dof"), GearParameters(Fz=10000.0), E_AXIS, V_AXIS, resolution=50)
    s = b.summary()
    assert s["points"]["hopf"] > 0 and s["points"]["divergence"] == 0
    assert 50 < s["hopf_frequency_hz"][0] < s["hopf_frequency_hz"][1] < 65
    with pytest.raises(LageshInputError, match="resolution"):
        stability_boundary(get_model("1dof"), GearParameters(), E_AXIS, V_AXIS, resolution=3)
    with pytest.raises(LageshInputError, match="different"):
        stability_boundary(get_model("1dof"), GearParameters(), E_AXIS, E_AXIS)


def test_a_wide_plane_says_what_its_sampling_cannot_draw():
    """The shimmy island (5 cm of e) in a plane 20 km wide: found exactly along the sampling
    lines, reported as unresolved rather than silently left out."""
    b = stability_boundary(get_model("1dof"), GearParameters(Fz=10000.0), GridAxis("e", -1e4, 1e4, 10),
                           GridAxis("V", 1.0, 200.0, 10))
    assert b.unresolved > 0 and b.summary()["unresolved_crossings"] == b.unresolved
    normal = stability_boundary(get_model("1dof"), GearParameters(Fz=10000.0), GridAxis("e", -0.1, 0.4, 10),
                                GridAxis("V", 1.0, 200.0, 10))
    assert normal.unresolved == 0 and normal.counts()["hopf"] > 100


def test_exact_line_check_counts_what_a_coarse_grid_misses():
    from lagesh.analysis.stability import boundary as bnd

    params = GearParameters(Fz=10000.0)
    x, y = GridAxis("e", -5.0, 5.0, 10), GridAxis("V", 1.0, 200.0, 10)
    xa, ya, crit = bnd._sample(get_model("1dof"), params, x, y, 20)  # cells of 0.5 m: the island is missed
    missed, needed = bnd.missed_crossings(get_model("1dof"), params, xa, ya, crit)
    assert missed > 0 and needed > 20
    xa, ya, crit = bnd._sample(get_model("1dof"), params, x, y, 800)
    assert bnd.missed_crossings(get_model("1dof"), params, xa, ya, crit)[0] < missed
