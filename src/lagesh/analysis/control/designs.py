"""Active shimmy control: three controller types behind one interface.

Every controller is a linear feedback law on the plant state x and (for
dynamic controllers) its own state z, the commanded actuator moment being
M = −gain·[x; z] (see :class:`~lagesh.analysis.dynamics.simulation.LinearFeedback`):

* **LQR** (:func:`~lagesh.analysis.control.lqr.design_lqr`) — state feedback
  minimising ∫ xᵀQx + R·M² dt;
* **pole placement** (:func:`~lagesh.analysis.control.placement.design_place`) —
  state feedback placing the closed-loop poles;
* **PID on the yaw angle** (:func:`~lagesh.analysis.control.pid.design_pid`) —
  M = −(kp·ψ + ki·∫ψ dt + kd·ψ̇_f) with a filtered derivative, the closed loop
  the augmented (n + 2)-state linear system.

:func:`design_controller` designs the one a
:class:`~lagesh.analysis.control.settings.ControllerSettings` describes; the
result is a :class:`~lagesh.analysis.control.controller_design.ControllerDesign`.
:func:`~lagesh.analysis.control.response.controlled_response` simulates a
design against the uncontrolled gear. The names of those modules are
re-exported here, where most callers import them from.
"""

from __future__ import annotations

from lagesh.analysis.control.controllability import (
    UNCONTROLLABLE_RTOL,
    check_stabilisable,
    uncontrollable_modes,
    unstable_uncontrollable_modes,
)
from lagesh.analysis.control.controller_design import (
    ControllerDesign,
    DesignRefused,
    plant_at,
    pole_distance,
    pole_text,
    poles_text,
    sort_poles,
)
from lagesh.analysis.control.lqr import check_weights, design_lqr, lqr_gain
from lagesh.analysis.control.pid import MAX_PID_TF, design_pid, pid_feedback
from lagesh.analysis.control.placement import (
    KEPT_MODE_RTOL,
    PLACE_RTOL,
    PLACE_RTOL_REPEATED,
    check_poles,
    default_poles,
    design_place,
    parse_poles,
    place_gain,
    placement_refusal,
)
from lagesh.analysis.control.response import (
    MAX_SIMULATED_HZ,
    MAX_SIMULATED_RATE,
    ControlledResponse,
    check_simulable,
    controlled_response,
    iter_controlled_response,
    saturate_to,
)
from lagesh.analysis.control.settings import ControllerSettings
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters


def design_controller(model: GearModel, params: GearParameters,
                      settings: ControllerSettings | None = None) -> ControllerDesign:
    """Design the controller ``settings`` describes at one operating point.

    A refusal (inputs that do not fit the model, a plant this type cannot act on)
    is raised as :class:`DesignRefused`, naming the type.
    """
    s = settings or ControllerSettings()
    try:
        if s.kind == "lqr":
            return design_lqr(model, params, s.q, s.r)
        if s.kind == "place":
            return design_place(model, params, s.poles)
        return design_pid(model, params, kp=s.kp, ki=s.ki, kd=s.kd, tf=s.tf)
    except DesignRefused:
        raise
    except LageshInputError as exc:
        raise DesignRefused(str(exc), s.kind) from None


__all__ = [
    "KEPT_MODE_RTOL", "MAX_PID_TF", "MAX_SIMULATED_HZ", "MAX_SIMULATED_RATE", "PLACE_RTOL",
    "PLACE_RTOL_REPEATED", "UNCONTROLLABLE_RTOL", "ControlledResponse", "ControllerDesign",
    "DesignRefused", "check_poles", "check_simulable", "check_stabilisable", "check_weights",
    "controlled_response", "default_poles", "design_controller", "design_lqr", "design_pid",
    "design_place", "iter_controlled_response", "lqr_gain", "parse_poles", "pid_feedback",
    "place_gain", "placement_refusal", "plant_at", "pole_distance", "pole_text", "poles_text",
    "saturate_to", "sort_poles", "uncontrollable_modes", "unstable_uncontrollable_modes",
]
