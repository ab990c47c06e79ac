"""Numbers as the user types them: C-locale parsing and formatting, and the rule a field
holds its value to (:class:`NumberSpec`).

Parsed in the C locale (``1.5``, never ``1,5``; no group separators) and checked by
the core's own rule (``ParameterSpec.check`` and friends); Qt-free except for
``QLocale``, so the input fields of :mod:`lagesh.gui.fields` and the project-file
checks share one reading of a number.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from PySide6.QtCore import QLocale

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.models import ModelLike, spec

#: The C locale with group separators refused: "1,000" is an error, not 1000.
C_LOCALE = QLocale.c()
C_LOCALE.setNumberOptions(
    QLocale.NumberOption.OmitGroupSeparator | QLocale.NumberOption.RejectGroupSeparator
)

#: A field's rule: raises :class:`LageshInputError` for a value that is not allowed. It is
#: given what the field holds — a number, each number of a list, or a text field's text.
Check = Callable[[Any], object]


@dataclass(frozen=True)
class NumberSpec:
    """What an input field holds: its name on screen, meaning, unit and rule.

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


def parse_number_list(text: str) -> tuple[float, ...] | None:
    """``"1, 2.5,3"`` as numbers (C locale), or ``None`` if any item is not a number."""
    items = [t.strip() for t in text.split(",")]
    if items == [""]:
        return ()
    values = [parse_number(t) for t in items]
    if any(v is None for v in values):
        return None
    return tuple(float(v) for v in values if v is not None)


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
