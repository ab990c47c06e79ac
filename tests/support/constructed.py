"""Linear gear-sized models whose eigenvalues are known by construction.

A = T·B(V, e)·T⁻¹ with B block diagonal: one 2×2 block per mode,
[[σ_k, ω_k], [−ω_k, σ_k]], σ_k = ω_k·(−ζ_k + α_k·V/V_ref + β_k·e/e_ref),
frequencies log-spaced over 1–60 Hz (a real gear's spread), and T a random
well-conditioned similarity (orthogonal × diagonal scaling, κ(T) ≤ ``kappa``).
A is affine in V and e, so the model file is written with plain numbers:
x_i' = Σ_j (a0_ij + a1_ij·V + a2_ij·e)·x_j. The eigenvalues at every
(V, e) are σ_k ± iω_k exactly: every verdict can be checked.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

V_REF, E_REF = 200.0, 0.3
_UNNAMED = itertools.count()


@dataclass(frozen=True)
class ConstructedModel:
    n: int
    omega: np.ndarray  #: (m,) rad/s
    zeta: np.ndarray  #: (m,)
    alpha: np.ndarray  #: (m,)
    beta: np.ndarray  #: (m,)
    A0: np.ndarray
    A1: np.ndarray  #: ∂A/∂V
    A2: np.ndarray  #: ∂A/∂e
    name: str

    def real_parts(self, V, e):
        """σ_k at (V, e): shape broadcast(V, e) + (m,)."""
        V = np.asarray(V, dtype=float)[..., None]
        e = np.asarray(e, dtype=float)[..., None]
        return self.omega * (-self.zeta + self.alpha * V / V_REF + self.beta * e / E_REF)

    def stable(self, V, e):
        return np.all(self.real_parts(V, e) < 0, axis=-1)

    def near_boundary(self, V, e, rtol=1e-3):
        """Points whose verdict a move of any real part by rtol·ω (its mode's frequency)
        could change: not surely stable and not surely unstable."""
        s = self.real_parts(V, e) / self.omega
        return ~np.all(s < -rtol, axis=-1) & ~np.any(s > rtol, axis=-1)

    def eigenvalues(self, V, e):
        s = self.real_parts(V, e)
        return np.concatenate([s + 1j * self.omega, s - 1j * self.omega], axis=-1)

    def matrix(self, V, e):
        return self.A0 + V * self.A1 + e * self.A2

    def text(self) -> str:
        states = [f"x{i}" for i in range(self.n)]
        lines = [
            "[model]", f'name = "{self.name}"',
            f'title = "constructed linear model, {self.n} states, known eigenvalues"',
            "states = [" + ", ".join(f'"{s}"' for s in states) + "]", "",
            "[parameters]",
            'V = { default = 50.0, unit = "m/s", description = "speed", min = -1e6, max = 1e6 }',
            'e = { default = 0.1, unit = "m", description = "caster", min = -1e6, max = 1e6 }',
            "", "[equations]",
        ]
        for i in range(self.n):
            terms = [f"({float(self.A0[i, j])!r} + {float(self.A1[i, j])!r}*V + {float(self.A2[i, j])!r}*e)*x{j}"
                     for j in range(self.n)]
            lines.append(f'x{i} = "' + " + ".join(terms) + '"')
        return "\n".join(lines) + "\n"

    def write(self, folder: Path) -> Path:
        path = Path(folder) / f"{self.name}.toml"
        path.write_text(self.text())
        return path


def constructed_model(n: int, seed: int = 0, kappa: float = 30.0,
                      name: str | None = None) -> ConstructedModel:
    """A model of ``n`` (even) states: m = n/2 modes between 1 and 60 Hz; several of them
    cross the axis inside V ∈ [0, 200] m/s, e ∈ [−0.3, 0.3] m."""
    if n % 2:
        raise ValueError("n must be even (2×2 mode blocks)")
    rng = np.random.default_rng(seed)
    m = n // 2
    omega = 2 * np.pi * np.geomspace(1.0, 60.0, m)
    zeta = rng.uniform(0.01, 0.05, m)
    alpha = rng.uniform(-0.05, 0.04, m)
    beta = rng.uniform(-0.04, 0.04, m)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    scale = np.geomspace(1.0, kappa, n)
    rng.shuffle(scale)
    T = Q * scale  # Q·diag(scale): κ(T) = kappa
    Tinv = np.linalg.inv(T)

    def blocks(diag, off):
        B = np.zeros((n, n))
        for k in range(m):
            i = 2 * k
            B[i, i] = B[i + 1, i + 1] = diag[k]
            B[i, i + 1], B[i + 1, i] = off[k], -off[k]
        return B

    B0 = blocks(-omega * zeta, omega)
    B1 = blocks(omega * alpha / V_REF, np.zeros(m))
    B2 = blocks(omega * beta / E_REF, np.zeros(m))
    A0, A1, A2 = (T @ B @ Tinv for B in (B0, B1, B2))
    # A model file's name is known process-wide once opened: unnamed models get a name of
    # their own, so tests in one process (or one xdist worker) never clash.
    return ConstructedModel(n, omega, zeta, alpha, beta, A0, A1, A2,
                            name or f"constructed{n}-{seed}-{next(_UNNAMED)}")
