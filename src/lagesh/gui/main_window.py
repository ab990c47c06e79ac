"""The main window: the tabs, the File menu, project files and QSettings."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from PySide6.QtCore import QSettings, Qt
from PySide6.QtGui import QAction, QCloseEvent, QKeySequence
from PySide6.QtWidgets import QFileDialog, QMainWindow, QMenu, QMessageBox, QTabWidget, QWidget

from lagesh import __version__
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.feedback import Feedback
from lagesh.gui.fields import INVALID_STYLE
from lagesh.gui.session import Session
from lagesh.gui.tabs import DEFAULT_TABS, AnalysisTab, StableRegionTab, Tab, TabContext
from lagesh.project import SUFFIX, Project, load_project, save_project

#: Version of the GUI's ``settings`` layout inside the project file.
SETTINGS_VERSION = 1
RECENT_KEY = "recentFiles"
GEOMETRY_KEY = "geometry"
MAX_RECENT = 8
PROJECT_FILTER = f"LaGeSh project (*{SUFFIX} *.json);;All files (*)"
DEFAULT_SIZE = (1280, 860)


def _shortcut(standard: QKeySequence.StandardKey, fallback: str) -> list[QKeySequence]:
    keys = QKeySequence.keyBindings(standard)
    return keys or [QKeySequence(fallback)]


class MainWindow(QMainWindow):
    """LaGeSh's window: one tab per analysis, sharing a :class:`Session`."""

    def __init__(self, tabs: Sequence[Callable[[TabContext], Tab]] = DEFAULT_TABS,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.session = Session(self)
        self.feedback = Feedback(self)
        self.setStyleSheet(INVALID_STYLE)
        ctx = TabContext(self.session, self.feedback)
        self.tab_widget = QTabWidget()
        self.tab_widget.setDocumentMode(True)
        self._tabs: dict[str, Tab] = {}
        for make in tabs:
            tab = make(ctx)
            self._tabs[tab.key] = tab
            self.tab_widget.addTab(tab, tab.title)
            tab.form.changed.connect(self._update_title)
            if isinstance(tab, StableRegionTab):
                tab.pointSent.connect(self.receive_point)
        self.session.parameterChanged.connect(lambda *_: self._update_title())
        self.session.modelChanged.connect(lambda *_: self._update_title())
        self.setCentralWidget(self.tab_widget)

        self.feedback.info.connect(lambda text: self.statusBar().showMessage(text, 8000))
        self.feedback.problem.connect(lambda text: self.statusBar().showMessage(f"⚠ {text}"))
        self.feedback.resolved.connect(lambda _source: self.statusBar().clearMessage())
        self.feedback.failure.connect(self._show_failure)
        self._dialog: QMessageBox | None = None

        self._path: Path | None = None
        self._build_menus()
        self._saved = self.snapshot()
        self._update_title()
        self._restore_geometry()
        self.statusBar().showMessage("Ready — every tab works on the defaults; press its buttons.")

    # -- tabs -----------------------------------------------------------------
    def tab(self, key: str) -> Tab:
        """The tab with settings key ``key`` (e.g. "stable_region")."""
        return self._tabs[key]

    @property
    def tabs(self) -> list[Tab]:
        return list(self._tabs.values())

    def receive_point(self, target: str, model: str, values: dict[str, float]) -> None:
        """Send a map point to the Stability tab or the model's controller tab, and show it."""
        key = "stability" if target == "stability" else f"controller_{model}"
        tab = self._tabs.get(key)
        if tab is None or not hasattr(tab, "set_point"):
            self.feedback.report_problem(f"no tab to receive the point ({key})")
            return
        tab.set_point(model, values)
        self.tab_widget.setCurrentWidget(tab)

    # -- menus ----------------------------------------------------------------
    def _build_menus(self) -> None:
        menu = self.menuBar().addMenu("&File")

        def action(text: str, slot: Callable[[], Any], keys: list[QKeySequence] | None,
                   tip: str) -> QAction:
            a = QAction(text, self)
            if keys:
                a.setShortcuts(keys)
            a.setStatusTip(tip)
            a.setToolTip(tip)
            a.triggered.connect(lambda _checked=False: slot())
            menu.addAction(a)
            return a

        self.new_action = action("&New", self.new_project,
                                 _shortcut(QKeySequence.StandardKey.New, "Ctrl+N"),
                                 "Start again from the default parameters and settings")
        self.open_action = action("&Open…", self.ask_open,
                                  _shortcut(QKeySequence.StandardKey.Open, "Ctrl+O"),
                                  "Open a LaGeSh project file")
        self.recent_menu = QMenu("Open &Recent", self)
        menu.addMenu(self.recent_menu)
        menu.addSeparator()
        self.save_action = action("&Save", self.save_project,
                                  _shortcut(QKeySequence.StandardKey.Save, "Ctrl+S"),
                                  "Save the parameters and every tab's settings")
        self.save_as_action = action("Save &As…", self.save_project_as,
                                     _shortcut(QKeySequence.StandardKey.SaveAs, "Ctrl+Shift+S"),
                                     "Save the project under a new name")
        menu.addSeparator()
        self.quit_action = action("&Quit", self.close,
                                  _shortcut(QKeySequence.StandardKey.Quit, "Ctrl+Q"),
                                  "Close LaGeSh")
        self._rebuild_recent_menu()

        help_menu = self.menuBar().addMenu("&Help")
        about = QAction("&About LaGeSh", self)
        about.triggered.connect(self._about)
        help_menu.addAction(about)

    def _about(self) -> None:
        self._open_dialog(QMessageBox.Icon.Information, "About LaGeSh",
                          f"LaGeSh {__version__} — landing-gear shimmy analysis: stability maps, "
                          "time simulation and active control (1-DOF and 2-DOF models).")

    # -- recent files ---------------------------------------------------------
    def recent_files(self) -> list[str]:
        value = QSettings().value(RECENT_KEY, [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or [])]

    def _set_recent(self, paths: list[str]) -> None:
        QSettings().setValue(RECENT_KEY, paths[:MAX_RECENT])
        self._rebuild_recent_menu()

    def _add_recent(self, path: Path) -> None:
        p = str(path.resolve())
        self._set_recent([p] + [r for r in self.recent_files() if r != p])

    def _rebuild_recent_menu(self) -> None:
        self.recent_menu.clear()
        recent = self.recent_files()
        for i, p in enumerate(recent, start=1):
            a = self.recent_menu.addAction(f"&{i} {Path(p).name}")
            a.setToolTip(p)
            a.setStatusTip(p)
            a.triggered.connect(lambda _checked=False, p=p: self.open_recent(p))
        if recent:
            self.recent_menu.addSeparator()
        clear = self.recent_menu.addAction("Clear list")
        clear.setEnabled(bool(recent))
        clear.triggered.connect(lambda: self._set_recent([]))

    # -- state ----------------------------------------------------------------
    @property
    def path(self) -> Path | None:
        return self._path

    def snapshot(self) -> dict[str, Any]:
        """The raw state of every input, to tell whether anything changed since the last save."""
        return {key: tab.snapshot() for key, tab in self._tabs.items()}

    def is_modified(self) -> bool:
        return self.snapshot() != self._saved

    def _mark_saved(self) -> None:
        self._saved = self.snapshot()
        self._update_title()

    def _update_title(self) -> None:
        name = self._path.name if self._path else "Untitled"
        self.setWindowTitle(f"{name}[*] — LaGeSh")
        self.setWindowModified(self.is_modified())

    def current_project(self) -> Project:
        """The project as it would be saved; raises if any input is invalid."""
        settings: dict[str, Any] = {"gui_settings_version": SETTINGS_VERSION}
        for key, tab in self._tabs.items():
            try:
                settings[key] = tab.settings()
            except LageshInputError as exc:
                self.tab_widget.setCurrentWidget(tab)
                raise LageshInputError(f"cannot save while the {tab.title} tab has an invalid "
                                       f"value: {exc}") from None
        return Project(self.session.parameters(), settings)

    def apply_project(self, project: Project, source: str = "project") -> None:
        """Show ``project``; its settings are checked first, so a bad one changes nothing."""
        doc = project.settings
        checked = {key: tab.check_settings(doc.get(key, {}), f"{source}: settings.{key}")
                   for key, tab in self._tabs.items()}
        for tab in self.tabs:
            if isinstance(tab, AnalysisTab):
                tab.runner.cancel()  # a result of the old project must not land in the new one
        model = checked.get("parameters", {}).get("model", "1dof")
        self.session.reset(project.parameters, model)
        for key, tab in self._tabs.items():
            tab.apply_settings(checked[key])

    # -- file actions ---------------------------------------------------------
    def new_project(self) -> bool:
        """Back to the defaults (asks first if there are unsaved changes)."""
        if not self.confirm_discard("start a new project"):
            return False
        self.apply_project(Project())
        self._path = None
        self._mark_saved()
        self.feedback.note("new project: default parameters and settings")
        return True

    def open_project(self, path: str | Path) -> bool:
        """Open ``path``; a missing, corrupt or invalid file is reported and changes nothing."""
        p = Path(path)
        try:
            project = load_project(p)
            self.apply_project(project, str(p))
        except ProjectFileError as exc:
            self._report_file_problem("Cannot open project", exc)
            if not p.exists() and str(p.resolve()) in self.recent_files():
                self._set_recent([r for r in self.recent_files() if r != str(p.resolve())])
            return False
        self._path = p
        self._add_recent(p)
        self._mark_saved()
        self.feedback.note(f"opened {p}")
        return True

    def save_project(self, path: str | Path | None = None) -> bool:
        """Save to ``path`` (default: the current file; asks for one if there is none)."""
        if path is None and self._path is None:
            return self.save_project_as()
        p = Path(path) if path is not None else self._path
        assert p is not None
        try:
            save_project(p, self.current_project())
        except LageshInputError as exc:
            self._report_file_problem("Cannot save project", exc)
            return False
        self._path = p
        self._add_recent(p)
        self._mark_saved()
        self.feedback.note(f"saved {p}")
        return True

    def save_project_as(self) -> bool:
        start = str(self._path) if self._path else f"untitled{SUFFIX}"
        path, _ = QFileDialog.getSaveFileName(self, "Save project as", start, PROJECT_FILTER)
        if not path:
            return False
        if not Path(path).name.endswith(".json"):
            path += SUFFIX
        return self.save_project(path)

    def ask_open(self) -> bool:
        if not self.confirm_discard("open another project"):
            return False
        start = str(self._path.parent) if self._path else ""
        path, _ = QFileDialog.getOpenFileName(self, "Open project", start, PROJECT_FILTER)
        return bool(path) and self.open_project(path)

    def open_recent(self, path: str) -> bool:
        return self.confirm_discard("open another project") and self.open_project(path)

    def _report_file_problem(self, title: str, exc: Exception) -> None:
        self.feedback.report_problem(str(exc))
        self._open_dialog(QMessageBox.Icon.Warning, title, str(exc))

    # -- unsaved changes and closing ------------------------------------------
    def ask_unsaved_changes(self, action: str) -> QMessageBox.StandardButton:
        """Ask Save / Discard / Cancel (tests replace ``QMessageBox.question``)."""
        return QMessageBox.question(
            self, "Unsaved changes",
            f"This project has unsaved changes. Save them before you {action}?",
            QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel,
            QMessageBox.StandardButton.Save,
        )

    def confirm_discard(self, action: str = "close") -> bool:
        """True if the current work may be replaced (saved, discarded or unchanged)."""
        if not self.is_modified():
            return True
        answer = self.ask_unsaved_changes(action)
        if answer == QMessageBox.StandardButton.Save:
            return self.save_project()
        return answer == QMessageBox.StandardButton.Discard

    def shutdown(self, msecs: int = 10000) -> bool:
        """Stop every tab's computations and wait for their threads."""
        done = [tab.shutdown(msecs) for tab in self.tabs]  # every tab, even if one times out
        return all(done)

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self.confirm_discard("close"):
            event.ignore()
            return
        self.shutdown()
        QSettings().setValue(GEOMETRY_KEY, self.saveGeometry())
        event.accept()

    def _restore_geometry(self) -> None:
        geometry = QSettings().value(GEOMETRY_KEY)
        if geometry is None or not self.restoreGeometry(geometry):
            self.resize(*DEFAULT_SIZE)

    # -- dialogs ----------------------------------------------------------------
    def _show_failure(self, summary: str, details: str) -> None:
        self.statusBar().showMessage(f"⚠ {summary}")
        self._open_dialog(QMessageBox.Icon.Critical, "LaGeSh — unexpected error",
                          summary + "\n\nThe window keeps working; details below.", details)

    def _open_dialog(self, icon: QMessageBox.Icon, title: str, text: str,
                     details: str = "") -> QMessageBox:
        """A window-modal message that does not block the caller (``open()``, not ``exec()``)."""
        box = QMessageBox(icon, title, text, QMessageBox.StandardButton.Ok, self)
        box.setWindowModality(Qt.WindowModality.WindowModal)
        if details:
            box.setDetailedText(details)
        box.open()
        self._dialog = box
        return box
