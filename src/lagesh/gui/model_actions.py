"""The main window's model files and Model menu (a mixin of
:class:`~lagesh.gui.main_window.MainWindow`).

File ▸ Open Model… compiles a model file off the GUI thread (:attr:`model_runner`,
its progress and Cancel in the status bar) and offers it to the session; Model ▸
Parts… opens the inspector of the current model's parts (:mod:`lagesh.gui.parts_view`)
and Model ▸ Airframe modes… switches a model with an airframe to the modes of a modal
table, by the same runner.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtGui import QAction
from PySide6.QtWidgets import QFileDialog

from lagesh.errors import LageshError, LageshInputError
from lagesh.gui.parts_view import PartsDialog, has_airframe, iter_with_airframe
from lagesh.gui.session import iter_load_model_file
from lagesh.gui.worker import ProgressPanel, TaskRunner
from lagesh.models import GearModel

if TYPE_CHECKING:
    from PySide6.QtCore import SignalInstance
    from PySide6.QtWidgets import QMenu

    from lagesh.gui.feedback import Feedback
    from lagesh.gui.recent import RecentList
    from lagesh.gui.session import Session

MODEL_FILTER = "LaGeSh model (*.toml)"
AIRFRAME_FILTER = "Airframe modal table (*.csv);;All files (*)"
__all__ = ["AIRFRAME_FILTER", "MODEL_FILTER", "ModelFilesMixin"]


class ModelFilesMixin:
    """File ▸ Open Model…, Model ▸ Parts… and Model ▸ Airframe modes… of the main window
    (which provides the session, feedback, status bar, signals and recent model files)."""

    if TYPE_CHECKING:  # provided by MainWindow
        session: Session
        feedback: Feedback
        recent_model_files: RecentList
        modelOpened: SignalInstance
        modelOpenFailed: SignalInstance
        airframeApplied: SignalInstance
        airframeFailed: SignalInstance

        def statusBar(self) -> Any: ...
        def menuBar(self) -> Any: ...
        def _report_file_problem(self, title: str, exc: Exception) -> None: ...

    def _build_model_runner(self) -> None:
        # File ▸ Open Model… compiles in a worker thread: its progress and Cancel, in the
        # status bar while it runs (the window keeps working meanwhile).
        self.model_runner = TaskRunner(self)
        self.model_runner.failed.connect(self._model_file_failed)
        self.model_runner.cancelled.connect(lambda label: self.feedback.note(f"{label}: cancelled"))
        self.model_progress = ProgressPanel(self.model_runner, compact=True)
        self.model_progress.cancel_button.setToolTip("Stop compiling the model file (nothing "
                                                     "changes)")
        self.model_progress.setVisible(False)
        self.model_runner.busyChanged.connect(self.model_progress.setVisible)
        self.statusBar().addPermanentWidget(self.model_progress)
        self._model_path: Path | None = None  #: the model file being compiled
        self._airframe_task = False  #: whether model_runner's task is Airframe modes…
        self.parts_dialog: PartsDialog | None = None

    def _build_model_menu(self) -> None:
        model_menu: QMenu = self.menuBar().addMenu("&Model")
        self.parts_action = QAction("&Parts…", self)
        self.parts_action.setStatusTip("What the current model is assembled from: each slot's "
                                       "part, origin, states, parameters and connections")
        self.parts_action.triggered.connect(lambda _checked=False: self.show_parts())
        model_menu.addAction(self.parts_action)
        self.airframe_action = QAction("&Airframe modes…", self)
        self.airframe_action.setStatusTip(
            "Replace the airframe slot's modes with a modal table (CSV: frequency_hz, "
            "damping_ratio, modal_mass_kg, lateral_shape, yaw_shape per mode); only for a "
            "model with an airframe slot")
        self.airframe_action.triggered.connect(lambda _checked=False: self.ask_airframe())
        model_menu.addAction(self.airframe_action)
        self.model_menu = model_menu
        self.session.modelChanged.connect(lambda *_: self._update_model_actions())
        self._update_model_actions()

    # -- the Model menu: parts and airframe modes ----------------------------------
    def _update_model_actions(self) -> None:
        on = has_airframe(self.session.model)
        self.airframe_action.setEnabled(on)
        self.airframe_action.setToolTip(
            "Replace the airframe's modes with a modal table (CSV)" if on else
            f"The {self.session.model.name} model has no airframe slot")

    def show_parts(self) -> PartsDialog:
        """Model ▸ Parts…: the inspector of the current model's parts (one window,
        following the session's model)."""
        if self.parts_dialog is None:
            self.parts_dialog = PartsDialog(self.session, self)
        self.parts_dialog.refresh()
        self.parts_dialog.show()
        self.parts_dialog.raise_()
        return self.parts_dialog

    def ask_airframe(self) -> bool:
        path, _ = QFileDialog.getOpenFileName(self, "Airframe modes", "", AIRFRAME_FILTER)
        return bool(path) and self.apply_airframe(path)

    def apply_airframe(self, path: str | Path) -> bool:
        """Switch the session to the current model with the airframe modes of the CSV at
        ``path`` (:func:`lagesh.models.airframe_swap.with_airframe`), built and compiled off the
        GUI thread as File ▸ Open Model… does. A table that cannot be used is reported
        (:attr:`airframeFailed`) and changes nothing. Returns whether the task started."""
        base = self.session.model
        if not has_airframe(base):
            self.feedback.report_problem(f"Airframe modes: the {base.name} model has no "
                                         "airframe slot")
            return False
        p = Path(path)
        self._model_path, self._airframe_task = p, True
        self.model_runner.start(iter_with_airframe, base, p, label=f"Airframe modes {p.name}",
                                on_done=lambda model: self._airframe_loaded(base, p, model))
        return True

    def _airframe_loaded(self, base: GearModel, p: Path, model: GearModel) -> None:
        self._airframe_task = False
        if self.session.model is not base:
            self.feedback.note(f"Airframe modes from {p.name}: not applied — the model changed "
                               "meanwhile")
            return
        self.session.offer_model_file(model)
        self.session.set_model(model)
        self.feedback.note(f"{model.name}: the airframe modes from {p}; it is the Parameters "
                           "tab's model now")
        self.airframeApplied.emit(model.name)

    def open_model_file(self, path: str | Path) -> bool:
        """Open the model file at ``path``: compiled off the GUI thread (progress and Cancel
        in the status bar), it then joins every model selector and becomes the Parameters
        tab's model (:attr:`modelOpened`). A file that cannot be used is reported, naming
        the file and the key, and changes nothing (:attr:`modelOpenFailed`). Returns
        whether the compile started (another one still running is superseded)."""
        p = Path(path)
        self._model_path, self._airframe_task = p, False
        self.model_runner.start(iter_load_model_file, p, label=f"Compiling {p.name}",
                                on_done=lambda model: self._model_file_loaded(p, model))
        return True

    def _model_file_loaded(self, p: Path, model: GearModel) -> None:
        self.session.offer_model_file(model)
        self.session.set_model(model)
        self.recent_model_files.add(p)
        self.feedback.note(f"opened the model {model.name} ({model.title}) from {p}; it is the "
                           "Parameters tab's model now and in every model selector")
        self.modelOpened.emit(model.name)

    def _model_file_failed(self, exc: object) -> None:
        """A model file that cannot be used: one message, in the status bar and a warning —
        not the dialog of an unexpected error, whatever went wrong inside."""
        p = self._model_path
        if self._airframe_task:
            self._airframe_task = False
            text = str(exc) if isinstance(exc, LageshError) else \
                f"{p}: cannot be used ({type(exc).__name__}: {exc})"[:300]
            self._report_file_problem("Cannot use airframe modes", LageshInputError(text))
            self.airframeFailed.emit(text)
            return
        if isinstance(exc, LageshError):
            problem = exc
        elif isinstance(exc, OSError):
            problem = LageshInputError(f"{p}: cannot be read ({exc.strerror or exc})")
        else:
            text = f"{type(exc).__name__}: {exc}"
            problem = LageshInputError(f"{p}: cannot be compiled "
                                       f"({text[:150] + '…' if len(text) > 150 else text})")
        self._report_file_problem("Cannot open model", problem)
        self.recent_model_files.forget_missing(p)
        self.modelOpenFailed.emit(str(problem))

    def ask_open_model(self) -> bool:
        path, _ = QFileDialog.getOpenFileName(self, "Open model", "", MODEL_FILTER)
        return bool(path) and self.open_model_file(path)
