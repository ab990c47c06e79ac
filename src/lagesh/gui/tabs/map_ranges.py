"""The min / max / points rows of the preset map planes' parameters (e, Fz, V), shared by
the Stable Region tab and the controller tabs' Envelope."""

from __future__ import annotations

from collections.abc import Mapping

from PySide6.QtWidgets import QGridLayout, QLabel, QWidget

from lagesh.gui.fields import Form, NumberField
from lagesh.gui.tabs.labels import field_label, set_field_label
from lagesh.gui.tabs.sweep_fields import THESIS_RANGES, points_spec, range_spec
from lagesh.models import GearModel

#: The parameters of the preset planes (V–e, V–Fz), in the order of their rows.
PLANE_PARAMETERS = ("e", "Fz", "V")


def add_range_rows(grid: QGridLayout, form: Form, points: Mapping[str, int],
                   context: str = "of the map",
                   points_what: str = "grid values") -> dict[str, list[QWidget]]:
    """A header row and one row per plane parameter — label, min, max, points — in ``grid``
    (rows 0–3), the fields on ``form`` as ``{name}_min``, ``{name}_max``, ``{name}_n``; the
    ranges start at the thesis's, the resolutions at ``points``. Returns the rows' widgets."""
    for col, text in enumerate(("", "min", "max", "points")):
        if text:
            grid.addWidget(QLabel(text), 0, col)
    rows: dict[str, list[QWidget]] = {}
    for row, name in enumerate(PLANE_PARAMETERS, start=1):
        lo, hi, _ = THESIS_RANGES[name]
        widgets: list[QWidget] = [
            field_label(name),
            form.number(f"{name}_min", range_spec(name, "min", context), lo),
            form.number(f"{name}_max", range_spec(name, "max", context), hi),
            form.number(f"{name}_n", points_spec(name, points_what), points[name]),
        ]
        for col, w in enumerate(widgets):
            grid.addWidget(w, row, col)
        rows[name] = widgets
    for col in (1, 2, 3):
        grid.setColumnStretch(col, 1)
    return rows


def set_range_model(rows: Mapping[str, list[QWidget]], model: GearModel,
                    context: str = "of the map") -> None:
    """Label the rows of :func:`add_range_rows` for ``model``; its bounds hold the ranges
    (the thesis's for a parameter it does not have)."""
    for name in PLANE_PARAMETERS:
        owner = model if model.uses(name) else None
        widgets = rows[name]
        set_field_label(widgets[0], name, model=owner)
        for w, end in zip(widgets[1:3], ("min", "max")):
            assert isinstance(w, NumberField)
            w.set_spec(range_spec(name, end, context, owner))
