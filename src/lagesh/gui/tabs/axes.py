"""Any model parameter as an axis: a parameter choice with its range and resolution.

Shared by the tabs that sweep parameters (Stable Region's custom plane,
Parameter Study, Bifurcation). A choice lists every parameter; those the
selected model does not use are greyed out, and refused when a run starts.
Picking a parameter resets its range to a sensible default for it; the
range itself is checked against the parameter (different axes, positive
ranges for positive-only parameters) when a run starts, and the offending
fields are marked.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from PySide6.QtGui import QStandardItemModel
from PySide6.QtWidgets import QGridLayout, QGroupBox, QLabel, QWidget

from lagesh.analysis.axes import GridAxis
from lagesh.errors import LageshInputError
from lagesh.gui.fields import ChoiceField, FieldError, Form, NumberField, NumberSpec
from lagesh.models import MODEL_TITLES, PARAMETER_SPECS, SPECS, model_parameters

#: Every parameter, shown with its meaning and unit.
PARAMETER_OPTIONS: list[tuple[str, str]] = [
    (s.name, f"{s.name} — {s.description} ({s.unit})") for s in PARAMETER_SPECS
]
POSITIVE_NAMES = ", ".join(s.name for s in PARAMETER_SPECS if s.positive)
#: The thesis's standard ranges; resolutions match the CLI reference map (501 × 400).
THESIS_RANGES: dict[str, tuple[float, float, int]] = {
    "e": (-0.1, 0.4, 501),
    "Fz": (0.0, 50000.0, 501),
    "V": (1.0, 200.0, 400),
}


def default_range(name: str) -> tuple[float, float, int]:
    """A sensible (min, max, points) for sweeping ``name``: the thesis's, or around its default."""
    if name in THESIS_RANGES:
        return THESIS_RANGES[name]
    s = SPECS[name]
    d = s.default
    if s.positive:
        lo, hi = 0.1 * d, 2.0 * d
    elif d > 0:
        lo, hi = 0.0, 2.0 * d
    elif d < 0:
        lo, hi = 2.0 * d, 0.0
    else:
        lo, hi = -1.0, 1.0
    return lo, hi, 401


def check_points(n: float) -> None:
    if n < 2:
        raise LageshInputError(f"{int(n)} points; allowed: a whole number ≥ 2")


def points_spec(label: str, what: str = "grid values") -> NumberSpec:
    return NumberSpec(f"{label} points", f"number of {what} of {label}", "",
                      "a whole number ≥ 2", check=check_points, integer=True)


def range_spec(name: str, end: str, context: str = "of the map") -> NumberSpec:
    """Spec of the min or max field of parameter ``name``'s range (a positive one starts > 0)."""
    s = SPECS[name]
    word = "smallest" if end == "min" else "largest"
    positive = s.positive and end == "min"

    def check(v: float) -> None:
        if positive and not v > 0:
            raise LageshInputError(f"{name} min = {v:g}; allowed: a value > 0 ({s.unit})")

    return NumberSpec(f"{name} {end}", f"{word} {s.description} {context}", s.unit,
                      "a finite number" + (" > 0" if positive else ""), check=check)


def chosen_range_spec(which: str, end: str, context: str) -> NumberSpec:
    """Spec of a min/max field whose parameter the user chooses (its unit follows the choice)."""
    word = "smallest" if end == "min" else "largest"
    return NumberSpec(f"{which} {end}", f"{word} value of the {which} parameter {context}",
                      f"unit of the chosen {which} parameter",
                      f"a finite number (> 0 for {POSITIVE_NAMES})")


def choice_label(name: str) -> str:
    """``"k_psi (Nm/rad)"``."""
    return f"{name} ({SPECS[name].unit})"


def restrict_to_model(field: ChoiceField, model: str) -> None:
    """Grey out the parameters ``model`` does not use (their keys stay valid settings)."""
    used = {s.name for s in model_parameters(model)}
    items = field.model()
    if isinstance(items, QStandardItemModel):
        for i, key in enumerate(field.keys()):
            item = items.item(i)
            if item is not None and key:  # "" is a "none" entry, always allowed
                item.setEnabled(key in used)


def check_used_by(field: ChoiceField, model: str) -> str:
    """The chosen parameter; raises :class:`FieldError` if ``model`` does not use it."""
    name = field.value()
    if name not in {s.name for s in model_parameters(model)}:
        raise FieldError(f"{name} is not a parameter of the {MODEL_TITLES[model]} model; "
                         "choose another one", [field])
    return name


def grid_axis(name: str, fields: tuple[NumberField, NumberField, NumberField]) -> GridAxis:
    """``GridAxis(name, min, max, n)`` from three fields; on a problem both ends are marked."""
    lo_f, hi_f, n_f = fields
    bad = [f for f in fields if not f.is_valid()]
    if bad:
        raise FieldError("; ".join(str(f.error()) for f in bad), bad)
    try:
        return GridAxis(name, float(lo_f.value()), float(hi_f.value()), int(n_f.value()))
    except LageshInputError as exc:
        for f in (lo_f, hi_f):
            f.set_error(str(exc))
        raise FieldError(str(exc), [lo_f, hi_f]) from None


class ChosenAxis:
    """A parameter choice plus min, max and points fields, all in one :class:`Form`.

    Keys: ``{prefix}_param``, ``{prefix}_min``, ``{prefix}_max``, ``{prefix}_n``.
    """

    def __init__(self, form: Form, prefix: str, which: str, default: str, context: str,
                 tooltip: str = "", points_what: str = "grid values",
                 start: tuple[float, float, int] | None = None,
                 n_spec: NumberSpec | None = None) -> None:
        self.form = form
        self.prefix = prefix
        self.which = which
        lo, hi, n = start or default_range(default)
        self.choice = form.choice(
            f"{prefix}_param", PARAMETER_OPTIONS, default=default,
            tooltip=tooltip or f"The {which} parameter {context}: any parameter of the model "
                               "(those the model does not use are greyed out). No unit.")
        self.min = form.number(f"{prefix}_min", chosen_range_spec(which, "min", context), lo)
        self.max = form.number(f"{prefix}_max", chosen_range_spec(which, "max", context), hi)
        self.n = form.number(f"{prefix}_n", n_spec or points_spec(which, points_what), n)
        self.picked: list[Callable[[str], Any]] = []
        self.choice.edited.connect(self._on_pick)

    @property
    def name(self) -> str:
        return self.choice.value()

    def _on_pick(self) -> None:
        # A range that fits k_psi is nonsense for e: start from the new parameter's own.
        lo, hi, _n = default_range(self.name)
        self.min.set_value(lo)
        self.max.set_value(hi)
        for callback in self.picked:
            callback(self.name)

    def restrict_to(self, model: str) -> None:
        restrict_to_model(self.choice, model)

    def axis(self, model: str) -> GridAxis:
        """The checked axis for ``model``; raises :class:`FieldError` marking the culprits."""
        return grid_axis(check_used_by(self.choice, model), (self.min, self.max, self.n))


class RangeGrid(QGroupBox):
    """A box of min / max / points rows, one per :class:`ChosenAxis`, labelled by its parameter."""

    def __init__(self, title: str, tooltip: str, axes: Sequence[ChosenAxis],
                 parent: QWidget | None = None) -> None:
        super().__init__(title, parent)
        self.setToolTip(tooltip)
        grid = QGridLayout(self)
        for col, text in enumerate(("", "min", "max", "points")):
            if text:
                grid.addWidget(QLabel(text), 0, col)
        self._labels: list[tuple[ChosenAxis, QLabel]] = []
        for row, axis in enumerate(axes, start=1):
            label = QLabel()
            for col, w in enumerate((label, axis.min, axis.max, axis.n)):
                grid.addWidget(w, row, col)
            self._labels.append((axis, label))
            axis.choice.currentIndexChanged.connect(lambda _i: self.refresh())
        for col in (1, 2, 3):
            grid.setColumnStretch(col, 1)
        self.grid = grid
        self.refresh()

    def refresh(self) -> None:
        for axis, label in self._labels:
            s = SPECS[axis.name]
            label.setText(choice_label(axis.name))
            label.setToolTip(f"{axis.which}: {axis.name}, {s.description} ({s.unit})")
