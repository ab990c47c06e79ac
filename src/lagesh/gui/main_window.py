"""The main window: the tabs, the File menu, the cluster, closing and QSettings.

The window is the GUI's edge for models: File ▸ Open Model… and a project's
model files become models on offer in the session
(:class:`~lagesh.gui.session.Session`), which every tab then works with.
The Model menu shows what the current model is assembled from (Parts…,
:mod:`lagesh.gui.parts_view`) and, for a model with an airframe, switches
it to the modes of a modal table (Airframe modes…), by the same path.

Split by concern: model files, their compiling runner and the Model menu are in
:mod:`lagesh.gui.model_actions`; the project state and File ▸ New/Open/Save in
:mod:`lagesh.gui.project_actions` (both mixins of :class:`MainWindow`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from PySide6.QtCore import QSettings, Qt, Signal
from PySide6.QtGui import QAction, QCloseEvent, QGuiApplication, QKeySequence
from PySide6.QtWidgets import (
    QInputDialog,
    QLabel,
    QMainWindow,
    QMenu,
    QMessageBox,
    QTabWidget,
    QWidget,
)

from lagesh import __version__
from lagesh.errors import LageshError, LageshInputError
from lagesh.gui.feedback import Feedback
from lagesh.gui.fields import INVALID_STYLE
from lagesh.gui.model_actions import AIRFRAME_FILTER, MODEL_FILTER, ModelFilesMixin
from lagesh.gui.project_actions import PROJECT_FILTER, SETTINGS_VERSION, ProjectFilesMixin
from lagesh.gui.project_models import MODEL_FILES_KEY
from lagesh.gui.recent import MAX_RECENT, RecentList
from lagesh.gui.session import Session
from lagesh.gui.tabs import DEFAULT_TABS, StableRegionTab, Tab, TabContext
from lagesh.gui.tabs.controller import ControllerTab

RECENT_KEY = "recentFiles"
RECENT_MODELS_KEY = "recentModels"
GEOMETRY_KEY = "geometry"
SCHEDULER_KEY = "cluster/scheduler"
__all__ = ["AIRFRAME_FILTER", "MAX_RECENT", "MODEL_FILES_KEY", "MODEL_FILTER", "PROJECT_FILTER",
           "SETTINGS_VERSION", "MainWindow", "fitted_size"]
DEFAULT_SIZE = (1280, 860)
#: The smallest window the tabs are laid out for (a smaller screen gets this and scrolls).
MINIMUM_SIZE = (1024, 640)


def fitted_size(size: tuple[int, int], available: tuple[int, int]) -> tuple[int, int]:
    """``size`` shrunk to fit the screen's ``available`` area, but not below
    :data:`MINIMUM_SIZE` (what the layout is designed for)."""
    return (max(min(size[0], available[0]), min(size[0], MINIMUM_SIZE[0])),
            max(min(size[1], available[1]), min(size[1], MINIMUM_SIZE[1])))


def _shortcut(standard: QKeySequence.StandardKey, fallback: str) -> list[QKeySequence]:
    keys = QKeySequence.keyBindings(standard)
    return keys or [QKeySequence(fallback)]


class MainWindow(ModelFilesMixin, ProjectFilesMixin, QMainWindow):
    """LaGeSh's window: one tab per analysis, sharing a :class:`Session`."""

    #: File ▸ Open Model… opened a model file (compiled off the GUI thread): its name.
    modelOpened = Signal(str)
    #: A model file could not be opened: the message shown (naming the file and the key).
    modelOpenFailed = Signal(str)
    #: Model ▸ Airframe modes…: the session is on the model with the CSV's modes (its name).
    airframeApplied = Signal(str)
    #: A modal table could not be used: the message shown (nothing changed).
    airframeFailed = Signal(str)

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
            if hasattr(tab, "partsRequested"):
                tab.partsRequested.connect(self.show_parts)
        self.session.parameterChanged.connect(lambda *_: self._update_title())
        self.session.modelChanged.connect(lambda *_: self._update_title())
        self.setCentralWidget(self.tab_widget)

        self.feedback.info.connect(lambda text: self.statusBar().showMessage(text, 8000))
        self.feedback.problem.connect(lambda text: self.statusBar().showMessage(f"⚠ {text}"))
        self.feedback.resolved.connect(lambda _source: self.statusBar().clearMessage())
        self.feedback.failure.connect(self._show_failure)
        self._dialog: QMessageBox | None = None

        self._path: Path | None = None
        # Where long runs go (File ▸ Cluster…): kept in QSettings, shown in the status bar.
        self.cluster_label = QLabel()
        self.cluster_label.setToolTip("Where bifurcation sweeps, parameter studies and amplitude "
                                      "maps are computed (File ▸ Cluster…)")
        self.statusBar().addPermanentWidget(self.cluster_label)
        self._build_model_runner()
        self.session.schedulerChanged.connect(self._show_scheduler)
        stored = QSettings().value(SCHEDULER_KEY, "")
        try:
            self.session.set_scheduler(str(stored or "") or None)
        except LageshError:
            QSettings().remove(SCHEDULER_KEY)  # (a value written by hand; local again)
        self._show_scheduler(self.session.scheduler or "")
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
        """Send a map point of the model named ``model`` to the Stability tab or a
        controller tab, and show it.

        A controller tab on the map's model takes it; else the thesis's tab of that model
        (``controller_1dof`` for 1dof), else the first controller tab, switched to the model.
        """
        tab: Tab | None
        if target == "stability":
            tab = self._tabs.get("stability")
        else:
            controllers = [t for t in self.tabs if isinstance(t, ControllerTab)]
            tab = next((t for t in controllers if t.model == model), None) \
                or self._tabs.get(f"controller_{model}") \
                or (controllers[0] if controllers else None)
            if tab is not None and model not in tab.controllable_models():
                self.feedback.report_problem(f"the {model} model has no actuator input: no "
                                             "controller to design for it")
                return
        if tab is None or not hasattr(tab, "set_point"):
            self.feedback.report_problem(f"no tab to receive the point ({target})")
            return
        tab.set_point(model, values)
        self.tab_widget.setCurrentWidget(tab)

    # -- menus ----------------------------------------------------------------
    def _build_menus(self) -> None:
        menu = self.menuBar().addMenu("&File")
        std = QKeySequence.StandardKey
        recent_menu = QMenu("Open &Recent", self)
        recent_models_menu = QMenu("Open Recent M&odel", self)
        # (attribute, text, slot, shortcut keys, tip); a QMenu is a submenu, None a separator
        entries: list[tuple[str, str, Callable[[], Any], list[QKeySequence] | None, str]
                     | QMenu | None] = [
            ("new_action", "&New", self.new_project, _shortcut(std.New, "Ctrl+N"),
             "Start again from the default parameters and settings"),
            ("open_action", "&Open…", self.ask_open, _shortcut(std.Open, "Ctrl+O"),
             "Open a LaGeSh project file"),
            recent_menu, None,
            ("open_model_action", "Open &Model…", self.ask_open_model, [QKeySequence("Ctrl+M")],
             ("Open a gear model file (TOML, DESIGN.md §8.1): it joins every model selector "
              "and becomes the Parameters tab's model")),
            recent_models_menu, None,
            ("cluster_action", "&Cluster (Dask scheduler)…", self.ask_scheduler, None,
             ("Run bifurcation sweeps, parameter studies and amplitude maps on "
              "a Dask distributed cluster (pip install \"lagesh[cluster]\"), or on local "
              "processes")),
            None,
            ("save_action", "&Save", self.save_project, _shortcut(std.Save, "Ctrl+S"),
             "Save the parameters and every tab's settings"),
            ("save_as_action", "Save &As…", self.save_project_as,
             _shortcut(std.SaveAs, "Ctrl+Shift+S"), "Save the project under a new name"),
            None,
            ("quit_action", "&Quit", self.close, _shortcut(std.Quit, "Ctrl+Q"), "Close LaGeSh"),
        ]
        for entry in entries:
            if entry is None:
                menu.addSeparator()
            elif isinstance(entry, QMenu):
                menu.addMenu(entry)
            else:
                attribute, text, slot, keys, tip = entry
                a = QAction(text, self)
                if keys:
                    a.setShortcuts(keys)
                a.setStatusTip(tip)
                a.setToolTip(tip)
                a.triggered.connect(lambda _checked=False, slot=slot: slot())
                menu.addAction(a)
                setattr(self, attribute, a)
        self.recent_menu, self.recent_models_menu = recent_menu, recent_models_menu
        self.recent_projects = RecentList(RECENT_KEY, recent_menu, self.open_recent)
        self.recent_model_files = RecentList(RECENT_MODELS_KEY, recent_models_menu,
                                             self.open_model_file)
        self._build_model_menu()

        help_menu = self.menuBar().addMenu("&Help")
        about = QAction("&About LaGeSh", self)
        about.triggered.connect(self._about)
        help_menu.addAction(about)

    # -- the cluster -------------------------------------------------------------
    def set_scheduler(self, address: str) -> bool:
        """Send long runs to the Dask scheduler at ``address`` ("" for local processes) and
        remember it; a malformed address is reported and changes nothing (False)."""
        try:
            self.session.set_scheduler(address.strip() or None)
        except LageshInputError as exc:
            self.feedback.report_problem(f"Cluster: {exc}", source="cluster")
            return False
        self.feedback.resolve("cluster")
        QSettings().setValue(SCHEDULER_KEY, self.session.scheduler or "")
        return True

    def ask_scheduler(self) -> None:
        text, ok = QInputDialog.getText(
            self, "Cluster — LaGeSh",
            "Dask scheduler address for long runs, tcp://HOST:PORT\n(empty: local processes; "
            "needs pip install \"lagesh[cluster]\" and workers with LaGeSh installed)",
            text=self.session.scheduler or "")
        if ok:
            self.set_scheduler(text)

    def _show_scheduler(self, address: str) -> None:
        self.cluster_label.setText(f"Runs: Dask cluster {address}" if address
                                   else "Runs: local processes")

    def _about(self) -> None:
        self._open_dialog(QMessageBox.Icon.Information, "About LaGeSh",
                          f"LaGeSh {__version__} — landing-gear shimmy analysis: stability maps, "
                          "time simulation and active control of any gear model — the thesis's "
                          "1-DOF and 2-DOF, the bundled ones, or a model file.")

    def shutdown(self, msecs: int = 10000) -> bool:
        """Stop every tab's computations, and a model file's compile, and wait for their
        threads."""
        done = [tab.shutdown(msecs) for tab in self.tabs]  # every tab, even if one times out
        done.append(self.model_runner.shutdown(msecs))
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
        # A window larger than the screen hides its right and lower parts (the
        # Parameters tab's values, the action buttons) on a small desktop.
        # (The offscreen platform's screen is a fiction: sizes there are the caller's.)
        screen = self.screen()
        if screen is not None and QGuiApplication.platformName() != "offscreen":
            avail = screen.availableGeometry()
            w, h = fitted_size((self.width(), self.height()), (avail.width(), avail.height()))
            if (w, h) != (self.width(), self.height()):
                self.resize(w, h)
                self.move(avail.topLeft())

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
