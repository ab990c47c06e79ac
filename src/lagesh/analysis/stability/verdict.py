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

#: Eigenvalues with |Re λ| ≤ MARGINAL_RTOL·max(1, |λ|max) are "on the axis": not stable.
MARGINAL_RTOL = 1e-9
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


@dataclass(frozen=True)
class GridStability:
    """Stability of every point of a (broadcast) parameter grid."""

    stable: NDArray[np.bool_]
    unstable_roots: NDArray[np.int16]  #: roots with Re ≥ −band (eigen) / RHP roots (Routh)
    max_real: NDArray[np.float64] | None  #: largest real part, 1/s (eigen method only)


def grid_stability(model: str, params: GearParameters, method: str = "routh") -> GridStability:
    """Classify every operating point held (as arrays) in ``params``.

    A point where the model has no equilibrium (or its linearisation is not
    finite) is not stable and gets ``unstable_roots = -1``: not analysable.
    """
    if check_method(method) == "routh":
        # One array per coefficient: never stacked into a (…, n+1) array,
        # whose short last axis numpy handles slowly.
        cols = [np.broadcast_to(c, params.shape) for c in characteristic_columns(model, params)]
        with np.errstate(all="ignore"):
            r = routh_hurwitz_columns(cols)
        unstable = (r.rhp_roots + (r.zero_row | r.zero_pivot)).astype(np.int16)
        valid = np.logical_and.reduce([np.isfinite(c) for c in cols])
        if not np.all(valid):
            unstable = np.where(valid, unstable, -1).astype(np.int16)
        return GridStability(r.stable & valid, unstable, None)
    A, _ = state_matrices(model, params)
    valid = np.all(np.isfinite(A), axis=(-2, -1))
    ev = np.linalg.eigvals(np.where(valid[..., None, None], A, 0.0))
    re = ev.real
    band = marginal_band(ev)[..., None]
    unstable = np.sum(re >= -band, axis=-1).astype(np.int16)
    unstable = np.where(valid, unstable, -1).astype(np.int16)
    return GridStability((unstable == 0) & valid, unstable,
                         np.where(valid, re.max(axis=-1), np.nan))


@dataclass(frozen=True)
class PointStability:
    """Eigen-analysis of one operating point, its modes named by what moves in them."""

    model: str
    poles: NDArray[np.complex128]  #: sorted by real part, largest first
    stable: bool
    max_real: float  #: 1/s
    routh_stable: bool
    modes: tuple[Mode, ...] = ()  #: least damped first (see :mod:`.modes`)
    equilibrium: dict[str, float] = field(default_factory=dict)  #: state → value there

    @property
    def verdict(self) -> str:
        return "stable" if self.stable else "unstable"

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
    poles = np.linalg.eigvals(A)
    poles = poles[np.lexsort((-poles.imag, -poles.real))]
    band = float(marginal_band(poles))
    routh = routh_hurwitz(characteristic_coefficients(m, params))
    return PointStability(
        model=m.name,
        poles=poles,
        stable=bool(np.all(poles.real < -band)),
        max_real=float(poles.real.max()),
        routh_stable=bool(routh.stable),
        modes=modes,
        equilibrium=dict(zip(m.states, map(float, lin.x))),
    )


def no_equilibrium_message(m: GearModel) -> str:
    """Why there is no verdict: Newton found no equilibrium (from where it started)."""
    start = ", ".join(f"{s} = {v:g}" for s, v in m.source.equilibrium) or "the origin"
    return (f"the {m.name} model has no equilibrium at this operating point: Newton's method "
            f"from {start} did not converge (see the model file's [equilibrium] guesses)")
