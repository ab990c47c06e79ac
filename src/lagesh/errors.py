"""Exceptions shared by the core, the CLI and the GUI.

Every error a user can cause (a bad value, an unknown name, an impossible
request, a corrupt file) is a :class:`LageshInputError`. The CLI turns it
into one line on stderr and exit status 2; the GUI shows its message.
"""

from __future__ import annotations


class LageshInputError(ValueError):
    """A request the user can fix: the message says what is wrong and what is allowed."""


class ParameterError(LageshInputError):
    """An invalid parameter name or value."""


class ProjectFileError(LageshInputError):
    """A project file that is missing, unreadable or not a valid LaGeSh project."""


class Cancelled(Exception):
    """Raised inside long computations when the caller asked them to stop."""
