"""Nonlinear shimmy: limit cycles and bifurcation diagrams by simulation.

Where the linear model is unstable, the saturating tyre bounds the motion
and it settles on a limit cycle. :func:`limit_cycle`
simulates the nonlinear model window by window and judges, after each
window, what the motion is doing:

* **limit cycle** — the peak amplitude of ψ has stopped changing: over the
  last three windows it changes by less than ``tolerance`` (relative) per
  window, *and* the change still to come, extrapolated from how fast the
  changes shrink (Aitken's Δ²), is below ``tolerance`` too. So a slow
  transient is never reported as a cycle;
* **decayed** — the amplitude has fallen below ``decay_amplitude``, or the
  linear model is stable and the envelope already shrinks at the linear
  decay rate (within 10 %: the motion is then small enough to be linear,
  and a stable linear motion decays to rest);
* **not settled** — neither by ``t_max``: reported as such, with the last
  amplitudes, never as a cycle;
* **diverged** — |ψ| passed π/2 (outside the model's validity).

Each run starts from ψ = ``psi0`` (default 0.1 rad, all else 0): above
the cycles these gears reach (a few hundredths of a rad), so the motion
approaches a cycle from above, where the saturated tyre damps fast, and a
large stable cycle that coexists with a stable equilibrium (a subcritical
branch) is found rather than missed. Start small (e.g. 0.005 rad) to see
only the branch reached from near rest.

The integration is DOP853 under the
:data:`~lagesh.analysis.integration.settings.TIME_HISTORY` settings: scipy's
(:func:`lagesh.analysis.integration.integrate`) on the model's equations
lambdified on floats, or — where the model has a numba kernel
(:mod:`lagesh.models.kernels`) — the same algorithm compiled
(:mod:`lagesh.analysis.integration.compiled`: the same steps, the same
results to rounding, tens of times faster). The amplitude is
:func:`~lagesh.analysis.integration.amplitude.peak_amplitude` and the verdict
:func:`~lagesh.analysis.integration.verdict.judge`.

:func:`iter_bifurcation` sweeps a parameter (speed by default), running
points in parallel in worker processes and yielding the fraction done after
each point (a cancel point: closing the generator cancels the points not
yet started).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.point import scalar_point
from lagesh.analysis.integration import TIME_HISTORY, integrate
from lagesh.analysis.integration.amplitude import cycle_frequency, peak_amplitude, yaw_index
from lagesh.analysis.integration.verdict import SETTLED, STATUSES, SettleRule, judge
from lagesh.analysis.parallel import check_scheduler, check_workers, iter_pieces
from lagesh.analysis.progress import Work, run
from lagesh.analysis.stability.critical import CriticalValues, critical_values
from lagesh.analysis.stability.verdict import point_stability
from lagesh.analysis.sweep import GridAxis, check_axis
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.kernels import rhs_kernel
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]
#: Most points one bifurcation sweep may have.
MAX_SWEEP_POINTS = 2000

#: What a point's motion settles to, in words: a template for each verdict, filled from
#: :meth:`LimitCycle.figures` (the CLI's status line; the GUI has wordings of its own).
PLAIN_WORDING = {
    "limit cycle": "settles on a limit cycle: ψ amplitude {amplitude} rad ({degrees}°) at "
                   "{frequency} Hz after {t_run} s",
    "decayed": "decays to rest (checked over {t_run} s)",
    "diverged": "diverges: |ψ| passed π/2 at about {t_run} s",
    "not settled": "not settled after {t_run} s (ψ amplitude still changing, last {last} rad)",
}


@dataclass(frozen=True)
class LimitCycle:
    """What the nonlinear motion at one operating point settles to."""

    model: GearModel
    params: GearParameters
    status: str  #: one of :data:`~lagesh.analysis.integration.verdict.STATUSES`
    amplitude: float  #: rad, ψ amplitude (half peak-to-peak) of the cycle; 0 if decayed, else nan
    frequency_hz: float  #: Hz, of the cycle (nan unless a limit cycle)
    last_amplitude: float  #: rad, ψ amplitude in the last window whatever the status
    t_run: float  #: s simulated
    window_amplitudes: Array  #: rad, ψ amplitude of each window
    rule: SettleRule
    linear_stable: bool
    linear_max_real: float  #: 1/s, largest real part of the linear model's poles
    t_last: Array = field(repr=False)  #: s, samples of the last window
    psi_last: Array = field(repr=False)  #: rad, ψ over the last window

    @property
    def settled(self) -> bool:
        return self.status in SETTLED

    def figures(self) -> dict[str, str]:
        """The numbers a description quotes, formatted: ``amplitude`` (rad), ``degrees``,
        ``frequency`` (Hz), ``t_run`` (s), ``last`` and ``last_degrees`` (the last window's
        amplitude)."""
        return {"amplitude": f"{self.amplitude:.4g}",
                "degrees": f"{math.degrees(self.amplitude):.2f}",
                "frequency": f"{self.frequency_hz:.2f}", "t_run": f"{self.t_run:g}",
                "last": f"{self.last_amplitude:.4g}",
                "last_degrees": f"{math.degrees(self.last_amplitude):.2f}"}

    def describe(self, wording: dict[str, str] = PLAIN_WORDING) -> str:
        """One sentence for a status line: ``wording``'s template for the verdict (one for
        each of :data:`~lagesh.analysis.integration.verdict.STATUSES`), filled from
        :meth:`figures`."""
        return wording[self.status].format(**self.figures())

    def as_dict(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return None if math.isnan(x) else float(x)

        return {"status": self.status, "amplitude_rad": num(self.amplitude),
                "frequency_hz": num(self.frequency_hz), "last_amplitude_rad": self.last_amplitude,
                "t_run": self.t_run, "linear_stable": self.linear_stable,
                "linear_max_real": self.linear_max_real}


def limit_cycle(model: GearModel, params: GearParameters,
                rule: SettleRule | None = None) -> LimitCycle:
    """Simulate the nonlinear model until its motion settles (see the module doc).

    Parameters
    ----------
    model
        The gear model.
    params
        One operating point (scalar parameters).
    rule
        Start, windows, limits and tolerances (:class:`SettleRule`; defaults if None).
    """
    return run(iter_limit_cycle(model, params, rule))


def iter_limit_cycle(model: GearModel, params: GearParameters,
                     rule: SettleRule | None = None) -> Work[LimitCycle]:
    """:func:`limit_cycle` as a generator: yields the fraction of ``t_max`` simulated
    after each window (a cancel point), returns the :class:`LimitCycle`."""
    rule = rule or SettleRule()
    m = model
    params = scalar_point(m, params, "a limit-cycle run needs scalar parameters")
    lin = point_stability(m, params)
    f = m.scalar_rhs(params)
    kernel = rhs_kernel(m.compiled)  # the compiled DOP853 where there is one (the same steps)
    p_vec = [float(v) for v in params.as_dict(list(m.parameter_names)).values()] + [0.0]
    yaw = yaw_index(m)
    x = np.array([lin.equilibrium[s] for s in m.states])
    psi_eq = float(x[yaw])
    x[yaw] += rule.psi0
    t0, amps = 0.0, []
    status: str | None = None
    tw = np.linspace(0.0, rule.window, rule.window_samples + 1)
    psi = np.zeros(1)
    while status is None:
        t_eval = t0 + tw
        if kernel is not None:
            from lagesh.analysis.integration.compiled import integrate_kernel

            s = TIME_HISTORY
            x, rows = integrate_kernel(kernel, x, t_eval, p_vec, s.rtol, s.atol, s.max_step, [yaw])
            psi, tl = rows[0] - psi_eq, t_eval
        else:
            sol = integrate(f, (t0, t_eval[-1]), x, TIME_HISTORY, t_eval=t_eval)
            x, psi, tl = sol.y[:, -1], sol.y[yaw] - psi_eq, sol.t
        t0 = float(tl[-1])
        if not np.all(np.isfinite(psi)) or np.max(np.abs(psi)) > math.pi / 2:
            status = "diverged"
            finite = psi[np.isfinite(psi)]
            amps.append(float(np.max(np.abs(finite))) if finite.size else math.inf)
            break
        amps.append(peak_amplitude(psi))
        if t0 >= rule.t_min - 1e-9:
            status = judge(np.array(amps[rule.first_judged:]), rule, lin.max_real, lin.stable)
        if status is None and t0 >= rule.t_max - 1e-9:
            status = "not settled"
        if status is None:
            yield min(1.0, t0 / rule.t_max)
    amp_arr = np.array(amps)
    last = float(amp_arr[-1])
    if status == "limit cycle":
        amplitude, freq = last, cycle_frequency(tl, psi)
    elif status == "decayed":
        amplitude, freq = 0.0, math.nan
    else:
        amplitude, freq = math.nan, math.nan
    return LimitCycle(m, params, status, amplitude, freq, last, t0, amp_arr, rule,
                      lin.stable, lin.max_real, tl, psi + psi_eq)


# --- bifurcation diagram ------------------------------------------------------


@dataclass(frozen=True)
class Bifurcation:
    """Limit-cycle amplitude of ψ along a swept parameter, with the linear stability changes."""

    model: GearModel
    sweep: GridAxis
    fixed: dict[str, float]  #: every other parameter's value
    rule: SettleRule
    points: tuple[LimitCycle, ...]  #: one per sweep value, in order
    critical: CriticalValues  #: the linear model's exact stability changes over the range

    @property
    def values(self) -> Array:
        return self.sweep.values

    @property
    def status(self) -> NDArray[np.str_]:
        return np.array([p.status for p in self.points])

    @property
    def amplitude(self) -> Array:
        """rad: cycle amplitude, 0 where decayed, nan where not settled or diverged."""
        return np.array([p.amplitude for p in self.points])

    @property
    def last_amplitude(self) -> Array:
        return np.array([p.last_amplitude for p in self.points])

    @property
    def frequency_hz(self) -> Array:
        return np.array([p.frequency_hz for p in self.points])

    @property
    def linear_stable(self) -> NDArray[np.bool_]:
        return np.array([p.linear_stable for p in self.points])

    def counts(self) -> dict[str, int]:
        s = self.status
        return {k: int(np.count_nonzero(s == k)) for k in STATUSES}

    def as_dict(self) -> dict[str, object]:
        return {
            "model": self.model.name,
            "sweep": {"name": self.sweep.name, "min": self.sweep.lo, "max": self.sweep.hi,
                      "n": self.sweep.n},
            "psi0": self.rule.psi0,
            "tolerance": self.rule.tolerance,
            "t_max": self.rule.t_max,
            "counts": self.counts(),
            "points": [{"value": float(v), **p.as_dict()}
                       for v, p in zip(self.values, self.points)],
            "linear_crossings": [c.as_dict() for c in self.critical.crossings],
            "linear_unstable_intervals": [list(iv) for iv in self.critical.unstable_intervals],
            "fixed": self.fixed,
        }


def _run_point(model: GearModel, params: GearParameters, rule: SettleRule) -> LimitCycle:
    """One sweep point (module level, so worker processes can unpickle it)."""
    return limit_cycle(model, params, rule)


def iter_bifurcation(model: GearModel, params: GearParameters, sweep: GridAxis,
                     rule: SettleRule | None = None, workers: int = 2,
                     scheduler: str | None = None) -> Work[Bifurcation]:
    """Limit cycle at each sweep value, yielding the fraction of points done.

    ``workers`` processes run points in parallel (1: in this process), or with
    ``scheduler`` (``tcp://HOST:PORT``) the points are tasks of that Dask cluster
    (:func:`lagesh.analysis.parallel.iter_pieces`); each point is the same pure
    computation either way. Closing the generator early cancels the points not yet started.
    """
    rule = rule or SettleRule()
    m = model
    check_axis(m, sweep)
    params = scalar_point(m, params, "the fixed parameters of a sweep must be scalars")
    if sweep.n > MAX_SWEEP_POINTS:
        raise LageshInputError(
            f"{sweep.n} sweep points; allowed: at most {MAX_SWEEP_POINTS}")
    if scheduler is None:
        check_workers(workers)
    else:
        scheduler = check_scheduler(scheduler)
    critical = critical_values(m, params, sweep.name, sweep.lo, sweep.hi)
    # The model itself goes to the workers (a user's file is not known there by name).
    pieces = [(m, params.replace(**{sweep.name: float(v)}), rule) for v in sweep.values]
    points = yield from iter_pieces(_run_point, pieces, workers, scheduler)
    fixed = fixed_values(m, params, (sweep.name,))
    return Bifurcation(m, sweep, fixed, rule, tuple(points), critical)


def bifurcation(model: GearModel, params: GearParameters, sweep: GridAxis,
                rule: SettleRule | None = None, **options: Any) -> Bifurcation:
    """Run :func:`iter_bifurcation` to completion (``workers``, ``scheduler`` as there)."""
    return run(iter_bifurcation(model, params, sweep, rule, **options))
