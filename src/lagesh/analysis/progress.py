"""Progress generators: how long computations report progress and are cancelled.

A long computation is a generator that yields the fraction done (0…1) after
each piece of work and returns its result. Each ``yield`` is where the GUI's
worker honours a cancel request; the CLI drives it with :func:`run` and a
progress display. :func:`forward` runs one inside another (its progress
mapped onto a part of the whole), :func:`one_step` makes a plain function
one. Nothing else re-writes these loops.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Generator
from typing import Any, TypeVar

T = TypeVar("T")

#: A long computation: yields progress fractions 0…1, returns its result.
Work = Generator[float, None, T]


def run(gen: Generator[float, None, T], report: Callable[[float], None] | None = None) -> T:
    """Drive a progress generator to completion and return its result.

    ``report(fraction)`` is called after each step (a shell's progress display);
    if it raises (or the run is interrupted), the generator is closed at once,
    so its clean-up (worker processes) runs before the exception goes on.
    """
    result: list[T] = []

    def kept() -> Generator[float, None, None]:
        result.append((yield from forward(gen)))

    with contextlib.closing(kept()) as steps:
        for frac in steps:
            if report is not None:
                report(frac)
    return result[0]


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
