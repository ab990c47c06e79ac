"""What generated kernels (:mod:`lagesh.models.kernels`) import: the printer's helpers that
numba cannot take from Python, compiled by numba (imported only where kernels are)."""

from __future__ import annotations

import numba
from numba import types

#: The one signature of every kernel: ``kernel(y, p, out)`` on float64 arrays.
SIGNATURE = types.void(types.float64[::1], types.float64[::1], types.float64[::1])


@numba.njit(cache=True)
def sign(x: float) -> float:
    """sympy's sign: ±1, 0 at 0 (nan stays nan)."""
    if x > 0:
        return 1.0
    if x < 0:
        return -1.0
    return 0.0 * x
