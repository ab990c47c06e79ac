"""Compare: LQR, pole placement and PID at one operating point, with the types that
cannot act on the plant left out and why — the same comparison in both shells.

``lagesh compare`` and a controller tab's Compare call :func:`compare`; the
rule of what is left out is
:func:`lagesh.analysis.control.merit.comparison_refusal`, and each type is
designed once (:func:`lagesh.analysis.control.merit.iter_compare_controllers`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from lagesh.analysis.control.merit import ControllerComparison, iter_compare_controllers
from lagesh.analysis.control.settings import CONTROLLER_LABELS, ControllerSettings
from lagesh.analysis.progress import Work
from lagesh.models import GearModel, GearParameters


@dataclass(frozen=True)
class RunSettings:
    """How every design of a comparison is simulated: start, run time, plant and actuator."""

    psi0: float = 0.1  #: rad
    t_end: float = 1.0  #: s
    nonlinear: bool = False
    moment_limit: float | None = None  #: Nm, None: unlimited
    rate_limit: float | None = None  #: Nm/s, None: unlimited

    def options(self) -> dict[str, Any]:
        """As keyword arguments of the simulations."""
        return {"psi0": self.psi0, "t_end": self.t_end, "nonlinear": self.nonlinear,
                "moment_limit": self.moment_limit, "rate_limit": self.rate_limit}


def compare(model: GearModel, params: GearParameters,
            controllers: Sequence[ControllerSettings],
            run: RunSettings = RunSettings()) -> Work[ControllerComparison]:
    """Design each of ``controllers`` once at ``params``, simulate each from the same start
    through the same actuator and rate it; a type that cannot act on this plant whatever
    its inputs is left out with the reason (``ControllerComparison.refused``)."""
    return (yield from iter_compare_controllers(model, params, tuple(controllers),
                                                **run.options()))


def refused_texts(cmp: ControllerComparison) -> list[str]:
    """"Pole placement is left out: <why>" for each type left out of ``cmp``."""
    return [f"{CONTROLLER_LABELS.get(kind, kind)} is left out: {why}"
            for kind, why in cmp.refused.items()]


def comparison_document(cmp: ControllerComparison, run: RunSettings) -> dict[str, Any]:
    """The JSON object of ``lagesh compare --json``: the run, and one row per design."""
    return {
        "model": cmp.model.name, "psi0": run.psi0, "t_end": run.t_end,
        "nonlinear": run.nonlinear, "moment_limit": run.moment_limit,
        "rate_limit": run.rate_limit,
        "open_loop_stable": cmp.responses[0].design.open_loop_stable,
        "controllers": cmp.table(),
        "refused": dict(cmp.refused),
    }
