"""The Test data tab's part of the project file: the record files with their operating
points, the modal file, the free parameters and their bounds — checked against the
tab's model before anything is shown (the files are read when the settings are
applied, so a file gone since shows its problem in its row)."""

from __future__ import annotations

from collections.abc import Mapping

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.tabs.test_data_inputs import OPERATING_NAMES
from lagesh.models import GearModel


def check_record_settings(doc: Mapping[str, object], model: GearModel, where: str
                          ) -> tuple[list[tuple[str, dict[str, float]]], str]:
    """The ``records`` (path and operating point of each) and ``modal`` path of the tab's
    settings, checked for ``model`` (the files are read when applied); raises
    :class:`~lagesh.errors.ProjectFileError` naming the key."""
    raw = doc.get("records", [])
    if not isinstance(raw, list):
        raise ProjectFileError(f"{where}.records must be a list of {{path, at}} objects")
    out = []
    for k, entry in enumerate(raw):
        key = f"{where}.records[{k}]"
        if not isinstance(entry, Mapping) or not isinstance(entry.get("path"), str) \
                or not entry["path"]:
            raise ProjectFileError(f"{key} must be an object with a file path (\"path\")")
        at = entry.get("at", {})
        if not isinstance(at, Mapping):
            raise ProjectFileError(f"{key}.at must be an object NAME: VALUE")
        point = {}
        for name, v in at.items():
            if name not in OPERATING_NAMES or not model.uses(name):
                allowed = ", ".join(n for n in OPERATING_NAMES if model.uses(n))
                raise ProjectFileError(f"{key}.at: {name!r} is not an operating point of the "
                                       f"{model.name} model; allowed: {allowed}")
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ProjectFileError(f"{key}.at.{name}: {v!r} is not a number")
            try:
                point[name] = float(model.spec(name).check(float(v)))  # type: ignore[arg-type]
            except LageshInputError as exc:
                raise ProjectFileError(f"{key}.at.{name}: {exc}") from None
        out.append((entry["path"], point))
    modal = doc.get("modal", "")
    if not isinstance(modal, str):
        raise ProjectFileError(f"{where}.modal must be a file path, or \"\" for none")
    return out, modal


def check_free_settings(doc: Mapping[str, object], model: GearModel, where: str
                        ) -> tuple[list[str], dict[str, tuple[float, float]]]:
    """The ``free`` and ``bounds`` of the tab's settings, checked for ``model``; raises
    :class:`~lagesh.errors.ProjectFileError` naming the key."""
    free = doc.get("free", [])
    if not isinstance(free, list) or not all(isinstance(n, str) for n in free):
        raise ProjectFileError(f"{where}.free must be a list of parameter names")
    for n in free:
        if n not in model.parameter_names:
            raise ProjectFileError(f"{where}.free: the {model.name} model has no parameter "
                                   f"{n!r}; allowed: {', '.join(model.parameter_names)}")
    raw = doc.get("bounds", {})
    if not isinstance(raw, Mapping):
        raise ProjectFileError(f"{where}.bounds must be an object NAME: [LO, HI]")
    bounds = {}
    for n, pair in raw.items():
        key = f"{where}.bounds.{n}"
        if n not in model.parameter_names:
            raise ProjectFileError(f"{key}: the {model.name} model has no parameter {n!r}")
        if not (isinstance(pair, list) and len(pair) == 2 and
                all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)):
            raise ProjectFileError(f"{key} must be [LO, HI], two numbers")
        lo, hi = float(pair[0]), float(pair[1])
        s = model.spec(n)
        try:
            s.check(lo)
            s.check(hi)
        except LageshInputError as exc:
            raise ProjectFileError(f"{key}: {exc}") from None
        if not lo < hi:
            raise ProjectFileError(f"{key}: LO must be below HI, got {lo:g} ≥ {hi:g}")
        bounds[n] = (lo, hi)
    return list(free), bounds
