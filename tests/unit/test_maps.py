"""Stability maps: eigenvalues and Routh–Hurwitz agree off the boundary.

The truth at each grid point is computed here, independently of
lagesh.analysis: numpy's eigenvalues of the state matrix (built by the
model builder, which tests/unit/test_models.py checks against DESIGN.md).
A point is on the boundary when its largest real part is within
BAND × (largest |eigenvalue|) of zero — there rounding decides — and is
left out of the comparison; the number of such points must be tiny.
"""

import numpy as np
import pytest

from lagesh.analysis.stability import maps
from lagesh.analysis.stability.maps import iter_stability_map, stability_map
from lagesh.analysis.stability.verdict import grid_stability, point_stability
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, get_model, state_matrices

BAND = 1e-7
E = GridAxis("e", -0.1, 0.4, 161)
FZ = GridAxis("Fz", 0.0, 50000.0, 161)
V = GridAxis("V", 1.0, 200.0, 121)
STIFFNESSES = [25000.0, 50000.0, 75000.0, 100000.0]


def true_roots(model, params, x, y):
    """(rhp count, on-boundary mask) from numpy's eigenvalues at every grid point."""
    grid = params.replace(**{x.name: x.values[None, :], y.name: y.values[:, None]})
    A, _ = state_matrices(model, grid)
    lam = np.linalg.eigvals(A)
    band = BAND * np.abs(lam).max(axis=-1)
    near = np.abs(lam.real.max(axis=-1)) <= band
    return np.sum(lam.real > 0, axis=-1), near, lam.real.max(axis=-1)


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize("k_psi", STIFFNESSES)
@pytest.mark.parametrize("plane", ["e-V", "Fz-V"])
def test_eigen_and_routh_maps_agree_off_the_boundary(model, k_psi, plane):
    if plane == "e-V":  # the thesis's planes and ranges (DESIGN.md §3)
        x, params = E, GearParameters(k_psi=k_psi, Fz=10000.0)
    else:
        x, params = FZ, GearParameters(k_psi=k_psi, e=0.1325)
    routh = stability_map(get_model(model), params, x, V, "routh")
    eigen = stability_map(get_model(model), params, x, V, "eigen")
    rhp, near, max_real = true_roots(model, params, x, V)
    off = ~near
    assert np.count_nonzero(near) <= 0.001 * near.size
    truth = rhp == 0
    # both classes are present, so the comparison means something
    assert 0.02 < truth[off].mean() < 0.98
    np.testing.assert_array_equal(routh.stable[off], truth[off])
    np.testing.assert_array_equal(eigen.stable[off], truth[off])
    np.testing.assert_array_equal(routh.stable[off], eigen.stable[off])
    # and not only the verdict: the number of right-half-plane roots too
    np.testing.assert_array_equal(routh.unstable_roots[off], rhp[off])
    np.testing.assert_array_equal(eigen.unstable_roots[off], rhp[off])
    np.testing.assert_allclose(eigen.max_real, max_real, rtol=1e-9, atol=1e-9 * np.abs(max_real).max())
    assert routh.max_real is None


def test_map_records_its_inputs():
    params = GearParameters(k_psi=75000.0, Fz=10000.0)
    r = stability_map(get_model("2dof"), params, E, V, "routh")
    assert r.model.name == "2dof" and r.method == "routh"
    assert r.x == E and r.y == V
    assert r.stable.shape == (V.n, E.n) and r.unstable_roots.shape == (V.n, E.n)
    np.testing.assert_array_equal(r.x_values, np.linspace(-0.1, 0.4, 161))
    np.testing.assert_array_equal(r.y_values, np.linspace(1.0, 200.0, 121))
    assert r.n_points == 161 * 121
    assert r.stable_percent == pytest.approx(100.0 * r.stable.mean())
    assert r.fixed == {k: v for k, v in params.scalar_dict().items() if k not in ("e", "V")}
    # rows follow y (V), columns follow x (e): spot-check against single points
    for i, j in [(0, 0), (60, 80), (120, 160), (100, 130)]:
        ps = point_stability(get_model("2dof"), params.replace(e=float(E.values[j]), V=float(V.values[i])))
        assert ps.stable == bool(r.stable[i, j])


def test_chunking_does_not_change_the_map(monkeypatch):
    params = GearParameters(k_psi=50000.0, Fz=10000.0)
    whole = stability_map(get_model("1dof"), params, E, V, "routh")
    monkeypatch.setitem(maps.CHUNK_POINTS, "routh", 1000)  # a few rows per chunk
    monkeypatch.setitem(maps.CHUNK_POINTS, "eigen", 1)  # one row per chunk
    chunked = stability_map(get_model("1dof"), params, E, V, "routh")
    np.testing.assert_array_equal(whole.stable, chunked.stable)
    np.testing.assert_array_equal(whole.unstable_roots, chunked.unstable_roots)
    gen = iter_stability_map(get_model("1dof"), params, E, GridAxis("V", 1.0, 200.0, 7), "eigen")
    fractions = []
    while True:
        try:
            fractions.append(next(gen))
        except StopIteration as stop:
            result = stop.value
            break
    assert fractions == pytest.approx([(k + 1) / 7 for k in range(7)])
    assert result.stable.shape == (7, E.n)


def test_any_two_parameters_make_a_plane():
    x = GridAxis("c_psi", 0.0, 200.0, 21)
    y = GridAxis("sigma", 0.1, 0.6, 11)
    params = GearParameters(e=0.1325, V=120.0)
    r = stability_map(get_model("1dof"), params, x, y, "routh")
    rhp, near, _ = true_roots("1dof", params, x, y)
    np.testing.assert_array_equal(r.stable[~near], (rhp == 0)[~near])
    # more damping helps: at a fixed sigma, stability is monotone in c_psi
    for row in r.stable:
        assert np.all(np.diff(row.astype(int)) >= 0)


def test_grid_stability_broadcasts_over_any_shape():
    p = GearParameters(e=np.linspace(-0.1, 0.4, 5)[:, None, None], V=np.array([10.0, 120.0])[None, :, None],
                       k_psi=np.array([25000.0, 100000.0, 150000.0]))
    for method in ("routh", "eigen"):
        g = grid_stability(get_model("2dof"), p, method)
        assert g.stable.shape == (5, 2, 3)
        for idx in np.ndindex(5, 2, 3):
            point = GearParameters(e=float(p.e[idx[0], 0, 0]), V=float(p.V[0, idx[1], 0]),
                                   k_psi=float(p.k_psi[idx[2]]))
            assert point_stability(get_model("2dof"), point).stable == bool(g.stable[idx])


@pytest.mark.parametrize(
    "text",
    ["e", "e=0:1", "e=a:1:5", "e=0:1:2.5", "e=1:0:5", "e=0:0:5", "e=0:1:1", "e=nan:1:5",
     "e=0:inf:5", "=0:1:5"],
)
def test_bad_axes_are_refused(text):
    with pytest.raises(LageshInputError) as info:
        GridAxis.parse(text)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(("text", "says"), [
    ("V=0:100:5", "V range starts at 0; allowed: a finite number > 0 (m/s)"),
    ("V=-5:100:5", "starts at -5"), ("foo=0:1:5", "foo is not a parameter of the 1dof model"),
    ("k_delta=1:2:5", "(it is one of 2dof"),
])
def test_axes_the_model_cannot_take_are_refused_before_any_work(text, says):
    with pytest.raises(LageshInputError) as info:
        stability_map(get_model("1dof"), GearParameters(), GridAxis.parse(text), GridAxis("e", 0, 1, 3))
    assert says in str(info.value)


def test_axis_parses():
    a = GridAxis.parse("V=1:200:400")
    assert (a.name, a.lo, a.hi, a.n) == ("V", 1.0, 200.0, 400)
    assert a.values[0] == 1.0 and a.values[-1] == 200.0 and a.values.size == 400


def test_too_large_or_degenerate_requests_are_refused_up_front():
    big = GridAxis("e", -0.1, 0.4, 10_000)
    with pytest.raises(LageshInputError, match=f"{maps.MAX_MAP_POINTS:,}"):
        next(iter_stability_map(get_model("1dof"), GearParameters(), big, GridAxis("V", 1.0, 200.0, 10_000)))
    with pytest.raises(LageshInputError, match="different"):
        stability_map(get_model("1dof"), GearParameters(), E, GridAxis("e", 0.0, 1.0, 3))
    with pytest.raises(LageshInputError, match="method"):
        stability_map(get_model("1dof"), GearParameters(), E, V, "bogus")
    with pytest.raises(LageshInputError, match="model"):
        stability_map(get_model("3dof"), GearParameters(), E, V)
    with pytest.raises(LageshInputError, match="scalar"):
        stability_map(get_model("1dof"), GearParameters(k_psi=np.array([1.0, 2.0])), E, V)
