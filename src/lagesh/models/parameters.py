"""A gear's parameters: what each one means and which values it takes; a set of values.

A :class:`ParameterSpec` states one parameter (name, description, unit,
default, exclusive bounds) — the thesis's table (README: Parameters) or a model
file's ``[parameters]``. A :class:`GearParameters` is an immutable set of
values checked against its specs; any value may be a numpy array instead of
a float, and every model broadcasts, so a whole grid of operating points is
one object and one call.

``GearParameters()`` holds the thesis's parameters at their defaults (the
1-DOF and 2-DOF models'); a model's own set comes from
:meth:`lagesh.models.GearModel.defaults`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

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


def _thesis(name: str, description: str, unit: str, default: float,
            positive: bool = False) -> ParameterSpec:
    return ParameterSpec(name, description, unit, default, 0.0 if positive else None)


#: The thesis's parameters (README: Parameters), in display order; the bundled 1dof and
#: 2dof model files state the same (a test holds them to it).
THESIS_SPECS: tuple[ParameterSpec, ...] = (
    _thesis("k_psi", "torsional (yaw) spring rate", "Nm/rad", 100000.0),
    _thesis("c_psi", "torsional damping constant", "Nm s/rad", 50.0),
    _thesis("Iz", "yaw moment of inertia of the lower gear", "kg m²", 1.0, True),
    _thesis("K", "tread-width moment constant", "Nm²/rad", -270.0),
    _thesis("Fz", "vertical (normal) tyre force", "N", 9000.0),
    _thesis("C_m_alpha", "tyre self-aligning moment derivative (per Fz)", "m/rad", -2.0),
    _thesis("C_f_alpha", "tyre side-force derivative (per Fz)", "1/rad", 20.0),
    _thesis("a", "half contact length of the tyre", "m", 0.1),
    _thesis("e", "caster length (trail)", "m", 0.05),
    _thesis("V", "aircraft (rolling) speed", "m/s", 100.0, True),
    _thesis("sigma", "tyre relaxation length", "m", 0.3, True),
    _thesis("k_delta", "lateral (bending) spring rate", "Nm/rad", 6100000.0),
    _thesis("c_delta", "lateral damping constant", "Nm s/rad", 300.0),
    _thesis("Ix", "lateral moment of inertia", "kg m²", 600.0, True),
    _thesis("lg", "landing gear height", "m", 2.5),
)
THESIS_SPEC_MAP: dict[str, ParameterSpec] = {s.name: s for s in THESIS_SPECS}


class GearParameters:
    """One gear at one (or, with array values, many) operating points.

    Values are in SI units; any may be a numpy array, and they broadcast
    against each other. Read them as attributes (``p.V``) or with
    :meth:`as_dict`. Construction validates every value against its spec.

    Parameters
    ----------
    values
        ``{name: value}`` (optional), overridden by keyword arguments.
    specs
        The parameters this set holds (default: the thesis's,
        :data:`THESIS_SPECS`); names not given take their defaults.
    """

    __slots__ = ("_specs", "_values")

    def __init__(self, values: Mapping[str, object] | None = None, /, *,
                 specs: Iterable[ParameterSpec] | Mapping[str, ParameterSpec] | None = None,
                 **changes: object) -> None:
        spec_map = (THESIS_SPEC_MAP if specs is None else
                    dict(specs) if isinstance(specs, Mapping) else {s.name: s for s in specs})
        given = {**(values or {}), **changes}
        for name in given:
            _known(spec_map, name)
        vals: dict[str, Value] = {}
        for name, s in spec_map.items():
            vals[name] = s.check(given[name]) if name in given else s.default
        object.__setattr__(self, "_specs", spec_map)
        object.__setattr__(self, "_values", vals)

    # -- access ------------------------------------------------------------------
    def __getattr__(self, name: str) -> Value:
        try:
            return object.__getattribute__(self, "_values")[name]
        except KeyError:
            raise AttributeError(f"no parameter {name!r} in this set") from None

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("GearParameters is immutable; use replace()")

    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v!r}" if np.ndim(v) == 0 else f"{k}=<array {np.shape(v)}>"
                          for k, v in self._values.items())
        return f"GearParameters({shown})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GearParameters):
            return NotImplemented
        return (self._specs == other._specs and self._values.keys() == other._values.keys()
                and all(np.array_equal(v, other._values[k]) for k, v in self._values.items()))

    def __hash__(self) -> int:
        return hash(tuple((k, float(v)) if np.ndim(v) == 0 else (k, id(v))
                          for k, v in self._values.items()))

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (tuple(self._specs.values()), self._values))

    @property
    def specs(self) -> dict[str, ParameterSpec]:
        """The parameters this set holds, in display order."""
        return dict(self._specs)

    def spec(self, name: str) -> ParameterSpec:
        return _known(self._specs, name)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object],
                     specs: Iterable[ParameterSpec] | None = None) -> GearParameters:
        """Build from ``{name: value}``; unknown names raise with the allowed list."""
        return cls(values, specs=specs)

    def replace(self, **changes: object) -> GearParameters:
        """A copy with some values changed (each change validated)."""
        new = object.__new__(GearParameters)
        vals = dict(self._values)
        for name, v in changes.items():
            vals[name] = _known(self._specs, name).check(v)
        object.__setattr__(new, "_specs", self._specs)
        object.__setattr__(new, "_values", vals)
        return new

    def as_dict(self, names: Iterable[str] | None = None) -> dict[str, Value]:
        """``{name: value}`` for ``names`` (default: all), in display order."""
        return {n: self._values[n] for n in (names or self._values)}

    def scalar_dict(self, names: Iterable[str] | None = None) -> dict[str, float]:
        """Scalar values as floats (for files and captions); arrays raise."""
        out: dict[str, float] = {}
        for n in (names or self._values):
            v = self._values[n]
            if np.ndim(v):
                raise ParameterError(f"{n} holds an array; a scalar value is needed here")
            out[n] = float(v)
        return out

    @property
    def shape(self) -> tuple[int, ...]:
        """The broadcast shape of all values (``()`` for a single point)."""
        return np.broadcast_shapes(*(np.shape(v) for v in self._values.values()))


def _rebuild(specs: tuple[ParameterSpec, ...], values: dict[str, Value]) -> GearParameters:
    new = object.__new__(GearParameters)
    object.__setattr__(new, "_specs", {s.name: s for s in specs})
    object.__setattr__(new, "_values", dict(values))
    return new


def _known(specs: Mapping[str, ParameterSpec], name: str) -> ParameterSpec:
    try:
        return specs[name]
    except KeyError:
        raise ParameterError(f"unknown parameter {name!r}; allowed: {', '.join(specs)}") from None


def derived_K(a: Value, C_f_alpha: Value, Fz: Value) -> Value:
    """K from its physical origin, K = -0.15·a²·C_f_alpha·Fz (Nm²/rad).

    Offered as an explicit option only: the published maps hold K fixed.
    """
    return -0.15 * np.asarray(a) ** 2 * np.asarray(C_f_alpha) * np.asarray(Fz)


def parse_assignment(text: str, specs: Mapping[str, ParameterSpec] = THESIS_SPEC_MAP,
                     ) -> tuple[str, float]:
    """Parse ``NAME=VALUE`` into a validated ``(name, value)`` for one of ``specs``."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"{text!r} is not NAME=VALUE; allowed names: {', '.join(specs)}")
    s = _known(specs, name)
    try:
        value = float(raw)
    except ValueError:
        raise ParameterError(f"{name}={raw!r} is not a number; allowed: {s.allowed} ({s.unit})") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name}={raw} is not finite; allowed: {s.allowed} ({s.unit})")
    s.check(value)
    return name, value
