"""Gear parameters, linear state matrices and nonlinear right-hand sides (pure numpy)."""

from __future__ import annotations

from lagesh.models.linear import (
    characteristic_coefficients,
    input_matrix,
    one_dof_matrices,
    state_matrices,
    two_dof_matrices,
)
from lagesh.models.parameters import (
    COORDINATES,
    MODEL_TITLES,
    MODELS,
    PARAMETER_NAMES,
    PARAMETER_SPECS,
    SPECS,
    STATE_NAMES,
    GearParameters,
    Model,
    ParameterSpec,
    check_model,
    check_used_by,
    derived_K,
    model_parameters,
    parse_assignment,
    spec,
)

__all__ = [
    "COORDINATES", "MODELS", "MODEL_TITLES", "PARAMETER_NAMES", "PARAMETER_SPECS", "SPECS", "STATE_NAMES",
    "GearParameters", "Model", "ParameterSpec", "characteristic_coefficients", "check_model", "check_used_by",
    "derived_K", "input_matrix", "model_parameters", "one_dof_matrices", "parse_assignment",
    "spec", "state_matrices", "two_dof_matrices",
]
