"""How tabs tell the user what happened: messages, problems and failures.

Tabs never open dialogs themselves; they report here and the main window
decides how to show it (status bar, message box). Every report is also kept
in a short log, so nothing a user should have seen is lost.
"""

from __future__ import annotations

import traceback
from collections import deque
from dataclasses import dataclass

from PySide6.QtCore import QObject, Signal

from lagesh.errors import LageshError

INFO, PROBLEM, FAILURE = "info", "problem", "failure"


@dataclass(frozen=True)
class Report:
    level: str  #: INFO, PROBLEM (the user can fix it) or FAILURE (unexpected)
    text: str
    details: str = ""
    source: str = ""  #: who reported it (a tab's key), for resolving it


class Feedback(QObject):
    """Reports from the tabs to whoever shows them."""

    #: A passing note ("map done in 0.4 s").
    info = Signal(str)
    #: Something the user can fix (bad input, impossible request): its message.
    problem = Signal(str)
    #: An unexpected error: a one-line summary and the traceback.
    failure = Signal(str, str)
    #: The problems reported from a source (a tab's key) are fixed: that source.
    resolved = Signal(str)

    def __init__(self, parent: QObject | None = None, keep: int = 200) -> None:
        super().__init__(parent)
        self.log: deque[Report] = deque(maxlen=keep)
        #: Source of the problem shown last (cleared when it is resolved).
        self.last_problem_source = ""

    def note(self, text: str) -> None:
        self.log.append(Report(INFO, text))
        self.info.emit(text)

    def report_problem(self, text: str, source: str = "") -> None:
        """Something the user can fix; ``source`` (e.g. a tab's key) can later :meth:`resolve` it."""
        self.log.append(Report(PROBLEM, text, source=source))
        self.last_problem_source = source
        self.problem.emit(text)

    def resolve(self, source: str) -> None:
        """The problems of ``source`` are fixed: whoever shows them may take them down."""
        if source and source == self.last_problem_source:
            self.last_problem_source = ""
            self.resolved.emit(source)

    def report_exception(self, exc: BaseException, context: str = "", source: str = "") -> None:
        """A user error becomes a problem; anything else a failure with its traceback."""
        prefix = f"{context}: " if context else ""
        if isinstance(exc, LageshError):
            self.report_problem(prefix + str(exc), source)
            return
        summary = f"{prefix}unexpected error — {type(exc).__name__}: {exc}"
        details = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        self.log.append(Report(FAILURE, summary, details))
        self.failure.emit(summary, details)

    def failures(self) -> list[Report]:
        return [r for r in self.log if r.level == FAILURE]
