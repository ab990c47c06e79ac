"""A design simulated: the same start without and with the controller, and its moment.

:func:`controlled_response` runs a design's plant (linear or nonlinear, with
actuator limits) against the uncontrolled gear, after refusing designs too
fast for the simulation to resolve (:func:`check_simulable`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.controller_design import ControllerDesign, pole_text
from lagesh.analysis.dynamics.simulation import SAMPLE_DT, Actuator, Simulation, iter_simulate
from lagesh.analysis.progress import Work, forward, run
from lagesh.errors import LageshInputError


@dataclass(frozen=True)
class ControlledResponse:
    """The same start without and with the controller, and the moment it costs."""

    design: ControllerDesign
    open_loop: Simulation
    closed_loop: Simulation
    actuator: Actuator = field(default_factory=Actuator)

    @property
    def moment(self) -> NDArray[np.float64]:
        """Delivered actuator moment (Nm) at every sample."""
        assert self.closed_loop.moment is not None
        return self.closed_loop.moment

    @property
    def commanded_moment(self) -> NDArray[np.float64]:
        """What the controller asked for, before saturation and rate limit (Nm)."""
        assert self.closed_loop.commanded_moment is not None
        return self.closed_loop.commanded_moment

    @property
    def peak_index(self) -> int:
        return int(np.argmax(np.abs(self.moment)))

    @property
    def peak_moment(self) -> float:
        """Largest delivered |M| over the run (Nm)."""
        return float(abs(self.moment[self.peak_index]))

    @property
    def peak_time(self) -> float:
        return float(self.closed_loop.t[self.peak_index])

    @property
    def peak_rate(self) -> float:
        """Largest |dM/dt| of the delivered moment between samples (Nm/s)."""
        t, m = self.closed_loop.t, self.moment
        return float(np.max(np.abs(np.diff(m) / np.diff(t)))) if t.size > 1 else 0.0

    @property
    def limit_reached(self) -> bool:
        """The commanded moment hit the moment limit (saturation was active)."""
        lim = self.actuator.moment_limit
        return lim is not None and bool(np.any(np.abs(self.commanded_moment) >= lim))

    @property
    def rate_limit_reached(self) -> bool:
        """The actuator slewed at its rate limit at some sample."""
        a = self.actuator
        if a.rate_limit is None:
            return False
        free = (saturate_to(self.commanded_moment, a.moment_limit) - self.moment) / a.time_constant
        return bool(np.any(np.abs(free) >= a.rate_limit))


def saturate_to(m: NDArray[np.float64], limit: float | None) -> NDArray[np.float64]:
    return m if limit is None else np.clip(m, -limit, limit)


#: Fastest oscillation a controlled run can show (Hz): the Nyquist frequency of its samples,
#: 1/(2·SAMPLE_DT). A faster closed-loop mode would be aliased in the response, its
#: settling time and its peak moment.
MAX_SIMULATED_HZ = 1.0 / (2.0 * SAMPLE_DT)
#: Fastest closed-loop pole (1/s) a controlled run follows: the integrated runs (nonlinear
#: plant, actuator limits) take steps of about 1/|p|: at 10⁵ 1/s a 1 s nonlinear run took
#: about a minute here, at this limit seconds.
MAX_SIMULATED_RATE = 2e4


#: What to change when a design is too fast to simulate, by controller type.
_SLOWER = {"lqr": "a larger R or smaller Q", "place": "slower poles",
           "pid": "smaller gains or a longer tf"}


def check_simulable(design: ControllerDesign) -> None:
    """Refuse a design whose closed loop the simulation cannot resolve: an oscillatory mode
    above :data:`MAX_SIMULATED_HZ` or a pole faster than :data:`MAX_SIMULATED_RATE`."""
    p = np.asarray(design.closed_loop_poles, dtype=complex)
    plant = np.asarray(design.open_loop_poles, dtype=complex)
    if not np.all(np.isfinite(plant)):
        raise LageshInputError("the gear at this operating point has poles that are not finite "
                               "numbers: choose parameters of a smaller magnitude")
    if plant.size and (
            np.max(np.abs(plant.imag)) / (2.0 * np.pi) > MAX_SIMULATED_HZ
            or np.max(np.abs(plant)) > MAX_SIMULATED_RATE):
        fastest = plant[np.argmax(np.abs(plant))]
        raise LageshInputError(
            f"the gear at this operating point already has a pole at {pole_text(fastest)} 1/s "
            f"({abs(fastest.imag) / (2.0 * np.pi):.4g} Hz), before any controller; the "
            f"simulation resolves modes up to {MAX_SIMULATED_HZ:g} Hz and poles up to "
            f"|p| = {MAX_SIMULATED_RATE:g} 1/s: choose parameters within that")
    if not np.all(np.isfinite(p)):
        raise LageshInputError(f"the {design.label} closed loop has poles that are not finite "
                               "numbers: smaller gains")
    hz = np.abs(p.imag) / (2.0 * np.pi)
    if hz.size and hz.max() > MAX_SIMULATED_HZ:
        raise LageshInputError(
            f"the {design.label} closed loop has a mode at {hz.max():.4g} Hz; the simulation "
            f"(samples {SAMPLE_DT * 1e3:g} ms apart) resolves modes up to "
            f"{MAX_SIMULATED_HZ:g} Hz: allowed are designs whose closed-loop modes all stay "
            f"below it ({_SLOWER.get(design.kind, 'smaller gains')})")
    fastest = p[np.argmax(np.abs(p))] if p.size else 0
    if abs(fastest) > MAX_SIMULATED_RATE:
        raise LageshInputError(
            f"the {design.label} closed loop has a pole at {pole_text(fastest)} 1/s; the "
            f"simulation follows poles up to |p| = {MAX_SIMULATED_RATE:g} 1/s: allowed are "
            f"designs whose closed-loop poles all stay within it "
            f"({_SLOWER.get(design.kind, 'smaller gains')})")


def controlled_response(design: ControllerDesign, **options: Any) -> ControlledResponse:
    """Run :func:`iter_controlled_response` to completion (same arguments)."""
    return run(iter_controlled_response(design, **options))


def iter_controlled_response(
    design: ControllerDesign,
    *,
    psi0: float = 0.1,
    t_end: float = 1.0,
    x0: ArrayLike | None = None,
    nonlinear: bool = False,
    moment_limit: float | None = None,
    rate_limit: float | None = None,
    actuator: Actuator | None = None,
) -> Work[ControlledResponse]:
    """Simulate ``design``'s plant from the same start without and with the controller.

    Yields the fraction done (the run without the controller is the first
    half, the one with it the second) and returns the :class:`ControlledResponse`.

    Parameters
    ----------
    psi0, x0, t_end
        Initial yaw angle (rad) or full plant state, and run time (s).
    nonlinear
        Run both against the nonlinear plant (the design stays linear).
    moment_limit, rate_limit
        Actuator saturation (Nm) and slew-rate limit (Nm/s); ``None``: none.
    actuator
        Alternatively a full :class:`Actuator` (e.g. another time constant).
    """
    if actuator is None:
        actuator = Actuator(moment_limit=moment_limit, rate_limit=rate_limit)
    elif moment_limit is not None or rate_limit is not None:
        raise LageshInputError("give either the limits or an actuator, not both")
    check_simulable(design)
    common = {"psi0": psi0, "t_end": t_end, "x0": x0, "nonlinear": nonlinear}
    open_loop = yield from forward(iter_simulate(design.model, design.params, **common), 0.0, 0.5)
    closed = yield from forward(iter_simulate(design.model, design.params,
                                              feedback=design.feedback, actuator=actuator,
                                              **common), 0.5, 1.0)
    return ControlledResponse(design, open_loop, closed, actuator)
