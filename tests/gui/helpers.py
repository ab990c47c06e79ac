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


def open_model_copy(window, dialogs, tmp_path, source, name: str, new_name: str) -> str:  # type: ignore[no-untyped-def]
    """File ▸ Open Model… on a copy of the model file ``source`` whose model ``name`` is
    renamed ``new_name`` (a name of its own, so tests do not share a registered model);
    returns ``new_name`` once it is compiled (off the GUI thread)."""
    path = tmp_path / source.name
    path.write_text(source.read_text().replace(f'"{name}"', f'"{new_name}"'))
    dialogs.model_path = str(path)
    window.open_model_action.trigger()
    wait_for_model(window)
    return new_name


def custom_plane(ui, tab, x: tuple[str, float, float, int], y: tuple[str, float, float, int],  # type: ignore[no-untyped-def]
                 ) -> None:
    """On the Stable Region tab: the custom plane over x = (name, min, max, points) and y,
    typed as a user does."""
    from lagesh.gui.tabs.stable_region import CUSTOM

    choose(tab.plane_field, CUSTOM)
    for axis, (name, lo, hi, n) in (("x", x), ("y", y)):
        choose(tab.custom[axis].choice, name)
        for key, value in (("min", lo), ("max", hi), ("n", n)):
            ui.type_into(tab.form[f"{axis}_{key}"], f"{value:g}")
