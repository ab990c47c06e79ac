"""The session: the gear parameters and model every tab starts from.

One small observable object between the core and the widgets. The
Parameters tab writes to it; the other tabs read it when they run, and
follow its signals to keep their starting values in step. It holds only
valid values: while a Parameters field is invalid, the session keeps the
last valid value and records the problem, and :meth:`Session.parameters`
refuses to hand out parameters a model needs while one of them is invalid.
"""

from __future__ import annotations

from collections.abc import Iterable

from PySide6.QtCore import QObject, Signal

from lagesh.errors import ParameterError
from lagesh.models import (
    MODEL_TITLES,
    PARAMETER_NAMES,
    GearParameters,
    check_model,
    model_parameters,
    spec,
)


class SessionProblem(ParameterError):
    """A parameter a computation needs is invalid in the Parameters tab."""


class Session(QObject):
    """Current parameter values (SI units) and the selected model."""

    #: A parameter's value changed: (name, new value).
    parameterChanged = Signal(str, float)
    #: The selected model changed ("1dof" or "2dof").
    modelChanged = Signal(str)
    #: A parameter became invalid in the Parameters tab, or valid again.
    problemsChanged = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._values: dict[str, float] = GearParameters().scalar_dict()
        self._problems: dict[str, str] = {}
        self._model = "1dof"

    @property
    def model(self) -> str:
        return self._model

    def set_model(self, model: str) -> None:
        check_model(model)
        if model != self._model:
            self._model = model
            self.modelChanged.emit(model)

    def value(self, name: str) -> float:
        return self._values[name]

    def values(self) -> dict[str, float]:
        return dict(self._values)

    def set_value(self, name: str, value: float) -> None:
        """Set a parameter (validated by its spec) and clear any problem recorded for it."""
        v = float(spec(name).check(value))
        if self._problems.pop(name, None) is not None:
            self.problemsChanged.emit()
        if v != self._values[name]:
            self._values[name] = v
            self.parameterChanged.emit(name, v)

    def set_problem(self, name: str, message: str) -> None:
        """Record that the Parameters tab holds an invalid entry for ``name``."""
        spec(name)
        if self._problems.get(name) != message:
            self._problems[name] = message
            self.problemsChanged.emit()

    def problems(self, model: str | None = None, exclude: Iterable[str] = ()) -> dict[str, str]:
        """Recorded problems, limited to the parameters ``model`` uses if given."""
        used = set(PARAMETER_NAMES if model is None else (s.name for s in model_parameters(model)))
        used -= set(exclude)
        return {k: v for k, v in self._problems.items() if k in used}

    def parameters(self, model: str | None = None, exclude: Iterable[str] = ()) -> GearParameters:
        """The current parameters; raises :class:`ParameterError` if a needed one is invalid.

        ``exclude`` names parameters the caller replaces anyway (their problems don't matter).
        """
        bad = self.problems(model, exclude)
        if bad:
            what = f" used by the {MODEL_TITLES[model]} model" if model else ""
            raise SessionProblem(
                f"fix the Parameters tab first — invalid value{'s' if len(bad) > 1 else ''}"
                f"{what}: " + "; ".join(bad.values())
            )
        return GearParameters(**self._values)

    def reset(self, params: GearParameters | None = None, model: str = "1dof") -> None:
        """Replace every value (defaults if ``params`` is None) and the model."""
        check_model(model)
        new = (params or GearParameters()).scalar_dict()
        if self._problems:
            self._problems.clear()
            self.problemsChanged.emit()
        for name in PARAMETER_NAMES:
            self._values[name] = new[name]
            self.parameterChanged.emit(name, new[name])
        self.set_model(model)
