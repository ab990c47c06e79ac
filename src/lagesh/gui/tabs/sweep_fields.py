"""Swept-parameter fields: any model parameter as a grid axis — a parameter choice with its
range and resolution (a :class:`~lagesh.analysis.sweep.GridAxis` once checked).

Shared by the tabs that sweep parameters (Stable Region's custom plane and the
controller's envelope map, Stability's Modes view, Parameter Study, Bifurcation,
Uncertainty). A choice lists the parameters of the tab's
model and is rebuilt when that model changes: the chosen parameter stays if
the new model has it, else a sensible one is chosen (the tab's default, or
V). Picking a parameter resets its range to a sensible default for it; the
range itself is checked against the model's parameter (different axes,
values the parameter may take) when a run starts, and the offending fields
are marked.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from PySide6.QtWidgets import QGridLayout, QGroupBox, QLabel, QWidget

from lagesh.analysis.sweep import GridAxis, check_axis
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.fields import ChoiceField, FieldError, Form, NumberField, NumberSpec
from lagesh.models import GearModel, ParameterSpec, check_used_by, spec

#: The thesis's standard ranges; resolutions match the CLI reference map (501 × 400).
THESIS_RANGES: dict[str, tuple[float, float, int]] = {
    "e": (-0.1, 0.4, 501),
    "Fz": (0.0, 50000.0, 501),
    "V": (1.0, 200.0, 400),
}
#: Points of a range around a parameter's default.
DEFAULT_POINTS = 401


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def parameter_options(model: GearModel, none: str | None = None) -> list[tuple[str, str]]:
    """``model``'s parameters for a choice, each with its meaning and unit (and first a
    "none" entry with key "" and label ``none``, if given)."""
    options = [(s.name, f"{s.name} — {s.description}{_unit(s.unit)}")
               for s in model.parameters]
    return ([("", none)] if none is not None else []) + options


def _spec(name: str, model: GearModel | None) -> ParameterSpec:
    """``model``'s spec of ``name``; without a model, the thesis's (else that of the first
    known model that has it)."""
    return spec(name) if model is None else model.spec(name)


def _inside(s: ParameterSpec, lo: float, hi: float) -> tuple[float, float]:
    """(lo, hi) moved inside the parameter's exclusive bounds, towards its default."""
    d = s.default
    if s.minimum is not None and not lo > s.minimum:
        lo = s.minimum + 0.1 * (d - s.minimum) if d > s.minimum else s.minimum + 1.0
    if s.maximum is not None and not hi < s.maximum:
        hi = s.maximum - 0.1 * (s.maximum - d) if d < s.maximum else s.maximum - 1.0
    return lo, hi


def default_range(name: str, model: GearModel | None = None) -> tuple[float, float, int]:
    """A sensible (min, max, points) for sweeping ``name`` of ``model``: the thesis's for
    e, V and Fz (where the model allows it), else around the model's default."""
    s = _spec(name, model)
    if name in THESIS_RANGES:
        lo, hi, n = THESIS_RANGES[name]
        if s.allows(lo) and s.allows(hi):
            return lo, hi, n
    d = s.default
    if s.positive:
        lo, hi = 0.1 * d, 2.0 * d
    elif d > 0:
        lo, hi = 0.0, 2.0 * d
    elif d < 0:
        lo, hi = 2.0 * d, 0.0
    else:
        lo, hi = -1.0, 1.0
    lo, hi = _inside(s, lo, hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):  # a degenerate spec
        lo, hi = d - 1.0, d + 1.0
    return lo, hi, DEFAULT_POINTS


def check_points(n: float) -> None:
    if n < 2:
        raise LageshInputError(f"{int(n)} points; allowed: a whole number ≥ 2")


def points_spec(label: str, what: str = "grid values") -> NumberSpec:
    return NumberSpec(f"{label} points", f"number of {what} of {label}", "",
                      "a whole number ≥ 2", check=check_points, integer=True)


def range_spec(name: str, end: str, context: str = "of the map",
               model: GearModel | None = None) -> NumberSpec:
    """Spec of the min or max field of parameter ``name``'s range (of ``model``, default the
    thesis's): the min end respects the parameter's lower bound, the max end its upper one."""
    s = _spec(name, model)
    word = "smallest" if end == "min" else "largest"
    bound = s.minimum if end == "min" else s.maximum
    op = ">" if end == "min" else "<"

    def check(v: float) -> None:
        if bound is not None and not (v > bound if end == "min" else v < bound):
            raise LageshInputError(f"{name} {end} = {v:g}; allowed: a value {op} {bound:g}"
                                   f"{_unit(s.unit)}")

    allowed = "a finite number" + (f" {op} {bound:g}" if bound is not None else "")
    return NumberSpec(f"{name} {end}", f"{word} {s.description} {context}", s.unit, allowed,
                      check=check)


def chosen_range_spec(which: str, end: str, context: str) -> NumberSpec:
    """Spec of a min/max field whose parameter the user chooses (its unit follows the choice)."""
    word = "smallest" if end == "min" else "largest"
    return NumberSpec(f"{which} {end}", f"{word} value of the {which} parameter {context}",
                      f"unit of the chosen {which} parameter",
                      "a finite number the chosen parameter may take (checked when a run starts)")


def choice_label(name: str, model: GearModel | None = None) -> str:
    """``"k_psi (Nm/rad)"``."""
    return f"{name}{_unit(_spec(name, model).unit)}"


def pick_parameter(model: GearModel, preferred: Iterable[str], taken: Iterable[str] = ()) -> str:
    """The first of ``preferred`` that ``model`` has and is not ``taken``; else its first
    parameter not taken (else its first parameter)."""
    m = model
    busy = set(taken)
    for name in (*preferred, *m.parameter_names):
        if m.uses(name) and name not in busy:
            return name
    return m.parameter_names[0]


def check_model_parameter(field: ChoiceField, model: GearModel) -> str:
    """The chosen parameter; raises :class:`FieldError` if ``model`` does not have it."""
    name = field.value()
    try:
        check_used_by(model, name)
    except LageshInputError as exc:
        raise FieldError(str(exc), [field]) from None
    return name


def check_parameter_setting(checked: Mapping[str, Any], key: str, model: GearModel,
                            where: str) -> None:
    """Refuse a parameter choice read from a file that ``model`` does not have ("" = none)."""
    if key not in checked or checked[key] == "":
        return
    try:
        check_used_by(model, checked[key])
    except LageshInputError as exc:
        raise ProjectFileError(f"{where}.{key}: {exc}") from None


class ParameterChoice(ChoiceField):
    """A choice of one of a model's parameters.

    Its options follow the tab's model, so a value read from a file is checked
    against the model the file sets (by the tab, :func:`check_parameter_setting`),
    not against the options shown now.
    """

    def check_value(self, key: object) -> None:
        if not isinstance(key, str):
            raise LageshInputError(f"{key!r} is not a parameter name")


def grid_axis(name: str, fields: tuple[NumberField, NumberField, NumberField],
              model: GearModel) -> GridAxis:
    """The checked ``GridAxis(name, min, max, n)`` of ``model`` from three fields; on a
    problem both ends are marked."""
    lo_f, hi_f, n_f = fields
    bad = [f for f in fields if not f.is_valid()]
    if bad:
        raise FieldError("; ".join(str(f.error()) for f in bad), bad)
    try:
        axis = GridAxis(name, float(lo_f.value()), float(hi_f.value()), int(n_f.value()))
        check_axis(model, axis)
    except LageshInputError as exc:
        for f in (lo_f, hi_f):
            f.set_error(str(exc))
        raise FieldError(str(exc), [lo_f, hi_f]) from None
    return axis


class ParameterPick:
    """A choice among the tab's model's parameters (``which``: its role, e.g. "x"), starting
    on ``default`` with the values ``start``, avoiding those ``taken()`` by other choices."""

    def __init__(self, which: str, default: str, model: Callable[[], GearModel],
                 taken: Callable[[], Iterable[str]], start: Any) -> None:
        self.which = which
        self.default = default
        self.model = model
        self.taken = taken
        self._start = start

    def current(self) -> GearModel:
        """The tab's model."""
        return self.model()


class ChosenAxis(ParameterPick):
    """A parameter choice plus min, max and points fields, all in one :class:`Form`.

    Keys: ``{prefix}_param``, ``{prefix}_min``, ``{prefix}_max``, ``{prefix}_n``.
    ``model()`` is the tab's model (:meth:`current`); call :meth:`set_model` when it changes.
    ``taken()`` names the parameters the tab's other choices hold (a fallback
    choice avoids them).
    """

    def __init__(self, form: Form, prefix: str, which: str, default: str, context: str,
                 model: Callable[[], GearModel], tooltip: str = "",
                 points_what: str = "grid values",
                 start: tuple[float, float, int] | None = None,
                 n_spec: NumberSpec | None = None,
                 taken: Callable[[], Iterable[str]] = lambda: ()) -> None:
        super().__init__(which, default, model, taken, start)
        self.form = form
        self.prefix = prefix
        m = self.current()
        self.choice = ParameterChoice(
            parameter_options(m), self.fallback(m),
            tooltip or f"The {which} parameter {context}: any parameter of the tab's model. "
                       "No unit.")
        form.add(f"{prefix}_param", self.choice, lambda: self.fallback(self.current()))
        self.min = form.number(f"{prefix}_min", chosen_range_spec(which, "min", context),
                               lambda: self.start_range()[0])
        self.max = form.number(f"{prefix}_max", chosen_range_spec(which, "max", context),
                               lambda: self.start_range()[1])
        self.n = form.number(f"{prefix}_n", n_spec or points_spec(which, points_what),
                             lambda: self.start_range()[2])
        self.picked: list[Callable[[str], Any]] = []
        self.choice.edited.connect(self._on_pick)

    @property
    def name(self) -> str:
        return self.choice.value()

    def fallback(self, model: GearModel) -> str:
        """The parameter chosen on ``model`` when no other is: the default, else V, else
        one the tab's other choices do not hold."""
        return pick_parameter(model, (self.default, "V"), self.taken())

    def start_range(self) -> tuple[float, float, int]:
        """The range the chosen parameter starts with."""
        name = self.name if self.choice.count() else self.default
        if self._start is not None and name == self.default:
            return self._start
        return default_range(name, self.current())

    def _on_pick(self) -> None:
        # A range that fits k_psi is nonsense for e: start from the new parameter's own.
        lo, hi, _n = self.start_range()
        self.min.set_value(lo)
        self.max.set_value(hi)
        for callback in self.picked:
            callback(self.name)

    def set_model(self, model: GearModel) -> None:
        """List ``model``'s parameters; the choice stays if it has it, else falls back
        (with that parameter's own range)."""
        before = self.name
        self.choice.set_options(parameter_options(model), fallback=self.fallback(model))
        if self.name != before:
            self._on_pick()

    def axis(self, model: GearModel) -> GridAxis:
        """The checked axis for ``model``; raises :class:`FieldError` marking the culprits."""
        return grid_axis(check_model_parameter(self.choice, model), (self.min, self.max, self.n),
                         model)

    def check_settings(self, checked: Mapping[str, Any], model: GearModel, where: str) -> None:
        check_parameter_setting(checked, f"{self.prefix}_param", model, where)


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
            model = axis.current()
            if not model.uses(axis.name):
                continue  # mid-way through a change of model: its own refresh follows
            s = model.spec(axis.name)
            label.setText(choice_label(axis.name, model))
            label.setToolTip(f"{axis.which}: {axis.name}, {s.description}"
                             f"{_unit(s.unit) or ' (no unit)'}")
