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

import math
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
REACHED, STEP_TOO_SMALL, NOT_FINITE = 0, -1, -2
STATUS_WORDS = {STEP_TOO_SMALL: "required step size is less than spacing between numbers",
                NOT_FINITE: "the state is no longer finite"}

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
    while t != t1:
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
            for i in range(dim):
                K[0, i] = fy[i]
            for s in range(1, _STAGES):
                for i in range(dim):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * _A[s, j]
                    ytmp[i] = y[i] + acc * h
                _rhs(f, mode, n, k, ytmp, p, K[s], parts)
            for i in range(dim):
                acc = 0.0
                for j in range(_STAGES):
                    acc += K[j, i] * _B[j]
                y_new[i] = y[i] + h * acc
            _rhs(f, mode, n, k, y_new, p, K[_STAGES], parts)
            nfev += _STAGES
            finite = True
            e5 = 0.0
            e3 = 0.0
            for i in range(dim):
                if not math.isfinite(y_new[i]) or not math.isfinite(K[_STAGES, i]):
                    finite = False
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
                a = _A_EXTRA[s - _STAGES - 1]
                for i in range(dim):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * a[j]
                    ytmp[i] = y[i] + acc * h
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
