"""Limit cycles of many operating points at once: a batched Dormand–Prince 8(5,3) integrator.

:func:`iter_batched_limit_cycles` answers, for every point of a batch of
operating points, what :func:`lagesh.analysis.dynamics.limit_cycle.limit_cycle`
answers for one: the nonlinear motion from ψ = ψ* + ``psi0`` settles on a
limit cycle (its amplitude and frequency), decays, does not settle by
``t_max``, or diverges (|ψ − ψ*| > π/2). The verdicts are the same because
the rule is the same code: every point is simulated in windows of
``rule.window`` seconds, ψ sampled on the same times (every
:data:`~lagesh.analysis.dynamics.simulation.SAMPLE_DT`), each window's
amplitude taken as :func:`~lagesh.analysis.dynamics.settling.peak_amplitude`
takes it (half the peak-to-peak, parabola-refined extremes;
:func:`peak_amplitudes` is its row-wise twin, number for number), and
:func:`~lagesh.analysis.dynamics.settling.judge` itself decides after each
window from the first verdict time ``t_min`` on.

Only the integration differs: instead of one ``solve_ivp`` per point, one
explicit Runge–Kutta scheme advances every point at once on numpy arrays —
the coefficients and the step-size control of scipy's DOP853 (Hairer's
8(5,3) pair, the method ``limit_cycle`` uses, with its tolerances), but
each point with its own step size, error estimate and accept/reject
decision. Points that reach their verdict leave the arrays, and within a
window so do points that have reached its end: the arrays shrink as the
work does. ψ at the sample times comes from the quintic Hermite
interpolant through ψ, ψ' and ψ'' at both ends of a step (its error is
≈ 3·10⁻⁶ of the amplitude at the ≈ 1.7 ms steps taken here; it is free,
since ψ' is a state and ψ'' is in the stages).

The right-hand side is the model's own equations as
:mod:`lagesh.models.symbolic` generates them (:func:`batch_rhs`: every
argument under a name of its own; with ``where`` in place of ``select``,
several times cheaper on the short arrays of a shrinking batch; for a large
model, its parts free of the states computed once a window:
:func:`_batch_parts`). Every operation on the batch is element-wise — no
BLAS product, no sum across points — so a point's result does not depend
on which other points share its batch: a map computed in
one chunk or in many gives identical arrays. That is also what lets work
be resumed: :class:`PointSet` is the state of some points at a window
boundary (picklable), :func:`iter_advance` carries it on, and the points
still running in several sets can be gathered into one
(:meth:`PointSet.concat`) and carried on together, with the same results.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.integrate
from numpy.typing import NDArray

from lagesh.analysis.dynamics.settling import STATUSES, SettleRule, cycle_frequency, judge
from lagesh.analysis.dynamics.simulation import ATOL, RTOL, SAMPLE_DT, yaw_index
from lagesh.analysis.progress import run
from lagesh.analysis.stability.verdict import MARGINAL_RTOL
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters, get_model

Array = NDArray[np.float64]
Codes = NDArray[np.int8]

#: Verdicts of a batch: :data:`~lagesh.analysis.dynamics.settling.STATUSES` and, for a point
#: where the model has no equilibrium (Newton did not converge) or no finite linearisation,
#: "no equilibrium" — such a point is not simulated (``limit_cycle`` refuses it).
BATCH_STATUSES = (*STATUSES, "no equilibrium")
LIMIT_CYCLE, DECAYED, NOT_SETTLED, DIVERGED, NO_EQUILIBRIUM = range(5)
RUNNING = -1


@dataclass(frozen=True)
class IntegratorSettings:
    """Error control of the batched integrator.

    The shimmy mode is ≈ 50 Hz and lightly damped: the tolerances are those
    of :mod:`lagesh.analysis.dynamics.simulation` (which ``limit_cycle``
    uses); the step is capped at 1/9 of a 56 Hz period, above the ≈ 1.7 ms
    that DOP853's error control then chooses (the cap matters only while
    the motion is tiny).
    """

    rtol: float = RTOL
    atol: float = ATOL
    max_step: float = 2e-3  #: s

    def __post_init__(self) -> None:
        if not (1e-14 <= self.rtol < 1e-2 and 0 < self.atol and 1e-6 <= self.max_step <= 0.1):
            raise LageshInputError(
                f"rtol = {self.rtol:g}, atol = {self.atol:g}, max_step = {self.max_step:g} s; "
                "allowed: 1e-14 ≤ rtol < 1e-2, atol > 0, 1e-6 ≤ max_step ≤ 0.1 s")


# scipy's DOP853 (Hairer's DOP853: 12 stages, 8th order, 5th- and 3rd-order error estimators).
_DOP = scipy.integrate.DOP853
_N_STAGES: int = _DOP.n_stages
_ORDER: int = _DOP.error_estimator_order
_EXPONENT = -1.0 / (_ORDER + 1)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0


def _terms(row: Any) -> list[tuple[int, float]]:
    return [(j, float(a)) for j, a in enumerate(np.asarray(row, dtype=float)) if a != 0]


#: The non-zero coefficients of each stage, of the solution and of both error estimators
#: (the tableau is sparse: fewer array operations).
_STAGES = [_terms(np.asarray(_DOP.A)[s, :s]) for s in range(_N_STAGES)]
_WEIGHTS = _terms(_DOP.B)
_E5 = _terms(_DOP.E5)
_E3 = _terms(_DOP.E3)


# --- the right-hand side ----------------------------------------------------------------

_RHS_CACHE: weakref.WeakKeyDictionary[GearModel, Callable[..., list[Any]]] = \
    weakref.WeakKeyDictionary()


def batch_rhs(model: GearModel) -> Callable[..., list[Any]]:
    """f(states…, parameters…, M) of ``model`` on numpy arrays, with Piecewise as ``where``.

    The same expressions as :attr:`CompiledModel.rhs
    <lagesh.models.symbolic.CompiledModel.rhs>`, and the same generated code
    for a large model (its DAG printer prints ``where`` already: nothing is
    generated here). A small model's ``rhs`` prints Piecewise with ``select``
    (≈ 15 µs a call whatever the length of the arrays), so f is printed again
    by :func:`~lagesh.models.symbolic.generate` with ``where=True``: sympy's
    printer with CSE, every argument under a name of its own (``_a<k>``), so
    that no name of the model (a parameter called ``numpy``, ``select`` or
    ``x0``) can shadow the generated code.
    """
    fn = _RHS_CACHE.get(model)
    if fn is None:
        c = model.compiled
        if c.small:
            import sympy as sp

            from lagesh.models.symbolic import generate

            symbols = [sp.Symbol(s, real=True) for s in (*c.states, *c.parameters)]
            symbols.append(sp.Symbol(c.input or "_no_input", real=True))
            fn = generate(symbols, [c.expressions[s] for s in c.states], "numpy", small=True,
                          where=True)
        else:
            fn = c.rhs
        _RHS_CACHE[model] = fn
    return fn


_PARTS_CACHE: weakref.WeakKeyDictionary[
    GearModel, tuple[Callable[..., list[Any]] | None, Callable[..., list[Any]]]] = \
    weakref.WeakKeyDictionary()


def _state_free_parts(exprs: Sequence[Any], states: set[Any]) -> list[Any]:
    """The largest subexpressions of ``exprs`` free of ``states`` that are not atoms: each
    is computed once a window instead of at every stage (walked as a DAG: once a node)."""
    from sympy.functions.elementary.piecewise import ExprCondPair

    from lagesh.models.symbolic import postorder

    order = postorder(exprs)  # every node once, its arguments before it
    depends: dict[int, bool] = {}
    for node in order:
        # A condition–value pair is printed by its Piecewise: never taken out whole.
        if isinstance(node, ExprCondPair) or node in states:
            depends[id(node)] = True
        else:
            depends[id(node)] = any(depends[id(a)] for a in node.args)
    parts: dict[Any, None] = {}
    for node in order:
        if depends[id(node)]:
            for a in node.args:
                if a.args and not depends[id(a)]:
                    parts.setdefault(a)
    for root in exprs:
        if root.args and not depends[id(root)]:
            parts.setdefault(root)
    return list(parts)


def _batch_parts(model: GearModel) -> tuple[Callable[..., list[Any]] | None,
                                            Callable[..., list[Any]]]:
    """(``hoist``, ``f``) for the integrator: ``hoist(parameters…, M)`` the subexpressions
    of f free of the states (:func:`_state_free_parts`), ``f(states…, parameters…, M,
    hoisted…)``. Only for a large model whose f the DAG printer printed (its code grows
    with the model; a 40-state linear file: 1600 coefficients a0 + a1·V + a2·e once a
    window, not at each of DOP853's 13 stages); otherwise ``hoist`` is None and ``f`` is
    :func:`batch_rhs`, unchanged."""
    parts = _PARTS_CACHE.get(model)
    if parts is None:
        c = model.compiled
        parts = (None, batch_rhs(model))
        if not c.small and hasattr(c.rhs, "source"):  # printed by the DAG printer
            import sympy as sp

            from lagesh.models.symbolic import generate

            x = [sp.Symbol(s, real=True) for s in c.states]
            rest = [sp.Symbol(s, real=True) for s in c.parameters]
            rest.append(sp.Symbol(c.input or "_no_input", real=True))
            f = [c.expressions[s] for s in c.states]
            hoisted = _state_free_parts(f, set(x))
            if hoisted:
                hoist = generate(rest, hoisted, "numpy", small=False)
                fn = generate([*x, *rest, *hoisted], f, "numpy", small=False)
                if hasattr(hoist, "source") and hasattr(fn, "source"):
                    parts = (hoist, fn)
        _PARTS_CACHE[model] = parts
    return parts


# --- the window amplitude and the verdict, row by row ------------------------------------


def peak_amplitudes(psi: Array) -> Array:
    """:func:`~lagesh.analysis.dynamics.settling.peak_amplitude` of every row of ``psi``
    (points × samples, at least 3 samples), with the same arithmetic: the same numbers."""
    d = np.diff(psi, axis=1)
    row, col = np.nonzero(d[:, :-1] * d[:, 1:] < 0)  # interior extremes (col + 1)
    y0, y1, y2 = psi[row, col], psi[row, col + 1], psi[row, col + 2]
    den = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        ext = np.where(den != 0, y1 - 0.125 * (y2 - y0) ** 2 / den, y1)
    hi = psi.max(axis=1)
    lo = psi.min(axis=1)
    np.maximum.at(hi, row, ext)
    np.minimum.at(lo, row, ext)
    has = np.zeros(psi.shape[0], dtype=bool)
    has[row] = True
    return np.where(has, 0.5 * (hi - lo), np.max(np.abs(psi), axis=1))


#: Windows of amplitude history kept: :func:`judge` looks at no more than the last four (and
#: at how many there are).
HISTORY = 4


def judge_rows(recent: Array, judged: int, rule: SettleRule, rate: Array,
               stable: NDArray[np.bool_]) -> list[str | None]:
    """:func:`~lagesh.analysis.dynamics.settling.judge` of every row of ``recent`` (the last
    :data:`HISTORY` window amplitudes, oldest first, of ``judged`` windows under judgement).

    ``judge`` reads only the last amplitude, whether there are four, and the last four,
    so it gets the last ``min(4, judged)``: the same verdict as on the whole history.
    It is called only where it can return one (a quick necessary condition picks those).
    """
    last = recent[:, -1]
    candidates = last < rule.decay_amplitude
    if judged >= 4:
        d = np.diff(recent, axis=1)
        with np.errstate(invalid="ignore"):
            small = np.all(np.abs(d) <= rule.tolerance * recent[:, 1:], axis=1)
        shrinking = stable & (d[:, 1] < 0) & (d[:, 2] < 0)
        candidates |= small | shrinking
    verdicts: list[str | None] = [None] * recent.shape[0]
    keep = min(HISTORY, judged)
    for i in np.flatnonzero(candidates):
        verdicts[i] = judge(recent[i, HISTORY - keep:], rule, float(rate[i]), bool(stable[i]))
    return verdicts


# --- the state of some points, and the integrator that carries it on -----------------------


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
    code: Codes  #: verdict (:data:`BATCH_STATUSES`), :data:`RUNNING` until there is one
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
        return self.code == RUNNING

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


def _combine(K: list[Array], terms: list[tuple[int, float]], h: Array | None = None,
             y: Array | None = None) -> Array:
    """Σ c_j·K_j (then y + h·Σ …), term by term in a fixed order: element-wise, so each point's
    value is the same whatever else is in the batch (a BLAS product would not promise it)."""
    (j, c), *rest = terms
    acc = K[j] * c
    tmp = np.empty_like(acc)
    for j, c in rest:
        np.multiply(K[j], c, out=tmp)
        acc += tmp
    if h is not None:
        acc *= h
    if y is not None:
        acc += y
    return acc


def _rows_sum(rows: Array) -> Array:
    """Σ over the first axis, added in a fixed order (per point, whatever the batch)."""
    s = rows[0]
    for r in rows[1:]:
        s = s + r
    return s


class _Integrator:
    """The batched DOP853 of one model under one rule (see the module doc)."""

    def __init__(self, m: GearModel, rule: SettleRule, settings: IntegratorSettings) -> None:
        self.hoist, self.fn = _batch_parts(m)
        self.n = m.n_states
        self.yaw = yaw_index(m.name)
        rate = m.coordinates.get(m.states[self.yaw])
        self.rate = m.states.index(rate) if rate is not None else None
        self.rule, self.settings = rule, settings
        self.n_win = max(8, round(rule.window / SAMPLE_DT))  # as limit_cycle samples

    def arguments(self, args: list[Any]) -> list[Any]:
        """The arguments of f after the states, from the model's parameters ``args`` (M = 0,
        then the subexpressions free of the states, if any): what the other methods take as
        ``args`` (a float, or one value a point, like the parameters)."""
        work = [*args, 0.0]
        if self.hoist is not None:
            work.extend(self.hoist(*work))
        return work

    def rhs(self, y: Array, args: list[Any]) -> Array:
        """f at states ``y`` (n, points); ``args`` from :meth:`arguments`."""
        vals = self.fn(*y, *args)
        out = np.empty_like(y)
        for i, v in enumerate(vals):
            out[i] = v
        return out

    def initial_step(self, y: Array, f: Array, args: list[Any]) -> Array:
        """scipy's ``select_initial_step`` (Hairer, Nørsett & Wanner II.4), point by point."""
        s = self.settings
        scale = s.atol + np.abs(y) * s.rtol
        d0 = np.sqrt(_rows_sum((y / scale) ** 2) / self.n)
        d1 = np.sqrt(_rows_sum((f / scale) ** 2) / self.n)
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
        h0 = np.minimum(h0, self.rule.window)
        f1 = self.rhs(y + h0 * f, args)
        d2 = np.sqrt(_rows_sum(((f1 - f) / scale) ** 2) / self.n) / h0
        dmax = np.maximum(d1, d2)
        h1 = np.where(dmax <= 1e-15, np.maximum(1e-6, h0 * 1e-3),
                      (0.01 / np.maximum(dmax, 1e-300)) ** (1.0 / (_ORDER + 1)))
        return np.minimum(np.minimum(100 * h0, h1), s.max_step)

    def step(self, y: Array, f: Array, h: Array, args: list[Any]) -> tuple[Array, Array, Array]:
        """One DOP853 step of every point (the equations are autonomous): y, f(y) and the
        error norm, as scipy's DOP853 computes them."""
        K = [f]
        for s in range(1, _N_STAGES):
            K.append(self.rhs(_combine(K, _STAGES[s], h, y), args))
        y_new = _combine(K, _WEIGHTS, h, y)
        f_new = self.rhs(y_new, args)
        K.append(f_new)
        scale = np.maximum(np.abs(y), np.abs(y_new))
        scale *= self.settings.rtol
        scale += self.settings.atol
        n5 = _rows_sum(np.square(_combine(K, _E5) / scale))
        n3 = _rows_sum(np.square(_combine(K, _E3) / scale))
        err = np.where((n5 == 0) & (n3 == 0), 0.0,
                       h * n5 / np.sqrt((n5 + 0.01 * n3) * self.n))
        return y_new, f_new, err

    def yaw_rates(self, y: Array, f: Array, args: list[Any]) -> tuple[Array, Array]:
        """ψ' and ψ'' at states ``y`` (f = f(y))."""
        if self.rate is not None:
            return y[self.rate], f[self.rate]
        # ψ is not a coordinate with a rate state: ψ'' = ∇f_ψ · f, by a directional difference.
        eps = 1e-7 * (1.0 + np.abs(y).max(axis=0)) / np.maximum(1.0, np.abs(f).max(axis=0))
        g = self.rhs(y + eps * f, args)
        return f[self.yaw], (g[self.yaw] - f[self.yaw]) / eps

    def window(self, pts: PointSet, active: NDArray[np.intp], t0: float) -> tuple[Array, Array]:
        """Integrate the ``active`` points of ``pts`` over one window from t0, in place.

        Returns ψ − ψ* at the window's sample times (active × samples) and, for
        each point, whether it failed: passed |ψ − ψ*| > π/2 or blew up (1, a
        divergence), or could not keep the error within tolerance with the
        smallest step (2); 0 if neither.
        """
        yaw, last = self.yaw, self.n_win
        dt = self.rule.window / last
        t_end = t0 + self.rule.window
        # The sample times, and beyond them a margin that one step's samples may overrun.
        pad = math.ceil(self.settings.max_step / dt) + 2
        times = t0 + dt * np.arange(last + 1 + pad, dtype=float)
        times[:last + 1] = t0 + np.linspace(0.0, self.rule.window, last + 1)  # as limit_cycle
        times[last] = t_end
        max_step = self.settings.max_step
        min_step = 10 * float(np.spacing(max(t_end, 1.0)))
        m = active.size
        samples = np.full((m, last + 1 + pad), np.nan)
        samples[:, 0] = pts.y[yaw, active] - pts.psi_eq[active]
        stuck_at = np.zeros(m, dtype=bool)  # could not keep the error within tolerance ...
        blew_up = np.zeros(m, dtype=bool)  # ... because the state stopped being finite
        # The work set: positions into ``active``, shrinking as points reach t_end.
        pos = np.arange(m)
        y, f, h = pts.y[:, active], pts.f[:, active], pts.h[active]
        args = self.arguments([a[active] if np.ndim(a) else a for a in pts.args])
        eq = pts.psi_eq[active]
        nxt = np.ones(m, dtype=np.intp)  # next sample
        rejected = np.zeros(m, dtype=bool)
        t = np.full(m, t0)
        steps = np.zeros(m, dtype=np.int64)
        while pos.size:
            h_want = np.minimum(h, max_step)
            room = t_end - t
            clipped = h_want >= room
            h_try = np.where(clipped, room, h_want)
            y_new, f_new, err = self.step(y, f, h_try, args)
            ok = err < 1.0  # nan (a blow-up) is not
            factor = _SAFETY * err ** _EXPONENT
            grow = np.minimum(factor, np.where(rejected, 1.0, _MAX_FACTOR))
            h_next = h_try * np.where(ok, grow, np.fmax(factor, _MIN_FACTOR))
            # A step cut short by the window's end says nothing about the next one.
            h_next = np.where(ok & clipped, np.maximum(h_next, h_want), h_next)
            t_new = np.where(clipped, t_end, t + h_try)
            self._sample(samples, pos, ok, t, t_new, h_try, y, f, y_new, f_new, args, eq, nxt,
                         times)
            y = np.where(ok, y_new, y)
            f = np.where(ok, f_new, f)
            t = np.where(ok, t_new, t)
            steps[pos] += ok
            rejected = ~ok
            h = h_next
            stuck = ~ok & (h_next < min_step)
            # Past |ψ − ψ*| > π/2 the verdict is in, and going on could take forever (sin ψ
            # of a runaway ψ oscillates ever faster): stop there.
            away = ok & (np.abs(y[yaw] - eq) > math.pi / 2)
            done = (t >= t_end) | stuck | away
            if np.any(done):
                stuck_at[pos[stuck]] = True
                blew_up[pos[stuck]] = ~np.all(np.isfinite(y_new[:, stuck]), axis=0)
                blew_up[pos[away]] = True
                at = active[pos[done]]
                pts.y[:, at], pts.f[:, at], pts.h[at] = y[:, done], f[:, done], h[done]
                keep = ~done
                pos, y, f, h, t = pos[keep], y[:, keep], f[:, keep], h[keep], t[keep]
                nxt, rejected, eq = nxt[keep], rejected[keep], eq[keep]
                args = [a[keep] if np.ndim(a) else a for a in args]
        pts.steps[active] += steps
        samples = samples[:, :last + 1]  # (nan where a point that failed took none)
        failure = np.where(stuck_at, 2, 0).astype(np.int8)
        with np.errstate(invalid="ignore"):
            blown = np.any(np.abs(samples) > math.pi / 2, axis=1) | blew_up
        failure[blown] = 1
        return samples, failure

    def _sample(self, samples: Array, pos: NDArray[np.intp], ok: NDArray[np.bool_], t: Array,
                t_new: Array, h: Array, y: Array, f: Array, y_new: Array, f_new: Array,
                args: list[Any], eq: Array, nxt: NDArray[np.intp], times: Array) -> None:
        """ψ − ψ* at the sample times inside each accepted step (quintic Hermite through ψ,
        ψ', ψ'' at both ends) into ``samples``; advances ``nxt``.

        Every point writes the same number of values, starting at its next
        sample: those past its step land on samples still to come (or in the
        margin beyond the last), which a later step overwrites — so no value
        is ever left there that its own step did not compute.
        """
        count = np.where(ok, np.searchsorted(times[:samples.shape[1] - 1], t_new,
                                             side="right") - nxt, 0)
        k_max = int(count.max(initial=0))
        if k_max <= 0:
            return
        v0, a0 = self.yaw_rates(y, f, args)
        v1, a1 = self.yaw_rates(y_new, f_new, args)
        p0 = y[self.yaw]
        dp = y_new[self.yaw] - p0
        hv0, hv1 = h * v0, h * v1
        h2 = h * h
        ha0, ha1 = h2 * a0, h2 * a1
        c2 = 0.5 * ha0
        c3 = 10 * dp - 6 * hv0 - 4 * hv1 - 1.5 * ha0 + 0.5 * ha1
        c4 = -15 * dp + 8 * hv0 + 7 * hv1 + 1.5 * ha0 - ha1
        c5 = 6 * dp - 3 * hv0 - 3 * hv1 - 0.5 * ha0 + 0.5 * ha1
        j = nxt + np.arange(k_max)[:, None]  # (k_max, work)
        th = (times[j] - t) / h
        val = th * c5
        for c in (c4, c3, c2, hv0):
            val += c
            val *= th
        val += p0 - eq
        samples[pos, j] = val
        nxt += count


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


def start_points(model: str | GearModel, params: GearParameters, rule: SettleRule,
                 settings: IntegratorSettings | None = None) -> PointSet:
    """Every operating point held in ``params`` (flattened, C order) at t = 0, ψ deviated by
    ``rule.psi0`` from its equilibrium; points with no equilibrium already judged."""
    settings = settings or IntegratorSettings()
    m = get_model(model)
    params = m.bind(params)
    size = int(np.prod(params.shape))
    x_eq, found, stable, max_real = _linear(m, params, size)
    args = _flat_arguments(m, params, size)
    integ = _Integrator(m, rule, settings)
    yaw = integ.yaw
    y = np.ascontiguousarray(x_eq.T)
    y[yaw] += rule.psi0
    y[:, ~found] = 0.0
    with np.errstate(all="ignore"):
        work = integ.arguments(args)
        f = integ.rhs(y, work)
        h = integ.initial_step(y, f, work)
    code = np.where(found, RUNNING, NO_EQUILIBRIUM).astype(np.int8)
    return PointSet(np.arange(size), args, y, f, h, x_eq[:, yaw].copy(), stable, max_real,
                    np.full((size, HISTORY), np.nan), code, np.full(size, np.nan),
                    np.full(size, np.nan), np.zeros(size), np.zeros(size, dtype=np.int64))


def iter_advance(model: str | GearModel, pts: PointSet, rule: SettleRule,
                 settings: IntegratorSettings | None = None, until: int | None = None,
                 ) -> Generator[float, None, PointSet]:
    """Carry the running points of ``pts`` on, window by window, until each has its verdict
    (or, with ``until``, until ``until`` windows have been simulated).

    Yields the fraction of the set's simulated time done after each window (a cancel
    point) and returns ``pts``, updated in place.
    """
    settings = settings or IntegratorSettings()
    m = get_model(model)
    integ = _Integrator(m, rule, settings)
    first = max(0, math.ceil(rule.t_min / rule.window - 1e-9) - 1)  # as limit_cycle judges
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
            pts.code[active[gone]] = np.where(failure[gone] == 1, DIVERGED, NOT_SETTLED)
            active, samples = active[~gone], samples[~gone]
        if t_end >= rule.t_min - 1e-9 and active.size:
            verdicts = judge_rows(pts.recent[active], k + 1 - first, rule, pts.max_real[active],
                                  pts.stable[active])
            for i, (p, v) in enumerate(zip(active, verdicts)):
                if v == "limit cycle":
                    pts.code[p] = LIMIT_CYCLE
                    pts.amplitude[p] = pts.recent[p, -1]
                    pts.frequency_hz[p] = cycle_frequency(grid, samples[i])
                elif v == "decayed":
                    pts.code[p] = DECAYED
                    pts.amplitude[p] = 0.0
        if t_end >= rule.t_max - 1e-9:
            pts.code[pts.running] = NOT_SETTLED
        run_time = np.where(pts.running, np.minimum(pts.t_run, rule.t_max), rule.t_max)
        yield float(run_time.mean()) / rule.t_max if pts.size else 1.0
    return pts


@dataclass(frozen=True)
class BatchedCycles:
    """What the nonlinear motion settles to at every point of a batch (arrays of one shape)."""

    model: str
    rule: SettleRule
    code: Codes  #: index into :data:`BATCH_STATUSES`
    amplitude: Array  #: rad, ψ amplitude (half peak-to-peak) of the cycle; 0 if decayed, else nan
    frequency_hz: Array  #: Hz, of the cycle (nan unless a limit cycle)
    last_amplitude: Array  #: rad, ψ amplitude in the last window simulated (nan: none)
    t_run: Array  #: s simulated
    linear_stable: NDArray[np.bool_]  #: the linearisation at the equilibrium is stable
    linear_max_real: Array  #: 1/s, largest real part of its poles (nan: no equilibrium)
    steps: NDArray[np.int64] = field(repr=False)  #: accepted integration steps
    settings: IntegratorSettings = field(default_factory=IntegratorSettings)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.code.shape)

    @property
    def status(self) -> NDArray[np.str_]:
        """Each point's verdict as text (see :data:`BATCH_STATUSES`)."""
        return np.asarray(BATCH_STATUSES)[self.code.reshape(-1)].reshape(self.code.shape)

    def counts(self) -> dict[str, int]:
        """Points of each verdict: the four of ``limit_cycle``, and "no equilibrium" if any."""
        out = {s: int(np.count_nonzero(self.code == k)) for k, s in enumerate(BATCH_STATUSES)}
        if not out["no equilibrium"]:
            del out["no equilibrium"]
        return out

    @classmethod
    def from_points(cls, model: str, rule: SettleRule, pts: PointSet, shape: tuple[int, ...],
                    settings: IntegratorSettings | None = None) -> BatchedCycles:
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
                   shaped(p.steps), settings or IntegratorSettings())


def iter_batched_limit_cycles(
    model: str | GearModel,
    params: GearParameters,
    rule: SettleRule | None = None,
    settings: IntegratorSettings | None = None,
) -> Generator[float, None, BatchedCycles]:
    """The limit cycle (or decay) of every operating point held in ``params``, all at once.

    Parameters
    ----------
    model
        A model name, model file or :class:`~lagesh.models.GearModel`.
    params
        Parameters whose values (scalars or arrays) broadcast to the batch's shape.
    rule
        Start (``psi0``, rad), windows, limits (s) and tolerance: :class:`SettleRule`.
    settings
        The integrator's tolerances and largest step (:class:`IntegratorSettings`).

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
    settings = settings or IntegratorSettings()
    m = get_model(model)
    params = m.bind(params)
    pts = start_points(m, params, rule, settings)
    pts = yield from iter_advance(m, pts, rule, settings)
    return BatchedCycles.from_points(m.name, rule, pts, params.shape, settings)


def batched_limit_cycles(model: str | GearModel, params: GearParameters,
                         rule: SettleRule | None = None,
                         settings: IntegratorSettings | None = None) -> BatchedCycles:
    """Run :func:`iter_batched_limit_cycles` to completion (same arguments)."""
    return run(iter_batched_limit_cycles(model, params, rule, settings))
