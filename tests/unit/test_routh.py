"""Routh–Hurwitz against numpy's roots, including the classical special cases.

"Off the boundary" is defined the way Routh–Hurwitz sees a polynomial: in
the normalised variable (s rescaled so the coefficients are ≤ 1 and the
roots O(1)), a polynomial is clear when every root is clear of the
imaginary axis and numpy's RHP count does not change under coefficient
perturbations of 1e-8 (100 × the band in which lagesh calls an entry of the
Routh array zero). Polynomials that are not clear are not used: their
count is decided by rounding. The special-case families are built in exact
arithmetic (small integers times dyadic numbers), so their zero pivots and
zero rows are exact; their known factor's roots are counted by
construction and only the random cofactor is checked with numpy.
"""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lagesh.analysis.stability.routh import hurwitz_determinants, normalise, routh_hurwitz

PERTURBATION = 1e-8
CLEAR = 1e-6


def scaled_monic(coeffs) -> np.ndarray:
    """c_k / (c_0·ω₀^k) with ω₀ = max_k |c_k/c_0|^(1/k): same half-planes, O(1) roots."""
    c = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
    c = c / c[0]
    k = np.arange(1, c.size)
    w0 = (np.abs(c[1:]) ** (1.0 / k)).max(initial=0.0)
    return c / (w0 if w0 > 0 else 1.0) ** np.arange(c.size)


def rhp_if_clear(coeffs, perturbation: float = PERTURBATION) -> int:
    """numpy's RHP count; rejects the example unless the polynomial is clear."""
    c = scaled_monic(coeffs)
    n = c.size - 1
    if n == 0:
        return 0

    def count(poly):
        r = np.roots(poly)
        assume(np.all(np.abs(r.real) > CLEAR * np.maximum(1.0, np.abs(r))))
        return int(np.sum(r.real > 0))

    want = count(c)
    # every coefficient but the leading one moved by ±perturbation at once
    directions = np.random.default_rng(n).choice([-1.0, 1.0], size=(4, n + 1))
    directions[:, 0] = 0.0
    for d in directions:
        for sign in (1.0, -1.0):
            assume(count(c + sign * perturbation * d) == want)
    return want


coefficient = st.one_of(
    st.integers(-6, 6).map(float),
    st.tuples(st.sampled_from([1.0, -1.0]), st.floats(1e-3, 10.0)).map(lambda t: t[0] * t[1]),
)


@st.composite
def polynomials(draw, min_degree=1, max_degree=8):
    n = draw(st.integers(min_degree, max_degree))
    lead = draw(st.one_of(st.sampled_from([1.0, -1.0, 2.0, 0.5]),
                          st.floats(0.01, 10.0).map(lambda x: x * draw(st.sampled_from([1, -1])))))
    rest = draw(st.lists(coefficient, min_size=n, max_size=n))
    return np.array([lead, *rest])


small_int_poly = st.lists(st.integers(-5, 5).map(float), min_size=1, max_size=7).filter(
    lambda c: c[0] != 0
)
dyadic_square = st.sampled_from([1 / 16, 1 / 4, 1 / 2, 1.0, 2.0, 3.0, 4.0, 9.0, 16.0])


# --- random polynomials -------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(c=polynomials())
def test_rhp_count_matches_numpy_roots(c):
    want = rhp_if_clear(c)
    r = routh_hurwitz(c)
    assert int(r.rhp_roots) == want
    assert bool(r.stable) is (want == 0)
    # a stable polynomial has an all-positive first column (after making it monic)
    if want == 0:
        assert np.all(r.first_column > 0)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 8).flatmap(
    lambda n: st.lists(polynomials(n, n), min_size=2, max_size=12)))
def test_batch_equals_one_by_one(polys):
    # the vectorised special cases must not leak between polynomials
    batch = routh_hurwitz(np.array(polys))
    for i, c in enumerate(polys):
        one = routh_hurwitz(c)
        assert batch.rhp_roots[i] == one.rhp_roots
        assert batch.zero_row[i] == one.zero_row
        assert batch.zero_pivot[i] == one.zero_pivot
        assert batch.stable[i] == one.stable
    grid = routh_hurwitz(np.array(polys).reshape(len(polys), 1, -1))
    assert grid.rhp_roots.shape == (len(polys), 1)
    np.testing.assert_array_equal(grid.rhp_roots[:, 0], batch.rhp_roots)


@settings(max_examples=200, deadline=None)
@given(c=small_int_poly.filter(lambda c: len(c) >= 2))
def test_small_integer_polynomials(c):
    # sparse small-integer polynomials hit zero pivots all the time
    want = rhp_if_clear(c)
    r = routh_hurwitz(c)
    assert int(r.rhp_roots) == want
    assert bool(r.stable) is (want == 0)


# --- a zero first-column entry ------------------------------------------------


@st.composite
def zero_pivot_quartics(draw):
    """s⁴ + a·s³ + b·s² + a·b·s + d: c₁·c₂ = c₀·c₃, so the s² row starts with 0."""
    a = draw(st.sampled_from([1.0, 2.0, 0.5, 4.0, -1.0, -2.0, 0.25, 3.0]))
    b = draw(st.sampled_from([1.0, 2.0, 3.0, 0.25, -2.0, -0.5, 5.0]))
    d = draw(st.sampled_from([1.0, 3.0, -2.0, 0.5, 5.0, -0.25, 7.0]))
    return np.array([1.0, a, b, a * b, d])


def test_textbook_zero_pivot():
    # s⁴ + s³ + 2s² + 2s + 3: two RHP roots (a standard ε-method example)
    r = routh_hurwitz([1.0, 1.0, 2.0, 2.0, 3.0])
    assert int(r.rhp_roots) == 2
    assert bool(r.zero_pivot) and not r.stable


@settings(max_examples=150, deadline=None)
@given(c=zero_pivot_quartics())
def test_zero_pivot_quartics(c):
    # (s² + b)(s² + a·s) + d has no imaginary-axis root for d ≠ 0
    want = rhp_if_clear(c)
    r = routh_hurwitz(c)
    assert bool(r.zero_pivot)
    assert not r.stable
    assert int(r.rhp_roots) == want


@settings(max_examples=150, deadline=None)
@given(c=zero_pivot_quartics(), q=small_int_poly,
       log_scale=st.one_of(st.integers(-3, 3).map(float), st.floats(-3.0, 3.0)))
def test_zero_pivot_times_a_factor_and_rescaled(c, q, log_scale):
    """Embedded in higher degrees, and with s → λ·s (roots × 1/λ).

    With λ = 10^u the exact zero becomes a rounding-level pivot; it must
    still be recognised (the polynomial is never called stable).
    """
    p = np.polymul(c, q)
    lam = 10.0 ** log_scale
    scaled = p * lam ** np.arange(p.size)
    want = rhp_if_clear(p)
    for poly in (p, scaled, 1e-6 * scaled, 1e9 * scaled):
        r = routh_hurwitz(poly)
        assert not r.stable
        assert int(r.rhp_roots) == want


@settings(max_examples=100, deadline=None)
@given(lead=st.integers(1, 3).map(float), zeros=st.integers(1, 6), tail=small_int_poly)
def test_runs_of_zero_coefficients(lead, zeros, tail):
    # c₁ = c₂ = … = 0: pivots vanish over and over (multiplying by (s + a) cannot fix it)
    c = np.array([lead, *([0.0] * zeros), *tail])
    assume(c[-1] != 0)
    want = rhp_if_clear(c)
    r = routh_hurwitz(c)
    assert not r.stable
    assert int(r.rhp_roots) == want


# --- an all-zero row ------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(w2=dyadic_square, q=small_int_poly, sign=st.sampled_from([1.0, -1.0]))
def test_zero_row_from_symmetric_roots(w2, q, sign):
    """(s² + w²)·q has roots ±jw, (s² − r²)·q has roots ±r: a Routh row vanishes."""
    p = np.polymul([1.0, 0.0, sign * w2], q)
    want = (sign < 0) + rhp_if_clear(q, 1e-7)
    r = routh_hurwitz(p)
    assert bool(r.zero_row)
    assert not r.stable
    assert int(r.rhp_roots) == want


@settings(max_examples=100, deadline=None)
@given(w1=dyadic_square, w2=dyadic_square, q=small_int_poly,
       signs=st.tuples(st.sampled_from([1.0, -1.0]), st.sampled_from([1.0, -1.0])))
def test_two_symmetric_factors(w1, w2, q, signs):
    # includes repeated axis roots (w1 = w2) and quadruples
    p = np.polymul(np.polymul([1.0, 0.0, signs[0] * w1], [1.0, 0.0, signs[1] * w2]), q)
    want = (signs[0] < 0) + (signs[1] < 0) + rhp_if_clear(q, 1e-7)
    r = routh_hurwitz(p)
    assert bool(r.zero_row)
    assert not r.stable
    assert int(r.rhp_roots) == want


@settings(max_examples=60, deadline=None)
@given(q=small_int_poly, k=st.integers(1, 2))
def test_roots_at_the_origin(q, k):
    p = np.polymul(q, [1.0] + [0.0] * k)  # s^k · q
    want = rhp_if_clear(q, 1e-7)
    r = routh_hurwitz(p)
    assert not r.stable
    assert bool(r.zero_row)
    assert int(r.rhp_roots) == want


def test_textbook_zero_rows():
    # s⁵ + 2s⁴ + 24s³ + 48s² − 25s − 50 = (s² − 1)(s² + 25)(s + 2): one RHP root
    r = routh_hurwitz([1.0, 2.0, 24.0, 48.0, -25.0, -50.0])
    assert bool(r.zero_row) and int(r.rhp_roots) == 1 and not r.stable
    # s⁴ + 1: roots (±1 ± j)/√2, two in the RHP; its first row pair gives a zero row
    r = routh_hurwitz([1.0, 0.0, 0.0, 0.0, 1.0])
    assert int(r.rhp_roots) == 2 and not r.stable
    # s⁸ + 1: four RHP roots, and zero pivots inside the auxiliary polynomial
    r = routh_hurwitz([1.0, 0, 0, 0, 0, 0, 0, 0, 1.0])
    assert int(r.rhp_roots) == 4 and not r.stable
    # marginal: s² + 1, s, s(s + 1)
    for c in ([1.0, 0.0, 1.0], [1.0, 0.0], [1.0, 1.0, 0.0]):
        r = routh_hurwitz(c)
        assert int(r.rhp_roots) == 0 and not r.stable


# --- scale -----------------------------------------------------------------------


@st.composite
def polynomials_from_roots(draw, decades=(-2.0, 5.0)):
    """Roots with moduli 1e-2 … 1e5 (the shimmy models span 2 … 400 1/s and
    coefficients 1 … 1e12) and real parts clearly off the axis. The RHP count
    is known by construction, not from numpy."""
    n_pairs = draw(st.integers(0, 3))
    n_real = draw(st.integers(0 if n_pairs else 1, 3))
    roots = []
    for _ in range(n_pairs):
        mod = 10 ** draw(st.floats(*decades))
        angle = draw(st.floats(0.02, np.pi / 2 - 0.02))  # from the imaginary axis
        side = draw(st.sampled_from([1.0, -1.0]))
        z = mod * complex(side * np.sin(angle), np.cos(angle))
        roots += [z, z.conjugate()]
    for _ in range(n_real):
        roots.append(draw(st.sampled_from([1.0, -1.0])) * 10 ** draw(st.floats(*decades)))
    # no pair ±z (that would be a genuine zero row)
    for i, z in enumerate(roots):
        for y in roots[i + 1:]:
            assume(abs(z + y) > 1e-3 * max(abs(z), abs(y)))
    rhp = sum(1 for z in roots if z.real > 0)
    return np.real(np.poly(roots)), rhp


@settings(max_examples=200, deadline=None)
@given(data=polynomials_from_roots(), gain=st.floats(-6.0, 12.0), log_lam=st.floats(-3.0, 3.0))
def test_scale_invariance(data, gain, log_lam):
    c, rhp = data
    lam = 10.0 ** log_lam
    variants = [c, c * 10.0 ** gain, -c, c * lam ** np.arange(c.size)]
    results = [routh_hurwitz(v) for v in variants]
    for r in results:
        assert int(r.rhp_roots) == rhp
        assert bool(r.stable) is (rhp == 0)
        assert not r.zero_pivot and not r.zero_row


def test_normalise_bounds_coefficients():
    c = np.array([2.0, 7.7e2, 2.6e5, 9.3e7, 3.6e9, 8.6e11])  # like the 2-DOF model
    n = normalise(c)
    assert n[0] == 1.0
    assert np.all(np.abs(n) <= 1.0 + 1e-12)
    assert np.max(np.abs(n[1:])) == pytest.approx(1.0)
    # same roots up to the scale ω₀
    r_c = np.sort(np.abs(np.roots(c)))
    r_n = np.sort(np.abs(np.roots(n)))
    ratio = r_c / r_n
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-8)


def test_leading_zero_is_an_error():
    with pytest.raises(ValueError, match="leading"):
        routh_hurwitz([0.0, 1.0, 2.0])


@settings(max_examples=100, deadline=None)
@given(data=polynomials_from_roots(decades=(-1.0, 1.0)))
def test_hurwitz_determinants_agree(data):
    # determinants in floating point: only for roots within two decades (with
    # moduli 1e-2 … 1e5 the minors underflow to ~1e-59 and lose their sign)
    c, rhp = data
    assume(c.size > 2)
    d = hurwitz_determinants(c)
    assert bool(np.all(d > 0)) is (rhp == 0)
