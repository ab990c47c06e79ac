"""Fixtures for the GUI tests: an isolated QSettings, a main window, no blocking dialogs."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest
from PySide6.QtCore import QCoreApplication, QEvent, QPoint, QSettings, Qt
from PySide6.QtWidgets import QFileDialog, QLineEdit, QMessageBox, QPushButton

from lagesh.gui import MainWindow, create_main_window
from lagesh.gui.tabs import AnalysisTab
from lagesh.gui.worker import wait_for_workers

RESULT_TIMEOUT_MS = 60_000


@pytest.fixture(autouse=True)
def isolated_qsettings(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Every test gets its own, empty QSettings store (never the user's) — and starts after
    the widgets earlier tests left for deletion are gone: pytest-qt closes a test's window
    after the test, and Qt deletes it at the next turn of the event loop, which would
    otherwise be this test's (a window with a 25-million-point map took seconds there)."""
    if QCoreApplication.instance() is not None:
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    folder = tmp_path_factory.mktemp("qsettings")
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, str(folder))
    QSettings.setPath(QSettings.Format.NativeFormat, QSettings.Scope.UserScope, str(folder))
    QCoreApplication.setOrganizationName("LaGeSh-tests")
    QCoreApplication.setApplicationName("LaGeSh-tests")
    yield


@dataclass
class Dialogs:
    """Records the unsaved-changes prompts and answers them."""

    answer: QMessageBox.StandardButton = QMessageBox.StandardButton.Discard
    questions: list[str] = field(default_factory=list)
    save_path: str = ""
    open_path: str = ""
    model_path: str = ""  #: what File ▸ Open Model…'s dialog (filter *.toml) returns


@pytest.fixture(autouse=True)
def dialogs(monkeypatch: pytest.MonkeyPatch) -> Dialogs:
    """Replace the blocking dialogs: a test that meets an unexpected one fails instead of hanging."""
    d = Dialogs()

    def question(_parent, _title, text, *_args, **_kwargs):  # type: ignore[no-untyped-def]
        d.questions.append(text)
        return d.answer

    def save_name(*_args, **_kwargs):  # type: ignore[no-untyped-def]
        assert d.save_path, "unexpected save dialog"
        return d.save_path, ""

    def open_name(*args, **kwargs):  # type: ignore[no-untyped-def]
        if any("*.toml" in str(a) for a in (*args, *kwargs.values())):
            assert d.model_path, "unexpected open-model dialog"
            return d.model_path, ""
        assert d.open_path, "unexpected open dialog"
        return d.open_path, ""

    monkeypatch.setattr(QMessageBox, "question", staticmethod(question))
    monkeypatch.setattr(QFileDialog, "getSaveFileName", staticmethod(save_name))
    monkeypatch.setattr(QFileDialog, "getOpenFileName", staticmethod(open_name))
    return d


@pytest.fixture
def window(qtbot, dialogs: Dialogs) -> Iterator[MainWindow]:  # type: ignore[no-untyped-def]
    win = create_main_window()
    qtbot.addWidget(win)
    win.show()
    qtbot.waitExposed(win)
    yield win
    assert win.shutdown(20_000), "worker threads did not end"
    assert wait_for_workers(20_000), "worker threads of superseded tasks did not end"
    failures = win.feedback.failures()
    assert not failures, f"unexpected errors reached the user: {failures}"


class UI:
    """What a user does, as test steps: type, paste, press a button and wait, click a plot."""

    def __init__(self, qtbot) -> None:  # type: ignore[no-untyped-def]
        self.qtbot = qtbot

    def type_into(self, field: QLineEdit, text: str) -> None:
        """Replace a field's text key by key: select all, delete, type."""
        field.setFocus()
        field.selectAll()
        self.qtbot.keyClick(field, Qt.Key.Key_Backspace)
        if text:
            self.qtbot.keyClicks(field, text)

    @staticmethod
    def paste_into(field: QLineEdit, text: str) -> None:
        """Replace a field's text in one user edit, as pasting does."""
        field.setFocus()
        field.selectAll()
        field.insert(text)

    def press(self, tab: AnalysisTab, button: QPushButton, timeout: int = RESULT_TIMEOUT_MS):  # type: ignore[no-untyped-def]
        """Click ``button`` and wait until ``tab`` shows its result; returns that result."""
        with self.qtbot.waitSignal(tab.resultShown, timeout=timeout) as blocker:
            self.qtbot.mouseClick(button, Qt.MouseButton.LeftButton)
        return blocker.args[0]

    def export(self, plot, path, what: str = "data", timeout: int = RESULT_TIMEOUT_MS) -> None:  # type: ignore[no-untyped-def]
        """Export the plot's data (or figure) to ``path`` and wait until it is written."""
        with self.qtbot.waitSignal(plot.exported, timeout=timeout):
            (plot.export_data if what == "data" else plot.export_figure)(path)

    def click(self, widget) -> None:  # type: ignore[no-untyped-def]
        self.qtbot.mouseClick(widget, Qt.MouseButton.LeftButton)

    def click_data_point(self, tab: AnalysisTab, x: float, y: float) -> None:
        """Click the tab's first axes at data coordinates (x, y), as a user would."""
        canvas = tab.plot.canvas
        canvas.draw()  # layout final, transforms current
        ax = tab.plot.figure.axes[0]
        px, py = ax.transData.transform((x, y))
        dpr = canvas.device_pixel_ratio
        height = tab.plot.figure.bbox.height
        pos = QPoint(round(px / dpr), round((height - py) / dpr))
        self.qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, pos=pos)


@pytest.fixture
def ui(qtbot) -> UI:  # type: ignore[no-untyped-def]
    return UI(qtbot)
