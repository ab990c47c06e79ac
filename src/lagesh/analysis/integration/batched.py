"""Limit cycles of many operating points at once, with the batched DOP853.

:func:`iter_batched_limit_cycles` answers, for every point of a batch of
operating points, what :func:`lagesh.analysis.dynamics.limit_cycle.limit_cycle`
answers for one: the nonlinear motion from ψ = ψ* + ``psi0`` settles on a
limit cycle (its amplitude and frequency), decays, does not settle by
``t_max``, or diverges (|ψ − ψ*| > π/2). The verdicts are the same because
the rule is the same code: every point is simulated in windows of
``rule.window`` seconds, ψ sampled on the same times (every
:data:`~lagesh.analysis.integration.settings.SAMPLE_DT`), each window's
amplitude is :func:`~lagesh.analysis.integration.amplitude.peak_amplitudes`
and :func:`~lagesh.analysis.integration.verdict.judge_rows` decides after
each window from the first verdict time ``t_min`` on.

Only the integration differs: instead of one solve_ivp per point, the
batched integrator of :mod:`~lagesh.analysis.integration.dopri` advances
every point at once, and points that reach their verdict leave the arrays.
A point's result does not depend on which other points share its batch, so
a map computed in one chunk or in many gives identical arrays. That is also
what lets work be resumed: :class:`PointSet` is the state of some points at
a window boundary (picklable), :func:`iter_advance` carries it on, and the
points still running in several sets can be gathered into one
(:meth:`PointSet.concat`) and carried on together, with the same results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.integration import verdict
from lagesh.analysis.integration.amplitude import cycle_frequency, peak_amplitudes
from lagesh.analysis.integration.dopri import BatchIntegrator
from lagesh.analysis.integration.points import Codes, PointSet
from lagesh.analysis.integration.settings import BATCHED, IntegrationSettings
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.progress import Work, run
from lagesh.analysis.stability.verdict import MARGINAL_RTOL
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]


def _flat_arguments(m: GearModel, params: GearParameters, size: int) -> list[Any]:
    """The model's parameters in its order: a float where the same everywhere, else flat."""
    out: list[Any] = []
    values = params.as_dict()
    for name in m.spec_map:
        v = np.asarray(values[name], dtype=float)
        flat = np.broadcast_to(v, params.shape).reshape(-1) if v.ndim else v.reshape(1)
        if flat.size and np.all(flat == flat[0]):
            out.append(float(flat[0]))
        else:
            out.append(np.ascontiguousarray(flat).reshape(size))
    return out


def _linear(m: GearModel, params: GearParameters, size: int,
            ) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_], Array]:
    """Equilibria (size, n); where one was found and A is finite; stability; largest real part
    (as :func:`~lagesh.analysis.stability.verdict.point_stability` decides them)."""
    n = m.n_states
    with np.errstate(all="ignore"):
        lin = m.linearise(params)
        A = np.broadcast_to(lin.matrix(), (*params.shape, n, n)).reshape(size, n, n)
    x = np.broadcast_to(lin.x, (*params.shape, n)).reshape(size, n).copy()
    found = np.broadcast_to(lin.found, params.shape).reshape(size)
    found = found & np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(x), axis=1)
    stable = np.zeros(size, dtype=bool)
    max_real = np.full(size, np.nan)
    if np.any(found):
        poles = np.linalg.eigvals(A[found])
        band = MARGINAL_RTOL * np.maximum(1.0, np.max(np.abs(poles), axis=-1))
        stable[found] = np.all(poles.real < -band[:, None], axis=-1)
        max_real[found] = poles.real.max(axis=-1)
    return x, found, stable, max_real


def start_points(model: GearModel, params: GearParameters, rule: SettleRule,
                 settings: IntegrationSettings = BATCHED) -> PointSet:
    """Every operating point held in ``params`` (flattened, C order) at t = 0, ψ deviated by
    ``rule.psi0`` from its equilibrium; points with no equilibrium already judged."""
    params = model.bind(params)
    size = int(np.prod(params.shape))
    x_eq, found, stable, max_real = _linear(model, params, size)
    args = _flat_arguments(model, params, size)
    integ = BatchIntegrator(model, rule, settings)
    yaw = integ.yaw
    y = np.ascontiguousarray(x_eq.T)
    y[yaw] += rule.psi0
    y[:, ~found] = 0.0
    with np.errstate(all="ignore"):
        work = integ.arguments(args)
        f = integ.rhs(y, work)
        h = integ.initial_step(y, f, work)
    code = np.where(found, verdict.RUNNING, verdict.NO_EQUILIBRIUM).astype(np.int8)
    return PointSet(np.arange(size), args, y, f, h, x_eq[:, yaw].copy(), stable, max_real,
                    np.full((size, verdict.HISTORY), np.nan), code, np.full(size, np.nan),
                    np.full(size, np.nan), np.zeros(size), np.zeros(size, dtype=np.int64))


def iter_advance(model: GearModel, pts: PointSet, rule: SettleRule,
                 settings: IntegrationSettings = BATCHED, until: int | None = None,
                 threads: int = 1) -> Work[PointSet]:
    """Carry the running points of ``pts`` on, window by window, until each has its verdict
    (or, with ``until``, until ``until`` windows have been simulated); a compiled window's
    points shared by ``threads`` threads (the same result for any number).

    Yields the fraction of the set's simulated time done after each window (a cancel
    point) and returns ``pts``, updated in place.
    """
    integ = BatchIntegrator(model, rule, settings, threads)
    first = rule.first_judged  # as limit_cycle judges
    grid = np.linspace(0.0, rule.window, integ.n_win + 1)
    stop = math.inf if until is None else until
    while pts.windows < stop:
        active = np.flatnonzero(pts.running)
        if active.size == 0:
            break
        k = pts.windows
        t0 = k * rule.window
        with np.errstate(all="ignore"):
            samples, failure = integ.window(pts, active, t0)
        t_end = t0 + rule.window
        pts.windows = k + 1
        pts.t_run[active] = t_end
        with np.errstate(invalid="ignore"):
            amp = peak_amplitudes(samples)
        gone = failure > 0
        if np.any(gone):  # as limit_cycle: the largest finite |ψ − ψ*| of the window
            finite = np.where(np.isfinite(samples[gone]), np.abs(samples[gone]), 0.0)
            amp[gone] = finite.max(axis=1)
        pts.recent[active, :-1] = pts.recent[active, 1:]
        pts.recent[active, -1] = amp
        if np.any(gone):
            # A blow-up diverges; a step-size failure is no verdict on the motion.
            pts.code[active[gone]] = np.where(failure[gone] == 1, verdict.DIVERGED,
                                              verdict.NOT_SETTLED)
            active, samples = active[~gone], samples[~gone]
        if t_end >= rule.t_min - 1e-9 and active.size:
            verdicts = verdict.judge_rows(pts.recent[active], k + 1 - first, rule,
                                          pts.max_real[active],
                                          pts.stable[active])
            for i, (p, v) in enumerate(zip(active, verdicts)):
                if v == "limit cycle":
                    pts.code[p] = verdict.LIMIT_CYCLE
                    pts.amplitude[p] = pts.recent[p, -1]
                    pts.frequency_hz[p] = cycle_frequency(grid, samples[i])
                elif v == "decayed":
                    pts.code[p] = verdict.DECAYED
                    pts.amplitude[p] = 0.0
        if t_end >= rule.t_max - 1e-9:
            pts.code[pts.running] = verdict.NOT_SETTLED
        run_time = np.where(pts.running, np.minimum(pts.t_run, rule.t_max), rule.t_max)
        yield float(run_time.mean()) / rule.t_max if pts.size else 1.0
    return pts


@dataclass(frozen=True)
class BatchedCycles:
    """What the nonlinear motion settles to at every point of a batch (arrays of one shape)."""

    model: GearModel
    rule: SettleRule
    code: Codes  #: index into :data:`~lagesh.analysis.integration.verdict.VERDICTS`
    amplitude: Array  #: rad, ψ amplitude (half peak-to-peak) of the cycle; 0 if decayed, else nan
    frequency_hz: Array  #: Hz, of the cycle (nan unless a limit cycle)
    last_amplitude: Array  #: rad, ψ amplitude in the last window simulated (nan: none)
    t_run: Array  #: s simulated
    linear_stable: NDArray[np.bool_]  #: the linearisation at the equilibrium is stable
    linear_max_real: Array  #: 1/s, largest real part of its poles (nan: no equilibrium)
    steps: NDArray[np.int64] = field(repr=False)  #: accepted integration steps
    settings: IntegrationSettings = BATCHED

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.code.shape)

    @property
    def status(self) -> NDArray[np.str_]:
        """Each point's verdict as text (one of
        :data:`~lagesh.analysis.integration.verdict.VERDICTS`)."""
        return verdict.verdict_names(self.code)

    def counts(self) -> dict[str, int]:
        """Points of each verdict: the four of ``limit_cycle``, and "no equilibrium" if any."""
        out = {s: int(np.count_nonzero(self.code == k)) for k, s in enumerate(verdict.VERDICTS)}
        if not out["no equilibrium"]:
            del out["no equilibrium"]
        return out

    @classmethod
    def from_points(cls, model: GearModel, rule: SettleRule, pts: PointSet, shape: tuple[int, ...],
                    settings: IntegrationSettings = BATCHED) -> BatchedCycles:
        """The result of a finished :class:`PointSet` whose indices cover ``shape``."""
        size = int(np.prod(shape))
        if pts.size != size or np.any(pts.running):
            raise ValueError("the point set does not hold a verdict for every point")
        order = np.argsort(pts.index, kind="stable")
        p = pts.take(order)
        last = p.recent[:, -1]

        def shaped(a: NDArray[Any]) -> NDArray[Any]:
            return a.reshape(shape)

        return cls(model, rule, shaped(p.code), shaped(p.amplitude), shaped(p.frequency_hz),
                   shaped(last), shaped(p.t_run), shaped(p.stable), shaped(p.max_real),
                   shaped(p.steps), settings)


def iter_batched_limit_cycles(
    model: GearModel,
    params: GearParameters,
    rule: SettleRule | None = None,
    settings: IntegrationSettings = BATCHED,
) -> Work[BatchedCycles]:
    """The limit cycle (or decay) of every operating point held in ``params``, all at once.

    Parameters
    ----------
    model
        The gear model.
    params
        Parameters whose values (scalars or arrays) broadcast to the batch's shape.
    rule
        Start (``psi0``, rad), windows, limits (s) and tolerance: :class:`SettleRule`.
    settings
        The integrator's tolerances and largest step.

    Yields
    ------
    float
        After each window: the fraction of the batch's simulated time done (a cancel
        point: closing the generator stops the work).

    Returns
    -------
    BatchedCycles
        Arrays of the batch's shape: verdict, amplitude (rad), frequency (Hz), run (s).
    """
    rule = rule or SettleRule()
    params = model.bind(params)
    pts = start_points(model, params, rule, settings)
    pts = yield from iter_advance(model, pts, rule, settings)
    return BatchedCycles.from_points(model, rule, pts, params.shape, settings)


def batched_limit_cycles(model: GearModel, params: GearParameters,
                         rule: SettleRule | None = None,
                         settings: IntegrationSettings = BATCHED) -> BatchedCycles:
    """Run :func:`iter_batched_limit_cycles` to completion (same arguments)."""
    return run(iter_batched_limit_cycles(model, params, rule, settings))
