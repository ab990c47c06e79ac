"""Figures of merit of a controller design, and the three types compared.

Definitions (all from the closed-loop run and poles of one design):

* **settling time** of ψ — the time after which |ψ(t)| stays within 2 % of
  the reference amplitude ψ_ref = |ψ0| (the largest |ψ| if ψ0 = 0). Read
  on the simulation samples (0.5 ms apart): the first sample after the last
  one outside the band; ``nan`` if the run ends outside it.
* **damping ratio of the shimmy mode** — ζ = −Re p/|p| of the closed-loop
  yaw mode (the oscillatory mode in which ψ participates most, see
  :mod:`~lagesh.analysis.stability.modes`), with its frequency |Im p|/2π;
  beside it the least-damped oscillatory mode, named (for a 2-DOF gear with
  LQR it is the lateral mode, not the shimmy mode).
* **peak moment** — the largest delivered |M| (Nm).
* **converges** — the run did not diverge, the |ψ| envelope over the last
  10 % of the run is below 1 % of ψ_ref, and it is not growing there (the
  largest |ψ| in the second half of that window is at most that of the
  first half) — unless it is below 0.1 % of ψ_ref throughout, a level at
  which "growing" is integration noise or a mode too slow to matter (a
  PID's integrator pole near 0). A run too short to decay therefore does
  not "converge"; one settling on a limit cycle does not either.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.controller_design import ControllerDesign, DesignRefused
from lagesh.analysis.control.designs import design_controller
from lagesh.analysis.control.placement import placement_refusal
from lagesh.analysis.control.response import ControlledResponse, iter_controlled_response
from lagesh.analysis.control.settings import CONTROLLER_KINDS, CONTROLLER_LABELS, ControllerSettings
from lagesh.analysis.dynamics.simulation import Simulation
from lagesh.analysis.progress import Work, forward, run
from lagesh.analysis.stability.modes import (
    Mode,
    identify_modes,
    least_damped_oscillatory,
    mode_of,
)
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

SETTLING_BAND = 0.02  #: of ψ_ref
CONVERGENCE_WINDOW = 0.10  #: last fraction of the run
CONVERGENCE_BAND = 0.01  #: of ψ_ref
CONVERGENCE_FLOOR = 0.001  #: of ψ_ref: below it the envelope counts as at rest


def reference_amplitude(sim: Simulation) -> float:
    """ψ_ref: |ψ(0)|, or the largest |ψ| if the run starts at ψ = 0 (rad)."""
    psi = np.abs(sim.yaw)
    ref = float(psi[0]) if psi[0] > 0 else float(psi.max())
    return ref


def settling_time(t: ArrayLike, psi: ArrayLike, psi_ref: float, band: float = SETTLING_BAND) -> float:
    """Time (s) after which |ψ| stays within ``band``·``psi_ref``; nan if it never does."""
    t = np.asarray(t, dtype=float)
    a = np.abs(np.asarray(psi, dtype=float))
    if psi_ref <= 0:
        return 0.0
    outside = np.flatnonzero(~(a <= band * psi_ref))
    if outside.size == 0:
        return float(t[0])
    k = int(outside[-1])
    return float("nan") if k == t.size - 1 else float(t[k + 1])


def converges(sim: Simulation, psi_ref: float | None = None) -> bool:
    """Whether the run settles (module docstring's definition)."""
    if sim.diverged:
        return False
    psi = np.abs(sim.yaw)
    ref = reference_amplitude(sim) if psi_ref is None else psi_ref
    if not np.all(np.isfinite(psi)):
        return False
    if ref <= 0:
        return True
    start = int(np.floor((1.0 - CONVERGENCE_WINDOW) * (psi.size - 1)))
    window = psi[start:]
    if window.size < 4:
        return False
    half = window.size // 2
    small = window.max() < CONVERGENCE_BAND * ref
    at_rest = window.max() < CONVERGENCE_FLOOR * ref
    return bool(small and (at_rest or window[half:].max() <= window[:half].max()))


def closed_loop_modes(design: ControllerDesign) -> tuple[Mode, ...]:
    """The closed loop's modes, named by what moves in them (:mod:`~lagesh.analysis.stability.modes`)."""
    return identify_modes(design.closed_loop_matrix, design.model.coordinates,
                          design.model.states)


@dataclass(frozen=True)
class FiguresOfMerit:
    """The numbers an engineer compares controllers by (module docstring)."""

    kind: str
    label: str
    closed_loop_stable: bool
    settling_time: float  #: s (nan: not settled within the run)
    damping_ratio: float  #: of the closed-loop yaw (shimmy) mode (nan if it does not oscillate)
    shimmy_frequency: float  #: Hz, of that mode
    least_damped_mode: str  #: name of the least-damped oscillatory closed-loop mode ("" if none)
    least_damped_ratio: float  #: its damping ratio
    least_damped_frequency: float  #: Hz
    peak_moment: float  #: Nm
    peak_time: float  #: s
    converged: bool
    limit_reached: bool
    rate_limit_reached: bool
    moment_limit: float | None  #: Nm
    rate_limit: float | None  #: Nm/s

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly dict (nan → None)."""
        out: dict[str, object] = {}
        for k, v in self.__dict__.items():
            out[k] = None if isinstance(v, float) and not np.isfinite(v) else v
        return out


def figures_of_merit(resp: ControlledResponse) -> FiguresOfMerit:
    """Settling time, shimmy-mode damping, peak moment and convergence of one response."""
    cl = resp.closed_loop
    ref = reference_amplitude(cl)
    modes = closed_loop_modes(resp.design)
    yaw, weakest = mode_of(modes), least_damped_oscillatory(modes)
    nan = float("nan")
    return FiguresOfMerit(
        kind=resp.design.kind,
        label=resp.design.label,
        closed_loop_stable=resp.design.closed_loop_stable,
        settling_time=settling_time(cl.t, cl.yaw, ref) if not cl.diverged else float("nan"),
        damping_ratio=yaw.damping_ratio if yaw else nan,
        shimmy_frequency=yaw.frequency_hz if yaw else nan,
        least_damped_mode=weakest.name if weakest else "",
        least_damped_ratio=weakest.damping_ratio if weakest else nan,
        least_damped_frequency=weakest.frequency_hz if weakest else nan,
        peak_moment=resp.peak_moment,
        peak_time=resp.peak_time,
        converged=converges(cl, ref),
        limit_reached=resp.limit_reached,
        rate_limit_reached=resp.rate_limit_reached,
        moment_limit=resp.actuator.moment_limit,
        rate_limit=resp.actuator.rate_limit,
    )


@dataclass(frozen=True)
class ControllerComparison:
    """Several controller types at the same operating point, same start, same actuator.

    ``refused`` holds the types left out, with why: a type that cannot act on this plant
    whatever its inputs (pole placement with an unstable mode the actuator moment cannot
    move, see :func:`~lagesh.analysis.control.placement.placement_refusal`).
    """

    model: GearModel
    params: GearParameters
    responses: tuple[ControlledResponse, ...]
    merits: tuple[FiguresOfMerit, ...]
    refused: dict[str, str] = field(default_factory=dict)  #: kind → why it was left out

    @property
    def open_loop(self) -> Simulation:
        """The uncontrolled run (the same for every controller)."""
        return self.responses[0].open_loop

    def table(self) -> list[dict[str, object]]:
        """One JSON-friendly row per controller: figures of merit, gain, settings."""
        rows = []
        for resp, merit in zip(self.responses, self.merits):
            row = merit.as_dict()
            row["gain"] = resp.design.gain.tolist()
            row["settings"] = resp.design.settings
            rows.append(row)
        return rows


def compare_controllers(model: GearModel, params: GearParameters,
                        settings: Sequence[ControllerSettings] | None = None,
                        **options: Any) -> ControllerComparison:
    """Run :func:`iter_compare_controllers` to completion (same arguments)."""
    return run(iter_compare_controllers(model, params, settings, **options))


def comparison_refusal(model: GearModel, params: GearParameters, kind: str) -> str | None:
    """Why controller type ``kind`` is left out of a comparison on ``model`` at ``params``
    whatever its inputs, or None if it takes part."""
    return placement_refusal(model, params) if kind == "place" else None


#: Share of a comparison's progress spent designing (the rest simulates).
_DESIGN_SHARE = 0.1


def iter_compare_controllers(
    model: GearModel,
    params: GearParameters,
    settings: Sequence[ControllerSettings] | None = None,
    *,
    psi0: float = 0.1,
    t_end: float = 1.0,
    nonlinear: bool = False,
    moment_limit: float | None = None,
    rate_limit: float | None = None,
) -> Work[ControllerComparison]:
    """Compare controllers (default: LQR, pole placement, PID with their defaults).

    Each type is designed once, then simulated from the same start with the same
    actuator, and its :class:`FiguresOfMerit` computed; yields the fraction done.
    A type that cannot act on this plant whatever its inputs (:func:`comparison_refusal`) is
    left out, with the reason, in ``refused``, instead of stopping the rest; a
    design refused for its inputs raises
    :class:`~lagesh.analysis.control.controller_design.DesignRefused` naming its type.
    If every type is left out, the comparison is refused with their reasons.
    """
    chosen = tuple(settings) if settings is not None else tuple(
        ControllerSettings(kind=k) for k in CONTROLLER_KINDS)
    if not chosen:
        raise LageshInputError("nothing to compare: give at least one controller")
    yield 0.0
    refused: dict[str, str] = {}
    designs: list[ControllerDesign] = []
    for k, s in enumerate(chosen):
        try:
            why = comparison_refusal(model, params, s.kind)
        except LageshInputError as exc:
            raise DesignRefused(str(exc), s.kind) from None
        if why is not None:
            refused[s.kind] = why
        else:
            designs.append(design_controller(model, params, s))
        yield _DESIGN_SHARE * (k + 1) / len(chosen)
    if not designs:
        raise LageshInputError("nothing to compare: " + "; ".join(
            f"{CONTROLLER_LABELS.get(k, k)} is left out: {why}" for k, why in refused.items()))
    responses = []
    span = (1.0 - _DESIGN_SHARE) / len(designs)
    for k, d in enumerate(designs):
        gen = iter_controlled_response(d, psi0=psi0, t_end=t_end, nonlinear=nonlinear,
                                       moment_limit=moment_limit, rate_limit=rate_limit)
        lo = _DESIGN_SHARE + k * span
        responses.append((yield from forward(gen, lo, lo + span)))
    return ControllerComparison(model, params, tuple(responses),
                                tuple(figures_of_merit(r) for r in responses), refused)


def merit_array(comparison: ControllerComparison, name: str) -> NDArray[np.float64]:
    """One figure of merit across the compared controllers (for bar charts)."""
    return np.array([float(getattr(m, name)) for m in comparison.merits])
