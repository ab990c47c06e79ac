"""Small helpers shared by the GUI tests."""

from __future__ import annotations

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QComboBox


def choose(field: QComboBox, key: str) -> None:
    """Pick ``key`` in a choice field as a user does (the ``activated`` path)."""
    i = field.findData(key)
    assert i >= 0, key
    field.setCurrentIndex(i)
    field.activated.emit(i)


def wait_for_model(window, timeout_ms: int = 300_000) -> None:  # type: ignore[no-untyped-def]
    """Wait until File ▸ Open Model… has compiled (off the GUI thread) and opened the file,
    or refused it; the event loop runs meanwhile."""
    runner = window.model_runner
    if not runner.busy:
        return
    loop = QEventLoop()

    def idle(busy: bool) -> None:
        if not busy:
            loop.quit()

    runner.busyChanged.connect(idle)
    QTimer.singleShot(timeout_ms, loop.quit)
    loop.exec()
    runner.busyChanged.disconnect(idle)
    assert not runner.busy, "the model file did not finish compiling"
