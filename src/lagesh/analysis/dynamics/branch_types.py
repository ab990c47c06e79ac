"""The results of a continuation of cycles, and its settings: :class:`ContinuationSettings`,
:class:`CyclePoint`, :class:`SpecialPoint` and :class:`Branch` (followed by
:class:`~lagesh.analysis.dynamics.branch.BranchFollower`, which re-exports them)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.hopf import HopfPoint
from lagesh.errors import LageshInputError

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: A non-trivial multiplier counts as outside the unit circle when |μ| > 1 + this.
FLOQUET_BAND = 1e-6
#: A fold: p turns back (a real multiplier through +1); period doubling: one through −1;
#: torus (Neimark–Sacker): a complex pair; branch point: a real one through +1 while p
#: goes on (a symmetry-breaking pitchfork of cycles).
KINDS = ("fold", "period-doubling", "torus", "branch-point")
#: Locating a special point: at most this many corrections, to this relative step.
LOCATE_ITERATIONS = 30
LOCATE_TOL = 1e-6


@dataclass(frozen=True)
class ContinuationSettings:
    """How a branch is followed (step lengths in scaled units: p over its range,
    T over the Hopf period, states in their own units)."""

    max_points: int = 400  #: per branch
    step: float = 0.01  #: first step
    step_min: float = 1e-6
    step_max: float = 0.1
    start_amplitude: float = 1e-3  #: ψ amplitude of the first cycle off the Hopf point (rad)
    max_amplitude: float = math.pi / 2  #: a branch ends beyond this ψ amplitude (rad)
    max_period_factor: float = 20.0  #: … or when T exceeds this × the Hopf period
    #: At least this many cycles drawn a branch: between converged cycles (no special point
    #: between them) further ones are filled in from a cubic Hermite guess in arclength and
    #: corrected to the same equations (:meth:`~lagesh.analysis.dynamics.branch.BranchFollower.densify`);
    #: 0: none filled in.
    dense_cycles: int = 100
    #: Period-doubled branches: at each located period doubling the branch of twice the
    #: period is followed too, and so on down a cascade up to this many doublings (periods up
    #: to 2**max_doublings times the first branch's); 0: none.
    max_doublings: int = 3

    def __post_init__(self) -> None:
        checks = [(isinstance(self.max_points, int) and 2 <= self.max_points <= 5000,
                   f"max_points = {self.max_points!r}; allowed: an integer from 2 to 5000"),
                  (0 < self.step_min <= self.step <= self.step_max <= 1,
                   "steps must satisfy 0 < step_min ≤ step ≤ step_max ≤ 1"),
                  (0 < self.start_amplitude < self.max_amplitude <= math.pi,
                   "amplitudes must satisfy 0 < start_amplitude < max_amplitude ≤ π"),
                  (isinstance(self.dense_cycles, int) and 0 <= self.dense_cycles <= 5000,
                   f"dense_cycles = {self.dense_cycles!r}; allowed: an integer from 0 to 5000"),
                  (isinstance(self.max_doublings, int) and 0 <= self.max_doublings <= 6,
                   f"max_doublings = {self.max_doublings!r}; allowed: an integer from 0 to 6")]
        for ok, message in checks:
            if not ok:
                raise LageshInputError(message)



@dataclass(frozen=True)
class CyclePoint:
    """One periodic orbit on a branch."""

    value: float  #: of the swept parameter
    period: float  #: s
    amplitude: float  #: max ψ over the cycle − ψ at the equilibrium (rad)
    stable: bool
    multipliers: CArray = field(repr=False)  #: Floquet multipliers, the trivial one first
    x0: Array = field(repr=False)  #: the state where the cycle crosses its phase plane
    trivial_error: float = 0.0  #: |trivial multiplier − 1| (a check of the computation)
    #: Filled in between two converged cycles (dense output): corrected to the equations by
    #: chord iterations to :data:`~lagesh.analysis.dynamics.branch_dense.DENSE_TOL`; its
    #: multipliers are a converged neighbour's (no stability change in between).
    dense: bool = False

    @property
    def unstable_multipliers(self) -> int:
        return int(np.count_nonzero(np.abs(self.multipliers[1:]) > 1 + FLOQUET_BAND))

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "amplitude": self.amplitude, "period": self.period,
                "stable": self.stable}


@dataclass(frozen=True)
class SpecialPoint:
    """A bifurcation of cycles on a branch."""

    kind: str  #: "fold", "period-doubling", "torus" or "branch-point" (see :data:`KINDS`)
    value: float
    amplitude: float
    period: float
    multipliers: CArray = field(repr=False)  #: at the located point, the trivial one first
    located: bool = True  #: False: the location search stopped short (the nearest cycle)
    after: int = 0  #: index on the branch of the cycle just before it
    x0: Array = field(default_factory=lambda: np.zeros(0), repr=False)  #: a state on it

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "value": self.value, "amplitude": self.amplitude,
                "period": self.period, "located": self.located}


@dataclass(frozen=True)
class Branch:
    """The cycles born at one Hopf point — or, with ``hopf`` None, the family through a
    cycle found by simulation (``origin``, a :class:`~lagesh.analysis.dynamics.seeds.Seed`),
    or the period-doubled family switched on at a period doubling of another branch
    (``doubled_from``) — in the order they were followed."""

    hopf: HopfPoint | None
    points: tuple[CyclePoint, ...]
    special: tuple[SpecialPoint, ...]
    end: str  #: why it ended (left the range, amplitude too large, closed on itself, …)
    repeats: float | None = None  #: the Hopf value of the branch this one is (reversed)
    ends_at: float | None = None  #: the Hopf value it shrank to at its end, if it did
    seconds: float = 0.0  #: wall time it took to follow
    origin: Any = None  #: the seed a branch not born at a Hopf point was followed from
    closed: bool = False  #: it came back to its seed: an isola (a closed family of cycles)
    #: Its period over that of the branch its family was born on: 2, 4, … for a branch
    #: followed from a period doubling (``doubled_from``), 1 otherwise.
    multiple: int = 1
    doubled_from: SpecialPoint | None = None  #: the period doubling it was switched on at

    @property
    def start(self) -> float:
        """Where it was followed from: the Hopf value, the period doubling's, or the seed's."""
        if self.hopf is not None:
            return self.hopf.value
        if self.doubled_from is not None:
            return self.doubled_from.value
        return float(self.origin.value)

    def label(self, name: str) -> str:
        if self.hopf is not None:
            return f"branch from {name} = {self.hopf.value:.6g}"
        if self.doubled_from is not None:
            return (f"period-{self.multiple} branch from the period doubling at "
                    f"{name} = {self.doubled_from.value:.6g}")
        kind = "isola" if self.closed else "family"
        return f"{kind} (no Hopf point) through the simulated cycle at {name} = {self.start:.6g}"

    def as_dict(self) -> dict[str, Any]:
        out = {"from_hopf": None if self.hopf is None else self.hopf.value,
               "points": [p.as_dict() for p in self.points],
               "special": [s.as_dict() for s in self.special], "end": self.end}
        if self.origin is not None:
            out |= {"seed": self.origin.as_dict(), "isola": self.closed}
        if self.doubled_from is not None:
            out |= {"from_period_doubling": self.doubled_from.value,
                    "period_multiple": self.multiple}
        return out
