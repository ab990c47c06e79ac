"""Describing functions: limit cycles predicted by harmonic balance of one harmonic.

The engineering method of the field (Somieski 1997): a limit cycle of ψ-amplitude ``a`` is
assumed to be one harmonic, ``x(θ) = x_eq + Re(X e^{iθ})`` with ``X_ψ = a`` (real: it fixes
the phase), and every nonlinearity of the model is replaced by its first-harmonic gain. It is
done numerically for ANY model file, on the model's compiled (vectorised) right-hand side —
no element has to be recognised: the first harmonic of f along the assumed motion,

    F1(X) = (1/π) ∫₀^{2π} f(x_eq + Re(X e^{iθ})) e^{-iθ} dθ     (``samples`` points, trapezoid),

is what the quasi-linear system must reproduce. The *describing matrix* N(X) is the
equilibrium's state matrix A₀ corrected along the oscillation's shape so that N·X = F1(X)
exactly (A₀ + (F1 − A₀X)Xᴴ/XᴴX; along X it acts as every element's describing-function
gain would — for a saturation of ψ alone, N·X is A₀·X with k replaced by k·N_sat(a) — and
only its critical eigenpair carries meaning), and the shape is its own critical
eigenvector: the pair (λ, v), v_ψ = 1, with

    F1(a·v) = λ·a·v                                              (2n real equations)

is solved by Newton's method at each amplitude, warm-started from the amplitude before (the
first from the linearisation's critical eigenpair), vectorised over every sweep value at
once. ``Re λ(a)`` is the growth rate of an oscillation of amplitude ``a``: a limit cycle is
predicted where it crosses zero (frequency ``Im λ/2π``), stable where it falls through zero
(d Re λ/da < 0: a larger oscillation decays, a smaller one grows), unstable where it rises.
Crossings are bracketed on the amplitude grid and refined by the secant method to
``amplitude_tolerance``. Where Re λ keeps one sign over the grid no prediction is made and
the searched range is reported. The sweep, the predicted cycles, their folds and Hopf points
are :mod:`lagesh.analysis.dynamics.describing_sweep`'s.

Limits of the method (stated with every result): one harmonic only; the mean (bias) of the
motion is kept at the equilibrium (exact for a model symmetric in ψ, as the bundled ones are);
the amplitude is that of the first harmonic of ψ (continuation reports max ψ − ψ_eq).
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

__all__ = [
    "DescribingSettings", "describing_matrix", "first_harmonic", "quasi_linear_eigen",
    "solve_at",
]


@dataclass(frozen=True)
class DescribingSettings:
    """Amplitude grid and tolerances of a describing-function prediction."""

    amplitude_lo: float = 1e-4  #: smallest ψ amplitude searched (rad)
    amplitude_hi: float = 0.3  #: largest (rad)
    amplitudes: int = 80  #: grid points, geometrically spaced
    samples: int = 256  #: θ samples per period for the first harmonic
    residual_tolerance: float = 1e-9  #: |F1/a − λv| relative to |λ|·|v| at a converged point
    amplitude_tolerance: float = 1e-7  #: relative, of a refined crossing
    max_iterations: int = 30  #: Newton steps per amplitude

    def __post_init__(self) -> None:
        if not (0 < self.amplitude_lo < self.amplitude_hi and math.isfinite(self.amplitude_hi)):
            raise LageshInputError(
                f"amplitudes must be 0 < LO < HI, got {self.amplitude_lo:g}:{self.amplitude_hi:g}")
        if not 4 <= self.amplitudes <= 2000:
            raise LageshInputError(f"amplitudes needs 4 to 2000 points, got {self.amplitudes}")
        if not 16 <= self.samples <= 4096:
            raise LageshInputError(f"samples must be 16 to 4096, got {self.samples}")

    @property
    def grid(self) -> Array:
        return np.geomspace(self.amplitude_lo, self.amplitude_hi, self.amplitudes)


#: The defaults.
DEFAULT_SETTINGS = DescribingSettings()


# -- the first harmonic ----------------------------------------------------------------------
def model_arguments(model: GearModel, params: GearParameters, extra_dims: int) -> list[Any]:
    return [np.asarray(v, dtype=float).reshape(np.shape(v) + (1,) * extra_dims)
            for v in model.bind(params).as_dict().values()]


def first_harmonic(model: GearModel, args: list[Any], x_eq: Array, X: CArray,
                   samples: int = 256) -> CArray:
    """F1 = (1/π)∫ f(x_eq + Re(X e^{iθ})) e^{-iθ} dθ for X (…, n) complex, x_eq (…, n);
    ``args``: the model's parameters, each broadcasting with (…, 1). (Real arithmetic
    throughout: x = x_eq + Re X cos θ − Im X sin θ, and each right-hand side's samples
    times the (N, 2) matrix of cos θ, −sin θ.)"""
    theta = 2 * np.pi * np.arange(samples) / samples
    c, s = np.cos(theta), np.sin(theta)
    x = x_eq[..., None] + X.real[..., None] * c - X.imag[..., None] * s  # (…, n, N)
    with np.errstate(all="ignore"):
        out = model.compiled.rhs(*np.moveaxis(x, -2, 0), *args, 0.0)
    W = (2.0 / samples) * np.stack([c, -s], axis=-1)  # (N, 2)
    shape = x.shape[:-2] + (samples,)
    F = np.stack([np.broadcast_to(np.asarray(v, dtype=float), shape) @ W for v in out], -2)
    return F[..., 0] + 1j * F[..., 1]


def describing_matrix(A0: Array, X: CArray, F1: CArray) -> CArray:
    """N(X) = A₀ + (F1 − A₀X)Xᴴ/XᴴX: the state matrix that maps X to its first harmonic."""
    r = F1 - np.einsum("...ij,...j->...i", A0, X)
    return A0 + r[..., :, None] * X.conj()[..., None, :] / np.sum(abs(X) ** 2, -1)[..., None, None]


# -- the nonlinear eigenproblem F1(a v) = λ a v --------------------------------------------
def linear_critical(A: Array, k: int) -> tuple[CArray, CArray]:
    """The oscillatory eigenpair of largest real part of each A (…, n, n), v_k = 1."""
    w, V = np.linalg.eig(A)
    score = np.where(w.imag > 1e-9, w.real, -np.inf)
    j = np.argmax(score, axis=-1)
    lam = np.take_along_axis(w, j[..., None], -1)[..., 0]
    v = np.take_along_axis(V, j[..., None, None], -1)[..., 0]
    return lam, v / v[..., k: k + 1]


def _residual(model: GearModel, args: list[Any], x_eq: Array, a: Array, v: CArray,
              lam: CArray, samples: int) -> CArray:
    F1 = first_harmonic(model, args, x_eq, a[..., None] * v, samples)
    return F1 / a[..., None] - lam[..., None] * v


def _pack(v: CArray, lam: CArray, k: int) -> Array:
    others = np.delete(v, k, axis=-1)
    return np.concatenate([others.real, others.imag, lam.real[..., None], lam.imag[..., None]], -1)


def _unpack(u: Array, n: int, k: int) -> tuple[CArray, CArray]:
    m = n - 1
    others = u[..., :m] + 1j * u[..., m: 2 * m]
    v = np.insert(others, k, 1.0, axis=-1)
    return v, u[..., 2 * m] + 1j * u[..., 2 * m + 1]


def _jacobian(model: GearModel, args_j: list[Any], x_eq: Array, a: Array, u: Array, g: Array,
              v: CArray, n: int, k: int, samples: int) -> Array:
    """∂g/∂u (…, 2n, 2n) of the packed residual g at u: the 2(n − 1) columns of v's free
    entries by forward differences (all perturbations in one evaluation), the two of λ
    exactly (∂G/∂λ = −v: G is linear in λ)."""
    m = 2 * (n - 1)
    h = 1e-7 * np.maximum(abs(u[..., :m]), 1.0)  # (…, m)
    up = np.broadcast_to(u, (m,) + u.shape).copy()  # (m, …, 2n)
    up[..., :m] += np.einsum("ij,...j->i...j", np.eye(m), h)
    vp, lp = _unpack(up, n, k)
    Gp = _residual(model, [np.broadcast_to(x, (m,) + x.shape) if np.ndim(x) else x
                           for x in args_j],
                   np.broadcast_to(x_eq, (m,) + x_eq.shape),
                   np.broadcast_to(a, (m,) + a.shape), vp, lp, samples)
    gp = np.concatenate([Gp.real, Gp.imag], -1)  # (m, …, 2n)
    J = np.empty(u.shape + (2 * n,))
    J[..., :m] = np.moveaxis((gp - g[None]) / np.moveaxis(h, -1, 0)[..., None], 0, -1)
    J[..., m] = np.concatenate([-v.real, -v.imag], -1)
    J[..., m + 1] = np.concatenate([v.imag, -v.real], -1)
    return J


CHORD_STEPS = 3  #: Newton steps per Jacobian (the chord method between)


def solve_at(model: GearModel, args: list[Any], x_eq: Array, a: Array, v: CArray, lam: CArray,
             settings: DescribingSettings, k: int) -> tuple[CArray, CArray, NDArray[np.bool_]]:
    """Newton's method (forward-difference Jacobian, all perturbations in one evaluation,
    renewed every ``CHORD_STEPS`` steps) for F1(a v)/a = λ v at every point; returns v, λ
    and the converged mask."""
    v, lam, ok, _ = solve_chord(model, args, x_eq, a, v, lam, settings, k)
    return v, lam, ok


def solve_chord(model: GearModel, args: list[Any], x_eq: Array, a: Array, v: CArray,
                lam: CArray, settings: DescribingSettings, k: int, jacobian: Array | None = None
                ) -> tuple[CArray, CArray, NDArray[np.bool_], Array | None]:
    """:func:`solve_at`, starting from ``jacobian`` (that of the amplitude before, say) if
    given — the first fresh one is then made at step ``CHORD_STEPS`` — and returning the
    Jacobians last used with v, λ and the converged mask. Each step evaluates only the
    points not yet converged (a point's steps are its own: the same whichever others are
    solved with it); a point whose residual is not finite is dropped (not converged)."""
    n = v.shape[-1]
    u0 = _pack(v, lam, k)
    P = u0.shape[:-1]
    M = int(np.prod(P))
    u = u0.reshape(M, 2 * n).copy()
    a_f = np.broadcast_to(a, P).reshape(M)
    xe = np.broadcast_to(x_eq, P + (n,)).reshape(M, n)
    args_f = [np.broadcast_to(x, P + (1,)).reshape(M, 1) if np.ndim(x) else x for x in args]
    Jm = None if jacobian is None else jacobian.reshape(M, 2 * n, 2 * n).copy()
    converged = np.zeros(M, dtype=bool)
    act = np.arange(M)
    for it in range(settings.max_iterations):
        args_a = [x[act] if np.ndim(x) else x for x in args_f]
        vv, ll = _unpack(u[act], n, k)
        G = _residual(model, args_a, xe[act], a_f[act], vv, ll, settings.samples)
        g = np.concatenate([G.real, G.imag], -1)
        scale = np.maximum(abs(ll), 1.0) * np.sqrt(np.sum(abs(vv) ** 2, -1))
        err = np.sqrt(np.sum(g ** 2, -1)) / scale
        done = err <= settings.residual_tolerance
        converged[act[done]] = True
        keep = ~done & np.isfinite(err)
        if not keep.any():
            break
        act, g, vv = act[keep], g[keep], vv[keep]
        args_a = [x[keep] if np.ndim(x) else x for x in args_a]
        if Jm is None or (it % CHORD_STEPS == 0 and (it or jacobian is None)):
            # a fresh Jacobian; the steps between reuse it (chord)
            if Jm is None:
                Jm = np.full((M, 2 * n, 2 * n), np.nan)
            Jm[act] = _jacobian(model, args_a, xe[act], a_f[act], u[act], g, vv, n, k,
                                settings.samples)
        J = Jm[act]
        with np.errstate(all="ignore"):
            try:
                du = np.linalg.solve(J, -g[..., None])[..., 0]
            except np.linalg.LinAlgError:
                du = np.stack([np.linalg.lstsq(Ji, -r, rcond=None)[0]
                               for Ji, r in zip(J, g)])
        u[act] += np.where(np.isfinite(du), du, 0.0)
    v, lam = _unpack(u.reshape(P + (2 * n,)), n, k)
    ok = converged.reshape(P) & np.isfinite(lam)
    return v, lam, ok, None if Jm is None else Jm.reshape(P + (2 * n, 2 * n))


def quasi_linear_eigen(model: GearModel, params: GearParameters, amplitudes: Array,
                       settings: DescribingSettings = DEFAULT_SETTINGS
                       ) -> Generator[float, None, tuple[CArray, CArray, Array, Array,
                                                         NDArray[np.bool_]]]:
    """Critical λ(a) and shape v(a) at every point of ``params`` (shape S) and amplitude:
    yields the fraction done; returns λ (S…, A), v (S…, A, n), the linear λ (S…), x_eq,
    and the converged mask (S…, A). Points not converged are NaN."""
    k = model.states.index("psi") if "psi" in model.states else 0
    eq = model.equilibrium(params)
    A0, _ = model.state_matrices(params)
    lam0, v0 = linear_critical(A0, k)
    shape = lam0.shape
    x_eq = np.broadcast_to(eq.x, shape + (model.n_states,))
    args = model_arguments(model, params, 1)
    lam_out = np.full(shape + (amplitudes.size,), np.nan + 0j)
    v_out = np.full(shape + (amplitudes.size, model.n_states), np.nan + 0j)
    ok_out = np.zeros(shape + (amplitudes.size,), dtype=bool)
    v, lam = v0, lam0
    prev: tuple[CArray, CArray, float] | None = None  # the solution before, for a predictor
    jac: Array | None = None  # the Jacobian of the amplitude before (chord across amplitudes)
    for j, a in enumerate(amplitudes):
        aa = np.full(shape, float(a))
        vg, lg = v, lam
        if prev is not None:  # linear extrapolation in log a from the two amplitudes before
            t = math.log(a / amplitudes[j - 1]) / math.log(amplitudes[j - 1] / prev[2])
            vg, lg = v + t * (v - prev[0]), lam + t * (lam - prev[1])
        v1, lam1, ok, jac = solve_chord(model, args, x_eq, aa, vg, lg, settings, k, jac)
        prev = (v, lam, float(amplitudes[j - 1])) if j else None
        lam_out[..., j] = np.where(ok, lam1, np.nan)
        v_out[..., j, :] = np.where(ok[..., None], v1, np.nan)
        ok_out[..., j] = ok
        v = np.where(ok[..., None], v1, v)  # warm start (a point that failed keeps its last)
        lam = np.where(ok, lam1, lam)
        yield (j + 1) / amplitudes.size
    return lam_out, v_out, lam0, x_eq, ok_out
