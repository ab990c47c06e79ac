"""How tightly ODEs are integrated: one settings type and its presets.

The shimmy mode of these gears is ≈ 50 Hz and lightly damped: an error per
step that looks harmless damps or feeds the mode over thousands of periods.
So every integration here uses DOP853 (Hairer's 8(5,3) Runge–Kutta pair)
with tight tolerances and a step capped well below a period. There are two
presets because there are two purposes:

* :data:`TIME_HISTORY` — a motion over seconds (simulation, limit cycles,
  amplitude maps): ``rtol`` 1e-8, ``atol`` 1e-10 and the step capped at
  1 ms (1/20 of a 50 Hz period); :data:`BATCHED` is the same tolerances for
  the batched integrator, whose step is capped at 2 ms (1/9 of a 56 Hz
  period, above the ≈ 1.7 ms that its error control chooses: the cap matters
  only while the motion is tiny);
* :data:`SHOOTING` — one period of a cycle with its variational equations,
  whose Newton corrections need the flow to 1e-10 (``rtol`` 1e-10, ``atol``
  1e-12, no step cap: a period is short).

Numpy-free and light: the CLI's help may import it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lagesh.errors import LageshInputError


@dataclass(frozen=True)
class IntegrationSettings:
    """DOP853's error control: relative and absolute tolerance, largest step (s)."""

    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float = 1e-3  #: s; ``math.inf``: no cap

    def __post_init__(self) -> None:
        if not (1e-14 <= self.rtol < 1e-2 and 0 < self.atol
                and (1e-6 <= self.max_step <= 0.1 or self.max_step == math.inf)):
            raise LageshInputError(
                f"rtol = {self.rtol:g}, atol = {self.atol:g}, max_step = {self.max_step:g} s; "
                "allowed: 1e-14 ≤ rtol < 1e-2, atol > 0, 1e-6 ≤ max_step ≤ 0.1 s")

#: Spacing of the samples of a motion over time (s): ≥ 40 samples per 50 Hz period.
SAMPLE_DT = 5e-4


#: A motion over seconds: simulation and one point's limit cycle.
TIME_HISTORY = IntegrationSettings()
#: The batched integrator (amplitude maps): the same tolerances, the step capped at 2 ms.
BATCHED = IntegrationSettings(max_step=2e-3)
#: One period of a cycle with its variational equations (continuation by shooting).
SHOOTING = IntegrationSettings(rtol=1e-10, atol=1e-12, max_step=math.inf)
