"""The state of some points of a batch at a window boundary (:class:`PointSet`).

What the batched integrator (:mod:`~lagesh.analysis.integration.dopri`)
advances and :mod:`~lagesh.analysis.integration.batched` carries from window
to window: picklable, so a piece of work can go to another process, and
several sets can be gathered into one (:meth:`PointSet.concat`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.integration import verdict

Array = NDArray[np.float64]
Codes = NDArray[np.int8]


@dataclass
class PointSet:
    """Points of a batch at a window boundary: the state to carry on, and the verdicts so far.

    Picklable (a piece of work for another process). Arrays run over the
    points (``m``); ``y`` and ``f`` are (n, m).
    """

    index: NDArray[np.intp]  #: each point's place in its batch
    args: list[Any]  #: the model's parameters in its order: a float, or one value a point
    y: Array  #: states
    f: Array  #: f(y)
    h: Array  #: s, next step
    psi_eq: Array  #: rad, ψ at the equilibrium
    stable: NDArray[np.bool_]  #: the linearisation is stable
    max_real: Array  #: 1/s, its largest real part
    recent: Array  #: (m, HISTORY) rad, ψ amplitude of the last windows, oldest first (nan: none)
    code: Codes  #: verdict (an index into VERDICTS), RUNNING until there is one
    amplitude: Array  #: rad
    frequency_hz: Array
    t_run: Array  #: s
    steps: NDArray[np.int64]  #: accepted steps
    windows: int = 0  #: windows simulated by the points still running

    @property
    def size(self) -> int:
        return int(self.index.size)

    @property
    def running(self) -> NDArray[np.bool_]:
        return self.code == verdict.RUNNING

    def take(self, mask: NDArray[np.bool_] | NDArray[np.intp]) -> PointSet:
        """The points selected by ``mask`` (boolean or indices)."""
        return replace(self, index=self.index[mask],
                       args=[a[mask] if np.ndim(a) else a for a in self.args],
                       y=self.y[:, mask], f=self.f[:, mask], h=self.h[mask],
                       psi_eq=self.psi_eq[mask], stable=self.stable[mask],
                       max_real=self.max_real[mask], recent=self.recent[mask], code=self.code[mask],
                       amplitude=self.amplitude[mask], frequency_hz=self.frequency_hz[mask],
                       t_run=self.t_run[mask], steps=self.steps[mask])

    @staticmethod
    def concat(sets: Sequence[PointSet]) -> PointSet:
        """One set of the points of ``sets`` (each running point at the same window)."""
        if len({s.windows for s in sets if np.any(s.running)}) > 1:
            raise ValueError("point sets at different windows cannot run together")
        first = sets[0]
        args: list[Any] = []
        for k, a in enumerate(first.args):
            column = [s.args[k] for s in sets]
            if all(np.ndim(v) == 0 for v in column) and all(v == a for v in column):
                args.append(a)
            else:
                args.append(np.concatenate([np.broadcast_to(v, (s.size,))
                                            for v, s in zip(column, sets)]))

        def cat(name: str, axis: int = 0) -> Any:
            return np.concatenate([getattr(s, name) for s in sets], axis=axis)

        return PointSet(cat("index"), args, cat("y", 1), cat("f", 1), cat("h"), cat("psi_eq"),
                        cat("stable"), cat("max_real"), cat("recent"), cat("code"),
                        cat("amplitude"), cat("frequency_hz"), cat("t_run"), cat("steps"),
                        max(s.windows for s in sets))
