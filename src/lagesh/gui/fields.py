"""Validated input fields and the forms that group them.

Every value a user types goes through a :class:`LineField`: a number
(:class:`NumberField`), a list of numbers (:class:`NumberListField`) or a
text with a rule of its own (:class:`TextField`). Each is parsed in the C
locale (:mod:`lagesh.gui.number_text`), checked by the core's own rule
(``ParameterSpec.check`` and friends), and marked with the dynamic property
``invalid`` — which :data:`INVALID_STYLE` paints red — plus a message saying
what is allowed. A :class:`Form` names a tab's fields (these and the choices
of :mod:`lagesh.gui.choices`), collects their values (refusing to hand out any
invalid one) and turns them into, and back from, the tab's part of the
project file.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Generic, TypeVar

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QLineEdit, QWidget

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.choices import CheckField, ChoiceField, wheel_needs_focus
from lagesh.gui.number_text import (
    C_LOCALE,
    NumberSpec,
    check_number,
    check_number_setting,
    format_number,
    parameter_spec,
    parse_number,
    parse_number_list,
    round_significant,
)

__all__ = [
    "C_LOCALE", "INVALID_STYLE", "CheckField", "ChoiceField", "Field", "FieldError", "Form",
    "LineField", "NumberField", "NumberListField", "NumberSpec", "TextField", "check_number",
    "check_number_setting", "format_number", "parameter_spec", "parse_number",
    "parse_number_list", "round_significant", "wheel_needs_focus",
]

#: Painted on any field whose ``invalid`` property is true.
INVALID_STYLE = """
QLineEdit[invalid="true"] {
    border: 2px solid #c62828;
    border-radius: 2px;
    background-color: #ffebee;
    color: #000000;
}
"""

Default = Any  # a value, or a zero-argument callable returning one
V = TypeVar("V")


class FieldError(LageshInputError):
    """One or more input fields hold values that are not allowed."""

    def __init__(self, message: str, fields: Sequence[QWidget] = ()) -> None:
        super().__init__(message)
        self.fields = tuple(fields)


def _resolve(default: Default) -> Any:
    return default() if callable(default) else default


class LineField(QLineEdit, Generic[V]):
    """A line edit for one value of type ``V``, validated as the user types.

    A kind of field says how its text reads (:meth:`parse`), how a value is
    shown (:meth:`format`), what a text that does not read says
    (:meth:`unreadable`) and which values are allowed (:meth:`check_value`,
    also applied to a value from a project file by :meth:`checked_setting`).
    """

    #: The user changed the text (not emitted for programmatic changes).
    edited = Signal()
    #: The field became valid (True) or invalid (False).
    validityChanged = Signal(bool)

    def __init__(self, spec: NumberSpec, value: V, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.spec = spec
        self._external: str | None = None
        self._error: str | None = None
        self.setToolTip(spec.tooltip)
        self.setAccessibleName(f"{spec.label} ({spec.unit})" if spec.unit else spec.label)
        self.setProperty("invalid", False)
        self.textEdited.connect(self._on_edited)
        self.set_value(value)

    # -- what a kind of field defines --------------------------------------------
    def parse(self, text: str) -> V | None:
        """``text`` as a value (not yet checked), or None if it does not read as one."""
        raise NotImplementedError

    def format(self, value: V) -> str:
        """How ``value`` is shown."""
        raise NotImplementedError

    def unreadable(self) -> str:
        """The message for a text :meth:`parse` cannot read."""
        s = self.spec
        return f"{s.label} = {self.text().strip()!r} is not allowed: {s.allowed}"

    def check_value(self, value: Any) -> None:
        """Raise :class:`LageshInputError` if ``value`` is not allowed here."""
        raise NotImplementedError

    def checked_setting(self, value: object) -> V:
        """A value read from a project file, checked (raises :class:`LageshInputError`) and
        as the field holds it."""
        raise NotImplementedError

    # -- value ---------------------------------------------------------------
    def error(self) -> str | None:
        """Why the current text is not allowed, or ``None`` if it is."""
        return self._error

    def is_valid(self) -> bool:
        return self._error is None

    def value(self) -> V:
        """The checked value; raises :class:`FieldError` if the text is not allowed."""
        if self._error is not None:
            raise FieldError(self._error, (self,))
        v = self.parse(self.text())
        assert v is not None
        return v

    def set_value(self, value: V) -> None:
        """Show ``value`` (clears any mark if it is allowed)."""
        self.set_text(self.format(value))

    def set_text(self, text: str) -> None:
        """Show ``text`` as typed (checked and marked), without it counting as a user edit."""
        self._external = None
        self.setText(text)
        self.setCursorPosition(0)
        self._revalidate()

    def set_spec(self, spec: NumberSpec) -> None:
        """Hold the field to another rule (e.g. the same parameter of another model); the
        text stays and is checked again."""
        if spec != self.spec:
            self.spec = spec
            self.setAccessibleName(f"{spec.label} ({spec.unit})" if spec.unit else spec.label)
            self._revalidate()

    def set_error(self, message: str) -> None:
        """Mark the field with a problem found by a cross-field rule (until the form is edited)."""
        self._external = message
        self._revalidate()

    def clear_error(self) -> None:
        """Drop a cross-field problem set by :meth:`set_error`."""
        if self._external is not None:
            self._external = None
            self._revalidate()

    # -- internals -----------------------------------------------------------
    def _on_edited(self, _text: str) -> None:
        self._external = None
        self._revalidate()
        self.edited.emit()

    def _compute_error(self) -> str | None:
        v = self.parse(self.text())
        if v is None:
            return self.unreadable()
        try:
            self.check_value(v)
        except LageshInputError as exc:
            return str(exc)
        return self._external

    def _revalidate(self) -> None:
        was_valid = self._error is None
        self._error = self._compute_error()
        invalid = self._error is not None
        if bool(self.property("invalid")) != invalid:
            self.setProperty("invalid", invalid)
            self.style().unpolish(self)
            self.style().polish(self)
        tip = self.spec.tooltip
        self.setToolTip(f"{tip}\n\n⚠ {self._error}" if invalid else tip)
        if was_valid == invalid:
            self.validityChanged.emit(not invalid)


class NumberField(LineField[float]):
    """A line edit for one number (a whole number if ``spec.integer``)."""

    def parse(self, text: str) -> float | None:
        return parse_number(text, self.spec.integer)

    def format(self, value: float) -> str:
        return format_number(value, self.spec.integer)

    def unreadable(self) -> str:
        s = self.spec
        kind = "a whole number" if s.integer else "a number"
        unit = f" ({s.unit})" if s.unit else ""
        return f"{s.label} = {self.text().strip()!r} is not {kind}; allowed: {s.allowed}{unit}"

    def check_value(self, value: float) -> None:
        check_number(self.spec, value)

    def checked_setting(self, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise LageshInputError(f"{value!r} is not a number")
        self.check_value(float(value))
        return int(value) if self.spec.integer else float(value)


class TextField(LineField[str]):
    """A line edit for text checked by a rule (e.g. a list of complex poles): its value is
    the stripped text, saved as a JSON string, and ``spec.check`` takes that text."""

    def parse(self, text: str) -> str:
        return text.strip()

    def format(self, value: str) -> str:
        return str(value)

    def check_value(self, value: object) -> None:
        s = self.spec
        if not isinstance(value, str):
            raise LageshInputError(f"{s.label} = {value!r} is not text; allowed: {s.allowed}")
        if s.check is not None:
            s.check(value.strip())

    def checked_setting(self, value: object) -> str:
        self.check_value(value)
        assert isinstance(value, str)
        return value


class NumberListField(LineField[tuple[float, ...]]):
    """A line edit for a comma-separated list of distinct numbers, e.g. ``100000, 75000``:
    its value is a tuple of floats, saved as a JSON list; ``spec.check`` is applied to each
    value."""

    def parse(self, text: str) -> tuple[float, ...] | None:
        return parse_number_list(text)

    def format(self, value: Iterable[float]) -> str:
        return ", ".join(format_number(v) for v in value)

    def unreadable(self) -> str:
        s = self.spec
        return (f"{s.label} = {self.text().strip()!r} is not a comma-separated list of "
                f"numbers; allowed: {s.allowed}")

    def check_value(self, value: object) -> None:
        s = self.spec
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            raise LageshInputError(f"{s.label} = {value!r} is not a list; allowed: {s.allowed}")
        values = list(value)
        if not values:
            raise LageshInputError(f"{s.label} is empty; allowed: {s.allowed}")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise LageshInputError(f"{s.label}: {v!r} is not a number; allowed: {s.allowed}")
            check_number(s, float(v))
        if len(set(values)) != len(values):
            raise LageshInputError(f"{s.label}: values repeat; allowed: {s.allowed}")

    def checked_setting(self, value: object) -> tuple[float, ...]:
        self.check_value(value)
        assert isinstance(value, Iterable)
        return tuple(float(x) for x in value)


Field = LineField[Any] | ChoiceField | CheckField


class Form(QObject):
    """A tab's named fields (and sub-forms), with validation and (de)serialisation.

    ``settings()`` gives ``{key: value}`` (sub-forms nested under their key),
    ``check_settings()`` validates such a dict from a file without changing
    anything, ``apply()`` shows it. Missing keys take the field's default, which
    may be a callable (e.g. "the Parameters tab's current value").
    """

    #: The user edited a field.
    changed = Signal()
    #: Some field's validity changed.
    validityChanged = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._fields: dict[str, Field] = {}
        self._defaults: dict[str, Default] = {}
        self._subforms: dict[str, Form] = {}

    # -- building ------------------------------------------------------------
    def add(self, key: str, field: Field, default: Default) -> Field:
        if key in self._fields or key in self._subforms:
            raise ValueError(f"duplicate form key {key!r}")
        self._fields[key] = field
        self._defaults[key] = default
        field.edited.connect(self._on_field_edited)
        if isinstance(field, LineField):
            field.validityChanged.connect(self._on_validity)
        return field

    def _on_validity(self, _ok: bool) -> None:
        self.validityChanged.emit()

    def number(self, key: str, spec: NumberSpec, default: Default,
               parent: QWidget | None = None) -> NumberField:
        field = NumberField(spec, _resolve(default), parent)
        self.add(key, field, default)
        return field

    def choice(self, key: str, options: Sequence[tuple[str, str]], default: Default,
               tooltip: str, parent: QWidget | None = None) -> ChoiceField:
        field = ChoiceField(options, _resolve(default), tooltip, parent)
        self.add(key, field, default)
        return field

    def remove(self, key: str) -> Field:
        """Take the field ``key`` out of the form (e.g. a row that another model does not
        have); the caller disposes of the widget."""
        field = self._fields.pop(key)
        del self._defaults[key]
        field.edited.disconnect(self._on_field_edited)
        if isinstance(field, LineField):
            field.validityChanged.disconnect(self._on_validity)
        return field

    def field_keys(self) -> list[str]:
        """This form's own field keys (not the sub-forms')."""
        return list(self._fields)

    def default(self, key: str) -> Default:
        """The default of field ``key`` as given: a value, or a callable giving one."""
        return self._defaults[key]

    def subform(self, key: str) -> Form:
        if key in self._fields or key in self._subforms:
            raise ValueError(f"duplicate form key {key!r}")
        sub = Form(self)
        sub.changed.connect(self.changed)
        sub.validityChanged.connect(self.validityChanged)
        self._subforms[key] = sub
        return sub

    def _on_field_edited(self) -> None:
        # A cross-field problem (min ≥ max, too many points) may be gone: recheck on the next run.
        for f in self.line_fields():
            f.clear_error()
        self.changed.emit()

    # -- access --------------------------------------------------------------
    def __getitem__(self, key: str) -> Field:
        return self._fields[key]

    def sub(self, key: str) -> Form:
        return self._subforms[key]

    def line_fields(self) -> Iterable[LineField[Any]]:
        """Every field that can be invalid (the typed ones), sub-forms' included."""
        for f in self._fields.values():
            if isinstance(f, LineField):
                yield f
        for sub in self._subforms.values():
            yield from sub.line_fields()

    def errors(self, keys: Iterable[str] | None = None) -> list[tuple[LineField[Any], str]]:
        """(field, message) for every invalid field among ``keys`` (default: all, recursively)."""
        fields: Iterable[LineField[Any]]
        if keys is None:
            fields = self.line_fields()
        else:
            fields = [f for k in keys if isinstance(f := self._fields[k], LineField)]
        return [(f, e) for f in fields if (e := f.error()) is not None]

    def value(self, key: str) -> Any:
        return self._fields[key].value()

    def values(self, keys: Iterable[str] | None = None) -> dict[str, Any]:
        """Values of ``keys`` (default: this form's own fields); any invalid one raises."""
        keys = list(self._fields if keys is None else keys)
        bad = self.errors(keys)
        if bad:
            raise FieldError("; ".join(e for _, e in bad), [f for f, _ in bad])
        return {k: self._fields[k].value() for k in keys}

    # -- settings ------------------------------------------------------------
    def settings(self) -> dict[str, Any]:
        """Every value (sub-forms nested); raises :class:`FieldError` if any is invalid."""
        bad = self.errors()
        if bad:
            raise FieldError("; ".join(e for _, e in bad), [f for f, _ in bad])
        out: dict[str, Any] = {k: f.value() for k, f in self._fields.items()}
        for k, sub in self._subforms.items():
            out[k] = sub.settings()
        return out

    def snapshot(self) -> dict[str, Any]:
        """The raw state of every field (text as typed), for change detection."""
        out: dict[str, Any] = {
            k: (f.text() if isinstance(f, LineField) else f.value())
            for k, f in self._fields.items()
        }
        for k, sub in self._subforms.items():
            out[k] = sub.snapshot()
        return out

    def described(self, prefix: str = "") -> dict[str, tuple[str, str]]:
        """Every field as ``{key: (label on screen, value as shown)}`` (sub-forms flattened).

        What a result is compared with to tell whether it still matches its inputs.
        """
        out: dict[str, tuple[str, str]] = {}
        for k, f in self._fields.items():
            if isinstance(f, LineField):
                label, shown = f.spec.label, f.text().strip()
            elif isinstance(f, ChoiceField):
                label, shown = k.replace("_", " "), f.currentText()
            else:
                label, shown = f.text(), "on" if f.value() else "off"
            out[prefix + k] = (label, shown)
        for k, sub in self._subforms.items():
            out.update(sub.described(f"{prefix}{k}."))
        return out

    def check_settings(self, doc: object, where: str) -> dict[str, Any]:
        """Validate settings read from a file; raise :class:`ProjectFileError` naming the key.

        Unknown keys are ignored (a newer LaGeSh may have written them).
        """
        if not isinstance(doc, Mapping):
            raise ProjectFileError(f"{where} must be an object, got {type(doc).__name__}")
        out: dict[str, Any] = {}
        for key, field in self._fields.items():
            if key not in doc:
                continue
            v = doc[key]
            try:
                if isinstance(field, LineField):
                    v = field.checked_setting(v)
                else:
                    field.check_value(v)
            except LageshInputError as exc:
                raise ProjectFileError(f"{where}.{key}: {exc}") from None
            out[key] = v
        for key, sub in self._subforms.items():
            if key in doc:
                out[key] = sub.check_settings(doc[key], f"{where}.{key}")
        return out

    def apply(self, settings: Mapping[str, Any]) -> None:
        """Show ``settings`` (as returned by :meth:`check_settings`); missing keys → defaults."""
        for key, field in self._fields.items():
            field.set_value(settings[key] if key in settings else _resolve(self._defaults[key]))
        for key, sub in self._subforms.items():
            sub.apply(settings.get(key, {}))

    def reset(self) -> None:
        self.apply({})
