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


class Kernel(numba.core.types.function_type.WrapperAddressProtocol):  # type: ignore[misc]
    """A compiled kernel as numba's first-class function, its machine-code address looked up
    once (passing the dispatcher itself looks it up on every call: a tenth of a small
    continuation's time). Callable from Python too."""

    def __init__(self, dispatcher: numba.core.registry.CPUDispatcher) -> None:
        from numba.experimental.function_type import _get_wrapper_address

        self.dispatcher = dispatcher  # keeps the machine code alive
        self.address = int(_get_wrapper_address(dispatcher, SIGNATURE))

    def __wrapper_address__(self) -> int:
        return self.address

    def signature(self) -> object:
        return SIGNATURE

    def __call__(self, y: object, p: object, out: object) -> None:
        self.dispatcher(y, p, out)
