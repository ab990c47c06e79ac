"""What the analyses ask of a model they were handed — no registry, no names looked up.

The analyses receive a :class:`~lagesh.models.model.GearModel` value from a
shell; these helpers work on that value alone. (Looking a model up by its
name is the shells' business: :mod:`lagesh.models.registry`.)
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import ParameterError
from lagesh.models.model import GearModel
from lagesh.models.modelfile import BUNDLED_NAMES, bundled_source
from lagesh.models.parameters import GearParameters


def check_used_by(model: GearModel, *names: str) -> None:
    """Refuse a parameter that ``model`` does not use (sweeping or setting it would do
    nothing), saying which bundled models have it."""
    for name in names:
        if model.uses(name):
            continue
        owners = [b for b in BUNDLED_NAMES if b != model.name
                  and any(s.name == name for s in bundled_source(b).parameters)]
        where = f" (it is one of {', '.join(owners)}'s)" if owners else ""
        raise ParameterError(f"{name} is not a parameter of the {model.name} model{where}; "
                             f"its parameters: {', '.join(model.parameter_names)}")


def fixed_values(model: GearModel, params: GearParameters,
                 exclude: Iterable[str] = ()) -> dict[str, float]:
    """``model``'s parameters as floats (for captions and files), without ``exclude``."""
    skip = set(exclude)
    return {k: v for k, v in model.bind(params).scalar_dict().items() if k not in skip}


def characteristic_coefficients(model: GearModel,
                                params: GearParameters) -> NDArray[np.float64]:
    """Coefficients of det(sI − A), highest power first, shape (…, n+1)."""
    cols = model.characteristic_columns(params)
    shape = np.broadcast_shapes(*(np.shape(c) for c in cols))
    return np.stack([np.broadcast_to(np.asarray(c, dtype=float), shape) for c in cols], axis=-1)
