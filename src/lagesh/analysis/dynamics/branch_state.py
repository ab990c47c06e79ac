"""One converged cycle of a branch in its unknowns (:class:`_State`), one direction of a
continuation (:class:`_Run`), and the bifurcations between two neighbouring cycles
(:func:`_crossings`: fold, period doubling, torus, branch point from the Floquet
multipliers) — shared by :mod:`~lagesh.analysis.dynamics.branch`,
:mod:`~lagesh.analysis.dynamics.branch_dense` and
:mod:`~lagesh.analysis.dynamics.period_doubling`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from lagesh.analysis.dynamics.branch_types import FLOQUET_BAND, SpecialPoint

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclass
class _Run:
    """One direction of a continuation: its cycles, special points and why it stopped."""

    points: list[_State]
    special: list[SpecialPoint]
    ends: str
    ends_at: float | None = None
    closed: bool = False



@dataclass
class _State:
    """A converged cycle in the unknowns X = (x₀, T, p) and its derived quantities."""

    X: Array
    tangent: Array  #: unit tangent of the branch (weighted norm), along the continuation
    multipliers: CArray  #: the trivial one first
    amplitude: float
    offset: Array  #: x₀ minus the equilibrium at p: flips where the branch passes a Hopf point
    jm: Array | None = None  #: the Newton matrix at the cycle (for the chord corrections)
    dense: bool = False  #: filled in between converged cycles (:meth:`BranchFollower.densify`)
    #: max |ψ(t) − ψ(t + T/2)| over the samples: on a period-doubled branch, how far its cycle
    #: is from going twice round a cycle of half its period (0 where it has collapsed onto one)
    half_gap: float = math.nan

    @property
    def x0(self) -> Array:
        return self.X[:-2]

    @property
    def T(self) -> float:
        return float(self.X[-2])

    @property
    def p(self) -> float:
        return float(self.X[-1])

    @property
    def p_slope(self) -> float:
        """dp/ds: changes sign at a fold."""
        return float(self.tangent[-1])


def half_gap(psi: Array | None) -> float:
    """max |ψ(t) − ψ(t + T/2)| from ψ at an odd number of evenly spaced samples over [0, T]
    (nan without them)."""
    if psi is None or psi.size < 3 or psi.size % 2 == 0:
        return math.nan
    h = (psi.size - 1) // 2
    return float(np.max(np.abs(psi[:h] - psi[h:2 * h])))


def _multipliers(M: Array) -> tuple[CArray, float]:
    """Floquet multipliers with the trivial one (closest to 1) first, and its distance to 1."""
    mu = np.linalg.eigvals(M)
    k = int(np.argmin(np.abs(mu - 1.0)))
    ordered = np.concatenate([mu[k:k + 1], np.delete(mu, k)])
    return ordered, float(abs(mu[k] - 1.0))


def _pair(mu_a: CArray, mu_b: CArray) -> list[tuple[complex, complex]]:
    """The non-trivial multipliers of two neighbouring cycles, paired so that the total
    distance is least (not each by its nearest: over a long step two of them may swap)."""
    if not mu_a.size or not mu_b.size:
        return []
    rows, cols = scipy.optimize.linear_sum_assignment(np.abs(mu_a[:, None] - mu_b[None, :]))
    return [(complex(mu_a[i]), complex(mu_b[j])) for i, j in zip(rows, cols)]


def _returns(seed: _State, a: _State, b: _State, rtol: float = 1e-2) -> bool:
    """The step a → b crosses the seed's p on the seed's cycle (amplitude, period within
    ``rtol``, interpolated): the branch has come round."""
    if (a.p - seed.p) * (b.p - seed.p) > 0 or a.p == b.p:
        return False
    t = (seed.p - a.p) / (b.p - a.p)
    amp = a.amplitude + t * (b.amplitude - a.amplitude)
    T = a.T + t * (b.T - a.T)
    return abs(amp - seed.amplitude) <= rtol * seed.amplitude and abs(T - seed.T) <= rtol * seed.T


def _unstable(st: _State) -> int:
    return sum(_outside(m) for m in st.multipliers[1:])


def _outside(mu: complex) -> bool:
    return abs(mu) > 1 + FLOQUET_BAND


def _crossings(a: _State, b: _State) -> list[tuple[str, complex, complex]]:
    """The bifurcations between two neighbouring cycles: (kind, the crossing multiplier at a,
    at b)."""
    out: list[tuple[str, complex, complex]] = []
    turned = a.p_slope * b.p_slope < 0
    for ma, mb in _pair(a.multipliers[1:], b.multipliers[1:]):
        if _outside(ma) == _outside(mb) or ma.imag < -1e-9:
            continue  # no crossing, or the lower member of a pair (its partner reports it)
        if abs(ma.imag) > 1e-3 and abs(mb.imag) > 1e-3:
            out.append(("torus", ma, mb))
        elif ma.real < 0:
            out.append(("period-doubling", ma, mb))
        else:
            # Through +1: a fold where p turns back, else a branch point of cycles.
            out.append(("fold" if turned else "branch-point", ma, mb))
    # A crossing the pairing misses — a complex pair that meets on the real axis and splits
    # within the step, one of them then leaving through −1 — still changes the number
    # outside: the multipliers outside nearest the circle, on the side with more, say which.
    change = abs(_unstable(b) - _unstable(a))
    seen = sum(2 if kind == "torus" else 1 for kind, _, _ in out)
    if change > seen:
        more = b if _unstable(b) > _unstable(a) else a
        left = sorted((complex(m) for m in more.multipliers[1:]
                       if _outside(m) and m.imag > -1e-9), key=lambda m: abs(m))
        for m in left:
            if seen >= change:
                break
            if abs(m.imag) > 1e-3:
                out.append(("torus", m, m))
                seen += 2
            else:
                out.append(("period-doubling" if m.real < 0 else
                            "fold" if turned else "branch-point", m, m))
                seen += 1
    if turned and not any(kind == "fold" for kind, _, _ in out):
        out.append(("fold", complex(1.0), complex(1.0)))  # p turned back with no multiplier seen crossing
    return out
