"""Stability of one or many operating points, by eigenvalues or Routh–Hurwitz."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.modes import (
    Mode,
    identify_modes,
    least_damped_oscillatory,
    mode_of,
)
from lagesh.analysis.stability.routh import routh_hurwitz, routh_hurwitz_columns
from lagesh.analysis.stability.spectra import (
    MARGINAL_RTOL,
    MAX_ENTRY,
    Verdict,
    classify_spectra,
    eigen_bounds,
    eigen_verdicts,
    marginal_band,
    verdict_of,
)
from lagesh.analysis.stability.trust import (
    METHODS,
    Method,
    check_method,
    point_trust_note,
    require_routh,
)
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import characteristic_coefficients, fixed_values

#: Names other modules import from here (the eigenvalues' verdict is :mod:`.spectra`'s,
#: the choice of method :mod:`.trust`'s).
__all__ = [
    "MARGINAL_RTOL", "MAX_ENTRY", "METHODS", "GridStability", "Method", "PointStability",
    "Verdict", "check_finite_point", "check_method", "classify_spectra", "eigen_bounds",
    "eigen_verdicts", "grid_stability", "marginal_band", "no_equilibrium_message",
    "point_stability", "verdict_of",
]


@dataclass(frozen=True)
class GridStability:
    """Stability of every point of a (broadcast) parameter grid."""

    stable: NDArray[np.bool_]
    unstable_roots: NDArray[np.int16]  #: roots with Re ≥ −band (eigen) / RHP roots (Routh)
    max_real: NDArray[np.float64] | None  #: largest real part, 1/s (eigen method only)


def grid_stability(model: GearModel, params: GearParameters, method: str = "routh", *,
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
            require_routh(model, params)
        # One array per coefficient: never stacked into a (…, n+1) array,
        # whose short last axis numpy handles slowly.
        cols = [np.broadcast_to(c, params.shape) for c in model.characteristic_columns(params)]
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
            A, _ = model.state_matrices(params)
            A = np.broadcast_to(A, params.shape + A.shape[-2:])[undecided]
            s_, u_, _ = classify_spectra(A)
            stable = stable.copy()
            stable[undecided] = s_
            unstable[undecided] = u_
        if not np.all(valid):
            unstable = np.where(valid, unstable, -1).astype(np.int16)
        return GridStability(stable, unstable, None)
    A, _ = model.state_matrices(params)
    return GridStability(*classify_spectra(A))


@dataclass(frozen=True)
class PointStability:
    """Eigen-analysis of one operating point, its modes named by what moves in them."""

    model: GearModel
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


def check_finite_point(A: NDArray[np.float64], params: GearParameters,
                       model: GearModel) -> None:
    """Refuse an operating point whose state matrix double precision cannot analyse."""
    with np.errstate(all="ignore"):
        size = float(np.max(np.abs(A))) if A.size else 0.0
    if np.isfinite(size) and size <= MAX_ENTRY:
        return
    extreme = [(n, v) for n, v in fixed_values(model, params).items()
               if v != 0 and not 1e-100 <= abs(v) <= 1e100]
    where = ("; extreme: " + ", ".join(f"{n} = {v:g} {model.spec(n).unit}" for n, v in extreme)
             if extreme else "")
    raise LageshInputError(
        f"at this operating point the state matrix has entries of size {size:.3g} — beyond "
        f"what double precision can analyse (allowed: entries up to {MAX_ENTRY:.0e}){where}; "
        "bring the parameters to physical magnitudes")


def point_stability(model: GearModel, params: GearParameters) -> PointStability:
    """Equilibrium, poles, verdict and named modes of one operating point (scalar params)."""
    m = model
    params = m.bind(params)
    if params.shape != ():
        raise LageshInputError("point_stability needs scalar parameters")
    with np.errstate(all="ignore"):
        lin = m.linearise(params)
    if not bool(lin.found):
        raise LageshInputError(no_equilibrium_message(m))
    A = lin.matrix()
    check_finite_point(A, params, m)
    modes = identify_modes(A, m.coordinates, m.states)
    poles, err = eigen_bounds(A)
    order = np.lexsort((-poles.imag, -poles.real))
    poles, err = poles[order], err[order]
    unstable, marginal = eigen_verdicts(poles, err)
    verdict = verdict_of(int(unstable), int(marginal))
    with np.errstate(all="ignore"):
        coeffs = np.asarray(characteristic_coefficients(m, params), dtype=float)
    note = point_trust_note(coeffs, poles, err)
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
        model=m,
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
