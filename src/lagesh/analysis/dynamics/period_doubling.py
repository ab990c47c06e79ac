"""Period-doubled branches: switching onto the cycles of twice the period at a period doubling.

At a located period doubling of a branch (a Floquet multiplier through −1,
:class:`~lagesh.analysis.dynamics.branch_types.SpecialPoint` of kind
``"period-doubling"``) a family of cycles of period 2T is born: near the
point each goes twice round, once on either side of the period-1 cycle, along
the eigenvector v of the monodromy matrix M for the multiplier −1. It is
switched onto as a branch is started at a Hopf point: Newton on (x₀, T, p) with
periodicity over 2T, the phase plane through the period doubling's x₀ normal
to the flow there, and in place of the arclength an *amplitude condition*
v·(x₀ − x₀,PD) = ε (the period-1 cycle, with v·(x₀ − x₀,PD) = 0, is excluded),
from the guess (x₀,PD + ε v, 2T, p_PD). From there the branch is continued like
any other (:meth:`~lagesh.analysis.dynamics.branch.BranchFollower._extend`):
its own Floquet multipliers — those of the map over 2T — say where it is
stable and where *it* period-doubles, so a cascade is followed doubling by
doubling (up to :attr:`~lagesh.analysis.dynamics.branch_types.ContinuationSettings.max_doublings`).
A doubled branch that comes back onto the period-1 branch (a period-doubling
"bubble": its cycle collapses onto one of half its period, measured by
max |ψ(t) − ψ(t + T/2)|) ends there, and the period doubling it reaches is not
switched at again.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics import shooting
from lagesh.analysis.dynamics.branch import BranchFollower
from lagesh.analysis.dynamics.branch_state import _State
from lagesh.analysis.dynamics.branch_types import Branch, SpecialPoint
from lagesh.analysis.dynamics.seeded import on_branch
from lagesh.analysis.progress import Work

Array = NDArray[np.float64]

#: The multiplier at a located period doubling must be within this of −1 to switch there.
AT_MINUS_ONE = 1e-3
#: Tries of the first doubled cycle, each with a quarter of the previous offset ε.
START_TRIES = 3
#: A doubled branch already followed covers a period doubling within this share of the range.
SAME_POINT = 1e-2


def doubled_start(follower: BranchFollower, sp: SpecialPoint) -> _State:
    """The first cycle of period ≈ 2T next to the period doubling ``sp`` (see the module
    doc), its tangent pointing away from the period-1 cycle. Raises
    :class:`~lagesh.analysis.dynamics.shooting.NoConvergence` if there is no multiplier at
    −1 there or Newton does not converge."""
    x0, T, p = np.asarray(sp.x0, dtype=float), float(sp.period), float(sp.value)
    _, M, _, _ = follower.flow.shoot(x0, T, p, True)
    assert M is not None
    mu, V = np.linalg.eig(M)
    k = int(np.argmin(np.abs(mu + 1.0)))
    if abs(mu[k] + 1.0) > AT_MINUS_ONE:
        raise shooting.NoConvergence(f"no multiplier at −1 there (nearest {mu[k]:.4g})")
    f = follower.flow.rhs(x0, p)
    normal = f / np.linalg.norm(f)
    v = np.real(V[:, k])
    v = v - (v @ normal) * normal  # on the phase plane
    v /= np.linalg.norm(v)
    # ε: the deviation's ψ component the branch's start amplitude (within a factor of 10);
    # smaller where Newton does not converge from there.
    eps = follower.s.start_amplitude / max(abs(float(v[follower.yaw])), 0.1)
    w = follower.w = follower.scales(2 * T)
    for attempt in range(START_TRIES):
        X0 = np.concatenate([x0 + eps * v, [2 * T, p]])
        try:
            X, Jm, psi = follower.correct(X0, normal, x0, None, None, 0.0, w, (v, eps))
            break
        except shooting.NoConvergence:
            if attempt == START_TRIES - 1:
                raise
            eps /= 4
    st = follower.state(X, Jm, psi)
    if abs(st.T - 2 * T) > 0.1 * T or not st.half_gap > 0:
        raise shooting.NoConvergence("Newton found no cycle of twice the period there")
    return st


def follow_doubled(follower: BranchFollower, parent: Branch, sp: SpecialPoint,
                   ) -> Generator[float, None, Branch]:
    """The branch of period 2T born at the period doubling ``sp`` of ``parent``, followed
    away from it to its end; a branch without cycles (its end says why) if none is found."""
    multiple = 2 * parent.multiple
    try:
        st = doubled_start(follower, sp)
    except shooting.NoConvergence as exc:
        return Branch(None, (), (), f"no period-doubled cycle found next to the period "
                      f"doubling ({exc})", multiple=multiple, doubled_from=sp)
    run = yield from follower._extend([st], follower.s.step, st.T, None,
                                      collapse=st.half_gap)
    states, special = follower.densify(run.points, run.special)
    return Branch(None, tuple(follower._cycle(s) for s in states), tuple(special), run.ends,
                  multiple=multiple, doubled_from=sp)


def _covered(value: float, multiple: int, branches: Sequence[Branch], width: float) -> bool:
    """A branch of ``multiple`` already starts or ends (collapsed) at ``value``."""
    for b in branches:
        if b.doubled_from is None or b.multiple != multiple:
            continue
        ends = [b.doubled_from.value] + ([b.points[-1].value]
                                         if b.points and b.end.startswith("shrank back") else [])
        if any(abs(e - value) <= SAME_POINT * width for e in ends):
            return True
    return False


def iter_doubled_branches(follower: BranchFollower, branches: Sequence[Branch],
                          known: Sequence[Branch]) -> Work[list[Branch]]:
    """The period-doubled branches of ``branches`` and, down the cascade, of those
    (:func:`follow_doubled` at each located period doubling), skipping a doubling another
    doubled branch already covers and a doubled cycle that lies on a branch of ``known``
    (found by the search, say). Yields the fraction done (of the doublings seen so far)."""
    s = follower.s
    width = follower.hi - follower.lo
    queue = [b for b in branches if b.repeats is None]
    out: list[Branch] = []
    done = 0
    while queue:
        b = queue.pop(0)
        if 2 * b.multiple > 2 ** s.max_doublings:
            continue
        for sp in b.special:
            if sp.kind != "period-doubling" or not sp.located or sp.x0.size != follower.n:
                continue
            if _covered(sp.value, 2 * b.multiple, [*known, *out], width):
                continue
            yield done / (done + 1 + len(queue))
            try:
                first = doubled_start(follower, sp)
                if on_branch(follower, first.p, first.amplitude, first.T, [*known, *out]):
                    continue  # the search found this family already
            except shooting.NoConvergence:
                pass  # (follow_doubled says so on the branch it returns)
            follower.w = follower.scales(2 * sp.period)  # (on_branch set its own)
            branch = yield from follow_doubled(follower, b, sp)
            out.append(branch)
            if branch.points:
                queue.append(branch)
            done += 1
    return out


def doubling_gap(branch: Branch) -> float:
    """How far a doubled branch's first cycle is from its period doubling's (the period's
    relative distance from twice the parent's): a check, 0 at the point itself."""
    if branch.doubled_from is None or not branch.points:
        return math.nan
    return abs(branch.points[0].period / (2 * branch.doubled_from.period) - 1.0)
