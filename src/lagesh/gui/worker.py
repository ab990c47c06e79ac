"""Long computations off the GUI thread, one request at a time per runner.

A :class:`TaskRunner` runs a core *generator* with superqt's
``thread_worker`` in Qt's thread pool. Each ``yield`` of the generator is a
progress report (fraction done, 0…1) and the point where a cancel request is
honoured; its return value is the result, delivered to a callback on the GUI
thread — so widgets and matplotlib figures are only ever touched there.

Starting a new request supersedes the running one: the old worker is asked
to stop at its next ``yield`` and everything it still emits is ignored.
Cancelling is immediate for the user (the runner is idle at once); the old
thread finishes its current chunk in the background and is discarded.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Generator
from typing import Any, TypeVar

from PySide6.QtCore import QObject, QThreadPool, Signal, Slot
from PySide6.QtWidgets import (
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWidget,
)
from superqt.utils import GeneratorWorker, thread_worker

T = TypeVar("T")


def one_step(func: Callable[..., T], *args: Any, **kwargs: Any) -> Generator[float, None, T]:
    """Run a plain function as a task: one ``yield`` (cancellable before it starts)."""
    yield 0.0
    return func(*args, **kwargs)


def _drive(gen: Generator[Any, Any, T]) -> Generator[Any, Any, T]:
    """What the worker thread iterates: ``gen``, which the runner keeps so it can close it."""
    return (yield from gen)


class _Task(QObject):
    """GUI-thread end of one worker: forwards its signals to the runner.

    Worker signals are emitted in the pool thread; connecting them to slots of
    this QObject (which lives in the GUI thread) makes Qt queue them here.
    """

    def __init__(self, runner: TaskRunner, worker: GeneratorWorker, label: str,
                 on_done: Callable[[Any], None], gen: Generator[Any, Any, Any]) -> None:
        super().__init__(runner)
        self.runner = runner
        self.worker = worker
        self.gen = gen
        self.label = label
        self.on_done = on_done
        worker.yielded.connect(self.yielded)
        worker.returned.connect(self.returned)
        worker.errored.connect(self.errored)
        worker.warned.connect(self.warned)
        worker.finished.connect(self.finished)

    @Slot(object)
    def yielded(self, value: object) -> None:
        self.runner._on_progress(self, value)

    @Slot(object)
    def returned(self, value: object) -> None:
        self.runner._on_returned(self, value)

    @Slot(object)
    def errored(self, exc: object) -> None:
        self.runner._on_errored(self, exc)

    @Slot(tuple)
    def warned(self, args: tuple) -> None:
        self.runner._on_warned(self, args)

    @Slot()
    def finished(self) -> None:
        self.runner._on_finished(self)


class TaskRunner(QObject):
    """Runs one cancellable core generator at a time; a new one supersedes the old."""

    #: A task started: its label.
    started = Signal(str)
    #: Progress of the current task: fraction done (0…1).
    progressed = Signal(float)
    #: The current task's result was delivered (after its callback ran).
    succeeded = Signal(str)
    #: The current task (or its result callback) raised: the exception.
    failed = Signal(object)
    #: The current task was cancelled by the user: its label.
    cancelled = Signal(str)
    #: A warning raised inside the current task: its text.
    warned = Signal(str)
    #: The runner went busy (True) or idle (False).
    busyChanged = Signal(bool)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._current: _Task | None = None
        self._live: set[_Task] = set()  # keeps superseded tasks alive until their thread ends
        self._closed = False

    @property
    def busy(self) -> bool:
        return self._current is not None

    @property
    def current_label(self) -> str:
        return self._current.label if self._current else ""

    def start(self, gen_func: Callable[..., Generator[Any, Any, Any]], *args: Any,
              label: str, on_done: Callable[[Any], None], **kwargs: Any) -> None:
        """Run ``gen_func(*args, **kwargs)`` off the GUI thread; ``on_done(result)`` on it."""
        if self._closed:
            raise RuntimeError("this runner has been shut down")
        was_busy = self.busy
        self._drop_current()
        if not inspect.isgeneratorfunction(gen_func):
            raise TypeError(f"{gen_func!r} is not a generator function (wrap it in one_step)")
        gen = gen_func(*args, **kwargs)  # creating it runs none of its body
        make = thread_worker(_drive, start_thread=False, ignore_errors=True,
                             worker_class=GeneratorWorker)
        worker = make(gen)
        task = _Task(self, worker, label, on_done, gen)
        self._current = task
        self._live.add(task)
        self.started.emit(label)
        if not was_busy:
            self.busyChanged.emit(True)
        worker.start()

    def cancel(self) -> bool:
        """Stop the current task (at its next yield); True if one was running."""
        task = self._current
        if task is None:
            return False
        self._drop_current()
        self.cancelled.emit(task.label)
        self.busyChanged.emit(False)
        return True

    def shutdown(self, msecs: int = 10000) -> bool:
        """Cancel everything and wait up to ``msecs`` for this runner's threads to end."""
        self._closed = True
        if self._current is not None:
            self._drop_current()
            self.busyChanged.emit(False)
        for task in list(self._live):
            task.worker.quit()
        return QThreadPool.globalInstance().waitForDone(msecs) if self._live else True

    # -- internals -----------------------------------------------------------
    def _drop_current(self) -> None:
        if self._current is not None:
            self._current.worker.quit()
            self._current = None

    def _is_current(self, task: _Task) -> bool:
        return task is self._current and not self._closed

    def _on_progress(self, task: _Task, value: object) -> None:
        if self._is_current(task) and isinstance(value, (int, float)):
            self.progressed.emit(float(value))

    def _on_returned(self, task: _Task, value: object) -> None:
        if not self._is_current(task):
            return
        self._current = None
        try:
            task.on_done(value)
        except Exception as exc:  # noqa: BLE001 — a drawing bug must still reach the user
            self.failed.emit(exc)
        else:
            self.succeeded.emit(task.label)
        self.busyChanged.emit(False)

    def _on_errored(self, task: _Task, exc: object) -> None:
        if not self._is_current(task):
            return
        self._current = None
        self.failed.emit(exc)
        self.busyChanged.emit(False)

    def _on_warned(self, task: _Task, args: tuple) -> None:
        if self._is_current(task) and args:
            self.warned.emit(f"{task.label}: {getattr(args[1], '__name__', 'warning')}: {args[0]}")

    def _on_finished(self, task: _Task) -> None:
        self._live.discard(task)
        # A cancelled worker just stops iterating; closing the generator now (its thread is
        # done with it) runs its cleanup at once rather than whenever it is collected — e.g.
        # a bifurcation sweep then cancels the jobs still queued for its worker processes.
        task.gen.close()
        if task is self._current and not self._closed:
            # Neither a result nor an error arrived (superqt turns a RuntimeError in the
            # worker into a warning): the user must still hear that nothing came of it.
            self._current = None
            self.failed.emit(RuntimeError(f"{task.label} stopped without a result"))
            self.busyChanged.emit(False)
        task.deleteLater()


class ProgressPanel(QWidget):
    """Progress bar, task label and Cancel button bound to a :class:`TaskRunner`."""

    def __init__(self, runner: TaskRunner, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.runner = runner
        self.label = QLabel("Ready")
        self.bar = QProgressBar()
        self.bar.setRange(0, 1000)
        self.bar.setValue(0)
        self.bar.setTextVisible(False)
        self.bar.setToolTip("Progress of the running computation")
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setToolTip("Stop the running computation (Esc)")
        self.cancel_button.setShortcut("Esc")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(runner.cancel)
        column = QVBoxLayout(self)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.label)
        row = QHBoxLayout()
        row.addWidget(self.bar, 1)
        row.addWidget(self.cancel_button)
        column.addLayout(row)
        runner.started.connect(self._on_started)
        runner.progressed.connect(self._on_progress)
        runner.busyChanged.connect(self._on_busy)

    def _on_started(self, label: str) -> None:
        self.label.setText(f"{label}…")
        # Busy indicator until the first real progress arrives (a one-chunk task never sends one).
        self.bar.setRange(0, 0)

    def _on_progress(self, fraction: float) -> None:
        if 0.0 < fraction < 1.0:
            self.bar.setRange(0, 1000)
            self.bar.setValue(round(1000 * fraction))
            self.label.setText(f"{self.runner.current_label}… {100 * fraction:.0f} %")

    def _on_busy(self, busy: bool) -> None:
        self.cancel_button.setEnabled(busy)
        if not busy:
            self.bar.setRange(0, 1000)
            self.bar.setValue(0)
            self.label.setText("Ready")
