"""PySide6 desktop shell over the LaGeSh core.

``create_main_window()`` builds the window (and the QApplication if needed)
without entering the event loop; ``run_app()`` shows it and runs the loop.
"""

from __future__ import annotations

from lagesh.gui.app import create_main_window, run_app
from lagesh.gui.main_window import MainWindow

__all__ = ["MainWindow", "create_main_window", "run_app"]
