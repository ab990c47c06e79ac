"""How the tabs name models and parameters on screen: selector entries and field labels."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from PySide6.QtWidgets import QFormLayout, QLabel, QWidget

from lagesh.errors import LageshInputError
from lagesh.models import GearModel, ModelLike, spec

MODEL_TOOLTIP = (
    "Model: the thesis's 1-DOF (yaw with an elastic tyre, 3rd order) and 2-DOF (yaw and "
    "lateral bending, 5th order), the DST nose-gear models with rake (dst5, dst7), the "
    "thesis's models with freeplay and friction, and every model file opened with "
    "File ▸ Open Model…. No unit."
)


def model_label(model: GearModel) -> str:
    """How a selector shows a model: its title, and for a model file the file's name."""
    if model.source.origin.startswith("bundled"):
        return model.title
    return f"{model.title} — {Path(model.source.origin).name}"


def model_options(models: Iterable[GearModel]) -> list[tuple[str, str]]:
    """A model selector's entries: (name, label) of each of ``models``."""
    return [(m.name, model_label(m)) for m in models]


def unit_text(unit: str) -> str:
    """``" (m)"``, or nothing for a parameter without a unit."""
    return f" ({unit})" if unit else ""


def field_label(name: str, text: str | None = None, model: ModelLike | None = None) -> QLabel:
    """A label ``"e (m)"`` for a parameter, with its description as tooltip."""
    label = QLabel()
    set_field_label(label, name, text, model)
    return label


def set_field_label(label: QLabel, name: str, text: str | None = None,
                    model: ModelLike | None = None) -> None:
    """Show parameter ``name`` of ``model`` (default: the thesis's) on ``label``."""
    try:
        s = spec(name, model)
    except LageshInputError:
        label.setText(text or name)
        return
    label.setText(text or f"{name}{unit_text(s.unit)}")
    label.setToolTip(f"{name}: {s.description}{unit_text(s.unit) or ' (no unit)'}")


def tip_label(text: str, tooltip: str) -> QLabel:
    """A row's label ``text`` with ``tooltip`` (that of the field beside it)."""
    label = QLabel(text)
    label.setToolTip(tooltip)
    return label


def add_row(layout: QFormLayout, text: str, widget: QWidget, tooltip: str | None = None) -> None:
    """A row ``text`` | ``widget`` in ``layout``, the label with ``tooltip`` (default: the
    widget's own)."""
    layout.addRow(tip_label(text, widget.toolTip() if tooltip is None else tooltip), widget)
