"""Validated input fields and the forms that group them.

Every number a user types goes through a :class:`NumberField`: parsed in the
C locale (``1.5``, never ``1,5``; no group separators), checked by the core's
own rule (``ParameterSpec.check`` and friends), and marked with the dynamic
property ``invalid`` — which :data:`INVALID_STYLE` paints red — plus a
message saying what is allowed. A :class:`Form` names a tab's fields, collects
their values (refusing to hand out any invalid one) and turns them into, and
back from, the tab's part of the project file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from PySide6.QtCore import QLocale, QObject, QSignalBlocker, Qt, Signal
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import QCheckBox, QComboBox, QLineEdit, QWidget

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.models import ModelLike, spec

#: Painted on any field whose ``invalid`` property is true.
INVALID_STYLE = """
QLineEdit[invalid="true"] {
    border: 2px solid #c62828;
    border-radius: 2px;
    background-color: #ffebee;
    color: #000000;
}
"""

#: The C locale with group separators refused: "1,000" is an error, not 1000.
C_LOCALE = QLocale.c()
C_LOCALE.setNumberOptions(
    QLocale.NumberOption.OmitGroupSeparator | QLocale.NumberOption.RejectGroupSeparator
)

Check = Callable[[float], object]
Default = Any  # a value, or a zero-argument callable returning one


class FieldError(LageshInputError):
    """One or more input fields hold values that are not allowed."""

    def __init__(self, message: str, fields: Sequence[QWidget] = ()) -> None:
        super().__init__(message)
        self.fields = tuple(fields)


@dataclass(frozen=True)
class NumberSpec:
    """What a number field holds: its name on screen, meaning, unit and rule.

    ``check`` raises :class:`LageshInputError` (with the allowed range in its
    message) for a value that is not allowed; ``allowed`` is the same rule in
    words, used when the text is not a number at all.
    """

    label: str
    description: str
    unit: str
    allowed: str
    check: Check | None = None
    integer: bool = False

    @property
    def tooltip(self) -> str:
        unit = self.unit or "no unit"
        return f"{self.label}: {self.description} ({unit}).\nAllowed: {self.allowed}."


def parameter_spec(name: str, model: ModelLike | None = None) -> NumberSpec:
    """The :class:`NumberSpec` of a gear parameter, from its :class:`ParameterSpec` — that of
    ``model`` if given (its description, unit and bounds), else the thesis's."""
    s = spec(name, model)
    return NumberSpec(name, s.description, s.unit, s.allowed, s.check)


def format_number(value: float, integer: bool = False) -> str:
    """Locale-independent text of ``value`` that parses back to exactly the same float."""
    if integer:
        return str(int(value))
    text = repr(float(value))  # the shortest exact round trip
    return text.removesuffix(".0")


def round_significant(value: float, digits: int) -> float:
    """``value`` rounded to ``digits`` significant digits (for values that come from a
    computation, e.g. a clicked grid point: 99.7519, not 99.75187969924812)."""
    return float(f"{float(value):.{digits}g}")


def parse_number(text: str, integer: bool = False) -> float | int | None:
    """``text`` as a number in the C locale, or ``None`` if it is not one."""
    t = text.strip()
    if not t:
        return None
    if integer:
        n, ok = C_LOCALE.toInt(t)
        return int(n) if ok else None
    v, ok = C_LOCALE.toDouble(t)
    if ok:
        return float(v)
    # Qt refuses a number too large for a double ("1e400") just like text; call it
    # infinite instead, so the field says "not finite" rather than "not a number".
    try:
        big = float(t)
    except ValueError:
        return None
    return big if math.isinf(big) else None


def check_number(s: NumberSpec, value: float) -> None:
    """Raise :class:`LageshInputError` if ``value`` is not allowed by ``s``."""
    if s.integer and value != int(value):
        raise LageshInputError(f"{s.label} = {value:g} is not a whole number; allowed: {s.allowed}")
    if not s.integer and not math.isfinite(value):
        raise LageshInputError(
            f"{s.label} = {value:g} is not finite; allowed: {s.allowed}"
            + (f" ({s.unit})" if s.unit else "")
        )
    if s.check is not None:
        s.check(value)


def check_number_setting(s: NumberSpec, value: object, where: str) -> float | int:
    """A number read from a file for a field with spec ``s``, checked; raises
    :class:`ProjectFileError` naming ``where`` (the key)."""
    try:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise LageshInputError(f"{value!r} is not a number")
        check_number(s, float(value))
    except LageshInputError as exc:
        raise ProjectFileError(f"{where}: {exc}") from None
    return int(value) if s.integer else float(value)


def _resolve(default: Default) -> Any:
    return default() if callable(default) else default


class NumberField(QLineEdit):
    """A line edit for one number, validated as the user types."""

    #: The user changed the text (not emitted for programmatic changes).
    edited = Signal()
    #: The field became valid (True) or invalid (False).
    validityChanged = Signal(bool)

    def __init__(self, spec: NumberSpec, value: float, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.spec = spec
        self._external: str | None = None
        self._error: str | None = None
        self.setToolTip(spec.tooltip)
        self.setAccessibleName(f"{spec.label} ({spec.unit})" if spec.unit else spec.label)
        self.setProperty("invalid", False)
        self.textEdited.connect(self._on_edited)
        self.set_value(value)

    # -- value ---------------------------------------------------------------
    def error(self) -> str | None:
        """Why the current text is not allowed, or ``None`` if it is."""
        return self._error

    def is_valid(self) -> bool:
        return self._error is None

    def value(self) -> float | int:
        """The checked value; raises :class:`FieldError` if the text is not allowed."""
        if self._error is not None:
            raise FieldError(self._error, (self,))
        v = parse_number(self.text(), self.spec.integer)
        assert v is not None
        return v

    def set_value(self, value: float) -> None:
        """Show ``value`` (clears any mark if it is allowed)."""
        self._external = None
        self.setText(format_number(value, self.spec.integer))
        self.setCursorPosition(0)
        self._revalidate()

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

    def check_value(self, value: float) -> None:
        """Raise :class:`LageshInputError` if ``value`` is not allowed here."""
        check_number(self.spec, value)

    # -- internals -----------------------------------------------------------
    def _on_edited(self, _text: str) -> None:
        self._external = None
        self._revalidate()
        self.edited.emit()

    def _compute_error(self) -> str | None:
        s = self.spec
        v = parse_number(self.text(), s.integer)
        if v is None:
            kind = "a whole number" if s.integer else "a number"
            unit = f" ({s.unit})" if s.unit else ""
            return f"{s.label} = {self.text().strip()!r} is not {kind}; allowed: {s.allowed}{unit}"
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


class TextField(NumberField):
    """A line edit for text checked by a rule (e.g. a list of complex poles).

    Same interface as :class:`NumberField` (so a :class:`Form` validates, saves and
    restores it), but its value is the stripped text, saved as a JSON string, and
    ``spec.check`` takes that text.
    """

    def value(self) -> str:  # type: ignore[override]
        if self._error is not None:
            raise FieldError(self._error, (self,))
        return self.text().strip()

    def set_value(self, value: str) -> None:  # type: ignore[override]
        self._external = None
        self.setText(str(value))
        self.setCursorPosition(0)
        self._revalidate()

    def check_value(self, value: object) -> None:
        s = self.spec
        if not isinstance(value, str):
            raise LageshInputError(f"{s.label} = {value!r} is not text; allowed: {s.allowed}")
        if s.check is not None:
            s.check(value.strip())  # type: ignore[arg-type]

    def _compute_error(self) -> str | None:
        try:
            self.check_value(self.text())
        except LageshInputError as exc:
            return str(exc)
        return self._external


def wheel_needs_focus(widget: QWidget) -> None:
    """Let the mouse wheel change ``widget`` (a combo box, a slider) only once it has the
    focus, and not give it the focus either: turning the wheel over a scrolling settings
    panel scrolls the panel, whatever passes under the pointer. The widget's
    ``wheelEvent`` ignores the event while unfocused, so that it goes to the panel."""
    widget.setFocusPolicy(Qt.FocusPolicy.StrongFocus)


class ChoiceField(QComboBox):
    """A combo box over fixed keys, shown by their labels. The mouse wheel changes it only
    when it has the focus (see :func:`wheel_needs_focus`)."""

    edited = Signal()

    def __init__(
        self, options: Sequence[tuple[str, str]], value: str, tooltip: str,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        for key, label in options:
            self.addItem(label, key)
        self.setToolTip(tooltip)
        # Long labels must not widen the input column: show them elided, list them in full.
        self.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.setMinimumContentsLength(12)
        wheel_needs_focus(self)
        self.set_value(value)
        self.activated.connect(lambda _i: self.edited.emit())

    def wheelEvent(self, event: QWheelEvent) -> None:
        if not self.hasFocus():
            event.ignore()  # the settings panel behind scrolls instead
            return
        super().wheelEvent(event)

    def keys(self) -> list[str]:
        return [self.itemData(i) for i in range(self.count())]

    def offers(self, key: str) -> bool:
        return self.findData(key) >= 0

    def set_options(self, options: Sequence[tuple[str, str]], fallback: str | None = None) -> None:
        """Offer ``options`` instead; the current key stays if it is among them, else
        ``fallback`` (default: the first). ``currentIndexChanged`` is emitted once, and only
        if the current key changed."""
        before = self.value() if self.count() else None
        if [(k, t) for k, t in options] == [(self.itemData(i), self.itemText(i))
                                           for i in range(self.count())]:
            return
        keys = [k for k, _ in options]
        key = before if before in keys else (fallback if fallback in keys else
                                             (keys[0] if keys else None))
        with QSignalBlocker(self):
            self.clear()
            for k, label in options:
                self.addItem(label, k)
            if key is not None:
                self.setCurrentIndex(self.findData(key))
        if key != before:
            self.currentIndexChanged.emit(self.currentIndex())

    def value(self) -> str:
        return str(self.currentData())

    def set_value(self, key: str) -> None:
        i = self.findData(key)
        if i < 0:
            raise LageshInputError(f"{key!r} is not one of {', '.join(self.keys())}")
        self.setCurrentIndex(i)

    def check_value(self, key: object) -> None:
        if key not in self.keys():
            raise LageshInputError(f"{key!r}; allowed: {', '.join(map(repr, self.keys()))}")


class NumberListField(NumberField):
    """A line edit for a comma-separated list of distinct numbers, e.g. ``100000, 75000``.

    Same interface as :class:`NumberField` (so a :class:`Form` validates, saves and
    restores it), but its value is a tuple of floats and it is saved as a JSON list.
    ``spec.check`` is applied to each value.
    """

    def value(self) -> tuple[float, ...]:  # type: ignore[override]
        if self._error is not None:
            raise FieldError(self._error, (self,))
        values = parse_number_list(self.text())
        assert values is not None
        return values

    def set_value(self, value: Iterable[float]) -> None:  # type: ignore[override]
        self._external = None
        self.setText(", ".join(format_number(v) for v in value))
        self.setCursorPosition(0)
        self._revalidate()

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
            super().check_value(float(v))
        if len(set(values)) != len(values):
            raise LageshInputError(f"{s.label}: values repeat; allowed: {s.allowed}")

    def _compute_error(self) -> str | None:
        s = self.spec
        values = parse_number_list(self.text())
        if values is None:
            return (f"{s.label} = {self.text().strip()!r} is not a comma-separated list of "
                    f"numbers; allowed: {s.allowed}")
        try:
            self.check_value(values)
        except LageshInputError as exc:
            return str(exc)
        return self._external


def parse_number_list(text: str) -> tuple[float, ...] | None:
    """``"1, 2.5,3"`` as numbers (C locale), or ``None`` if any item is not a number."""
    items = [t.strip() for t in text.split(",")]
    if items == [""]:
        return ()
    values = [parse_number(t) for t in items]
    if any(v is None for v in values):
        return None
    return tuple(float(v) for v in values if v is not None)


class CheckField(QCheckBox):
    """A check box for an on/off setting, saved as a JSON boolean."""

    edited = Signal()

    def __init__(self, text: str, value: bool, tooltip: str, parent: QWidget | None = None) -> None:
        super().__init__(text, parent)
        self.setToolTip(tooltip)
        self.set_value(value)
        self.clicked.connect(lambda _checked: self.edited.emit())

    def value(self) -> bool:
        return self.isChecked()

    def set_value(self, value: bool) -> None:
        self.setChecked(bool(value))

    def check_value(self, value: object) -> None:
        if not isinstance(value, bool):
            raise LageshInputError(f"{value!r}; allowed: true or false")


Field = NumberField | ChoiceField | CheckField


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
        if isinstance(field, NumberField):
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
        if isinstance(field, NumberField):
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
        for f in self.number_fields():
            f.clear_error()
        self.changed.emit()

    # -- access --------------------------------------------------------------
    def __getitem__(self, key: str) -> Field:
        return self._fields[key]

    def sub(self, key: str) -> Form:
        return self._subforms[key]

    def number_fields(self) -> Iterable[NumberField]:
        for f in self._fields.values():
            if isinstance(f, NumberField):
                yield f
        for sub in self._subforms.values():
            yield from sub.number_fields()

    def errors(self, keys: Iterable[str] | None = None) -> list[tuple[NumberField, str]]:
        """(field, message) for every invalid field among ``keys`` (default: all, recursively)."""
        fields: Iterable[NumberField]
        if keys is None:
            fields = self.number_fields()
        else:
            fields = [f for k in keys if isinstance(f := self._fields[k], NumberField)]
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
            k: (f.text() if isinstance(f, NumberField) else f.value())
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
            if isinstance(f, NumberField):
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
                if isinstance(field, TextField):
                    field.check_value(v)
                elif isinstance(field, NumberListField):
                    field.check_value(v)
                    v = [float(x) for x in v]
                elif isinstance(field, NumberField):
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        raise LageshInputError(f"{v!r} is not a number")
                    field.check_value(float(v))
                    v = int(v) if field.spec.integer else float(v)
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
