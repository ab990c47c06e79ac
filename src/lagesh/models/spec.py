"""What one parameter of a gear model means and which values it takes.

A :class:`ParameterSpec` is one row of a model file's ``[parameters]``
(:mod:`lagesh.models.modelfile`): name, description, unit, default and
exclusive bounds. Sets of values checked against specs are
:class:`lagesh.models.parameters.GearParameters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import ParameterError

Value = float | NDArray[np.float64]


@dataclass(frozen=True)
class ParameterSpec:
    """What one parameter means and which values it may take (bounds are exclusive)."""

    name: str
    description: str
    unit: str
    default: float
    minimum: float | None = None  #: values must be > minimum (None: no bound)
    maximum: float | None = None  #: values must be < maximum

    @property
    def positive(self) -> bool:
        """Only values > 0 are allowed (the bound that matters for logarithmic ranges)."""
        return self.minimum is not None and self.minimum >= 0

    @property
    def allowed(self) -> str:
        """Human-readable allowed range."""
        bounds = [f"> {self.minimum:g}" if self.minimum is not None else "",
                  f"< {self.maximum:g}" if self.maximum is not None else ""]
        text = " and ".join(b for b in bounds if b)
        return "a finite number" + (f" {text}" if text else "")

    def allows(self, value: float) -> bool:
        return (math.isfinite(value)
                and (self.minimum is None or value > self.minimum)
                and (self.maximum is None or value < self.maximum))

    def check(self, value: object) -> Value:
        """Return ``value`` as float or float array, or raise :class:`ParameterError`."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{self.name} = {value!r} is not a number; allowed: {self.allowed} ({self.unit})"
            ) from None
        bad = ~np.isfinite(arr)
        if self.minimum is not None:
            bad |= ~(arr > self.minimum)
        if self.maximum is not None:
            bad |= ~(arr < self.maximum)
        if np.any(bad):
            shown = arr[bad].flat[0] if arr.ndim else float(arr)
            raise ParameterError(
                f"{self.name} = {shown:g} is out of range; allowed: {self.allowed} ({self.unit})"
            )
        return float(arr) if arr.ndim == 0 else arr
