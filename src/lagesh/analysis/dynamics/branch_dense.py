"""Dense output of a branch of cycles: cycles filled in between converged neighbours
(:func:`densify`, called by
:meth:`~lagesh.analysis.dynamics.branch.BranchFollower.densify`), each corrected to the
branch's equations — by chord iterations with the ends' Newton matrices interpolated, by full
Newton where those do not converge — so every drawn cycle is a cycle to :data:`DENSE_TOL`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics import shooting
from lagesh.analysis.dynamics.branch_state import _State, _unstable, half_gap
from lagesh.analysis.dynamics.branch_types import SpecialPoint
from lagesh.analysis.integration.amplitude import peak_amplitude

Array = NDArray[np.float64]


class BranchFollower(Protocol):
    """What densifying takes of :class:`~lagesh.analysis.dynamics.branch.BranchFollower` (a
    protocol, so this module need not import the one that imports it)."""

    flow: shooting.Flow
    n: int
    lo: float
    hi: float
    w: Array
    s: Any

    def correct(self, *args: Any) -> Any: ...
    def equilibrium(self, p: float) -> Array: ...
    def residual(self, *args: Any, **kwargs: Any) -> Any: ...
    def state(self, *args: Any) -> _State: ...


#: Dense output: a cycle filled in between converged ones is corrected until the chord
#: step is below this (scaled: states in their units, T over the reference period, p over
#: the range) — far below a pixel of any diagram, and at the Newton tolerance of converged cycles.
DENSE_TOL = 1e-8
DENSE_ITERATIONS = 8


def densify(follower: BranchFollower, states: list[_State], special: list[SpecialPoint],
            ) -> tuple[list[_State], list[SpecialPoint]]:
    """Dense output: fill in cycles between converged neighbours until the branch has
    :attr:`ContinuationSettings.dense_cycles`, in the steps inside the range with no
    special point and the same stability at both ends. Each is guessed by the cubic Hermite interpolant
    of X = (x₀, T, p) in arclength (the ends and their tangents) and corrected to the
    same equations — periodicity, the step's phase plane, and the plane normal to the
    interpolant's tangent — by chord iterations (the ends' Newton matrices interpolated,
    integrating only the flow) to :data:`DENSE_TOL`; by full Newton if they do not
    converge. So every drawn cycle is a cycle to that tolerance, not an interpolation;
    the multipliers of those filled in are an end's (the one whose trivial
    multiplier is nearer 1). ``special``'s ``after``
    indices are renumbered."""
    target = follower.s.dense_cycles
    N = len(states)
    busy = {sp.after for sp in special}
    ok = [i for i in range(N - 1) if i not in busy and not states[i].dense
          and _unstable(states[i]) == _unstable(states[i + 1])
          and all(follower.lo <= st.p <= follower.hi for st in states[i:i + 2])]
    if target <= N or not ok:
        return states, special
    # Shares by arclength (the longest steps get the most), at least the number asked for.
    lengths = np.array([float(np.linalg.norm(follower.w * (states[i + 1].X - states[i].X)))
                        for i in ok])
    need = target - N
    shares = np.floor(need * lengths / lengths.sum()).astype(int)
    for j in np.argsort(-(need * lengths / lengths.sum() - shares))[:need - shares.sum()]:
        shares[j] += 1
    fill = dict(zip(ok, shares.tolist()))
    out: list[_State] = []
    index: dict[int, int] = {}
    for i, st in enumerate(states):
        index[i] = len(out)
        out.append(st)
        if fill.get(i, 0) > 0:
            out += _fill(follower, st, states[i + 1], fill[i])
    special = [dataclasses.replace(sp, after=index.get(sp.after, sp.after)) for sp in special]
    return out, special

def _fill(follower: BranchFollower, a: _State, b: _State, k: int) -> list[_State]:
    """``k`` cycles evenly spaced in arclength between the converged a and b."""
    n, w = follower.n, follower.w
    h = float((w * a.tangent) @ (w * (b.X - a.X)))
    if not h > 0 or a.jm is None or b.jm is None:
        return []
    f_a = follower.flow.rhs(a.x0, a.p)
    normal = f_a / np.linalg.norm(f_a)
    out = []
    for j in range(1, k + 1):
        th = j / (k + 1)
        h00, h10 = 2 * th**3 - 3 * th**2 + 1, th**3 - 2 * th**2 + th
        h01, h11 = -2 * th**3 + 3 * th**2, th**3 - th**2
        guess = h00 * a.X + h10 * h * a.tangent + h01 * b.X + h11 * h * b.tangent
        d = ((6 * th**2 - 6 * th) * (a.X - b.X) / h + (3 * th**2 - 4 * th + 1) * a.tangent
             + (3 * th**2 - 2 * th) * b.tangent)
        t_th = d / np.linalg.norm(w * d)
        # Its multipliers: the ends' better computed ones (trivial one nearer 1).
        near = a if abs(a.multipliers[0] - 1) <= abs(b.multipliers[0] - 1) else b
        J = (1 - th) * a.jm + th * b.jm  # the ends' Newton matrices, interpolated
        J[n, :n], J[n, n:] = normal, 0.0
        J[n + 1] = w * w * t_th
        try:
            st = _chord(follower, guess, J, normal, a.x0, t_th, near)
        except shooting.NoConvergence:
            try:
                X, Jm, psi = follower.correct(guess, normal, a.x0, t_th, guess, 0.0, w)
                st = follower.state(X, Jm, psi)
            except shooting.NoConvergence:
                continue
        out.append(st)
    return out

def _chord(follower: BranchFollower, X: Array, J: Array, normal: Array, anchor: Array, t_th: Array,
           near: _State) -> _State:
    """Chord iterations from X with the fixed matrix J (only the flow integrated), to
    :data:`DENSE_TOL`; the state takes ``near``'s multipliers and tangent."""
    n, w = follower.n, follower.w
    guess = X.copy()
    previous = math.inf
    for _ in range(DENSE_ITERATIONS):
        G, _, _, psi = follower.residual(X, normal, anchor, t_th, guess, 0.0, w, None,
                                     variational=False)
        try:
            dX = np.linalg.solve(J, -G)
        except np.linalg.LinAlgError:
            raise shooting.NoConvergence("singular chord matrix") from None
        size = float(np.max(np.abs(w * dX)))
        if size > 0.5 * previous:
            raise shooting.NoConvergence("chord iterations not converging")
        X = X + dX
        if size < DENSE_TOL:
            assert psi is not None
            x_eq = follower.equilibrium(float(X[n + 1]))
            amplitude = peak_amplitude(psi) if np.all(np.isfinite(x_eq)) else math.nan
            return _State(X, near.tangent, near.multipliers, amplitude, X[:n] - x_eq,
                          None, True, half_gap(psi))
        previous = size
    raise shooting.NoConvergence("chord iterations did not converge")
