"""Long computations off the GUI thread, one request at a time per runner.

A :class:`TaskRunner` runs a core *generator* in a worker thread. Each
``yield`` of the generator is a progress report (fraction done, 0…1) and the
point where a cancel request is honoured; its return value is the result,
delivered to a callback on the GUI thread — so widgets and matplotlib
figures are only ever touched there.

Starting a new request supersedes the running one: the old worker is asked
to stop at its next ``yield`` and everything it still emits is ignored.
Cancelling is immediate for the user (the runner is idle at once); the old
thread finishes its current chunk in the background and is discarded.

Lifetimes are explicit, because a QObject must die in the thread it lives
in: each task's signal emitter (:class:`_Task`) is created on the GUI thread
and emitted from the worker thread (Qt queues those signals to the GUI
thread). The runner keeps it until the worker thread has *ended*
(``Thread.join`` on receiving its last signal), so the last reference is
always dropped — and the QObject destroyed — on the GUI thread. (superqt's
``thread_worker``, used before, let the pool thread drop the last reference
to its worker, destroying a GUI-thread QObject from the pool thread with its
signals still queued: a rare segfault in the event loop.) Nothing here
touches process-global state such as ``warnings.showwarning``.
"""

from __future__ import annotations

import inspect
import threading
import time
from collections.abc import Callable, Generator
from typing import Any

from PySide6.QtCore import QObject, Signal, Slot
from PySide6.QtWidgets import (
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

#: Every task whose thread has not been joined yet, across all runners.
_LIVE: set[_Task] = set()
#: Ended tasks, kept until the event loop has left their last slot: a QObject must not be
#: destroyed inside its own slot, so the last reference is dropped on a later call.
_ENDED: list[_Task] = []


def active_workers() -> int:
    """Worker threads still running (or ended but not yet collected), over all runners."""
    return sum(1 for task in _LIVE if task.thread.is_alive())


def wait_for_workers(msecs: int = 10000) -> bool:
    """Wait up to ``msecs`` for every worker thread to end; True if they all did."""
    deadline = time.monotonic() + msecs / 1000.0
    for task in list(_LIVE):
        task.thread.join(max(0.0, deadline - time.monotonic()))
    return active_workers() == 0


class _Task(QObject):
    """One request: its generator, its worker thread, and the signals that cross back.

    Created on the GUI thread (so it lives there); :meth:`_work` runs in the
    worker thread and only emits this object's signals, which Qt queues to
    the slots below on the GUI thread.
    """

    progressed = Signal(object)
    returned = Signal(object)
    errored = Signal(object)
    ended = Signal()

    def __init__(self, runner: TaskRunner, gen: Generator[Any, Any, Any], label: str,
                 on_done: Callable[[Any], None]) -> None:
        super().__init__()
        self.runner = runner
        self.gen = gen
        self.label = label
        self.on_done = on_done
        self.abort = threading.Event()
        self.progressed.connect(self._progressed)
        self.returned.connect(self._returned)
        self.errored.connect(self._errored)
        self.ended.connect(self._ended)
        self.thread = threading.Thread(target=self._work, name=f"lagesh: {label}", daemon=True)

    def _work(self) -> None:
        """The worker thread: drive the generator, checking for a cancel at every yield."""
        try:
            while not self.abort.is_set():
                try:
                    value = next(self.gen)
                except StopIteration as stop:
                    if not self.abort.is_set():
                        self.returned.emit(stop.value)
                    break
                self.progressed.emit(value)
        except BaseException as exc:  # noqa: BLE001 — every failure must reach the GUI thread
            self.errored.emit(exc)
        finally:
            self.ended.emit()

    @Slot(object)
    def _progressed(self, value: object) -> None:
        self.runner._on_progress(self, value)

    @Slot(object)
    def _returned(self, value: object) -> None:
        self.runner._on_returned(self, value)

    @Slot(object)
    def _errored(self, exc: object) -> None:
        self.runner._on_errored(self, exc)

    @Slot()
    def _ended(self) -> None:
        # The last signal of the thread: it has nothing left to do but return.
        self.thread.join()
        _ENDED.clear()  # tasks that ended earlier: their slots have long returned
        _LIVE.discard(self)
        _ENDED.append(self)
        # A cancelled generator just stopped being iterated; closing it now (its thread is
        # done with it) runs its clean-up at once rather than whenever it is collected — e.g.
        # a bifurcation sweep then cancels the jobs still queued for its worker processes.
        self.gen.close()
        self.runner._on_ended(self)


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
    #: The runner went busy (True) or idle (False).
    busyChanged = Signal(bool)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._current: _Task | None = None
        self._tasks: set[_Task] = set()  # this runner's tasks whose threads are not joined
        self._closed = False

    @property
    def busy(self) -> bool:
        return self._current is not None

    @property
    def current_label(self) -> str:
        return self._current.label if self._current else ""

    @property
    def thread_count(self) -> int:
        """This runner's worker threads still running (superseded ones included)."""
        return sum(1 for task in self._tasks if task.thread.is_alive())

    def start(self, gen_func: Callable[..., Generator[Any, Any, Any]], *args: Any,
              label: str, on_done: Callable[[Any], None], **kwargs: Any) -> None:
        """Run ``gen_func(*args, **kwargs)`` off the GUI thread; ``on_done(result)`` on it."""
        if self._closed:
            raise RuntimeError("this runner has been shut down")
        if not inspect.isgeneratorfunction(gen_func):
            raise TypeError(f"{gen_func!r} is not a generator function (wrap it in one_step)")
        was_busy = self.busy
        self._drop_current()
        _ENDED.clear()
        gen = gen_func(*args, **kwargs)  # creating it runs none of its body
        task = _Task(self, gen, label, on_done)
        self._current = task
        self._tasks.add(task)
        _LIVE.add(task)
        self.started.emit(label)
        if not was_busy:
            self.busyChanged.emit(True)
        task.thread.start()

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
        deadline = time.monotonic() + msecs / 1000.0
        for task in list(self._tasks):
            task.abort.set()
            task.thread.join(max(0.0, deadline - time.monotonic()))
        return self.thread_count == 0

    # -- internals -----------------------------------------------------------
    def _drop_current(self) -> None:
        if self._current is not None:
            self._current.abort.set()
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

    def _on_ended(self, task: _Task) -> None:
        self._tasks.discard(task)
        if self._is_current(task):
            # Neither a result nor an error arrived: the user must still hear of it.
            self._current = None
            self.failed.emit(RuntimeError(f"{task.label} stopped without a result"))
            self.busyChanged.emit(False)


class ProgressPanel(QWidget):
    """Progress bar, task label and Cancel button bound to a :class:`TaskRunner`."""

    def __init__(self, runner: TaskRunner, parent: QWidget | None = None,
                 compact: bool = False) -> None:
        """``compact``: label, bar and button in one row (for a toolbar), no Esc shortcut."""
        super().__init__(parent)
        self.runner = runner
        self.label = QLabel("Ready")
        self.bar = QProgressBar()
        self.bar.setRange(0, 1000)
        self.bar.setValue(0)
        self.bar.setTextVisible(False)
        self.bar.setToolTip("Progress of the running task")
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(runner.cancel)
        if compact:
            self.cancel_button.setToolTip("Stop the running export (the file is not written)")
            self.bar.setMaximumWidth(160)
            self.bar.setMaximumHeight(14)
            row = QHBoxLayout(self)
            row.setContentsMargins(6, 0, 0, 0)
            row.addWidget(self.label)
            row.addWidget(self.bar)
            row.addWidget(self.cancel_button)
        else:
            self.cancel_button.setToolTip("Stop the running computation (Esc)")
            self.cancel_button.setShortcut("Esc")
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
