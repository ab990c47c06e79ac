"""What every tab shares: the session, a form, reporting, and (for analyses) a runner.

A tab is a QWidget with a ``key`` (its section in the project file's
``settings``) and a ``title``. The main window only uses the interface here:
``settings()``, ``check_settings()``, ``apply_settings()``, ``reset()``,
``snapshot()`` and ``shutdown()`` — so new tabs need no change to it beyond
being listed.

A tab with a model selector works on :meth:`Tab.current_model`, the
:class:`~lagesh.models.GearModel` its selector's name stands for in the
session; that model, not its name, is what the tab hands the analyses.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QFormLayout,
    QFrame,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QScrollArea,
    QSizePolicy,
    QVBoxLayout,
    QWidget,
)

from lagesh.errors import LageshError, LageshInputError
from lagesh.gui.canvas import PlotPanel
from lagesh.gui.feedback import Feedback
from lagesh.gui.fields import ChoiceField, FieldError, Form
from lagesh.gui.session import Session, SessionProblem
from lagesh.gui.tabs.labels import (
    MODEL_TOOLTIP,
    model_options,
)
from lagesh.gui.worker import ProgressPanel, TaskRunner
from lagesh.models import GearModel

PROBLEM_STYLE = "color: #b71c1c;"
STALE_STYLE = ("background-color: #fff3cd; color: #5c4400; border: 1px solid #e0b400; "
               "border-radius: 3px; padding: 4px;")


@dataclass(frozen=True)
class TabContext:
    """What a tab is given: the shared session and the reporting channel."""

    session: Session
    feedback: Feedback


class Tab(QWidget):
    """Base of all tabs."""

    key: ClassVar[str]
    title: ClassVar[str]

    #: A result was drawn (the result object).
    resultShown = Signal(object)

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.session = ctx.session
        self.feedback = ctx.feedback
        self.form = Form(self)
        self.message = QLabel()
        self.message.setWordWrap(True)
        self.message.setStyleSheet(PROBLEM_STYLE)
        self.message.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self._message_from_session = False
        # After every edit the message shows the first invalid field's problem (or nothing).
        self.form.validityChanged.connect(self._show_field_problems)
        self.form.changed.connect(self._show_field_problems)
        self.session.problemsChanged.connect(self._on_session_problems)

    # -- project file ----------------------------------------------------------
    def settings(self) -> dict[str, Any]:
        """This tab's settings for the project file (raises :class:`FieldError` if invalid)."""
        return self.form.settings()

    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        """Validate this tab's settings read from a file (raises ``ProjectFileError`` naming
        the key); ``model``: the project's model, which a selector that follows the
        Parameters tab's model takes where the file sets none."""
        return self.form.check_settings(doc, where)

    def settings_model(self, checked: Mapping[str, Any], model: str | None) -> str:
        """The name of the model this tab will be on with the ``checked`` settings applied
        (``model``: the project's)."""
        field = getattr(self, "model_field", None)
        if field is None:
            return model or self.session.model.name
        key = next((k for k in self.form.field_keys() if self.form[k] is field), "model")
        if key in checked:
            return str(checked[key])
        default = self.form.default(key)
        if isinstance(default, str):
            return default
        return model or self.session.model.name

    def apply_settings(self, settings: Mapping[str, Any]) -> None:
        self.form.apply(settings)
        self._set_message("")

    def reset(self) -> None:
        self.apply_settings({})

    def snapshot(self) -> dict[str, Any]:
        return self.form.snapshot()

    def shutdown(self, msecs: int = 10000) -> bool:
        return True

    def add_model_field(self, layout: QFormLayout, key: str = "model",
                        offered: Callable[[], Sequence[str]] | None = None,
                        default: str | None = None, tooltip: str = MODEL_TOOLTIP) -> ChoiceField:
        """A model selector offering every model of the session (or ``offered()``) and
        following as model files are opened.

        With no ``default`` it starts from, and follows, the Parameters tab's model;
        with one it starts there and stays until the user picks another. A change of
        the model calls :meth:`model_changed`.
        """
        def options() -> list[tuple[str, str]]:
            names = offered() if offered else self.session.models()
            return model_options(self.session.model_named(n) for n in names)

        field = self.form.choice(key, options(),
                                 default=(lambda: self.session.model.name) if default is None
                                 else default,
                                 tooltip=tooltip)
        self.session.modelsChanged.connect(lambda: field.set_options(options()))
        if default is None:
            self.session.modelChanged.connect(
                lambda m: field.set_value(m) if field.offers(m) else None)
        field.currentIndexChanged.connect(lambda _i: self.model_changed(field.value()))
        self.session.modelReloaded.connect(
            lambda m: self.model_changed(m) if field.value() == m else None)
        label = QLabel("Model")
        label.setToolTip(tooltip)
        layout.addRow(label, field)
        return field

    def model_changed(self, model: str) -> None:
        """The tab's model is now the one named ``model`` (:meth:`current_model`): rebuild
        what depends on it (override)."""

    # -- reporting ------------------------------------------------------------
    def show_problem(self, text: str, from_session: bool = False) -> None:
        """Show a problem the user can fix, here and in the status bar (until it is fixed).

        ``from_session``: the problem is an invalid value in the Parameters tab, so it
        goes away as soon as that value is fixed there.
        """
        self._set_message(text)
        self._message_from_session = from_session
        self.feedback.report_problem(f"{self.title}: {text}", source=self.key)

    def _set_message(self, text: str) -> None:
        """The one place the tab's message changes; an empty one resolves its problem."""
        self.message.setText(text)
        self._message_from_session = False
        if not text:
            self.feedback.resolve(self.key)

    def report(self, exc: BaseException) -> None:
        """Show any exception: its message here, and through the feedback channel."""
        if isinstance(exc, FieldError):
            for f in exc.fields:
                f.setFocus()
                break
        text = str(exc) if isinstance(exc, LageshError) else f"{type(exc).__name__}: {exc}"
        self._set_message(text)
        self.feedback.report_exception(exc, self.title, source=self.key)

    def _show_field_problems(self) -> None:
        """After every edit: the first invalid field's problem, or — all fixed — nothing."""
        bad = self.form.errors()
        if bad:
            self.message.setText(bad[0][1])
        elif self.message.text() and not self._message_from_session:
            self._set_message("")  # (a Parameters-tab problem goes when that is fixed)

    def _session_problem_open(self) -> bool:
        """Whether the Parameters tab still holds an invalid value this tab needs."""
        return bool(self.session.problems(self.current_model()))

    def current_model(self) -> GearModel:
        """The model this tab works on (its own selector's, or the Parameters tab's)."""
        field = getattr(self, "model_field", None)
        return self.session.model_named(field.value()) if field is not None \
            else self.session.model

    def _on_session_problems(self) -> None:
        # "Fix the Parameters tab first" is gone once the Parameters tab is valid again.
        if self._message_from_session and not self._session_problem_open():
            self._set_message("")


class AnalysisTab(Tab):
    """A tab with inputs on the left and a plot on the right, computing off the GUI thread."""

    placeholder: ClassVar[str] = "Press a button on the left to draw a plot."
    INPUT_WIDTH: ClassVar[int] = 340
    #: The tab's model selector, if it has one (:meth:`model_group`).
    model_field: ChoiceField

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.runner = TaskRunner(self)
        self.runner.failed.connect(self.report)
        self.runner.cancelled.connect(lambda label: self.feedback.note(f"{label}: cancelled"))
        self.progress = ProgressPanel(self.runner)
        self.plot = PlotPanel(self.placeholder)
        self.plot.exportFailed.connect(self.report)
        self.plot.exported.connect(lambda p: self.feedback.note(f"exported {p}"))
        self.summary = QLabel()
        self.summary.setWordWrap(True)
        self.summary.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.summary.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Minimum)

        inputs = QWidget()
        self.inputs = QVBoxLayout(inputs)
        scroll = QScrollArea()
        scroll.setWidget(inputs)
        scroll.setWidgetResizable(True)
        scroll.setFixedWidth(self.INPUT_WIDTH)
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self._scroll = scroll

        #: Shown over the result when its inputs have changed since it was drawn.
        self.stale_note = QLabel()
        self.stale_note.setWordWrap(True)
        self.stale_note.setStyleSheet(STALE_STYLE)
        self.stale_note.setToolTip("The result below was computed from other inputs than the "
                                   "ones now set; it does not match them until recomputed.")
        self.stale_note.hide()
        self._shown_inputs: dict[str, tuple[str, str]] | None = None
        self._stale_timer = QTimer(self)
        self._stale_timer.setSingleShot(True)
        self._stale_timer.setInterval(0)  # after every follower of the change has updated
        self._stale_timer.timeout.connect(self.check_stale)
        self.session.parameterChanged.connect(lambda *_: self._stale_timer.start())
        self.session.modelChanged.connect(lambda *_: self._stale_timer.start())
        self.form.changed.connect(self._stale_timer.start)

        right = QVBoxLayout()
        right.addWidget(self.stale_note)
        right.addWidget(self.plot, 1)
        right.addWidget(self.summary)
        #: Where subclasses add rows under the plot.
        self.below_plot = right
        left = QVBoxLayout()
        left.addWidget(scroll, 1)
        #: Under the scrolling inputs: pinned groups, progress and messages (always in view).
        self._pinned = left
        root = QHBoxLayout(self)
        root.addLayout(left)
        root.addLayout(right, 1)

    def pinned_group(self, title: str, tooltip: str = "") -> QFormLayout:
        """A titled group under the scrolling inputs, always in view (e.g. the action buttons)."""
        box = QGroupBox(title)
        if tooltip:
            box.setToolTip(tooltip)
        box.setFixedWidth(self.INPUT_WIDTH)
        layout = QFormLayout(box)
        self._pinned.addWidget(box)
        return layout

    #: Lines of text the message under the action buttons has room for, always: a message
    #: that appears or goes never moves the buttons (a longer one scrolls in that room).
    MESSAGE_LINES: ClassVar[int] = 3

    def finish_inputs(self) -> None:
        """Call after adding the inputs: progress and messages go under the scrolling inputs,
        with the pinned groups (the action buttons), always in view at any window height.
        The message has a room of its own, of :data:`MESSAGE_LINES` lines, empty or not."""
        self.progress.setFixedWidth(self.INPUT_WIDTH)
        self._pinned.addWidget(self.progress)
        self.message.setAlignment(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop)
        self.message_area = QScrollArea()
        self.message_area.setWidget(self.message)
        self.message_area.setWidgetResizable(True)
        self.message_area.setFrameShape(QFrame.Shape.NoFrame)
        self.message_area.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.message_area.setFixedWidth(self.INPUT_WIDTH)
        self.message_area.setFixedHeight(
            self.MESSAGE_LINES * self.message.fontMetrics().lineSpacing()
            + 2 * self.message.margin() + 4)
        self._pinned.addWidget(self.message_area)
        self.inputs.addStretch(1)

    def group(self, title: str, tooltip: str = "") -> QFormLayout:
        """Add a titled group of rows to the inputs column and return its layout."""
        box = QGroupBox(title)
        if tooltip:
            box.setToolTip(tooltip)
        layout = QFormLayout(box)
        layout.setFieldGrowthPolicy(QFormLayout.FieldGrowthPolicy.AllNonFixedFieldsGrow)
        self.inputs.addWidget(box)
        return layout

    def model_group(self, title: str = "Model") -> QFormLayout:
        """The first group of the inputs, holding the tab's model selector
        (:attr:`model_field`, following the Parameters tab's model); returns its layout."""
        layout = self.group(title)
        self.model_field = self.add_model_field(layout)
        return layout

    @staticmethod
    def action_button(layout: QFormLayout, text: str, tooltip: str, slot: Callable[[], Any],
                      shortcut: str = "") -> QPushButton:
        """A button in a row of its own in ``layout`` (e.g. a :meth:`pinned_group`) that
        calls ``slot``."""
        button = QPushButton(text)
        button.setToolTip(tooltip)
        if shortcut:
            button.setShortcut(shortcut)
        button.clicked.connect(lambda _checked=False: slot())
        layout.addRow(button)
        return button

    def collect(self, collector: Callable[[], Any]) -> Any | None:
        """Run ``collector`` (which reads and checks inputs); on a problem show it, return None."""
        try:
            return collector()
        except LageshInputError as exc:
            if isinstance(exc, FieldError):
                for f in exc.fields:
                    f.setFocus()
                    break
            self.show_problem(str(exc), from_session=isinstance(exc, SessionProblem))
            return None

    def start(self, gen_func: Callable[..., Any], *args: Any, label: str,
              on_done: Callable[[Any], None], **kwargs: Any) -> None:
        """Start a task on this tab's runner (superseding any running one).

        The inputs as they are now are kept with the task: when its result is
        drawn, they are what it is compared with (:meth:`check_stale`).
        """
        self._set_message("")
        inputs = self.result_inputs()

        def done(result: Any) -> None:
            on_done(result)
            self.result_drawn(inputs)

        self.runner.start(gen_func, *args, label=label, on_done=done, **kwargs)

    # -- results that no longer match their inputs -----------------------------------
    def swept_parameters(self) -> set[str]:
        """Parameters the result covers a range of (their single values do not matter)."""
        return set()

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """Everything the next result depends on: ``{key: (label, value as shown)}``.

        This tab's fields, plus every parameter of its model taken from the
        Parameters tab (those this tab sets itself, or sweeps, excepted).
        """
        inputs = self.form.described()
        try:
            m = self.current_model()
        except LageshInputError:
            return inputs
        values = self.session.values_for(m)
        skip = set(inputs) | self.swept_parameters()
        for s in m.parameters:
            if s.name not in skip:
                inputs[f"parameter {s.name}"] = (s.name, f"{values[s.name]:.10g} {s.unit}".rstrip())
        return inputs

    def result_drawn(self, inputs: dict[str, tuple[str, str]] | None = None) -> None:
        """The result now shown was computed from ``inputs`` (default: the current ones)."""
        self._shown_inputs = self.result_inputs() if inputs is None else inputs
        self.check_stale()

    def stale_inputs(self) -> list[tuple[str, str, str]]:
        """(label, shown value, current value) of every input changed since the result."""
        if self._shown_inputs is None or not self.plot.has_plot:
            return []
        now = self.result_inputs()
        keys = list(dict.fromkeys([*self._shown_inputs, *now]))
        out = []
        for k in keys:
            old, new = self._shown_inputs.get(k), now.get(k)
            if old != new:
                label = new[0] if new else old[0] if old else k
                out.append((label, old[1] if old else "—", new[1] if new else "—"))
        return out

    def check_stale(self) -> bool:
        """Show or hide the out-of-date note; True if the shown result no longer matches."""
        changed = self.stale_inputs()
        if not changed:
            self.stale_note.hide()
            return False
        parts = [f"<b>{label}</b> ({old} → {new})" for label, old, new in changed[:3]]
        if len(changed) > 3:
            parts.append(f"{len(changed) - 3} more")
        self.stale_note.setText(
            "⚠ <b>Out of date:</b> " + ", ".join(parts) + " changed since this was computed; "
            f"{self.recompute_hint} to update it.")
        self.stale_note.show()
        return True

    #: How to recompute, for the out-of-date note.
    recompute_hint: ClassVar[str] = "press the button on the left again"

    def shutdown(self, msecs: int = 10000) -> bool:
        done = [self.runner.shutdown(msecs), self.plot.shutdown(msecs)]  # both, even if one waits
        return all(done)

