"""State matrices, characteristic polynomials and nonlinear right-hand sides.

Checked against independent computations: DESIGN.md §2's matrices typed in
here, numpy's eigenvalue-based ``np.poly``, scalar builds of each grid point,
and central finite differences of the nonlinear models.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lagesh.models import (
    STATE_NAMES,
    GearParameters,
    characteristic_coefficients,
    get_model,
    input_matrix,
    nonlinear_rhs,
    scalar_rhs,
    state_matrices,
)
from lagesh.models.closed_form import one_dof_matrices, two_dof_matrices

MODELS = ("1dof", "2dof")

#: Physically sensible ranges, wider than the thesis's (SI units).
RANGES = {
    "k_psi": (1e3, 1e6),
    "c_psi": (0.0, 1e3),
    "Iz": (0.1, 10.0),
    "K": (-2000.0, 2000.0),
    "Fz": (0.0, 1e5),
    "C_m_alpha": (-5.0, 5.0),
    "C_f_alpha": (0.0, 50.0),
    "a": (0.0, 0.5),
    "e": (-0.5, 0.5),
    "V": (0.5, 300.0),
    "sigma": (0.05, 1.0),
    "k_delta": (1e5, 1e8),
    "c_delta": (0.0, 5e3),
    "Ix": (10.0, 5e3),
    "lg": (0.0, 5.0),
}

gear_points = st.fixed_dictionaries(
    {name: st.floats(lo, hi, allow_nan=False, allow_infinity=False) for name, (lo, hi) in RANGES.items()}
).map(lambda d: GearParameters(**d))


def design_matrices(p: GearParameters, model: str) -> tuple[np.ndarray, np.ndarray]:
    """DESIGN.md §2, typed in independently of lagesh.models.closed_form."""
    tyre_moment = p.Fz * (p.C_m_alpha - p.e * p.C_f_alpha) / (p.Iz * p.sigma)
    damping = -p.c_psi / p.Iz + p.K / (p.V * p.Iz)
    if model == "1dof":
        A = np.array([
            [0.0, 1.0, 0.0],
            [-p.k_psi / p.Iz, damping, tyre_moment],
            [p.V, p.e - p.a, -p.V / p.sigma],
        ])
        B = np.array([[0.0], [1.0 / p.Iz], [0.0]])
        return A, B
    A = np.array([
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [-p.k_psi / p.Iz, damping, 0.0, 0.0, tyre_moment],
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [p.Fz * p.e / p.Ix, 0.0, -p.k_delta / p.Ix, -p.c_delta / p.Ix,
         -p.lg * p.Fz * p.C_f_alpha / (p.Ix * p.sigma)],
        [p.V, p.e - p.a, 0.0, p.lg, -p.V / p.sigma],
    ])
    B = np.array([[0.0], [1.0 / p.Iz], [0.0], [0.0], [0.0]])
    return A, B


def assert_poly_close(coeffs: np.ndarray, A: np.ndarray) -> None:
    """coeffs ≈ np.poly(A), each coefficient to 1e-9 of its natural size.

    |c_k| is at most the k-th elementary symmetric function of the
    eigenvalue moduli, which is also the size of the rounding in np.poly.
    """
    lam = np.linalg.eigvals(A)
    expected = np.real(np.poly(lam))
    size = np.poly(-np.abs(lam))  # e_k(|λ|), all ≥ 0
    assert coeffs.shape == expected.shape
    assert np.all(np.abs(coeffs - expected) <= 1e-9 * size + 1e-300), (coeffs, expected)


@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=60, deadline=None)
@given(p=gear_points)
def test_matrices_are_design_md(model, p):
    A, B = state_matrices(model, p)
    A_ref, B_ref = design_matrices(p, model)
    np.testing.assert_allclose(A, A_ref, rtol=1e-14, atol=0)
    np.testing.assert_allclose(B, B_ref, rtol=1e-14, atol=0)
    np.testing.assert_array_equal(input_matrix(model, p), B)


@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=100, deadline=None)
@given(p=gear_points)
def test_characteristic_polynomial_is_np_poly(model, p):
    A, _ = state_matrices(model, p)
    c = characteristic_coefficients(get_model(model), p)
    assert c.shape == (len(STATE_NAMES[model]) + 1,)
    assert_poly_close(c, A)


@pytest.mark.parametrize("model", MODELS)
def test_characteristic_polynomial_on_a_broadcast_grid(model):
    rng = np.random.default_rng(3)
    e = np.linspace(-0.1, 0.4, 7)
    V = np.linspace(1.0, 200.0, 5)
    k_psi = np.array([25000.0, 100000.0, 250000.0])
    Fz = rng.uniform(0.0, 50000.0, size=(3, 1, 1))
    p = GearParameters(e=e[None, None, :], V=V[None, :, None], k_psi=k_psi[:, None, None], Fz=Fz)
    n = len(STATE_NAMES[model])
    c = characteristic_coefficients(get_model(model), p)
    A, B = state_matrices(model, p)
    assert p.shape == (3, 5, 7)
    assert c.shape == (3, 5, 7, n + 1)
    assert A.shape == (3, 5, 7, n, n)
    assert B.shape == (3, 5, 7, n, 1)
    for idx in np.ndindex(p.shape):
        point = GearParameters(e=e[idx[2]], V=V[idx[1]], k_psi=k_psi[idx[0]], Fz=float(Fz[idx[0], 0, 0]))
        A1, B1 = state_matrices(model, point)
        np.testing.assert_array_equal(A[idx], A1)
        np.testing.assert_array_equal(B[idx], B1)
        np.testing.assert_array_equal(c[idx], characteristic_coefficients(get_model(model), point))
        assert_poly_close(c[idx], A1)


def test_builders_broadcast_every_parameter():
    # Iz appears in B as well: an array Iz must reach B's shape too.
    Iz = np.array([0.5, 1.0, 2.0])
    p = GearParameters(Iz=Iz[:, None], lg=np.array([1.0, 2.5]))
    A1, B1 = one_dof_matrices(p)
    A2, B2 = two_dof_matrices(p)
    assert A1.shape == (3, 2, 3, 3) and B1.shape == (3, 2, 3, 1)
    assert A2.shape == (3, 2, 5, 5) and B2.shape == (3, 2, 5, 1)
    np.testing.assert_allclose(B2[:, 0, 1, 0], 1.0 / Iz)
    np.testing.assert_allclose(A2[0, :, 4, 3], [1.0, 2.5])
    # lg is not in the 1-DOF model: its matrices do not depend on it
    np.testing.assert_array_equal(A1[:, 0], A1[:, 1])


def central_jacobian(f, x0: np.ndarray, moment: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """∂f/∂x and ∂f/∂M at x0 by central differences.

    The step is small because the tyre's aligning moment has a large third
    derivative (sin(π·α/α_g) with α_g = 10°): with h = 1e-6 the O(h²) error
    alone reaches 2e-4 where A's entry is exactly 0 (C_m_alpha = e·C_f_alpha).
    At the origin f's terms are all O(h), so rounding stays O(eps·|A|).
    """
    n = x0.size
    J = np.empty((n, n))
    for j in range(n):
        h = 1e-8
        dx = np.zeros(n)
        dx[j] = h
        J[:, j] = (f(0.0, x0 + dx, moment) - f(0.0, x0 - dx, moment)) / (2 * h)
    hm = 1e-3
    dM = (f(0.0, x0, moment + hm) - f(0.0, x0, moment - hm)) / (2 * hm)
    return J, dM


POINTS = [
    GearParameters(),
    GearParameters(e=0.1325, V=120.0),
    GearParameters(e=-0.1, V=1.0, Fz=50000.0, k_psi=25000.0),
    GearParameters(e=0.4, V=200.0, Fz=0.0, C_m_alpha=1.5, K=500.0, lg=0.5, Iz=3.0, Ix=100.0),
]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("p", POINTS)
def test_nonlinear_model_linearises_to_A(model, p):
    f = nonlinear_rhs(model, p)
    n = len(STATE_NAMES[model])
    A, B = state_matrices(model, p)
    J, dM = central_jacobian(f, np.zeros(n))
    scale = np.abs(A).max(axis=0)  # per column
    np.testing.assert_allclose(J, A, rtol=0, atol=1e-6 * scale.max())
    for j in range(n):  # column by column, so small columns are checked on their own scale
        np.testing.assert_allclose(J[:, j], A[:, j], rtol=0, atol=1e-6 * max(scale[j], 1.0))
    np.testing.assert_allclose(dM, B[:, 0], rtol=1e-9)
    np.testing.assert_array_equal(f(0.0, np.zeros(n)), np.zeros(n))


@pytest.mark.parametrize("model", MODELS)
def test_nonlinear_rhs_is_vectorised(model):
    # solve_ivp's vectorized=True passes states as (n, k)
    p = GearParameters(e=0.1325, V=120.0)
    f = nonlinear_rhs(model, p)
    n = len(STATE_NAMES[model])
    X = np.random.default_rng(0).normal(scale=0.05, size=(n, 4))
    batch = f(0.0, X)
    for k in range(4):
        np.testing.assert_allclose(batch[:, k], f(0.0, X[:, k]), rtol=1e-15)


def test_nonlinear_tyre_saturates():
    # beyond δ_lim the side force stops growing, beyond α_g the aligning moment vanishes
    p = GearParameters(e=0.0, k_psi=0.0, c_psi=0.0, K=0.0)
    f = nonlinear_rhs("1dof", p)
    sigma = p.sigma
    big = sigma * np.tan(np.deg2rad(20.0))  # α = 20°
    # with e = 0 only the aligning moment drives ψ'': zero beyond α_g
    assert f(0.0, np.array([0.0, 0.0, big]))[1] == 0.0
    p2 = GearParameters(e=0.3, C_m_alpha=0.0, k_psi=0.0, c_psi=0.0, K=0.0)
    f2 = nonlinear_rhs("1dof", p2)
    at_6 = f2(0.0, np.array([0.0, 0.0, sigma * np.tan(np.deg2rad(6.0))]))[1]
    at_20 = f2(0.0, np.array([0.0, 0.0, big]))[1]
    expected = -p2.e * p2.C_f_alpha * p2.Fz * np.deg2rad(5.0) / p2.Iz
    assert at_6 == pytest.approx(expected, rel=1e-12)
    assert at_20 == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=60, deadline=None)
@given(p=gear_points, data=st.data())
def test_scalar_rhs_is_the_numpy_rhs(model, p, data):
    # the float evaluation solve_ivp uses must be the same equations, saturation included
    n = len(STATE_NAMES[model])
    x = np.array(data.draw(st.lists(st.floats(-0.5, 0.5), min_size=n, max_size=n)))
    x[-1] *= 0.2  # y1 up to 0.1 m: α up to ~18°, beyond both tyre limits
    moment = data.draw(st.floats(-5000.0, 5000.0))
    a = nonlinear_rhs(model, p)(0.0, x, moment)
    b = scalar_rhs(model, p)(0.0, x, moment)
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max())


@pytest.mark.parametrize("model", MODELS)
def test_scalar_rhs_linearises_to_A(model):
    p = GearParameters(e=0.1325, V=120.0)
    A, B = state_matrices(model, p)
    J, dM = central_jacobian(scalar_rhs(model, p), np.zeros(len(STATE_NAMES[model])))
    np.testing.assert_allclose(J, A, rtol=0, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(dM, B[:, 0], rtol=1e-9)


# --- the closed form is the file's: the fast path proved equal to the symbolic path ------

def _file_only(name: str):
    """The bundled model's file without its closed form: the generic (symbolic) path."""
    from lagesh.models.model import GearModel
    from lagesh.models.modelfile import bundled_source

    return GearModel(bundled_source(name))


def _random_grid(model, rng: np.random.Generator, shape: tuple[int, ...]) -> GearParameters:
    """Every parameter of ``model`` an array of ``shape``: its default times 0.2…5, some
    signs flipped where the parameter has no lower bound (e, K, C_m_alpha may be either)."""
    values = {}
    for s in model.parameters:
        v = s.default * rng.uniform(0.2, 5.0, shape)
        if s.minimum is None:
            v = v * rng.choice([-1.0, 1.0], shape)
        values[s.name] = v
    return model.defaults(**values)


def _coefficient_scale(A: np.ndarray) -> np.ndarray:
    """The natural size of each coefficient of det(sI − A): e_k(|λ|), (…, n+1)."""
    lam = np.abs(np.linalg.eigvals(A))
    n = lam.shape[-1]
    out = np.zeros(lam.shape[:-1] + (n + 1,))
    out[..., 0] = 1.0
    for k in range(n):  # e_k by the recurrence of multiplying out ∏(s + |λ_k|)
        out[..., 1:] = out[..., 1:] + lam[..., k, None] * out[..., :-1]
    return out


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_closed_form_equals_the_files_symbolic_path(name, seed):
    from lagesh.models import get_model
    from lagesh.models.closed_form import CLOSED_FORMS

    fast, file_only = get_model(name), _file_only(name)
    assert fast.fast_path is CLOSED_FORMS[name] and file_only.fast_path is None
    assert fast.parameters == file_only.parameters and fast.states == file_only.states
    p = _random_grid(fast, np.random.default_rng(seed), (7, 9))
    # The equilibrium: the origin, found everywhere, by both.
    e_fast, e_file = fast.equilibrium(p), file_only.equilibrium(p)
    assert e_fast.x.shape == e_file.x.shape == (7, 9, fast.n_states)
    np.testing.assert_array_equal(e_fast.x, 0.0)
    np.testing.assert_array_equal(e_file.x, 0.0)
    assert e_fast.found.all() and e_file.found.all()
    # A and B.
    A, B = fast.state_matrices(p)
    A_file, B_file = file_only.state_matrices(p)
    scale = np.abs(A_file).max(axis=(-2, -1), keepdims=True)
    np.testing.assert_allclose(A, A_file, rtol=1e-10, atol=1e-14 * scale.max())
    assert np.all(np.abs(A - A_file) <= 1e-10 * np.abs(A_file) + 1e-14 * scale)
    np.testing.assert_allclose(B, B_file, rtol=1e-12, atol=0)
    # det(sI − A), coefficient by coefficient, each to its natural size.
    c_fast = characteristic_coefficients(fast, p)
    c_file = characteristic_coefficients(file_only, p)
    size = _coefficient_scale(A_file)
    assert c_fast.shape == c_file.shape == (7, 9, fast.n_states + 1)
    assert np.all(np.abs(c_fast - c_file) <= 1e-10 * size), np.abs(c_fast - c_file).max()
    # The linearisation (what continuation and verdicts ask for) agrees entry by entry.
    lin_fast, lin_file = fast.linearise(p), file_only.linearise(p)
    np.testing.assert_allclose(lin_fast.matrix(), lin_file.matrix(), rtol=1e-10,
                               atol=1e-14 * scale.max())
    assert fast.coordinates == file_only.coordinates


@pytest.mark.parametrize("name", MODELS)
def test_the_closed_form_equals_the_symbolic_path_at_single_points(name):
    from lagesh.models import get_model

    fast, file_only = get_model(name), _file_only(name)
    rng = np.random.default_rng(42)
    for _ in range(25):
        p = _random_grid(fast, rng, ())
        p = fast.defaults(**{k: float(v) for k, v in p.as_dict().items()})
        A, B = fast.state_matrices(p)
        A_file, B_file = file_only.state_matrices(p)
        np.testing.assert_allclose(A, A_file, rtol=1e-10, atol=1e-14 * np.abs(A_file).max())
        np.testing.assert_allclose(B, B_file, rtol=1e-12)
        cols = [np.asarray(c, dtype=float) for c in fast.characteristic_columns(p)]
        cols_file = [np.asarray(c, dtype=float) for c in file_only.characteristic_columns(p)]
        size = _coefficient_scale(A_file)
        assert np.all(np.abs(np.array(cols) - np.array(cols_file)) <= 1e-10 * size)


def test_a_closed_form_is_attached_only_to_the_model_it_is_of():
    from lagesh.models.closed_form import ONE_DOF, TWO_DOF
    from lagesh.models.model import GearModel
    from lagesh.models.modelfile import bundled_source

    for name, closed in (("2dof", ONE_DOF), ("1dof", TWO_DOF), ("dst7", ONE_DOF)):
        with pytest.raises(ValueError, match="is not of"):
            GearModel(bundled_source(name), closed)


# --- a model is a value: pickled by its source, rebuilt once per process ---------------

def _in_worker(model):
    """Runs in a spawned process: what arrived, and whether it is that process's one copy."""
    import os

    from lagesh.models import get_model

    compiled_on_arrival = model._compiled is not None
    A, _ = model.state_matrices(model.defaults())
    return {"pid": os.getpid(), "id": id(model), "name": model.name, "closed": model.closed,
            "compiled_on_arrival": compiled_on_arrival, "A": A,
            "registry": get_model(model.name) is model}


@pytest.mark.parametrize("which", ["1dof", "design_1dof.toml"])
def test_a_model_pickles_into_a_fresh_process(which):
    import multiprocessing
    import pickle
    from concurrent.futures import ProcessPoolExecutor
    from pathlib import Path

    from lagesh.models import get_model, load_model_file

    model = (get_model(which) if which == "1dof"
             else load_model_file(Path(__file__).parent / "model_files" / which))
    assert pickle.loads(pickle.dumps(model)) is model  # in this process: the same object
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        first = pool.submit(_in_worker, model).result(timeout=300)
        second = pool.submit(_in_worker, model).result(timeout=300)
    A, _ = model.state_matrices(model.defaults())
    for got in (first, second):
        assert got["name"] == model.name and got["closed"] == model.closed
        assert got["registry"]  # known there by its name, as the same object
        np.testing.assert_array_equal(got["A"], A)
    # One worker, one copy: built (and, for a file, compiled) once.
    assert first["pid"] == second["pid"] and first["id"] == second["id"]
    assert second["compiled_on_arrival"] or model.closed is not None
    assert model.closed == ("1dof" if which == "1dof" else None)
