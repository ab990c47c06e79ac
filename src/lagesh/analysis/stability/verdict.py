"""Stability of one or many operating points, by eigenvalues or Routh–Hurwitz."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.modes import (
    Mode,
    identify_modes,
    least_damped_oscillatory,
    mode_of,
)
from lagesh.analysis.stability.routh import routh_hurwitz, routh_hurwitz_columns
from lagesh.errors import LageshInputError
from lagesh.models import (
    GearModel,
    GearParameters,
    characteristic_coefficients,
    characteristic_columns,
    fixed_values,
    get_model,
    spec,
    state_matrices,
)

Method = Literal["eigen", "routh"]
METHODS: tuple[Method, ...] = ("eigen", "routh")

#: The broad band of whole-grid classifications: |Re λ| ≤ MARGINAL_RTOL·max(1, |λ|max).
#: A grid point with a root inside it, and every single operating point, is judged by
#: :func:`eigen_bounds` (each eigenvalue against its own rounding error).
MARGINAL_RTOL = 1e-9
#: The rounding error of a state matrix's entries, in units of eps·n·|A| (each entry is
#: computed from the parameters in a few operations; the residual adds its own).
ROUNDING_FACTOR = 8.0
EPS = float(np.finfo(float).eps)
#: Routh–Hurwitz is trusted only up to this order (beyond it the characteristic
#: polynomial of a gear whose modes span decades cannot be judged in double precision) ...
ROUTH_MAX_ORDER = 8
#: ... and only where each root's real part exceeds this many times the rounding
#: error its coefficients allow (see :func:`routh_trust`).
ROUTH_SAFETY = 1e3
Verdict = Literal["stable", "unstable", "marginal"]
#: Largest |entry| of a state matrix analysed (its characteristic polynomial's
#: coefficients are products of up to n entries and must stay finite).
MAX_ENTRY = 1e150


def check_method(method: str) -> Method:
    """Return ``method`` if known, else raise with the allowed list."""
    if method not in METHODS:
        raise LageshInputError(f"unknown method {method!r}; allowed: {', '.join(METHODS)}")
    return method  # type: ignore[return-value]


def marginal_band(eigenvalues: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Half-width of the band around Re = 0 inside which a root counts as marginal."""
    return MARGINAL_RTOL * np.maximum(1.0, np.max(np.abs(eigenvalues), axis=-1))


def eigen_bounds(A: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Eigenvalues of state matrices (…, n, n) and a bound on each one's error.

    The bound is first-order and a posteriori: with right eigenvectors x_i, left ones
    y_i (rows of X⁻¹, so y_iᴴx_i = 1), residual r_i = A·x_i − λ_i·x_i and entries of A
    known to δ = ROUNDING_FACTOR·n·eps·|A|,

        |Δλ_i| ≤ |y_i|ᵀ·(|r_i| + δ·|x_i|).

    It measures each eigenvalue against what its own eigenvectors touch, so it does
    not change under a diagonal similarity (units of the states): a root of
    −4·10⁻⁶ 1/s beside one of −3·10⁸ 1/s (V → 0) is resolved, where a band
    relative to the largest |λ| would swallow it. Where the error discs of m
    eigenvalues overlap (a multiple root: eigenvectors nearly dependent) the Hölder
    bound ‖A‖·(δ/‖A‖)^(1/m) is used if larger. Non-finite matrices get nan eigenvalues and
    infinite bounds.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[-1]
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    A = np.where(valid[..., None, None], A, 0.0)
    with np.errstate(all="ignore"):
        w, X = np.linalg.eig(A)
        try:
            Y = np.linalg.inv(X)
        except np.linalg.LinAlgError:
            Y = np.linalg.pinv(X)
        R = A @ X - X * w[..., None, :]
        absA = np.abs(A)
        delta = ROUNDING_FACTOR * n * EPS * (absA @ np.abs(X))
        first = np.einsum("...ij,...ji->...i", np.abs(Y), np.abs(R) + delta)
        norm = np.sqrt(np.sum(absA**2, axis=(-2, -1)))[..., None] if n else 0.0
        # First-order theory holds while an eigenvalue's error disc holds no other
        # eigenvalue. Where m of them overlap (a multiple root, nearly dependent
        # eigenvectors) they can move by up to ‖A‖·(δ/‖A‖)^(1/m) (Hölder): the larger
        # of the two is used.
        first = np.where(np.isfinite(first), first, np.inf)
        tol = ROUNDING_FACTOR * n * EPS
        reach = np.maximum(first[..., :, None], first[..., None, :])
        cluster = np.sum(np.abs(w[..., :, None] - w[..., None, :]) <= reach, axis=-1)
        holder = norm * tol ** (1.0 / np.maximum(cluster, 1))
        err = np.where(cluster > 1, np.maximum(first, holder), first)
    w = np.where(valid[..., None], w, np.nan)
    err = np.where(valid[..., None] & np.isfinite(err), err, np.inf)
    return w, err


def eigen_verdicts(w: NDArray[np.complex128], err: NDArray[np.float64]
                   ) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
    """(surely unstable roots, marginal roots) of each spectrum from :func:`eigen_bounds`.

    A root is unstable when Re λ > its error bound, marginal when |Re λ| is within it:
    the sign of its real part cannot be told in double precision.
    """
    with np.errstate(invalid="ignore"):
        re = w.real
        unstable = np.sum(re > err, axis=-1).astype(np.int16)
        marginal = np.sum(~(re > err) & ~(re < -err), axis=-1).astype(np.int16)
    return unstable, marginal


def verdict_of(unstable: int, marginal: int) -> Verdict:
    """The one verdict: unstable if a root is surely in the right half-plane, else
    marginal if one is within its rounding error of the axis, else stable."""
    return "unstable" if unstable else "marginal" if marginal else "stable"


def routh_trust(coeffs: NDArray[np.float64], poles: NDArray[np.complex128],
                err: NDArray[np.float64]) -> str | None:
    """Why Routh–Hurwitz on ``coeffs`` cannot be trusted at this point (None: it can).

    The characteristic polynomial p(s) = Σ c_k s^(n−k) is a worse representation
    than the matrix: a root r moves by up to eps·Σ|c_k||r|^(n−k)/|p′(r)| when
    each coefficient is rounded. Where that (times :data:`ROUTH_SAFETY`) reaches
    |Re r| for some root r, no coefficient test can tell the root's side; above
    :data:`ROUTH_MAX_ORDER` states the eigenvalues are used whatever the check says.
    """
    n = poles.size
    if n > ROUTH_MAX_ORDER:
        return (f"{n} states: above {ROUTH_MAX_ORDER} a characteristic polynomial is too "
                "badly conditioned for a coefficient test; the eigenvalues decide")
    c = np.asarray(coeffs, dtype=float)
    if not np.all(np.isfinite(c)):
        return "the characteristic polynomial's coefficients overflow; the eigenvalues decide"
    if np.any(np.abs(poles.real) <= err):
        return "a root is within its rounding error of the axis: no test can decide"
    with np.errstate(all="ignore"):
        r = np.abs(poles)
        size = np.sum(np.abs(c)[None, :] * r[:, None] ** np.arange(n, -1, -1)[None, :], axis=1)
        diff = poles[:, None] - poles[None, :]
        np.fill_diagonal(diff, 1.0)
        dp = np.abs(np.prod(diff, axis=1)) * abs(c[0])
        moved = ROUTH_SAFETY * EPS * size / dp
    bad = ~(moved < np.abs(poles.real))
    if np.any(bad):
        k = int(np.argmax(np.where(bad, np.abs(poles), -1.0)))
        return (f"the characteristic polynomial cannot resolve the root {_root(poles[k])} "
                "(its coefficients' rounding moves it across the axis); the eigenvalues decide")
    return None


def _root(z: complex) -> str:
    return f"{z.real:+.4g}" + (f"{z.imag:+.4g}j" if z.imag else "") + " 1/s"


@dataclass(frozen=True)
class GridStability:
    """Stability of every point of a (broadcast) parameter grid."""

    stable: NDArray[np.bool_]
    unstable_roots: NDArray[np.int16]  #: roots with Re ≥ −band (eigen) / RHP roots (Routh)
    max_real: NDArray[np.float64] | None  #: largest real part, 1/s (eigen method only)


def grid_stability(model: str, params: GearParameters, method: str = "routh", *,
                   trusted: bool = False) -> GridStability:
    """Classify every operating point held (as arrays) in ``params``.

    A point where the model has no equilibrium (or its linearisation is not
    finite) is not stable and gets ``unstable_roots = -1``: not analysable.
    ``routh`` is refused (:class:`~.trust.RouthUntrusted`) where it is not
    trustworthy (:mod:`.trust`), unless the caller checked the request
    already (``trusted``).
    """
    if check_method(method) == "routh":
        if not trusted:
            from lagesh.analysis.stability.trust import require_routh

            require_routh(model, params)
        # One array per coefficient: never stacked into a (…, n+1) array,
        # whose short last axis numpy handles slowly.
        cols = [np.broadcast_to(c, params.shape) for c in characteristic_columns(model, params)]
        with np.errstate(all="ignore"):
            r = routh_hurwitz_columns(cols)
        unstable = (r.rhp_roots + (r.zero_row | r.zero_pivot)).astype(np.int16)
        valid = np.logical_and.reduce([np.isfinite(c) for c in cols])
        stable = r.stable & valid
        # Where the array met a zero (to its tolerance) the test cannot decide: on the
        # boundary itself, or where the polynomial's roots differ by many decades (V → 0).
        # There the eigenvalues decide, as for a single point.
        undecided = valid & (r.zero_row | r.zero_pivot)
        if np.any(undecided):
            A, _ = state_matrices(model, params)
            A = np.broadcast_to(A, params.shape + A.shape[-2:])[undecided]
            s_, u_, _ = classify_spectra(A)
            stable = stable.copy()
            stable[undecided] = s_
            unstable[undecided] = u_
        if not np.all(valid):
            unstable = np.where(valid, unstable, -1).astype(np.int16)
        return GridStability(stable, unstable, None)
    A, _ = state_matrices(model, params)
    return GridStability(*classify_spectra(A))


def classify_spectra(A: NDArray[np.float64], ev: NDArray[np.complex128] | None = None
                     ) -> tuple[NDArray[np.bool_], NDArray[np.int16], NDArray[np.float64]]:
    """(stable, roots not surely stable, largest real part) of state matrices (…, n, n):
    the eigenvalue map's classification, the same as :func:`point_stability`'s verdict.

    Every point is first judged against the broad band of :func:`marginal_band`
    (relative to its largest |λ|); a point with a root inside that band — near
    the axis, or beside a much larger root (V → 0) — is judged again by each
    root's own error bound (:func:`eigen_bounds`): stable when every real part is
    surely negative. ``ev`` are the eigenvalues if computed already. Non-finite
    matrices: not stable, −1 roots (not analysable), nan.
    """
    A = np.asarray(A, dtype=float)
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    if ev is None:
        with np.errstate(all="ignore"):
            ev = np.linalg.eigvals(np.where(valid[..., None, None], A, 0.0))
    re = ev.real
    band = marginal_band(ev)[..., None]
    unstable = np.sum(re >= -band, axis=-1).astype(np.int16)
    near = valid & np.any(np.abs(re) <= band, axis=-1)
    if np.any(near):
        w, err = eigen_bounds(A[near])
        surely, marginal = eigen_verdicts(w, err)
        unstable[near] = surely + marginal
    unstable = np.where(valid, unstable, -1).astype(np.int16)
    return (unstable == 0) & valid, unstable, np.where(valid, re.max(axis=-1), np.nan)


@dataclass(frozen=True)
class PointStability:
    """Eigen-analysis of one operating point, its modes named by what moves in them."""

    model: str
    poles: NDArray[np.complex128]  #: sorted by real part, largest first
    stable: bool  #: every eigenvalue's real part surely negative
    max_real: float  #: 1/s
    #: Routh–Hurwitz's verdict where it can be trusted, None where not (see ``routh_note``).
    routh_stable: bool | None
    modes: tuple[Mode, ...] = ()  #: least damped first (see :mod:`.modes`)
    equilibrium: dict[str, float] = field(default_factory=dict)  #: state → value there
    verdict: Verdict = "unstable"  #: "stable", "unstable" or "marginal" (eigenvalues decide)
    errors: NDArray[np.float64] | None = None  #: each pole's rounding-error bound, 1/s
    routh_note: str | None = None  #: why Routh–Hurwitz is not trusted here (None: it is)

    @property
    def marginal_roots(self) -> int:
        """Poles whose real part is within their own rounding error of 0."""
        if self.errors is None:
            return 0
        return int(np.sum(np.abs(self.poles.real) <= self.errors))

    def describe_verdict(self) -> str:
        """"stable", "unstable" or "marginal (…)" with the reason it cannot be decided."""
        if self.verdict != "marginal":
            return self.verdict
        k = self.marginal_roots
        return (f"marginal ({k} root{'s' if k != 1 else ''} within rounding error of the "
                "imaginary axis: stability cannot be decided in double precision)")

    @property
    def shimmy(self) -> Mode | None:
        """The yaw (ψ) mode: the shimmy mode."""
        return mode_of(self.modes)

    @property
    def least_damped(self) -> Mode | None:
        """The least-damped oscillatory mode, whichever coordinate moves in it."""
        return least_damped_oscillatory(self.modes)

    @property
    def shimmy_frequency(self) -> float:
        """Hz, of the yaw (shimmy) mode (nan if the yaw coordinate does not oscillate)."""
        return self.shimmy.frequency_hz if self.shimmy else math.nan

    @property
    def damping_ratio(self) -> float:
        """Of the yaw (shimmy) mode (nan if none)."""
        return self.shimmy.damping_ratio if self.shimmy else math.nan

    def describe_modes(self) -> str:
        """"yaw (ψ) mode 56.39 Hz, ζ = −0.0001" — and the least-damped one if it is another."""
        s, ld = self.shimmy, self.least_damped
        if s is None and ld is None:
            return "no oscillatory mode"
        text = s.describe() if s else "no oscillating yaw mode"
        if ld is not None and ld is not s:
            text += f"; least damped: {ld.describe()}"
        return text


def check_finite_point(A: NDArray[np.float64], params: GearParameters, model: str) -> None:
    """Refuse an operating point whose state matrix double precision cannot analyse."""
    with np.errstate(all="ignore"):
        size = float(np.max(np.abs(A))) if A.size else 0.0
    if np.isfinite(size) and size <= MAX_ENTRY:
        return
    extreme = [(n, v) for n, v in fixed_values(model, params).items()
               if v != 0 and not 1e-100 <= abs(v) <= 1e100]
    where = ("; extreme: " + ", ".join(f"{n} = {v:g} {spec(n, model).unit}" for n, v in extreme)
             if extreme else "")
    raise LageshInputError(
        f"at this operating point the state matrix has entries of size {size:.3g} — beyond "
        f"what double precision can analyse (allowed: entries up to {MAX_ENTRY:.0e}){where}; "
        "bring the parameters to physical magnitudes")


def point_stability(model: str, params: GearParameters) -> PointStability:
    """Equilibrium, poles, verdict and named modes of one operating point (scalar params)."""
    m = get_model(model)
    params = m.bind(params)
    if params.shape != ():
        raise LageshInputError("point_stability needs scalar parameters")
    with np.errstate(all="ignore"):
        lin = m.linearise(params)
    if not bool(lin.found):
        raise LageshInputError(no_equilibrium_message(m))
    A = lin.matrix()
    check_finite_point(A, params, m.name)
    modes = identify_modes(A, m.coordinates, m.states)
    poles, err = eigen_bounds(A)
    order = np.lexsort((-poles.imag, -poles.real))
    poles, err = poles[order], err[order]
    unstable, marginal = eigen_verdicts(poles, err)
    verdict = verdict_of(int(unstable), int(marginal))
    with np.errstate(all="ignore"):
        coeffs = np.asarray(characteristic_coefficients(m, params), dtype=float)
    note = routh_trust(coeffs, poles, err)
    routh_stable: bool | None = None
    if note is None:
        with np.errstate(all="ignore"):
            routh = routh_hurwitz(coeffs)
        routh_stable = bool(routh.stable)
        if routh_stable != (verdict == "stable"):
            why = (" (an entry of its array is zero to its tolerance)"
                   if bool(routh.zero_row | routh.zero_pivot) else "")
            note = (f"Routh–Hurwitz says {'stable' if routh_stable else 'not stable'}{why}, "
                    f"the eigenvalues (each outside its error bound) say {verdict}; "
                    "the eigenvalues decide")
            routh_stable = None
    return PointStability(
        model=m.name,
        poles=poles,
        stable=verdict == "stable",
        max_real=float(poles.real.max()),
        routh_stable=routh_stable,
        modes=modes,
        equilibrium=dict(zip(m.states, map(float, lin.x))),
        verdict=verdict,
        errors=err,
        routh_note=note,
    )


def no_equilibrium_message(m: GearModel) -> str:
    """Why there is no verdict: Newton found no equilibrium (from where it started)."""
    start = ", ".join(f"{s} = {v:g}" for s, v in m.source.equilibrium) or "the origin"
    return (f"the {m.name} model has no equilibrium at this operating point: Newton's method "
            f"from {start} did not converge (see the model file's [equilibrium] guesses)")
