"""Application start-up: the QApplication, the main window and the event loop."""

from __future__ import annotations

import sys
from types import TracebackType

from PySide6.QtWidgets import QApplication

from lagesh.gui.main_window import MainWindow

ORGANIZATION = "LaGeSh"
APPLICATION = "LaGeSh"


def application() -> QApplication:
    """The running QApplication, created (and named, for QSettings) if there is none."""
    app = QApplication.instance()
    if app is None:
        app = QApplication(sys.argv[:1])
    assert isinstance(app, QApplication)
    if not app.organizationName():
        # Only when nobody chose names before (tests pick their own, isolated ones).
        app.setOrganizationName(ORGANIZATION)
        app.setApplicationName(APPLICATION)
    return app


def create_main_window() -> MainWindow:
    """The LaGeSh main window, not shown; creates the QApplication if none exists.

    Does not enter the event loop, so tests and scripts can drive the window.
    """
    app = application()
    window = MainWindow()
    window._application = app  # keep the application alive as long as the window
    return window


def run_app() -> int:
    """Show the main window and run the event loop; returns the exit code."""
    app = application()
    window = create_main_window()
    previous = sys.excepthook

    def excepthook(kind: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
        # An exception escaping a slot must reach the user, not only the terminal.
        previous(kind, exc, tb)
        window.feedback.report_exception(exc)

    sys.excepthook = excepthook
    try:
        window.show()
        return int(app.exec())
    finally:
        sys.excepthook = previous
