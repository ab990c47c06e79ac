"""A gear's parameters: a set of values, checked against what each one means.

A :class:`~lagesh.models.spec.ParameterSpec` states one parameter (name,
description, unit, default, exclusive bounds) — a model file's
``[parameters]``; the thesis's table (README: Parameters) is that of the
bundled ``1dof`` and ``2dof`` files (:data:`THESIS_SPECS`, read from them).
A :class:`GearParameters` is an immutable set of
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
from typing import Any

import numpy as np

from lagesh.errors import ParameterError
from lagesh.models.modelfile import ModelFileError, bundled_source
from lagesh.models.spec import ParameterSpec, Value

#: The thesis's models: their bundled files state the thesis's parameters (README:
#: Parameters); 2dof's are 1dof's and the lateral ones.
THESIS_MODELS = ("1dof", "2dof")


def _thesis_specs() -> tuple[ParameterSpec, ...]:
    """The thesis's parameters as the bundled 1dof and 2dof files state them, in display
    order (1dof's, then those only 2dof has); a parameter both state must mean the same."""
    specs: dict[str, ParameterSpec] = {}
    for model in THESIS_MODELS:
        for s in bundled_source(model).parameters:
            if specs.setdefault(s.name, s) != s:  # pragma: no cover — a packaging mistake
                raise ModelFileError(f"bundled model {model}: [parameters] {s.name} differs "
                                     f"from {THESIS_MODELS[0]}'s")
    return tuple(specs.values())


#: The thesis's parameters (README: Parameters), in display order, read from the bundled
#: files (:data:`THESIS_MODELS`): the default specs of :class:`GearParameters`.
THESIS_SPECS: tuple[ParameterSpec, ...] = _thesis_specs()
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

    def restricted(self, specs: Iterable[ParameterSpec]) -> GearParameters:
        """These values for the parameters ``specs`` (others dropped, the missing ones at
        their defaults); a value is checked again only where its spec differs from this
        set's (a model's :meth:`~lagesh.models.model.GearModel.bind`)."""
        spec_map = {s.name: s for s in specs}
        vals: dict[str, Value] = {}
        for name, s in spec_map.items():
            if name not in self._values:
                vals[name] = s.default
            elif self._specs[name] == s:
                vals[name] = self._values[name]
            else:
                vals[name] = s.check(self._values[name])
        return _rebuild(tuple(spec_map.values()), vals)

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
