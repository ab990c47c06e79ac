"""Measured modes against the model's: frequency and damping ratio with exact derivatives.

At each modal point's speed the model is linearised at its equilibrium
(A = ∂f/∂x there) and its modes are named as
:func:`~lagesh.analysis.stability.modes.identify_modes` names them ("yaw",
"lateral", …). A point with a ``mode`` name is matched to the mode of that
name, else to the oscillatory mode nearest in frequency. The derivative of
the eigenvalue is dλ/dθ = wᴴ (dA/dθ) v / (wᴴ v) (v, w right and left
eigenvectors), with dA/dθ exact: ∂J/∂θ plus Σₖ ∂J/∂xₖ · dx*ₖ/dθ, the shift of
the equilibrium dx*/dθ = −J⁻¹ ∂f/∂θ — all from the generated second
derivatives of :class:`~lagesh.analysis.fit.sensitivity.SensitivityParts`.
Frequency f = Im λ/2π (Hz), damping ratio ζ = −Re λ/|λ|.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from lagesh.analysis.fit.data import ModalPoint
from lagesh.analysis.fit.sensitivity import SensitivityParts
from lagesh.analysis.stability.modes import COORDINATE_NAMES, identify_modes
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

__all__ = ["modal_residuals"]

Array = NDArray[np.float64]


def _equilibrium(model: GearModel, values: dict[str, float]) -> Array:
    params = GearParameters(values, specs=model.parameters)
    x = np.asarray(model.equilibrium(params).x, dtype=float).reshape(-1)
    if not np.all(np.isfinite(x)):
        raise LageshInputError(f"the {model.name} model has no equilibrium at "
                               f"V = {values.get('V', math.nan):g} m/s with these parameters")
    return x


def modal_residuals(model: GearModel, parts: SensitivityParts, base: dict[str, float],
                    theta: Array, points: Sequence[ModalPoint],
                    ) -> tuple[Array, Array, Array, Array]:
    """Model minus measured frequency (Hz) and damping ratio at each point, and their
    derivatives by θ: (freq residuals (k,), damping residuals (k,), d freq (k, p),
    d damping (k, p))."""
    p = len(parts.free)
    df, dz = np.zeros((len(points), p)), np.zeros((len(points), p))
    rf, rz = np.zeros(len(points)), np.zeros(len(points))
    for k, pt in enumerate(points):
        values = dict(base)
        values.update({nm: float(v) for nm, v in zip(parts.free, theta)})
        values["V"] = pt.V
        x = _equilibrium(model, values)
        args = [values[nm] for nm in parts.names]
        _, J, F = parts.first(x, args)
        dJdx, _, dJdth = parts.second(x, args)
        A = np.asarray(J, dtype=float)
        lam, W, V = scipy.linalg.eig(A, left=True, right=True)
        j = _match(A, lam, model, pt)
        v, w = V[:, j], W[:, j]
        try:
            dxeq = -np.linalg.solve(A, np.asarray(F, dtype=float).T)  # (n, p)
        except np.linalg.LinAlgError:
            dxeq = np.zeros((model.n_states, p))
        dA = np.asarray(dJdth, dtype=float) + np.einsum("ijk,ka->aij", dJdx, dxeq)
        dlam = np.array([w.conj() @ dA[a] @ v for a in range(p)]) / (w.conj() @ v)
        L = lam[j]
        mag = abs(L)
        rf[k] = L.imag / (2 * math.pi) - pt.frequency_hz
        rz[k] = -L.real / mag - pt.damping_ratio
        df[k] = dlam.imag / (2 * math.pi)
        dmag = (L.real * dlam.real + L.imag * dlam.imag) / mag
        dz[k] = -(dlam.real * mag - L.real * dmag) / mag ** 2
    return rf, rz, df, dz


def _match(A: Array, lam: NDArray[np.complex128], model: GearModel, pt: ModalPoint) -> int:
    """Index of the eigenvalue (Im > 0) that the point measures: by its mode's name, else
    the nearest in frequency."""
    upper = [j for j in range(lam.size) if lam[j].imag > 0]
    if not upper:
        raise LageshInputError(f"modal point at V = {pt.V:g} m/s: the {model.name} model has "
                               "no oscillatory mode there")
    if pt.mode is not None:
        modes = identify_modes(A, model.coordinates, model.states)
        names = {COORDINATE_NAMES.get(m.coordinate, m.coordinate): m.pole for m in modes
                 if m.oscillatory}
        if pt.mode not in names:
            raise LageshInputError(f"modal point at V = {pt.V:g} m/s: mode {pt.mode!r}; "
                                   f"allowed: {', '.join(sorted(names))}")
        pole = names[pt.mode]
        return min(upper, key=lambda j: abs(lam[j] - pole))
    target = 2 * math.pi * pt.frequency_hz
    return min(upper, key=lambda j: abs(lam[j].imag - target))
