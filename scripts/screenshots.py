"""Render every LaGeSh tab, after pressing its buttons on the defaults, to PNG files.

Usage::

    QT_QPA_PLATFORM=offscreen python scripts/screenshots.py [--out docs/screenshots] [--size 1024x640]

Writes parameters.png, stable_region.png, stability.png, controller_1dof.png
and controller_2dof.png (the Start view), plus controller_*_roots.png and
controller_*_moment.png for the other two controller views; controller_pid.png,
controller_place.png, controller_limit.png, controller_compare.png and
controller_envelope.png for the controller work beyond the thesis. QSettings go to
a temporary folder, so the user's recent files and window geometry stay
untouched. stable_region.png shows the exact boundary over the map and the
critical speeds of the clicked point; study.png and bifurcation.png the two
analysis tabs beyond the thesis, bifurcation_continuation.png the continued
branches over the sweep and cycle.png one cycle opened by a click;
parameters_dst7.png a bundled model beyond the thesis and
stable_region_bistable.png the bistable region of 1dof-friction; test_data.png the
Test data tab after a fit of the README's example records.

``--size WxH`` sets the window size (default 1280x860); the small-screen set in
docs/screenshots/1024x640 is made with ``--size 1024x640 --out docs/screenshots/1024x640``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QCoreApplication, QEventLoop, QSettings, QTimer
from PySide6.QtWidgets import QApplication, QPushButton

from lagesh.gui import MainWindow, create_main_window
from lagesh.gui.tabs import AnalysisTab

SIZE = (1280, 860)
TIMEOUT_MS = 300_000  # (a loaded machine: the amplitude map took > 120 s)


def isolate_settings(folder: str) -> None:
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, folder)
    QCoreApplication.setOrganizationName("LaGeSh-screenshots")
    QCoreApplication.setApplicationName("LaGeSh-screenshots")


def press_and_wait(tab: AnalysisTab, button: QPushButton) -> None:
    """Click ``button`` and run the event loop until ``tab`` has shown its result."""
    loop = QEventLoop()
    failed: list[object] = []
    tab.resultShown.connect(loop.quit)
    tab.runner.failed.connect(lambda exc: (failed.append(exc), loop.quit()))
    timer = QTimer(singleShot=True, interval=TIMEOUT_MS)
    timer.timeout.connect(loop.quit)
    timer.start()
    button.click()
    if tab.runner.busy:
        loop.exec()
    tab.resultShown.disconnect(loop.quit)
    if failed:
        raise SystemExit(f"{tab.title}: {button.text()} failed: {failed[0]}")
    if not timer.isActive():
        raise SystemExit(f"{tab.title}: {button.text()} gave no result within {TIMEOUT_MS} ms")
    if tab.message.text():
        raise SystemExit(f"{tab.title}: {button.text()}: {tab.message.text()}")


def shoot(window: MainWindow, path: Path) -> None:
    app = QApplication.instance()
    current = window.tab_widget.currentWidget()
    if isinstance(current, AnalysisTab):
        current.plot.canvas.draw()
    for _ in range(3):
        app.processEvents()
    if not window.grab().save(str(path)):
        raise SystemExit(f"cannot write {path}")
    print(f"wrote {path}")


def shoot_controllers_beyond_the_thesis(window: MainWindow, out: Path) -> None:
    """The 1-DOF Controller tab's other types, a saturated actuator, Compare and Envelope."""
    tab = window.tab("controller_1dof")
    window.tab_widget.setCurrentWidget(tab)
    tab.type_field.set_value("pid")
    press_and_wait(tab, tab.view_buttons["start"])
    shoot(window, out / "controller_pid.png")
    tab.type_field.set_value("place")
    press_and_wait(tab, tab.view_buttons["roots"])
    shoot(window, out / "controller_place.png")
    tab.type_field.set_value("lqr")
    tab.moment_limit_field.set_value(2000.0)  # below the LQR's peak: the actuator saturates
    press_and_wait(tab, tab.view_buttons["moment"])
    tab.reveal(tab.moment_limit_field)
    shoot(window, out / "controller_limit.png")
    press_and_wait(tab, tab.compare_button)
    shoot(window, out / "controller_compare.png")
    tab.moment_limit_field.set_value(3500.0)
    tab.envelope_inputs.plane_field.set_value("V-Fz")  # where the fixed gain stops working
    press_and_wait(tab, tab.envelope_button)
    tab.reveal(tab.envelope_button)
    shoot(window, out / "controller_envelope.png")
    tab.reset()  # nothing left unsaved, so closing the window asks nothing


def shoot_analyses_beyond_the_thesis(window: MainWindow, out: Path) -> None:
    """Parameter Study (the thesis's k_psi table at Fz = 10000 N) and Bifurcation tabs."""
    fz = window.session.value("Fz")
    window.session.set_value("Fz", 10000.0)  # as on the Parameters tab: the thesis's load
    study = window.tab("study")
    window.tab_widget.setCurrentWidget(study)
    press_and_wait(study, study.run_button)  # rows k_psi = 100000, 75000, 50000, 25000
    shoot(window, out / "study.png")

    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    bif.point.set_values({"e": 0.1325})
    # Wide enough that the legend leaves both linear stability changes' labels readable.
    for field, value in ((bif.sweep.min, 1.0), (bif.sweep.max, 200.0), (bif.sweep.n, 21)):
        field.set_value(value)
    press_and_wait(bif, bif.run_button)
    shoot(window, out / "bifurcation.png")
    # Beyond the sweep: the continued branches over it, and one cycle opened by a click.
    press_and_wait(bif, bif.continue_button)
    shoot(window, out / "bifurcation_continuation.png")
    assert bif.continued is not None
    branch = bif.continued.relevant_branches[0]
    bif.show_cycle(branch.points[len(branch.points) // 2])
    dialog = bif.cycle_dialog
    assert dialog is not None
    for _ in range(3):
        QApplication.instance().processEvents()
    dialog.plot.canvas.draw()
    dialog.grab().save(str(out / "cycle.png"))
    print(f"wrote {out / 'cycle.png'}")
    dialog.close()
    # Back to the defaults: a modified project would make closing the window ask to save.
    window.session.set_value("Fz", fz)
    bif.reset()


def shoot_models(window: MainWindow, out: Path) -> None:
    """dst7 on the Parameters tab, and the bistable region of 1dof-friction (M_f = 2 Nm)."""
    params = window.tab("parameters")
    window.tab_widget.setCurrentWidget(params)
    window.session.set_model("dst7")  # as choosing it on the Parameters tab does
    shoot(window, out / "parameters_dst7.png")
    window.session.set_model("1dof-friction")
    window.session.set_value("Fz", 10000.0)
    window.session.set_value("M_f", 2.0)
    region = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(region)
    region.model_field.set_value("1dof-friction")
    for key, value in (("e_n", 201), ("V_n", 200)):
        region.form[key].set_value(value)
    press_and_wait(region, region.routh_button)
    press_and_wait(region, region.bistable_button)
    shoot(window, out / "stable_region_bistable.png")
    region.reset()
    window.session.reset()


def shoot_live(window: MainWindow, out: Path) -> None:
    """A drag of k_psi caught mid-way on the Stable Region tab (1dof, Fz = 10 kN, 501 × 500),
    and the Stability tab's Modes view of the 2dof gear (e = 0.1325 m, Fz = 10 kN)."""
    app = QApplication.instance()
    region = window.tab("stable_region")
    window.tab_widget.setCurrentWidget(region)
    fz = window.session.value("Fz")
    window.session.set_value("Fz", 10000.0)
    region.form["V_n"].set_value(500)
    press_and_wait(region, region.routh_button)
    region.pick(0.13, 100.0)
    region.live.choice.set_value("k_psi")
    for u in (0.45, 0.4, 0.36):  # k_psi down to 100000 / 4^0.28 ≈ 68000 Nm/rad, held
        region.live.set_position(u, held=True)
        while region.loop.pending:
            app.processEvents()
    shoot(window, out / "stable_region_live.png")
    region.live.set_position(0.36, held=False)
    region.live.forget()
    region.reset()

    stability = window.tab("stability")
    window.tab_widget.setCurrentWidget(stability)
    stability.model_field.set_value("2dof")
    stability.point.set_values({"e": 0.1325})
    press_and_wait(stability, stability.modes_button)
    shoot(window, out / "stability_modes.png")
    stability.reset()
    window.session.set_value("Fz", fz)  # back to the defaults: closing must not ask to save


def shoot_many_runs(window: MainWindow, out: Path) -> None:
    """The Uncertainty tab (1dof, e = 0.1325 m, Fz = 10 kN, k_psi ±20 %, C_f_alpha ±10 %) and
    the Bifurcation tab's amplitude map (1dof, Fz = 10 kN, e 0.05…0.25 m × V 60…180 m/s)."""
    fz, e = window.session.value("Fz"), window.session.value("e")
    window.session.set_value("Fz", 10000.0)
    window.session.set_value("e", 0.1325)
    unc = window.tab("uncertainty")
    window.tab_widget.setCurrentWidget(unc)
    press_and_wait(unc, unc.run_button)
    shoot(window, out / "uncertainty.png")
    window.session.set_value("e", e)
    bif = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(bif)
    for axis, (lo, hi, n) in ((bif.amp_x, (0.05, 0.25, 60)), (bif.amp_y, (60.0, 180.0, 60))):
        axis.min.set_value(lo)
        axis.max.set_value(hi)
        axis.n.set_value(n)
    press_and_wait(bif, bif.amplitude_button)
    shoot(window, out / "amplitude_map.png")
    bif.reset()
    unc.reset()
    window.session.set_value("Fz", fz)
    for key in ("controller_1dof", "controller_2dof", "bifurcation"):
        window.tab(key).reset()  # (their e followed the session's there and back)


def shoot_test_data(window: MainWindow, out: Path) -> None:
    """The Test data tab: the three drum-run records of scripts/fit_example.py (1dof),
    k_psi, c_psi and sigma free, after Fit."""
    import subprocess

    tab = window.tab("test_data")
    window.tab_widget.setCurrentWidget(tab)
    with tempfile.TemporaryDirectory() as folder:
        subprocess.run([sys.executable, str(Path(__file__).with_name("fit_example.py")), folder],
                       check=True, capture_output=True)
        for V in (20, 40, 80):
            tab.add_records([Path(folder) / f"run_V{V}.csv"], {"V": float(V)})
        for name in ("k_psi", "c_psi", "sigma"):
            tab.free.checks[name].click()
        press_and_wait(tab, tab.fit_button)
        shoot(window, out / "test_data.png")


def window_size(text: str) -> tuple[int, int]:
    """``"1024x640"`` → (1024, 640)."""
    try:
        w, h = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 1024x640") from None
    if w < 200 or h < 200:
        raise argparse.ArgumentTypeError(f"{text!r}: at least 200x200")
    return w, h


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "screenshots")
    parser.add_argument("--size", type=window_size, default=SIZE, metavar="WxH",
                        help="window size in pixels (default %(default)s; the issue's small "
                             "screen is 1024x640)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as settings_dir:
        isolate_settings(settings_dir)
        window = create_main_window()
        window.resize(*args.size)
        window.show()

        window.tab_widget.setCurrentWidget(window.tab("parameters"))
        shoot(window, args.out / "parameters.png")

        region = window.tab("stable_region")
        window.tab_widget.setCurrentWidget(region)
        press_and_wait(region, region.routh_button)
        press_and_wait(region, region.eigen_button)
        region.pick(0.13, 100.0)  # inside the unstable island of the defaults
        shoot(window, args.out / "stable_region.png")

        stability = window.tab("stability")
        window.tab_widget.setCurrentWidget(stability)
        press_and_wait(stability, stability.run_button)
        shoot(window, args.out / "stability.png")

        for key in ("controller_1dof", "controller_2dof"):
            tab = window.tab(key)
            window.tab_widget.setCurrentWidget(tab)
            for view, suffix in (("roots", "_roots"), ("moment", "_moment"), ("start", "")):
                press_and_wait(tab, tab.view_buttons[view])
                shoot(window, args.out / f"{key}{suffix}.png")

        shoot_controllers_beyond_the_thesis(window, args.out)
        shoot_analyses_beyond_the_thesis(window, args.out)
        shoot_models(window, args.out)
        shoot_live(window, args.out)
        shoot_many_runs(window, args.out)
        shoot_test_data(window, args.out)

        window.shutdown()
        window.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
