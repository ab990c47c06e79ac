"""scipy's DOP853, step for step, compiled by numba: one period of a cycle in microseconds.

:func:`dop853` is the algorithm of ``scipy.integrate.solve_ivp(method="DOP853")``
— its tableau (taken from scipy), its first-step selection, error norm
(the 5th- and 3rd-order estimators combined), step-size factors (safety 0.9,
0.2…10) and its 7th-order dense output at requested times — written as
plain loops and compiled once for every model: the right-hand side is a
*kernel* of :mod:`lagesh.models.kernels`, passed as a first-class function of
one signature, so this module's machine code is cached on disk and the
kernel is the only thing compiled per model. Its results equal scipy's to
rounding (the sums are taken in another order; tests compare them), so which
path ran never changes an answer.

``mode`` 0 integrates y' = f(y); mode 1 the variational equations of the
shooting method: y = (x, W) with W the n × (n + k) matrix (∂φ/∂x₀ | ∂φ/∂p)
row by row, W' = J·W + (0 | ∂f/∂p), from one kernel call per stage giving f,
J and the k columns ∂f/∂p (:func:`lagesh.models.kernels.flow_kernel`).

Returns the end state, a status (0 reached the end; −1 the step size fell
below scipy's smallest; −2 the state stopped being finite) and the number of
kernel calls; the rows ``rows`` of the state at the times ``t_eval`` are
written into ``samples`` (scipy's dense output, as with ``t_eval``).
"""

from __future__ import annotations

import itertools
import math
import threading
from typing import Any

import numba
import numpy as np
import scipy.integrate
from numba import types

from lagesh.models.kernels import kernel_signature

_DOP = scipy.integrate.DOP853
_A = np.ascontiguousarray(_DOP.A, dtype=np.float64)
_B = np.ascontiguousarray(_DOP.B, dtype=np.float64)
_C = np.ascontiguousarray(_DOP.C, dtype=np.float64)
_E3 = np.ascontiguousarray(_DOP.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_DOP.E5, dtype=np.float64)
_D = np.ascontiguousarray(_DOP.D, dtype=np.float64)
_A_EXTRA = np.ascontiguousarray(_DOP.A_EXTRA, dtype=np.float64)
_C_EXTRA = np.ascontiguousarray(_DOP.C_EXTRA, dtype=np.float64)
_STAGES = int(_DOP.n_stages)  # 12
_EXTENDED = _STAGES + 1 + _A_EXTRA.shape[0]  # 16
_EXPONENT = -1.0 / (int(_DOP.error_estimator_order) + 1)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0

#: Status codes of :func:`dop853`.
REACHED, STEP_TOO_SMALL, NOT_FINITE, TOO_MANY_STEPS, BAD_SPAN = 0, -1, -2, -3, -4
#: Most steps one integration takes (a runaway time span is refused, never run for hours).
MAX_STEPS = 2_000_000
STATUS_WORDS = {STEP_TOO_SMALL: "required step size is less than spacing between numbers",
                NOT_FINITE: "the state is no longer finite",
                TOO_MANY_STEPS: f"more than {MAX_STEPS:,} steps",
                BAD_SPAN: "the end time is not a finite time after the start"}

_KERNEL = types.FunctionType(kernel_signature())
_SIGNATURE = types.Tuple((types.float64[::1], types.int64, types.int64))(
    _KERNEL, types.int64, types.int64, types.int64, types.float64[::1], types.float64,
    types.float64, types.float64[::1], types.float64, types.float64, types.float64,
    types.float64[::1], types.int64[::1], types.float64[:, ::1])


@numba.njit(cache=True)
def _rhs(f: Any, mode: int, n: int, k: int, y: Any, p: Any, out: Any, parts: Any) -> None:
    """out = y' (mode 0: f(y); mode 1: the variational equations, see the module doc)."""
    if mode == 0:
        f(y, p, out)
        return
    f(y, p, parts)
    m = n + k
    for i in range(n):
        out[i] = parts[i]
    for i in range(n):
        row = n + i * n
        for j in range(m):
            s = 0.0
            for q in range(n):
                s += parts[row + q] * y[n + q * m + j]
            if j >= n:
                s += parts[n + n * n + (j - n) * n + i]
            out[n + i * m + j] = s


@numba.njit(cache=True)
def _rms(x: Any, scale: Any) -> float:
    s = 0.0
    for i in range(x.size):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.size)


@numba.njit(cache=True)
def _stage_state(K: Any, a: Any, s: int, y: Any, h: float, out: Any) -> None:
    """out = y + h·Σ_{j<s} a_j K_j: the state at which stage s is evaluated."""
    for i in range(y.size):
        acc = 0.0
        for j in range(s):
            acc += K[j, i] * a[j]
        out[i] = y[i] + acc * h


@numba.njit(cache=True)
def _stages(f: Any, mode: int, n: int, k: int, y: Any, fy: Any, h: float, p: Any, K: Any,
            ytmp: Any, y_new: Any, parts: Any, rtol: float, atol: float) -> tuple[float, float]:
    """One DOP853 step of size h from (y, fy): the stages into K (K[12] = f(y_new)), y_new,
    and the squared norms of the 5th- and 3rd-order error estimates (scipy's)."""
    dim = y.size
    for i in range(dim):
        K[0, i] = fy[i]
    for s in range(1, _STAGES):
        _stage_state(K, _A[s], s, y, h, ytmp)
        _rhs(f, mode, n, k, ytmp, p, K[s], parts)
    for i in range(dim):
        acc = 0.0
        for j in range(_STAGES):
            acc += K[j, i] * _B[j]
        y_new[i] = y[i] + h * acc
    _rhs(f, mode, n, k, y_new, p, K[_STAGES], parts)
    e5 = 0.0
    e3 = 0.0
    for i in range(dim):
        sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        a5 = 0.0
        a3 = 0.0
        for j in range(_STAGES + 1):
            a5 += K[j, i] * _E5[j]
            a3 += K[j, i] * _E3[j]
        a5 /= sc
        a3 /= sc
        e5 += a5 * a5
        e3 += a3 * a3
    return e5, e3


@numba.njit(_SIGNATURE, cache=True)
def dop853(f: Any, mode: int, n: int, k: int, y0: Any, t0: float, t1: float, p: Any,
           rtol: float, atol: float, max_step: float, t_eval: Any, rows: Any,
           samples: Any) -> tuple[Any, int, int]:
    dim = y0.size
    parts = np.empty(n + n * n + n * k if mode == 1 else 1)
    y = y0.copy()
    fy = np.empty(dim)
    _rhs(f, mode, n, k, y, p, fy, parts)
    nfev = 1
    n_eval = t_eval.size
    ie = 0
    if not (math.isfinite(t1) and t1 >= t0):  # forward only, over a finite span
        return y, BAD_SPAN, nfev
    interval = abs(t1 - t0)
    if interval == 0.0:
        for ie in range(n_eval):
            for r in range(rows.size):
                samples[r, ie] = y[rows[r]]
        return y, REACHED, nfev
    # scipy's select_initial_step (forward only)
    scale = np.empty(dim)
    for i in range(dim):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _rms(y, scale)
    d1 = _rms(fy, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    ytmp = y + h0 * fy
    f1 = np.empty(dim)
    _rhs(f, mode, n, k, ytmp, p, f1, parts)
    nfev += 1
    d2 = _rms(f1 - fy, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (-_EXPONENT)
    h_abs = min(100.0 * h0, h1, interval, max_step)

    K = np.empty((_EXTENDED, dim))
    y_new = np.empty(dim)
    F = np.empty((7, dim))
    t = t0
    steps = 0
    while t != t1:
        steps += 1
        if steps > MAX_STEPS:
            return y, TOO_MANY_STEPS, nfev
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        h = 0.0
        t_new = t
        while not accepted:
            if h_abs < min_step:
                return y, STEP_TOO_SMALL, nfev
            t_new = t + h_abs
            if t_new - t1 > 0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            e5, e3 = _stages(f, mode, n, k, y, fy, h, p, K, ytmp, y_new, parts, rtol, atol)
            nfev += _STAGES
            finite = True
            for i in range(dim):
                if not math.isfinite(y_new[i]) or not math.isfinite(K[_STAGES, i]):
                    finite = False
            if not finite:
                return y, NOT_FINITE, nfev
            if e5 == 0.0 and e3 == 0.0:
                error_norm = 0.0
            else:
                error_norm = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * dim)
            if error_norm < 1.0:
                if error_norm == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * error_norm ** _EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= max(_MIN_FACTOR, _SAFETY * error_norm ** _EXPONENT)
                rejected = True
        if ie < n_eval and t_eval[ie] <= t_new:
            # scipy's dense output: three more stages, then the 7th-order interpolant
            for s in range(_STAGES + 1, _EXTENDED):
                _stage_state(K, _A_EXTRA[s - _STAGES - 1], s, y, h, ytmp)
                _rhs(f, mode, n, k, ytmp, p, K[s], parts)
                nfev += 1
            for i in range(dim):
                dy = y_new[i] - y[i]
                F[0, i] = dy
                F[1, i] = h * K[0, i] - dy
                F[2, i] = 2.0 * dy - h * (K[_STAGES, i] + K[0, i])
                for r in range(4):
                    acc = 0.0
                    for j in range(_EXTENDED):
                        acc += _D[r, j] * K[j, i]
                    F[3 + r, i] = h * acc
            while ie < n_eval and t_eval[ie] <= t_new:
                x = (t_eval[ie] - t) / h
                for r in range(rows.size):
                    c = rows[r]
                    v = 0.0
                    for q in range(7):
                        v += F[6 - q, c]
                        v *= x if q % 2 == 0 else 1.0 - x
                    samples[r, ie] = v + y[c]
                ie += 1
        for i in range(dim):
            y[i] = y_new[i]
            fy[i] = K[_STAGES, i]
        t = t_new
    return y, REACHED, nfev


_WINDOW_SIGNATURE = types.void(
    _KERNEL, types.float64[:, ::1], types.float64[:, ::1], types.float64[::1],
    types.float64[:, ::1], types.float64, types.float64, types.float64[::1], types.int64,
    types.int64, types.float64[::1], types.float64, types.float64, types.float64, types.float64,
    types.float64[:, ::1], types.int64[::1], types.int64[::1], types.int64[::1])


@numba.njit(cache=True)
def _yaw_rates(f: Any, y: Any, fy: Any, p: Any, yaw: int, rate: int, g: Any,
               ytmp: Any, parts: Any) -> tuple[float, float]:
    """ψ' and ψ'' at y (fy = f(y)): from ψ's rate state, else by a directional difference
    (as :meth:`~lagesh.analysis.integration.dopri.BatchIntegrator.yaw_rates`)."""
    if rate >= 0:
        return y[rate], fy[rate]
    ymax = 0.0
    fmax = 0.0
    for i in range(y.size):
        ymax = max(ymax, abs(y[i]))
        fmax = max(fmax, abs(fy[i]))
    eps = 1e-7 * (1.0 + ymax) / max(1.0, fmax)
    for i in range(y.size):
        ytmp[i] = y[i] + eps * fy[i]
    _rhs(f, 0, y.size, 0, ytmp, p, g, parts)
    return fy[yaw], (g[yaw] - fy[yaw]) / eps


@numba.njit(_WINDOW_SIGNATURE, cache=True, nogil=True)
def window_batch(f: Any, Y: Any, FY: Any, H: Any, P: Any, t0: float, t_end: float,
                 times: Any, yaw: int, rate: int, psi_eq: Any, rtol: float, atol: float,
                 max_step: float, min_step: float, samples: Any, stuck: Any, blew: Any,
                 steps: Any) -> None:
    """One window of the batched integrator, point by point: exactly the steps of
    :meth:`lagesh.analysis.integration.dopri.BatchIntegrator.window` (its step control, its
    quintic Hermite samples of ψ − ψ*, its stop past |ψ − ψ*| > π/2), each point's state,
    f and next step updated in place in the rows of Y, FY, H."""
    m, dim = Y.shape
    K = np.empty((_EXTENDED, dim))
    ytmp = np.empty(dim)
    y_new = np.empty(dim)
    g = np.empty(dim)
    parts = np.empty(1)
    n_times = samples.shape[1] - 1
    for pt in range(m):
        y = Y[pt]
        fy = FY[pt]
        p = P[pt]
        eq = psi_eq[pt]
        h = H[pt]
        t = t0
        nxt = 1
        rejected = False
        count = 0
        while True:
            h_want = min(h, max_step)
            room = t_end - t
            clipped = h_want >= room
            h_try = room if clipped else h_want
            e5, e3 = _stages(f, 0, dim, 0, y, fy, h_try, p, K, ytmp, y_new, parts, rtol, atol)
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h_try * e5 / math.sqrt((e5 + 0.01 * e3) * dim)
            ok = err < 1.0  # nan (a blow-up) is not
            factor = math.inf if err == 0.0 else _SAFETY * err ** _EXPONENT
            if ok:
                h_next = h_try * min(factor, 1.0 if rejected else _MAX_FACTOR)
                if clipped:
                    h_next = max(h_next, h_want)
            else:
                h_next = h_try * (max(_MIN_FACTOR, factor))
            t_new = t_end if clipped else t + h_try
            if ok:
                # samples inside the step: times[nxt …] ≤ t_new
                last = nxt
                while last < n_times and times[last] <= t_new:
                    last += 1
                if last > nxt:
                    v0, a0 = _yaw_rates(f, y, fy, p, yaw, rate, g, ytmp, parts)
                    v1, a1 = _yaw_rates(f, y_new, K[_STAGES], p, yaw, rate, g, ytmp, parts)
                    p0 = y[yaw]
                    dp = y_new[yaw] - p0
                    hv0 = h_try * v0
                    hv1 = h_try * v1
                    h2 = h_try * h_try
                    ha0 = h2 * a0
                    ha1 = h2 * a1
                    c2 = 0.5 * ha0
                    c3 = 10 * dp - 6 * hv0 - 4 * hv1 - 1.5 * ha0 + 0.5 * ha1
                    c4 = -15 * dp + 8 * hv0 + 7 * hv1 + 1.5 * ha0 - ha1
                    c5 = 6 * dp - 3 * hv0 - 3 * hv1 - 0.5 * ha0 + 0.5 * ha1
                    for j in range(nxt, last):
                        th = (times[j] - t) / h_try
                        val = th * c5
                        val += c4
                        val *= th
                        val += c3
                        val *= th
                        val += c2
                        val *= th
                        val += hv0
                        val *= th
                        samples[pt, j] = val + (p0 - eq)
                    nxt = last
                for i in range(dim):
                    y[i] = y_new[i]
                    fy[i] = K[_STAGES, i]
                t = t_new
                count += 1
            rejected = not ok
            h = h_next
            if not ok and h_next < min_step:
                stuck[pt] = 1
                for i in range(dim):
                    if not math.isfinite(y_new[i]):
                        blew[pt] = 1
                break
            if ok and abs(y[yaw] - eq) > math.pi / 2:
                blew[pt] = 1
                break
            if t >= t_end:
                break
        H[pt] = h
        steps[pt] += count


def integrate_kernel(kernel: Any, x0: Any, t_eval: Any, p: Any, rtol: float, atol: float,
                     max_step: float, rows: Any) -> tuple[Any, Any]:
    """y' = f(y) from x0 at t_eval[0] to t_eval[-1]: (the end state, the ``rows`` of the state
    at ``t_eval``), as ``solve_ivp(method="DOP853", t_eval=…)`` gives them. A failure — the
    step size below scipy's smallest, or a state no longer finite (where scipy's steps would
    shrink until they fail) — raises :class:`~lagesh.errors.IntegrationError`."""
    from lagesh.errors import IntegrationError

    t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
    samples = np.full((len(rows), t_eval.size), np.nan)
    y, status, _ = dop853(kernel, 0, len(x0), 0, np.ascontiguousarray(x0, dtype=np.float64),
                          float(t_eval[0]), float(t_eval[-1]), np.ascontiguousarray(p, dtype=np.float64),
                          rtol, atol, max_step, t_eval, np.asarray(rows, dtype=np.int64), samples)
    if status != REACHED:
        raise IntegrationError(f"integration failed: {STATUS_WORDS[status]}")
    return y, samples


_BATCH_SIGNATURE = types.void(
    _KERNEL, types.int64, types.int64, types.int64, types.float64[:, ::1], types.float64[::1],
    types.float64[:, ::1], types.float64, types.float64, types.float64, types.int64,
    types.int64[::1], types.float64[:, ::1], types.float64[:, :, ::1], types.int64[::1])


@numba.njit(_BATCH_SIGNATURE, cache=True, nogil=True)
def dop853_batch(f: Any, mode: int, n: int, k: int, Y0: Any, T: Any, P: Any, rtol: float,
                 atol: float, max_step: float, n_samples: int, rows: Any, Y: Any,
                 samples: Any, status: Any) -> None:
    """:func:`dop853` over [0, T[i]] from every row of Y0 with the parameters P[i]: the end
    states into Y, the ``rows`` of the state at ``n_samples`` evenly spaced times over
    [0, T[i]] into samples[i] (none if 0), the status into status[i]. Runs without the GIL:
    threads may each take a slice of the rows (:func:`in_threads`)."""
    t_eval = np.empty(n_samples)
    out = np.empty((rows.size, n_samples))
    for i in range(Y0.shape[0]):
        if not (T[i] > 0.0 and math.isfinite(T[i])):  # forward, over a finite time only
            status[i] = STEP_TOO_SMALL
            Y[i, :] = np.nan
            samples[i, :, :] = np.nan
            continue
        for j in range(n_samples):
            t_eval[j] = T[i] * j / (n_samples - 1) if n_samples > 1 else T[i]
        y, st, _ = dop853(f, mode, n, k, Y0[i], 0.0, T[i], P[i], rtol, atol, max_step, t_eval,
                          rows, out)
        status[i] = st
        for c in range(y.size):
            Y[i, c] = y[c]
        for r in range(rows.size):
            for j in range(n_samples):
                samples[i, r, j] = out[r, j]



#: Slices a thread takes of a batch in :func:`in_threads` (more than one, so that one slow point
#: does not leave the other threads idle).
SLICES_PER_THREAD = 4


#: One pool of each size a process asked for (a few at most; their idle threads end with the
#: process).
_POOLS: dict[int, Any] = {}
_POOLS_LOCK = threading.Lock()
_IN_POOL = threading.local()


def _pool(threads: int) -> Any:
    """The process's pool of ``threads`` threads (made once: starting threads for every window
    would cost more than a small batch's window)."""
    from concurrent.futures import ThreadPoolExecutor

    with _POOLS_LOCK:
        if threads not in _POOLS:
            _POOLS[threads] = ThreadPoolExecutor(
                threads, thread_name_prefix="lagesh-compiled",
                initializer=lambda: setattr(_IN_POOL, "busy", True))
        return _POOLS[threads]


def in_threads(run: Any, size: int, threads: int) -> None:
    """``run(lo, hi)`` over contiguous slices of 0…size on ``threads`` threads at once (here,
    in one call, if 1, fewer than two points, or already on one of the pool's threads — a
    slice waiting for slices of its own could wait for ever): for the compiled loops that run
    without the GIL, whose every point's result is the same whichever slice holds it. The
    slices are :data:`SLICES_PER_THREAD` a thread, taken in turn as threads come free; every
    slice has ended before this returns or raises."""
    if threads <= 1 or size < 2 or getattr(_IN_POOL, "busy", False):
        run(0, size)
        return
    from concurrent.futures import wait

    edges = np.unique(np.linspace(0, size, min(size, threads * SLICES_PER_THREAD) + 1).astype(int))
    pool = _pool(threads)
    jobs = [pool.submit(run, lo, hi) for lo, hi in itertools.pairwise(edges)]
    wait(jobs)
    for job in jobs:
        job.result()


def shoot_batch(kernel: Any, mode: int, n: int, k: int, Y0: Any, T: Any, P: Any, rtol: float,
                atol: float, max_step: float, n_samples: int, rows: Any,
                workers: int = 1) -> tuple[Any, Any, Any]:
    """:func:`dop853_batch` with its outputs allocated — (end states, samples (points, rows,
    n_samples), statuses) — on ``workers`` threads, each a contiguous slice of the points
    (the compiled loop runs without the GIL, so the threads run at once; each point's result
    is the same whichever thread ran it)."""
    Y0 = np.ascontiguousarray(Y0, dtype=np.float64)
    T = np.ascontiguousarray(T, dtype=np.float64)
    P = np.ascontiguousarray(P, dtype=np.float64)
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    size = Y0.shape[0]
    Y = np.empty_like(Y0)
    samples = np.empty((size, rows.size, n_samples))
    status = np.zeros(size, dtype=np.int64)

    def run(lo: int, hi: int) -> None:
        dop853_batch(kernel, mode, n, k, Y0[lo:hi], T[lo:hi], P[lo:hi], rtol, atol, max_step,
                     n_samples, rows, Y[lo:hi], samples[lo:hi], status[lo:hi])

    in_threads(run, size, workers)
    return Y, samples, status
