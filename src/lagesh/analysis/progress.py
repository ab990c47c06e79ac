"""Progress generators: how long computations report progress and are cancelled.

A long computation is a generator that yields the fraction done (0…1) after
each piece of work and returns its result. Each ``yield`` is where the GUI's
worker honours a cancel request; the CLI just drives it with :func:`run`.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any, TypeVar

T = TypeVar("T")

#: A long computation: yields progress fractions 0…1, returns its result.
Work = Generator[float, None, T]


def run(gen: Generator[float, None, T]) -> T:
    """Drive a progress generator to completion and return its result."""
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            return stop.value


def forward(gen: Generator[float, None, T], lo: float = 0.0, hi: float = 1.0,
            ) -> Generator[float, None, T]:
    """Yield from ``gen`` with its progress mapped onto [lo, hi]; return its result.

    Closes ``gen`` if the caller stops early (a cancel), so its clean-up runs at once.
    """
    try:
        while True:
            try:
                frac = next(gen)
            except StopIteration as stop:
                return stop.value
            yield lo + (hi - lo) * frac
    finally:
        gen.close()


def one_step(func: Callable[..., T], *args: Any, **kwargs: Any) -> Generator[float, None, T]:
    """Run a plain function as work: one ``yield`` (cancellable before it starts)."""
    yield 0.0
    return func(*args, **kwargs)
