"""Swept parameters: a grid axis (NAME=MIN:MAX:N) and a sweep range (NAME=MIN:MAX).

An axis is only a name and a range; which names a model has, and which
values they may take, is the model's: :func:`check_axis` and
:func:`check_sweep_range` hold an axis to a model before any work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import check_used_by

__all__ = [
    "GridAxis", "check_axis", "check_plane", "check_sweep_range", "every_nth", "parse_range",
    "plane", "row_chunks",
]


@dataclass(frozen=True)
class GridAxis:
    """A parameter swept over ``n`` evenly spaced values from ``lo`` to ``hi``."""

    name: str
    lo: float
    hi: float
    n: int

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lo) and np.isfinite(self.hi)) or not self.lo < self.hi:
            raise LageshInputError(
                f"range of {self.name} must have finite MIN < MAX, got {self.lo:g}:{self.hi:g}"
            )
        if not isinstance(self.n, (int, np.integer)) or self.n < 2:
            raise LageshInputError(f"{self.name} needs N ≥ 2 points, got {self.n}")

    @property
    def values(self) -> NDArray[np.float64]:
        return np.linspace(self.lo, self.hi, int(self.n))

    @classmethod
    def parse(cls, text: str) -> GridAxis:
        """Parse ``NAME=MIN:MAX:N``."""
        name, sep, rng = text.partition("=")
        parts = rng.split(":")
        if not sep or len(parts) != 3 or not name.strip():
            raise LageshInputError(f"{text!r} is not NAME=MIN:MAX:N (e.g. V=1:200:400)")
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


def check_axis(model: GearModel, axis: GridAxis) -> None:
    """Refuse an axis ``model`` does not have, or one whose values it may not take."""
    check_sweep_range(axis.name, axis.lo, axis.hi, model)


def check_sweep_range(name: str, lo: float, hi: float, model: GearModel) -> None:
    """Refuse an unknown parameter, a non-finite or empty range, or values it may not take."""
    check_used_by(model, name)
    s = model.spec(name)
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise LageshInputError(f"range of {name} must have finite MIN < MAX, got {lo:g}:{hi:g}")
    for end, v in (("starts", lo), ("ends", hi)):
        if not s.allows(v):
            raise LageshInputError(f"{name} range {end} at {v:g}; allowed: {s.allowed} ({s.unit})")


def parse_range(text: str, model: GearModel) -> tuple[str, float, float]:
    """Parse ``NAME=MIN:MAX`` into a ``(name, lo, hi)`` checked against ``model``."""
    name, sep, rng = text.partition("=")
    parts = rng.split(":")
    if not sep or len(parts) != 2 or not name.strip():
        raise LageshInputError(f"{text!r} is not NAME=MIN:MAX (e.g. V=1:200)")
    name = name.strip()
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise LageshInputError(f"{text!r}: MIN and MAX must be numbers (e.g. V=1:200)") from None
    check_sweep_range(name, lo, hi, model)
    return name, lo, hi


def every_nth(axis: GridAxis, stride: int) -> GridAxis:
    """Every ``stride``-th value of ``axis`` from its first (a coarser grid on the same
    points, for a preview that must fit a time budget); ``stride`` 1 is ``axis`` itself."""
    if stride <= 1:
        return axis
    n = max(2, (axis.n - 1) // stride + 1)
    step = (axis.hi - axis.lo) / (axis.n - 1)
    return GridAxis(axis.name, axis.lo, axis.lo + (n - 1) * stride * step, n)


def check_plane(x: GridAxis, y: GridAxis, max_points: int, what: str = "",
                example: str = "") -> None:
    """Refuse a plane with the same parameter on both axes, or of more than ``max_points``
    points (``what``: " for an amplitude map", say; ``example``: a size that fits)."""
    if x.name == y.name:
        raise LageshInputError(f"x and y must be different parameters, both are {x.name}")
    if x.n * y.n > max_points:
        raise LageshInputError(f"grid of {x.n} × {y.n} = {x.n * y.n:,} points is too large{what}; "
                               f"allowed: at most {max_points:,} points{example}")


def plane(params: GearParameters, x: GridAxis, y: GridAxis,
          rows: slice = slice(None)) -> GearParameters:
    """``params`` with ``x``'s values along the last axis and ``y``'s (those of ``rows``)
    along the one before: the (ny, nx) grid of a map plane (rows follow y)."""
    return params.replace(**{x.name: x.values[None, :], y.name: y.values[rows, None]})


def row_chunks(x: GridAxis, y: GridAxis, points: int) -> list[slice]:
    """The rows of the ``x`` × ``y`` plane in chunks of at most ``points`` points (at least
    one row each), in order."""
    step = max(1, points // x.n)
    return [slice(start, min(y.n, start + step)) for start in range(0, y.n, step)]
