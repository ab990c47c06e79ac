"""Swept parameters: a grid axis (NAME=MIN:MAX:N) and a sweep range (NAME=MIN:MAX)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError
from lagesh.models import spec


@dataclass(frozen=True)
class GridAxis:
    """A parameter swept over ``n`` evenly spaced values from ``lo`` to ``hi``."""

    name: str
    lo: float
    hi: float
    n: int

    def __post_init__(self) -> None:
        s = spec(self.name)
        if not (np.isfinite(self.lo) and np.isfinite(self.hi)) or not self.lo < self.hi:
            raise LageshInputError(
                f"range of {self.name} must have finite MIN < MAX, got {self.lo:g}:{self.hi:g}"
            )
        if not isinstance(self.n, (int, np.integer)) or self.n < 2:
            raise LageshInputError(f"{self.name} needs N ≥ 2 points, got {self.n}")
        if s.positive and self.lo <= 0:
            raise LageshInputError(
                f"{self.name} range starts at {self.lo:g}; allowed: values > 0 ({s.unit})"
            )

    @property
    def values(self) -> NDArray[np.float64]:
        return np.linspace(self.lo, self.hi, int(self.n))

    @classmethod
    def parse(cls, text: str) -> GridAxis:
        """Parse ``NAME=MIN:MAX:N``."""
        name, sep, rng = text.partition("=")
        parts = rng.split(":")
        if not sep or len(parts) != 3:
            raise LageshInputError(f"{text!r} is not NAME=MIN:MAX:N (e.g. V=1:200:400)")
        spec(name.strip())
        try:
            lo, hi = float(parts[0]), float(parts[1])
            n = int(parts[2])
        except ValueError:
            raise LageshInputError(
                f"{text!r}: MIN and MAX must be numbers and N an integer (e.g. V=1:200:400)"
            ) from None
        return cls(name.strip(), lo, hi, n)

    def text(self) -> str:
        return f"{self.name}={self.lo:g}:{self.hi:g}:{self.n}"



def check_sweep_range(name: str, lo: float, hi: float) -> None:
    """Refuse an unknown parameter, a non-finite or empty range, or values it may not take."""
    s = spec(name)
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise LageshInputError(f"range of {name} must have finite MIN < MAX, got {lo:g}:{hi:g}")
    if s.positive and lo <= 0:
        raise LageshInputError(f"{name} range starts at {lo:g}; allowed: values > 0 ({s.unit})")


def parse_range(text: str) -> tuple[str, float, float]:
    """Parse ``NAME=MIN:MAX`` into a checked ``(name, lo, hi)``."""
    name, sep, rng = text.partition("=")
    parts = rng.split(":")
    if not sep or len(parts) != 2:
        raise LageshInputError(f"{text!r} is not NAME=MIN:MAX (e.g. V=1:200)")
    name = name.strip()
    spec(name)
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise LageshInputError(f"{text!r}: MIN and MAX must be numbers (e.g. V=1:200)") from None
    check_sweep_range(name, lo, hi)
    return name, lo, hi
