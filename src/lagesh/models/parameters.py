"""The gear's parameters: names, meanings, units, defaults and validation.

Names are the ones the application shows and the CLI and project files use
(DESIGN.md §1). A :class:`GearParameters` is immutable; any field may hold a
numpy array instead of a float, and every model builder broadcasts, so a
whole grid of operating points is one object and one call.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import ParameterError

Model = Literal["1dof", "2dof"]
MODELS: tuple[Model, ...] = ("1dof", "2dof")
MODEL_TITLES: dict[str, str] = {
    "1dof": "1-DOF (yaw, 3rd order)",
    "2dof": "2-DOF (yaw + lateral, 5th order)",
}
#: State names in state-vector order, as used in CSV columns and plots.
STATE_NAMES: dict[str, tuple[str, ...]] = {
    "1dof": ("psi", "dpsi", "y1"),
    "2dof": ("psi", "dpsi", "delta", "ddelta", "y1"),
}

#: Mechanical coordinates (angles) and the state that is their rate; the tyre
#: deflection y1 is a first-order state of its own.
COORDINATES: dict[str, dict[str, str]] = {
    "1dof": {"psi": "dpsi"},
    "2dof": {"psi": "dpsi", "delta": "ddelta"},
}

Value = float | NDArray[np.float64]

_BOTH = frozenset(MODELS)
_TWO = frozenset({"2dof"})


@dataclass(frozen=True)
class ParameterSpec:
    """What one parameter means and which values it may take."""

    name: str
    description: str
    unit: str
    default: float
    models: frozenset[str]
    positive: bool = False  # strictly > 0 (else: any finite value)

    @property
    def allowed(self) -> str:
        """Human-readable allowed range."""
        return "a finite number > 0" if self.positive else "a finite number"

    def check(self, value: object) -> Value:
        """Return ``value`` as float or float array, or raise :class:`ParameterError`."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{self.name} = {value!r} is not a number; allowed: {self.allowed} ({self.unit})"
            ) from None
        bad = ~np.isfinite(arr)
        if self.positive:
            bad |= ~(arr > 0)
        if np.any(bad):
            shown = arr[bad].flat[0] if arr.ndim else float(arr)
            raise ParameterError(
                f"{self.name} = {shown:g} is out of range; allowed: {self.allowed} ({self.unit})"
            )
        return float(arr) if arr.ndim == 0 else arr


PARAMETER_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec("k_psi", "torsional (yaw) spring rate", "Nm/rad", 100000.0, _BOTH),
    ParameterSpec("c_psi", "torsional damping constant", "Nm s/rad", 50.0, _BOTH),
    ParameterSpec("Iz", "yaw moment of inertia of the lower gear", "kg m²", 1.0, _BOTH, True),
    ParameterSpec("K", "tread-width moment constant", "Nm²/rad", -270.0, _BOTH),
    ParameterSpec("Fz", "vertical (normal) tyre force", "N", 9000.0, _BOTH),
    ParameterSpec(
        "C_m_alpha", "tyre self-aligning moment derivative (per Fz)", "m/rad", -2.0, _BOTH
    ),
    ParameterSpec("C_f_alpha", "tyre side-force derivative (per Fz)", "1/rad", 20.0, _BOTH),
    ParameterSpec("a", "half contact length of the tyre", "m", 0.1, _BOTH),
    ParameterSpec("e", "caster length (trail)", "m", 0.05, _BOTH),
    ParameterSpec("V", "aircraft (rolling) speed", "m/s", 100.0, _BOTH, True),
    ParameterSpec("sigma", "tyre relaxation length", "m", 0.3, _BOTH, True),
    ParameterSpec("k_delta", "lateral (bending) spring rate", "Nm/rad", 6100000.0, _TWO),
    ParameterSpec("c_delta", "lateral damping constant", "Nm s/rad", 300.0, _TWO),
    ParameterSpec("Ix", "lateral moment of inertia", "kg m²", 600.0, _TWO, True),
    ParameterSpec("lg", "landing gear height", "m", 2.5, _TWO),
)
SPECS: dict[str, ParameterSpec] = {s.name: s for s in PARAMETER_SPECS}
PARAMETER_NAMES: tuple[str, ...] = tuple(SPECS)


def spec(name: str) -> ParameterSpec:
    """The spec of parameter ``name``; unknown names raise with the allowed list."""
    try:
        return SPECS[name]
    except KeyError:
        raise ParameterError(
            f"unknown parameter {name!r}; allowed: {', '.join(PARAMETER_NAMES)}"
        ) from None


def model_parameters(model: str) -> tuple[ParameterSpec, ...]:
    """The parameters ``model`` uses, in display order."""
    check_model(model)
    return tuple(s for s in PARAMETER_SPECS if model in s.models)


def check_used_by(model: str, *names: str) -> None:
    """Refuse a parameter that ``model`` does not use (sweeping or setting it would do nothing)."""
    for name in names:
        s = spec(name)
        if model not in s.models:
            raise ParameterError(
                f"{name} ({s.description}) belongs to the {', '.join(sorted(s.models))} model; "
                f"the {model} model does not use it"
            )


def check_model(model: str) -> Model:
    """Return ``model`` if it is a known model name, else raise."""
    if model not in MODELS:
        raise ParameterError(f"unknown model {model!r}; allowed: {', '.join(MODELS)}")
    return model  # type: ignore[return-value]


def derived_K(a: Value, C_f_alpha: Value, Fz: Value) -> Value:
    """K from its physical origin, K = -0.15·a²·C_f_alpha·Fz (Nm²/rad).

    Offered as an explicit option only: the published maps hold K fixed.
    """
    return -0.15 * np.asarray(a) ** 2 * np.asarray(C_f_alpha) * np.asarray(Fz)


@dataclass(frozen=True)
class GearParameters:
    """One gear at one (or, with array values, many) operating points.

    Every field is in SI units (see :data:`PARAMETER_SPECS`). Fields may be
    floats or numpy arrays that broadcast against each other. Construction
    validates: everything finite, ``Iz``, ``Ix``, ``sigma`` and ``V`` > 0.
    """

    k_psi: Value = 100000.0
    c_psi: Value = 50.0
    Iz: Value = 1.0
    K: Value = -270.0
    Fz: Value = 9000.0
    C_m_alpha: Value = -2.0
    C_f_alpha: Value = 20.0
    a: Value = 0.1
    e: Value = 0.05
    V: Value = 100.0
    sigma: Value = 0.3
    k_delta: Value = 6100000.0
    c_delta: Value = 300.0
    Ix: Value = 600.0
    lg: Value = 2.5

    def __post_init__(self) -> None:
        for s in PARAMETER_SPECS:
            object.__setattr__(self, s.name, s.check(getattr(self, s.name)))

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> GearParameters:
        """Build from ``{name: value}``; unknown names raise with the allowed list."""
        for name in values:
            spec(name)
        return cls(**{k: v for k, v in values.items()})  # type: ignore[arg-type]

    def replace(self, **changes: object) -> GearParameters:
        """A copy with some values changed (validated)."""
        for name in changes:
            spec(name)
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def as_dict(self, names: Iterable[str] | None = None) -> dict[str, Value]:
        """``{name: value}`` for ``names`` (default: all), in display order."""
        return {n: getattr(self, n) for n in (names or PARAMETER_NAMES)}

    def scalar_dict(self, model: str | None = None) -> dict[str, float]:
        """Scalar values as floats (for files and captions); arrays raise."""
        names = [s.name for s in (model_parameters(model) if model else PARAMETER_SPECS)]
        out: dict[str, float] = {}
        for n in names:
            v = getattr(self, n)
            if np.ndim(v):
                raise ParameterError(f"{n} holds an array; a scalar value is needed here")
            out[n] = float(v)
        return out

    @property
    def shape(self) -> tuple[int, ...]:
        """The broadcast shape of all values (``()`` for a single point)."""
        return np.broadcast_shapes(*(np.shape(getattr(self, n)) for n in PARAMETER_NAMES))


def parse_assignment(text: str) -> tuple[str, float]:
    """Parse ``NAME=VALUE`` into a validated ``(name, value)``."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"{text!r} is not NAME=VALUE; allowed names: {', '.join(PARAMETER_NAMES)}")
    s = spec(name)
    try:
        value = float(raw)
    except ValueError:
        raise ParameterError(f"{name}={raw!r} is not a number; allowed: {s.allowed} ({s.unit})") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name}={raw} is not finite; allowed: {s.allowed} ({s.unit})")
    s.check(value)
    return name, value
