"""Stability of one or many operating points, by eigenvalues or Routh–Hurwitz."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.routh import routh_hurwitz, routh_hurwitz_columns
from lagesh.errors import LageshInputError
from lagesh.models import GearParameters, characteristic_coefficients, state_matrices
from lagesh.models.linear import characteristic_columns

Method = Literal["eigen", "routh"]
METHODS: tuple[Method, ...] = ("eigen", "routh")

#: Eigenvalues with |Re λ| ≤ MARGINAL_RTOL·max(1, |λ|max) are "on the axis": not stable.
MARGINAL_RTOL = 1e-9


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
    """Classify every operating point held (as arrays) in ``params``."""
    if check_method(method) == "routh":
        # One array per coefficient: never stacked into a (…, n+1) array,
        # whose short last axis numpy handles slowly.
        cols = characteristic_columns(model, params)
        r = routh_hurwitz_columns([np.broadcast_to(c, params.shape) for c in cols])
        unstable = r.rhp_roots + (r.zero_row | r.zero_pivot)
        return GridStability(r.stable, unstable.astype(np.int16), None)
    A, _ = state_matrices(model, params)
    ev = np.linalg.eigvals(A)
    re = ev.real
    band = marginal_band(ev)[..., None]
    unstable = np.sum(re >= -band, axis=-1).astype(np.int16)
    return GridStability(unstable == 0, unstable, re.max(axis=-1))


@dataclass(frozen=True)
class PointStability:
    """Eigen-analysis of one operating point."""

    model: str
    poles: NDArray[np.complex128]  #: sorted by real part, largest first
    stable: bool
    max_real: float  #: 1/s
    shimmy_frequency: float  #: Hz, of the least-damped oscillatory mode (nan if none)
    damping_ratio: float  #: of that mode (nan if none)
    routh_stable: bool

    @property
    def verdict(self) -> str:
        return "stable" if self.stable else "unstable"


def least_damped_mode(poles: NDArray[np.complex128]) -> tuple[float, float]:
    """(frequency in Hz, damping ratio) of the oscillatory pole with the largest real part."""
    osc = poles[poles.imag > 1e-9 * max(1.0, float(np.max(np.abs(poles))))]
    if osc.size == 0:
        return float("nan"), float("nan")
    p = osc[np.argmax(osc.real)]
    return float(abs(p.imag) / (2 * np.pi)), float(-p.real / abs(p))


def point_stability(model: str, params: GearParameters) -> PointStability:
    """Poles, verdict and shimmy frequency of one operating point (scalar params)."""
    if params.shape != ():
        raise LageshInputError("point_stability needs scalar parameters")
    A, _ = state_matrices(model, params)
    poles = np.linalg.eigvals(A)
    poles = poles[np.lexsort((-poles.imag, -poles.real))]
    band = float(marginal_band(poles))
    freq, zeta = least_damped_mode(poles)
    routh = routh_hurwitz(characteristic_coefficients(model, params))
    return PointStability(
        model=model,
        poles=poles,
        stable=bool(np.all(poles.real < -band)),
        max_real=float(poles.real.max()),
        shimmy_frequency=freq,
        damping_ratio=zeta,
        routh_stable=bool(routh.stable),
    )
