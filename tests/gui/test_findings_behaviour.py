"""The window's behaviour findings of issues 17 and 18, each as the user met it.

- a value moved on a tab's slider belongs to its model: another model starts from its own
  values and slider range;
- after a drag in the Stability tab's Modes view, the panels keep their y labels and the
  summary stops saying "(moving)";
- the mouse wheel over the settings panel scrolls it, and changes a combo box or a slider
  only when that has the focus;
- the action buttons stay where they are when a message appears;
- a live drag over a 25-million-point map shows a (coarsened) preview about as fast as over
  a small one;
- File ▸ Open Model compiles off the GUI thread (progress, Cancel), the window keeps
  processing events meanwhile, and a file that cannot be used is a message, not a dialog
  about an unexpected error.
"""

from __future__ import annotations

import time

import pytest
from PySide6.QtCore import QEvent, QPoint, QPointF, Qt, QTimer
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QApplication, QWidget

from lagesh.gui.live import FIRST_FRAME_POINTS, slider_range
from lagesh.models import get_model
from tests.gui.helpers import choose
from tests.support.constructed import constructed_model

# -- (a) a moved value belongs to its model ----------------------------------------------


@pytest.fixture
def region(window):
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    for key, value in (("e_n", 101), ("V_n", 80)):
        tab.form[key].set_value(value)
    return tab


def drag_to(qtbot, tab, u: float) -> None:
    """Hold the tab's slider at position ``u`` and let the frame be drawn."""
    tab.live.set_position(u, held=True)
    qtbot.waitUntil(lambda: not tab.loop.pending, timeout=300_000)


def test_a_moved_value_stays_with_its_model(qtbot, window, region, ui):
    region.form["e_n"].set_value(21)
    region.form["V_n"].set_value(16)
    assert region.live.name == "k_psi"
    drag_to(qtbot, region, region.live.range.position(33266.0))
    moved = region.live.value()
    assert moved == pytest.approx(33266.0, rel=1e-2)
    region.live.set_position(region.live.slider.value(), held=False)  # let go: the exact map
    qtbot.waitUntil(lambda: not region.runner.busy, timeout=300_000)

    params = window.tab("parameters")
    choose(params.model_field, "dst7")
    assert region.model_field.value() == "dst7" and region.live.name == "k_psi"
    own = get_model("dst7").spec("k_psi")
    assert region.live.value() == own.default == 300000.0
    assert not region.live.overrides()
    assert region.live.range == slider_range(own, own.default)  # its own range, not 1dof's
    result = ui.press(region, region.routh_button, timeout=300_000)
    assert result.model.name == "dst7" and result.fixed["k_psi"] == own.default

    # Back on 1dof, its moved value is there again, on its range.
    choose(params.model_field, "1dof")
    assert region.live.overrides() == {"k_psi": moved}
    assert region.live.value() == moved
    assert region.live.range == slider_range(get_model("1dof").spec("k_psi"), moved)


def test_the_stability_tabs_moved_value_stays_with_its_model_too(qtbot, window, ui):
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    stab.live.choice.set_value("k_psi")
    drag_to(qtbot, stab, 0.2)
    moved = stab.live.value()
    assert moved != 100000.0
    stab.model_field.set_value("dst7")
    assert stab.live.name == "k_psi" and stab.live.value() == 300000.0
    assert stab.parameters(get_model("dst7")).k_psi == 300000.0


# -- (b) the Modes view after a drag -------------------------------------------------------


def _labels_inside(tab) -> list[str]:  # type: ignore[no-untyped-def]
    """The y labels of the Modes panels that are drawn inside the figure."""
    fig = tab.plot.figure
    renderer = tab.plot.canvas.get_renderer()
    inside = []
    for ax in tab._mode_panels:
        label = ax.yaxis.label
        box = label.get_window_extent(renderer)
        if label.get_text() and label.get_visible() and box.x0 >= 0 and \
                box.x1 <= fig.bbox.width and box.width > 0:
            inside.append(label.get_text())
    return inside


def test_modes_view_keeps_its_y_labels_and_drops_moving_at_rest(qtbot, window, ui):
    stab = window.tab("stability")
    window.tab_widget.setCurrentWidget(stab)
    ui.press(stab, stab.modes_button)
    stab.plot.canvas.draw()  # (as the event loop does once idle)
    assert len(_labels_inside(stab)) == 3
    stab.live.choice.set_value("k_psi")
    for u in (0.3, 0.35, 0.4, 0.45):  # several frames: each redrawn in place
        drag_to(qtbot, stab, u)
        assert "(moving)" in stab.summary.text()
        assert len(_labels_inside(stab)) == 3, f"y labels lost at u = {u}"
    with qtbot.waitSignal(stab.resultShown, timeout=300_000):
        stab.live.set_position(0.45, held=False)
    qtbot.waitUntil(lambda: not stab.runner.busy, timeout=300_000)
    assert "(moving)" not in stab.summary.text()
    assert stab.modes.fixed["k_psi"] == pytest.approx(stab.live.value())
    stab.plot.canvas.draw()
    assert len(_labels_inside(stab)) == 3
    assert not stab.check_stale()


# -- (c) the mouse wheel over the settings panel -------------------------------------------


def wheel(widget: QWidget, steps: int = -1) -> None:
    """A mouse-wheel turn of ``steps`` notches (negative: downwards) over the middle of
    ``widget``, as the window system delivers it (a spontaneous QWheelEvent: only those
    go on to the parent widgets when the widget under the pointer ignores them)."""
    top = widget.window()
    pos = widget.mapTo(top, QPoint(widget.width() // 2, widget.height() // 2))
    QTest.wheelEvent(top.windowHandle(), QPointF(pos), QPoint(0, 120 * steps))
    QApplication.processEvents()


def test_the_wheel_scrolls_the_settings_panel_not_a_combo_box(qtbot, window):
    window.resize(1024, 640)
    tab = window.tab("controller_1dof")
    window.tab_widget.setCurrentWidget(tab)
    gain = tab.envelope_inputs.gain_field
    scroll = tab._scroll.verticalScrollBar()
    qtbot.waitUntil(lambda: scroll.maximum() > 0)  # the settings are taller than the panel
    tab._scroll.ensureWidgetVisible(gain)
    before, value = scroll.value(), gain.value()
    assert gain.focusPolicy() == Qt.FocusPolicy.StrongFocus
    window.tab_widget.setFocus()
    assert not gain.hasFocus()
    down = before < scroll.maximum() / 2  # (where the panel can still go)
    wheel(gain, -1 if down else 1)
    assert gain.value() == value, "an unfocused combo box took the wheel"
    assert scroll.value() != before, "the settings panel did not scroll"
    # Focused (clicked or tabbed into), it takes the wheel as usual.
    window.activateWindow()
    gain.setFocus()
    qtbot.waitUntil(gain.hasFocus)
    wheel(gain, -1 if gain.currentIndex() == 0 else 1)
    assert gain.value() != value


def test_the_wheel_over_an_unfocused_slider_scrolls_too(qtbot, window):
    window.resize(1024, 640)
    tab = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(tab)
    scroll = tab._scroll.verticalScrollBar()
    qtbot.waitUntil(lambda: scroll.maximum() > 0)
    slider = tab.live.slider
    tab._scroll.ensureWidgetVisible(slider)
    scroll.setValue(scroll.value() - min(scroll.value(), 40))
    before, position = scroll.value(), slider.value()
    window.tab_widget.setFocus()
    wheel(slider, -1 if before < scroll.maximum() / 2 else 1)
    assert slider.value() == position and not tab.live.overrides()
    assert scroll.value() != before


# -- (d) the action buttons stay put -------------------------------------------------------


@pytest.mark.parametrize("key, button", [("stable_region", "routh_button"),
                                         ("stability", "run_button")])
def test_action_buttons_stay_put_when_a_message_appears(qtbot, window, key, button):
    window.resize(1024, 640)
    tab = window.tab(key)
    window.tab_widget.setCurrentWidget(tab)
    widget = getattr(tab, button)

    def y() -> int:
        QApplication.sendPostedEvents(None, QEvent.Type.LayoutRequest)
        return widget.mapTo(window, QPoint(0, 0)).y()

    start = y()
    long = ("fix the Parameters tab first — invalid value used by the 1-DOF model: "
            "k_psi = -5 is not allowed; allowed: a finite stiffness > 0 Nm/rad, e.g. the "
            "thesis's 100000 (this message is long enough to wrap over several lines)")
    for text in ("V min = 300 is above V max = 200", long, ""):
        if text:
            tab.show_problem(text)
        else:
            tab._set_message("")
        assert y() == start, f"the button moved for the message {text!r}"
    tab.show_problem("x " * 400)  # longer than the space reserved: it scrolls, nothing moves
    assert y() == start


# -- (e) a preview over a 25-million-point map ---------------------------------------------


def test_live_drag_on_a_huge_map_previews_as_fast_as_on_a_small_one(qtbot, region):
    # A small map's first frame: the reference this machine, now, sets.
    drag_to(qtbot, region, 0.45)
    small = region.frame_times[-1]
    region.live.forget()
    region.budget.cost_per_point = None  # a fresh start, as on a new map
    region.form["e_n"].set_value(5000)
    region.form["V_n"].set_value(5000)  # 25 000 000 points, the most a map may have
    t0 = time.perf_counter()
    drag_to(qtbot, region, 0.55)
    first = time.perf_counter() - t0
    preview = region.result
    assert preview.extras.get("preview")
    assert preview.n_points <= FIRST_FRAME_POINTS  # coarsened from the first frame on
    assert "every" in region.summary.text() and "point in each direction" in region.summary.text()
    # Relative to the small map's frame (generous: a loaded machine must not fail it).
    assert first < 20 * small + 1.0, (first, small)
    # Later frames follow the cost learned: within the budget, again coarsened.
    drag_to(qtbot, region, 0.6)
    assert region.result.n_points < 25_000_000


# -- (f) File ▸ Open Model off the GUI thread ----------------------------------------------


def test_open_model_compiles_off_the_gui_thread(qtbot, window, tmp_path):
    path = constructed_model(40, name="big_gear_40").write(tmp_path)
    ticks: list[float] = []
    timer = QTimer()
    timer.setInterval(50)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start()
    t0 = time.perf_counter()
    assert window.open_model_file(path)  # returns at once: the compile runs in a worker
    returned = time.perf_counter() - t0
    assert window.model_runner.busy
    assert window.model_progress.label.text().startswith("Compiling big_gear_40.toml")
    assert window.model_progress.isVisible() and window.model_progress.cancel_button.isEnabled()
    failed: list[str] = []
    window.modelOpenFailed.connect(failed.append)
    qtbot.waitUntil(lambda: not window.model_runner.busy, timeout=600_000)
    total = time.perf_counter() - t0
    timer.stop()
    assert not failed, failed
    assert window.session.model.name == "big_gear_40"
    assert window.tab("stable_region").model_field.offers("big_gear_40")
    # The event loop kept running: the timer ticked through the compile, with no gap
    # longer than a third of the compile (and at least 0.5 s), however busy the machine.
    gaps = [b - a for a, b in zip([t0, *ticks], [*ticks, t0 + total])]
    assert returned < max(0.5, total / 3), (returned, total)
    assert max(gaps) < max(0.5, total / 3), (max(gaps), total)


def test_open_model_can_be_cancelled(qtbot, window, tmp_path):
    path = constructed_model(40, name="cancelled_gear_40").write(tmp_path)
    assert window.open_model_file(path)
    assert window.model_runner.busy
    window.model_progress.cancel_button.click()
    assert not window.model_runner.busy
    assert window.session.model.name == "1dof"
    assert "cancelled_gear_40" not in window.session.models()


def test_a_bad_model_file_is_a_message_not_an_unexpected_error(qtbot, window, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[model]\nname = "bad"\ntitle = "bad"\nstates = ["psi"]\n\n'
                    '[parameters]\nk = { default = 1.0, unit = "", description = "k" }\n\n'
                    '[equations]\npsi = "k*psi +"\n')
    with qtbot.waitSignal(window.modelOpenFailed, timeout=300_000) as blocker:
        window.open_model_file(path)
    text = blocker.args[0]
    assert "bad.toml" in text and len(text) <= 400
    assert window.session.model.name == "1dof" and "bad" not in window.session.models()
    assert "bad.toml" in window.statusBar().currentMessage()
    assert window._dialog is not None and "unexpected" not in window._dialog.windowTitle()
    assert not window.feedback.failures()


def test_a_window_fits_a_small_screen_down_to_the_size_it_is_laid_out_for():
    from lagesh.gui.main_window import MINIMUM_SIZE, fitted_size

    assert fitted_size((1280, 860), (1920, 1080)) == (1280, 860)  # room: kept
    assert fitted_size((1280, 860), (1024, 640)) == (1024, 640)  # shrunk to the screen
    assert fitted_size((1280, 860), (1100, 700)) == (1100, 700)
    assert fitted_size((1280, 860), (800, 600)) == MINIMUM_SIZE  # never below the design
    assert fitted_size((900, 500), (800, 600)) == (900, 500)  # a smaller saved size is kept
