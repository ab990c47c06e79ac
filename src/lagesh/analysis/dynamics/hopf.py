"""Hopf points along a swept parameter, and which way each one's cycles are born.

Where a complex pair of the equilibrium's eigenvalues crosses the imaginary
axis (from :func:`~lagesh.analysis.stability.critical.critical_values`), the
first Lyapunov coefficient l₁ (Kuznetsov's formula, with the multilinear
forms B and C taken as central differences of the *exact* Jacobian) says
whether it is *supercritical* (l₁ < 0: small stable cycles are born on the
side where the equilibrium is unstable) or *subcritical* (l₁ > 0: unstable
cycles on the stable side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.shooting import Flow
from lagesh.analysis.stability.critical import CriticalValues
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Step of the central differences of the Jacobian that give B and C (state units).
LYAPUNOV_STEP = 1e-4
#: Relative step of the central difference of d Re λ / dp.
SLOPE_STEP = 1e-6
#: |l₁| below this (relative to ω) is too close to zero to call the Hopf point either way.
DEGENERATE = 1e-9


@dataclass(frozen=True)
class HopfPoint:
    """Where a complex pair of the equilibrium crosses the imaginary axis."""

    value: float  #: of the swept parameter
    frequency_hz: float
    lyapunov_coefficient: float  #: first Lyapunov coefficient l₁ (normalised eigenvectors)
    stabilising: bool | None  #: the equilibrium becomes stable as p rises (None: a further mode)
    slope: float  #: d Re λ / dp of the crossing pair
    yaw: int  #: index of ψ in the states
    equilibrium: Array = field(repr=False)  #: (n,)
    eigenvector: CArray = field(repr=False)  #: q with A q = iω q, |q| = 1

    @property
    def cycle_side(self) -> int:
        """+1 when the small cycles are born for p above the Hopf point, −1 below
        (from the normal form: r² = −(d Re λ/dp)(p − p_H) / (ω l₁)); 0 if degenerate."""
        if self.criticality == "degenerate" or self.slope == 0:
            return 0
        return 1 if -self.slope / self.lyapunov_coefficient > 0 else -1

    def predicted_amplitude(self, value: float) -> float:
        """The ψ amplitude of the small cycle at ``value`` by the normal form
        (2 r |q_ψ|); nan on the side without cycles. Exact as ``value`` → p_H."""
        omega = 2 * math.pi * self.frequency_hz
        r2 = -self.slope * (value - self.value) / (omega * self.lyapunov_coefficient)
        if not r2 >= 0:
            return math.nan
        return 2 * math.sqrt(r2) * abs(self.eigenvector[self.yaw])

    @property
    def criticality(self) -> str:
        """"supercritical" (l₁ < 0), "subcritical" (l₁ > 0) or "degenerate" (l₁ ≈ 0)."""
        scale = 2 * math.pi * self.frequency_hz
        if abs(self.lyapunov_coefficient) <= DEGENERATE * max(scale, 1.0):
            return "degenerate"
        return "supercritical" if self.lyapunov_coefficient < 0 else "subcritical"

    def as_dict(self) -> dict[str, Any]:
        side = {1: "above", -1: "below", 0: None}[self.cycle_side]
        return {"value": self.value, "frequency_hz": self.frequency_hz,
                "criticality": self.criticality,
                "lyapunov_coefficient": self.lyapunov_coefficient, "cycles_born": side}



def _multilinear(flow: Flow, x: Array, p: float) -> tuple[Any, Any]:
    """B(u, v) and C(u, v, w) at x as functions of real vectors, by central differences
    of the exact Jacobian (second and third derivatives of f)."""
    h = LYAPUNOV_STEP

    def B(u: Array, v: Array) -> Array:
        return (flow.jacobian(x + h * u, p) - flow.jacobian(x - h * u, p)) @ v / (2 * h)

    def C(u: Array, v: Array, w: Array) -> Array:
        J = flow.jacobian
        return ((J(x + h * u + h * v, p) - J(x + h * u - h * v, p)
                 - J(x - h * u + h * v, p) + J(x - h * u - h * v, p)) @ w) / (4 * h * h)

    return B, C


def _complex(form: Any, *args: CArray) -> CArray:
    """A real multilinear form applied to complex vectors (expanded by linearity)."""
    parts = [(a.real, a.imag) for a in args]
    out = np.zeros(len(args[0]), dtype=complex)
    for choice in range(2 ** len(args)):
        vecs, power = [], 0
        for k, (re, im) in enumerate(parts):
            if choice >> k & 1:
                vecs.append(im)
                power += 1
            else:
                vecs.append(re)
        out += (1j ** power) * form(*vecs)
    return out


def first_lyapunov(A: Array, B: Any, C: Any, omega: float) -> tuple[float, CArray]:
    """l₁ at a Hopf point (Kuznetsov, Elements of Applied Bifurcation Theory, (3.20))
    and the normalised eigenvector q (A q = iω q)."""
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    k = int(np.argmin(np.abs(lam - 1j * omega)))
    q = V[:, k] / np.linalg.norm(V[:, k])
    lamT, W = np.linalg.eig(A.T)
    j = int(np.argmin(np.abs(lamT + 1j * omega)))
    pvec = W[:, j]
    pvec = pvec / np.conj(np.conj(pvec) @ q)  # ⟨p, q⟩ = p̄ᵀ q = 1
    qb = np.conj(q)
    I = np.eye(n)
    h11 = np.linalg.solve(A, _complex(B, q, qb))
    h20 = np.linalg.solve(2j * omega * I - A, _complex(B, q, q))
    c1 = (np.conj(pvec) @ _complex(C, q, q, qb) - 2 * (np.conj(pvec) @ _complex(B, q, h11.astype(complex)))
          + np.conj(pvec) @ _complex(B, qb, h20))
    return float(np.real(c1) / (2 * omega)), q


def hopf_points(model: GearModel, params: GearParameters, critical: CriticalValues,
                flow: Flow) -> tuple[HopfPoint, ...]:
    """Every Hopf crossing of the sweep, with its criticality."""
    out = []
    for c in (*critical.crossings, *critical.mode_crossings):
        if c.kind != "hopf":
            continue
        lin = model.linearise(params.replace(**{critical.name: c.value}))
        if not bool(lin.found):
            continue
        x = np.asarray(lin.x, dtype=float)
        A = lin.matrix()
        omega = 2 * math.pi * c.frequency_hz
        B, Cf = _multilinear(flow, x, c.value)
        l1, q = first_lyapunov(A, B, Cf, omega)
        stabilising = None if not c.changes_stability else c.direction == "stabilising"
        slope = _eigenvalue_slope(model, params, critical, c.value, omega)
        out.append(HopfPoint(c.value, c.frequency_hz, l1, stabilising, slope, flow.yaw, x, q))
    return tuple(sorted(out, key=lambda h: h.value))


def _eigenvalue_slope(model: GearModel, params: GearParameters, critical: CriticalValues,
                      value: float, omega: float) -> float:
    """d Re λ / dp of the pair crossing at iω, by a central difference."""
    h = SLOPE_STEP * max(abs(value), critical.hi - critical.lo)
    re = []
    for v in (value - h, value + h):
        lin = model.linearise(params.replace(**{critical.name: v}))
        lam = np.linalg.eigvals(lin.matrix())
        re.append(float(lam[int(np.argmin(np.abs(lam - 1j * omega)))].real))
    return (re[1] - re[0]) / (2 * h)

