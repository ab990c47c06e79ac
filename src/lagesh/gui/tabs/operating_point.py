"""The operating point a tab sets locally: fields for e, V and Fz, following the Parameters tab."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import ClassVar

from PySide6.QtWidgets import QFormLayout, QLabel

from lagesh.gui.fields import Form, NumberField, NumberSpec, parameter_spec, round_significant
from lagesh.gui.session import Session, carries
from lagesh.gui.tabs.labels import field_label, set_field_label
from lagesh.models import SPECS, GearModel, GearParameters

#: An operating point the thesis controls: the 1-DOF gear shimmies there (DESIGN.md §3).
SHIMMY_POINT: dict[str, float] = {"e": 0.1325, "V": 120.0}


class OperatingPoint:
    """Fields for the parameters a tab lets you set locally (e, V, Fz — those its model has).

    They start from the Parameters tab (the session's values for the tab's
    model) and follow every change made there that reaches the tab's model;
    editing them here changes only this tab. All other parameters come from
    the Parameters tab. A field the tab's model does not have is hidden and
    not used.
    """

    NAMES: ClassVar[tuple[str, ...]] = ("e", "V", "Fz")
    TOOLTIP = ("These values start from the Parameters tab and follow its changes; "
               "editing them here changes this tab only. All other parameters are "
               "taken from the Parameters tab.")

    def __init__(self, form: Form, session: Session, layout: QFormLayout,
                 model: Callable[[], GearModel], names: Iterable[str] = NAMES,
                 defaults: Mapping[str, float] | None = None) -> None:
        """``model()``: the tab's model. ``defaults``: where this tab
        starts instead of the Parameters tab's value (e.g. an operating point that
        shimmies) — for models whose parameter means what the thesis's does; it still
        follows later changes there."""
        self.form = form
        self.session = session
        self._model = model
        self._layout = layout
        self._starts = dict(defaults or {})
        self.names = tuple(names)
        self.fields: dict[str, NumberField] = {}
        self.labels: dict[str, QLabel] = {}
        self._shown_model = self.model()
        for name in self.names:
            f = form.number(name, self._spec(name, self._shown_model),
                            default=lambda n=name: self.start_value(n))
            self.fields[name] = f
            self.labels[name] = field_label(name)
            layout.addRow(self.labels[name], f)
        session.parameterChanged.connect(self._follow)
        self._show(self._shown_model)

    def model(self) -> GearModel:
        """The tab's model."""
        return self._model()

    @staticmethod
    def _spec(name: str, model: GearModel) -> NumberSpec:
        return parameter_spec(name, model if model.uses(name) else None)

    def active_names(self, model: GearModel | None = None) -> tuple[str, ...]:
        """The names the tab's model (or ``model``) has, of those this point offers."""
        m = self.model() if model is None else model
        return tuple(n for n in self.names if m.uses(n))

    def start_value(self, name: str) -> float:
        """Where the field of ``name`` starts for the tab's model."""
        m = self.model()
        if not m.uses(name):
            f = self.fields.get(name)
            return f.value() if f is not None and f.is_valid() else SPECS[name].default
        start = self._starts.get(name)
        if start is not None and name in SPECS and carries(SPECS[name], m.spec(name)):
            return start
        return self.session.values_for(m)[name]

    def set_model(self, model: GearModel) -> None:
        """The tab's model is now ``model``: show its fields; a value it shares with the
        previous model (same name, unit and default) stays, the others start afresh."""
        old, new = self._shown_model, model
        self._shown_model = new
        self._show(new)
        for name in self.active_names(new):
            f = self.fields[name]
            if not (old.uses(name) and carries(old.spec(name), new.spec(name)) and f.is_valid()):
                f.set_value(self.start_value(name))

    def _show(self, model: GearModel) -> None:
        for name, f in self.fields.items():
            used = model.uses(name)
            self._layout.setRowVisible(f, used)
            f.set_spec(self._spec(name, model))
            set_field_label(self.labels[name], name, model=model if used else None)

    def _follow(self, name: str, value: float) -> None:
        f = self.fields.get(name)
        if f is not None and name in self.active_names() and \
                name in self.session.shared_names(self.model()):
            f.set_value(value)

    def values(self) -> dict[str, float]:
        """The local values the tab's model uses (raises :class:`FieldError` if any is invalid)."""
        return self.form.values(self.active_names())

    def set_values(self, values: Mapping[str, float], digits: int | None = None) -> None:
        """Show ``values``; ``digits``: round computed ones to that many significant digits."""
        active = self.active_names()
        for name, v in values.items():
            if name in active:
                self.fields[name].set_value(v if digits is None else round_significant(v, digits))

    def parameters(self, model: GearModel | None = None) -> GearParameters:
        """Session parameters for ``model`` (default: the tab's) with this tab's local values."""
        m = self.model() if model is None else model
        local = self.form.values(self.active_names(m))
        return self.session.parameters(m, exclude=local).replace(**local)
