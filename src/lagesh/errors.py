"""Exceptions shared by the core, the CLI and the GUI.

Every error LaGeSh reports itself is a :class:`LageshError`. Its kinds:
:class:`LageshInputError` for what a user can cause (a bad value, an unknown
name, an impossible request, a corrupt file) and :class:`IntegrationError` for
an ODE integration that failed. The CLI turns a ``LageshError`` into one line
on stderr and exit status 2; the GUI shows its message.
"""

from __future__ import annotations


class LageshError(Exception):
    """An error LaGeSh reports as one message (CLI: one line on stderr, exit status 2)."""


class LageshInputError(LageshError, ValueError):
    """A request the user can fix: the message says what is wrong and what is allowed."""


class IntegrationError(LageshError, RuntimeError):
    """An ODE integration that failed (step size too small, non-finite state, …)."""


class ParameterError(LageshInputError):
    """An invalid parameter name or value."""


class ProjectFileError(LageshInputError):
    """A project file that is missing, unreadable or not a valid LaGeSh project."""


class Cancelled(Exception):
    """Raised inside long computations when the caller asked them to stop."""
