"""One operating point: the parameters of a run that needs every value to be a scalar."""

from __future__ import annotations

from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters


def scalar_point(model: GearModel, params: GearParameters, refusal: str) -> GearParameters:
    """``params`` bound onto ``model`` (every parameter given a value); raises
    :class:`~lagesh.errors.LageshInputError` with the message ``refusal`` unless they are
    one operating point (scalars, no grid)."""
    params = model.bind(params)
    if params.shape != ():
        raise LageshInputError(refusal)
    return params
