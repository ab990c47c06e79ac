"""Gear models as data: model files, their parameters, equilibria and linearisations.

Every model — the thesis's ``1dof`` and ``2dof``, the Dynamical Systems
Toolbox's ``dst5`` and ``dst7``, the thesis's future work ``1dof-friction``
and ``2dof-friction``, or a user's file — is a :class:`GearModel` obtained
with :func:`get_model` (by name or path). The functions here take a model's
name (or the model) and a :class:`GearParameters` and work on whole grids.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import ParameterError
from lagesh.models.model import Equilibrium, GearModel
from lagesh.models.modelfile import ModelFileError
from lagesh.models.parameters import (
    THESIS_SPEC_MAP,
    THESIS_SPECS,
    GearParameters,
    derived_K,
    parse_assignment,
)
from lagesh.models.registry import BUNDLED, get_model, known_models, load_model_file
from lagesh.models.spec import ParameterSpec
from lagesh.models.values import characteristic_coefficients, check_used_by, fixed_values

ModelLike = str | GearModel
#: The bundled models' names (``--model`` also takes the path of a model file).
MODELS: tuple[str, ...] = BUNDLED
#: The thesis's parameters (the default :class:`GearParameters`), as the bundled 1dof and
#: 2dof files state them.
PARAMETER_SPECS: tuple[ParameterSpec, ...] = THESIS_SPECS
SPECS: dict[str, ParameterSpec] = THESIS_SPEC_MAP
PARAMETER_NAMES: tuple[str, ...] = tuple(THESIS_SPEC_MAP)


class _ModelView(Mapping[str, Any]):
    """``VIEW[model]`` → an attribute of that model (for names used as dictionary keys)."""

    def __init__(self, attribute: str) -> None:
        self._attribute = attribute

    def __getitem__(self, model: str) -> Any:
        try:
            return getattr(get_model(model), self._attribute)
        except ParameterError:
            raise KeyError(model) from None

    def __iter__(self) -> Iterator[str]:
        return iter(MODELS)

    def __len__(self) -> int:
        return len(MODELS)


#: model → title, state names, mechanical coordinates (coordinate → rate state).
MODEL_TITLES: Mapping[str, str] = _ModelView("title")
STATE_NAMES: Mapping[str, tuple[str, ...]] = _ModelView("states")
COORDINATES: Mapping[str, dict[str, str]] = _ModelView("coordinates")


def check_model(model: ModelLike) -> str:
    """The model's name, if it is a known model (or a readable model file); else raise."""
    return get_model(model).name


def model_parameters(model: ModelLike) -> tuple[ParameterSpec, ...]:
    """The parameters ``model`` uses, in display order."""
    return get_model(model).parameters


def spec(name: str, model: ModelLike | None = None) -> ParameterSpec:
    """The spec of parameter ``name`` — of ``model`` if given, else the thesis's, else that
    of the first known model that has it (for labels and units)."""
    if model is not None:
        return get_model(model).spec(name)
    if name in THESIS_SPEC_MAP:
        return THESIS_SPEC_MAP[name]
    for m in known_models():
        if m.uses(name):
            return m.spec(name)
    raise ParameterError(f"unknown parameter {name!r}; allowed: {', '.join(THESIS_SPEC_MAP)}")


def state_matrices(model: ModelLike,
                   params: GearParameters) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A (…, n, n) and B (…, n, 1) of ``model`` at its equilibrium, over the whole grid."""
    return get_model(model).state_matrices(params)


def input_matrix(model: ModelLike, params: GearParameters) -> NDArray[np.float64]:
    """B: how the actuator moment enters, at the equilibrium."""
    return get_model(model).state_matrices(params)[1]


def nonlinear_rhs(model: ModelLike, params: GearParameters) -> Any:
    """The model's f(t, x, M) on numpy arrays (x (n,) or (n, k), broadcasting parameters)."""
    return get_model(model).rhs(params)


def scalar_rhs(model: ModelLike, params: GearParameters) -> Any:
    """The model's f(t, x, M) on floats, for one state at a time (what an ODE solver calls)."""
    return get_model(model).scalar_rhs(params)


def characteristic_columns(model: ModelLike, params: GearParameters) -> list[Any]:
    """The coefficients of det(sI − A), highest power first, one array per power."""
    return get_model(model).characteristic_columns(params)


__all__ = [
    "COORDINATES", "MODELS", "MODEL_TITLES", "PARAMETER_NAMES", "PARAMETER_SPECS", "SPECS",
    "STATE_NAMES", "Equilibrium", "GearModel", "GearParameters", "ModelFileError", "ModelLike",
    "ParameterSpec", "characteristic_coefficients", "characteristic_columns", "check_model",
    "check_used_by", "derived_K", "fixed_values", "get_model", "input_matrix", "known_models",
    "load_model_file", "model_parameters", "nonlinear_rhs", "parse_assignment", "scalar_rhs", "spec",
    "state_matrices",
]
