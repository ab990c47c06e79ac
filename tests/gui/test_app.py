"""The window as a whole: start-up, tab order, tooltips, error reporting, the full walk."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
from PySide6.QtWidgets import QComboBox, QLineEdit, QPushButton

from lagesh.gui.fields import NumberField
from lagesh.gui.tabs import AnalysisTab, stability

TAB_TITLES = ["Parameters", "Stable Region", "Stability", "1-DOF Controller", "2-DOF Controller",
              "Parameter Study", "Bifurcation", "Uncertainty", "Test data"]


def run_python(code: str, tmp_path) -> subprocess.CompletedProcess[str]:  # type: ignore[no-untyped-def]
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", HOME=str(tmp_path),
               XDG_CONFIG_HOME=str(tmp_path))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=120, env=env, check=False)


def test_create_main_window_makes_the_application_and_returns_at_once(tmp_path):
    out = run_python("""
        from PySide6.QtWidgets import QApplication
        assert QApplication.instance() is None
        from lagesh.gui import create_main_window
        w = create_main_window()
        assert QApplication.instance() is not None
        assert not w.isVisible()
        print([w.tab_widget.tabText(i) for i in range(w.tab_widget.count())])
    """, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(TAB_TITLES)


def test_lagesh_without_arguments_shows_the_window_and_runs_the_loop(tmp_path):
    out = run_python("""
        from PySide6.QtCore import QTimer
        from PySide6.QtWidgets import QApplication
        from lagesh.gui import MainWindow
        app = QApplication([])
        seen = []
        def check():
            seen.extend(w for w in app.topLevelWidgets() if isinstance(w, MainWindow) and w.isVisible())
            app.quit()
        QTimer.singleShot(200, check)
        from lagesh.cli.main import main
        code = main([])
        print(code, len(seen))
    """, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "1"]


def test_tabs_in_order(window):
    assert [window.tab_widget.tabText(i) for i in range(window.tab_widget.count())] == TAB_TITLES


def test_every_input_has_a_tooltip_with_description_and_unit(window):
    for tab in window.tabs:
        for w in tab.findChildren(QLineEdit) + tab.findChildren(QComboBox) + tab.findChildren(QPushButton):
            if isinstance(w.parent(), QComboBox):
                continue
            assert w.toolTip().strip(), f"{tab.title}: {type(w).__name__} {w.text() if hasattr(w, 'text') else ''} has no tooltip"
        for f in tab.findChildren(NumberField):
            tip = f.toolTip()
            assert f.spec.description in tip, (tab.title, f.spec.label)
            assert (f.spec.unit or "no unit") in tip, (tab.title, f.spec.label)
            assert "Allowed:" in tip


def test_an_unexpected_error_in_a_worker_reaches_the_user(qtbot, window, monkeypatch, ui):
    def broken(*_args):  # type: ignore[no-untyped-def]
        yield 0.0
        raise ZeroDivisionError("simulated bug")

    monkeypatch.setattr(stability, "stability_run", broken)
    tab = window.tab("stability")
    with qtbot.waitSignal(window.feedback.failure, timeout=30_000) as blocker:
        tab.run_button.click()
    summary, details = blocker.args
    assert "ZeroDivisionError: simulated bug" in summary and "Traceback" in details
    assert "simulated bug" in window.statusBar().currentMessage()
    assert "simulated bug" in tab.message.text()
    assert window._dialog is not None and window._dialog.isVisible()
    assert "ZeroDivisionError" in window._dialog.detailedText()
    assert not tab.runner.busy
    window.feedback.log.clear()  # seen; the fixture checks no other failure happened
    # The window keeps working: the next run succeeds.
    monkeypatch.undo()
    run = ui.press(tab, tab.run_button)
    assert run.stability.stable and tab.message.text() == ""


@pytest.mark.parametrize("tab_index", range(1, 5))
def test_every_button_on_the_defaults_draws_a_labelled_plot(qtbot, window, tab_index, ui):
    """A new user's walk: press each button of each tab without editing anything."""
    tab = window.tabs[tab_index]
    assert isinstance(tab, AnalysisTab)
    window.tab_widget.setCurrentWidget(tab)
    buttons = [b for b in tab.findChildren(QPushButton)
               if b.isVisible() and b.isEnabled() and b is not tab.progress.cancel_button]
    assert buttons
    for button in buttons:
        ui.press(tab, button)
        axes = tab.plot.figure.axes
        assert axes, f"{tab.title} / {button.text()}: nothing drawn"
        for ax in axes:
            assert ax.get_ylabel(), f"{tab.title} / {button.text()}: unlabelled y axis"
            assert ax.has_data()
        data_axes = [ax for ax in axes if ax.get_label() != "<colorbar>"]
        assert data_axes[-1].get_xlabel(), f"{tab.title} / {button.text()}: unlabelled x axis"
        assert axes[0].get_title() or tab.plot.figure.get_suptitle()
        assert tab.summary.text()
        assert tab.message.text() == ""


def test_worker_emitters_die_on_the_gui_thread(qtbot):
    """Every task's signal emitter lives on the GUI thread and is destroyed there, after its
    worker thread ended — never from the worker thread (superqt's worker did, at random)."""
    import gc
    import threading

    from PySide6.QtCore import QObject, Qt

    from lagesh.gui import worker

    runner = worker.TaskRunner()
    destroyed_in: list[str] = []
    tasks: list[QObject] = []

    def job(k):
        for i in range(3):
            gc.collect()  # collections in the worker thread must not reach Qt objects
            yield i / 3
        return k

    for k in range(40):
        runner.start(job, k, label=f"job {k}", on_done=lambda _v: None)
        task = runner._current
        task.destroyed.connect(lambda *_a: destroyed_in.append(threading.current_thread().name),
                               Qt.ConnectionType.DirectConnection)
        tasks.append(task)
        if k % 3 == 0:
            runner.cancel()
    del task, tasks
    qtbot.waitUntil(lambda: not runner.busy and worker.active_workers() == 0, timeout=30_000)
    runner.start(job, 99, label="last", on_done=lambda _v: None)  # purges the ended tasks
    qtbot.waitUntil(lambda: not runner.busy, timeout=30_000)
    assert runner.shutdown(10_000)
    gc.collect()
    qtbot.waitUntil(lambda: len(destroyed_in) >= 40, timeout=10_000)
    assert set(destroyed_in) == {threading.main_thread().name}
