"""The main window's project files: its state, File ▸ New/Open/Save, the recent
projects and unsaved changes (a mixin of :class:`~lagesh.gui.main_window.MainWindow`).

A project (:mod:`lagesh.project`) holds the session's parameters and model, every
tab's settings and the model files in use (:mod:`lagesh.gui.project_models`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtWidgets import QFileDialog, QMessageBox

from lagesh.errors import LageshError, LageshInputError
from lagesh.gui.project_models import (
    MODEL_FILES_KEY,
    load_current_project,
    model_files_in_use,
    reopen_model_files,
)
from lagesh.gui.tabs import AnalysisTab
from lagesh.project import SUFFIX, Project, save_project

if TYPE_CHECKING:
    from PySide6.QtWidgets import QTabWidget

    from lagesh.gui.feedback import Feedback
    from lagesh.gui.recent import RecentList
    from lagesh.gui.session import Session
    from lagesh.gui.tabs import Tab
    from lagesh.gui.worker import TaskRunner

#: Version of the GUI's ``settings`` layout inside the project file.
SETTINGS_VERSION = 1
PROJECT_FILTER = f"LaGeSh project (*{SUFFIX} *.json);;All files (*)"
__all__ = ["PROJECT_FILTER", "SETTINGS_VERSION", "ProjectFilesMixin"]


class ProjectFilesMixin:
    """The project state and File menu's project actions of the main window (which
    provides the tabs, session, feedback, model runner, recent lists and dialogs)."""

    _path: Path | None
    _saved: dict[str, Any]

    if TYPE_CHECKING:  # provided by MainWindow
        session: Session
        feedback: Feedback
        tab_widget: QTabWidget
        model_runner: TaskRunner
        recent_projects: RecentList
        recent_model_files: RecentList
        _tabs: dict[str, Tab]

        @property
        def tabs(self) -> list[Tab]: ...
        def setWindowTitle(self, title: str) -> None: ...
        def setWindowModified(self, modified: bool) -> None: ...
        def _open_dialog(self, icon: QMessageBox.Icon, title: str, text: str,
                         details: str = "") -> QMessageBox: ...

    # -- recent files ---------------------------------------------------------
    def recent_files(self) -> list[str]:
        return self.recent_projects.paths()

    def recent_models(self) -> list[str]:
        return self.recent_model_files.paths()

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
        files = model_files_in_use(self.session, self.tabs)
        if files:
            settings[MODEL_FILES_KEY] = files
        model = self.session.model
        return Project(self.session.parameters(model), settings, model=model.name)

    def apply_project(self, project: Project, source: str = "project") -> list[str]:
        """Show ``project``; its settings are checked first, so a bad one changes nothing.

        Its model files join every selector before the check. Returns notes for the user
        (the project's own, e.g. a changed model file, and those of reopening files).
        """
        doc = project.settings
        notes = list(project.notes) + reopen_model_files(self.session, project, source)
        checked = {key: tab.check_settings(doc.get(key, {}), f"{source}: settings.{key}",
                                           project.model)
                   for key, tab in self._tabs.items()}
        for tab in self.tabs:
            if isinstance(tab, AnalysisTab):
                tab.runner.cancel()  # a result of the old project must not land in the new one
        self.model_runner.cancel()  # (nor a model file still compiling for the old one)
        self.session.reset(project.parameters, project.model)
        for key, tab in self._tabs.items():
            tab.apply_settings(checked[key])
        return notes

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
            project = load_current_project(self.session, p)
            notes = self.apply_project(project, str(p))
        except LageshError as exc:
            self._report_file_problem("Cannot open project", exc)
            self.recent_projects.forget_missing(p)
            return False
        self._path = p
        self.recent_projects.add(p)
        self._mark_saved()
        self.feedback.note(f"opened {p}" + "".join(f" — note: {n}" for n in notes))
        return True

    def save_project(self, path: str | Path | None = None) -> bool:
        """Save to ``path`` (default: the current file; asks for one if there is none)."""
        if path is None and self._path is None:
            return self.save_project_as()
        p = Path(path) if path is not None else self._path
        assert p is not None
        try:
            save_project(p, self.current_project())
        except LageshError as exc:
            self._report_file_problem("Cannot save project", exc)
            return False
        self._path = p
        self.recent_projects.add(p)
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
