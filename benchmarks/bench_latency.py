"""Latency of the window, offscreen: a parameter moved → the map drawn, and button → drawn.

Run: ``QT_QPA_PLATFORM=offscreen python benchmarks/bench_latency.py [MOVES]``
(default 60 moves per drag). The whole GUI is built as ``lagesh`` builds it;
the Stable Region tab draws a 501 × 500 V–e map, then the "Move a parameter"
slider drags k_psi over MOVES positions (each a slider move as a mouse drag
makes it). One move's latency runs from the slider's new position to the
frame on the canvas (computed, drawn and painted), with everything the event
loop does in between — the first frame (which takes the figure's bitmap)
included. Median and 95th percentile per model, with the points each frame
held (a frame too slow for its budget is drawn on every n-th point).

Then button → drawn: a press of Routh-Hurwitz / Eigenvalue until the map and
its exact boundary are on the canvas, median of 3, for the map drawn as an
image (now) and as a pcolormesh (how it was drawn before, substituted here
for the comparison), side by side in this run.

Target (issue 12): dragging k_psi redraws the 501 × 500 map with a median
under 100 ms and a 95th percentile under 200 ms.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from PySide6.QtCore import QCoreApplication, QSettings
from PySide6.QtWidgets import QApplication

import lagesh.gui.tabs.stable_region as stable_region_module
from lagesh.gui import create_main_window
from lagesh.plotting import maps as map_plots

GRID = {"e_n": 501, "V_n": 500}
MODELS = ("1dof", "2dof", "dst7")
TARGET_MEDIAN_S, TARGET_P95_S = 0.100, 0.200
TIMEOUT_S = 120.0


def wait(app: QApplication, done: Callable[[], bool]) -> None:
    t0 = time.perf_counter()
    while not done():
        app.processEvents()
        if time.perf_counter() - t0 > TIMEOUT_S:
            raise RuntimeError("timed out")


def press(app: QApplication, tab: Any, method: str) -> float:
    """Seconds from the press to the exact map drawn on the canvas."""
    drawn: list[bool] = []
    cid = tab.plot.canvas.mpl_connect("draw_event", lambda _e: drawn.append(True))
    shown: list[bool] = []
    tab.resultShown.connect(lambda _r: shown.append(True))
    button = tab.routh_button if method == "routh" else tab.eigen_button
    t0 = time.perf_counter()
    button.click()
    wait(app, lambda: bool(shown))
    drawn.clear()
    wait(app, lambda: bool(drawn))
    t = time.perf_counter() - t0
    tab.plot.canvas.mpl_disconnect(cid)
    tab.resultShown.disconnect()
    return t


def drag(app: QApplication, tab: Any, moves: int) -> tuple[list[float], list[int]]:
    """Latency of each move of a drag of k_psi, and the points of each frame."""
    tab.live.choice.set_value("k_psi")
    latencies, points = [], []
    painted: list[bool] = []
    tab.plot.canvas.installEventFilter(_PaintSpy(painted))
    for u in np.linspace(0.5, 0.8, moves + 1)[1:]:  # (0.5 is where it starts)
        painted.clear()
        t0 = time.perf_counter()
        tab.live.set_position(float(u), held=True)
        wait(app, lambda: not tab.loop.pending and bool(painted))
        latencies.append(time.perf_counter() - t0)
        points.append(tab.result.n_points)
    shown: list[bool] = []
    tab.resultShown.connect(lambda _r: shown.append(True))
    tab.live.set_position(0.8, held=False)  # release: the exact map
    wait(app, lambda: bool(shown))
    tab.resultShown.disconnect()
    return latencies, points


class _PaintSpy:
    """Notes every paint of the canvas (the frame reached the screen buffer)."""

    def __new__(cls, flag: list[bool]) -> Any:
        from PySide6.QtCore import QEvent, QObject

        class Spy(QObject):
            def eventFilter(self, _obj: Any, event: Any) -> bool:
                if event.type() == QEvent.Type.Paint:
                    flag.append(True)
                return False

        spy = Spy()
        _KEEP.append(spy)
        return spy


_KEEP: list[Any] = []


def pcolormesh_map(ax: Any, result: Any, bistable: Any = None, *, edges: bool = False) -> Any:
    """The map drawn as before: a QuadMesh of every cell (for the before/after comparison);
    the Plot of :func:`~lagesh.plotting.maps.draw_stability_map` without its image."""
    plot = map_plots.draw_stability_map(ax, result, bistable, edges=edges)
    image = plot.image
    codes = image.get_array()
    image.remove()
    ax.pcolormesh(result.x_values, result.y_values, codes,
                  cmap=ListedColormap(map_plots.MAP_COLORS), vmin=-0.5,
                  vmax=len(map_plots.MAP_COLORS) - 0.5, shading="nearest", rasterized=True)
    return replace(plot, images=())


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q))


def main(argv: list[str]) -> int:
    moves = int(argv[0]) if argv else 60
    with tempfile.TemporaryDirectory() as folder:
        QSettings.setDefaultFormat(QSettings.Format.IniFormat)
        QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, folder)
        QCoreApplication.setOrganizationName("LaGeSh-bench")
        window = create_main_window()
        window.resize(1280, 860)
        window.show()
        app = QApplication.instance()
        assert isinstance(app, QApplication)
        tab = window.tab("stable_region")
        window.tab_widget.setCurrentWidget(tab)
        for key, value in GRID.items():
            tab.form[key].set_value(value)
        print(f"LaGeSh window latency (offscreen, {window.width()} × {window.height()}), "
              f"V–e map 501 × 500 = 250,500 points\n")
        print("Drag k_psi (log slider), one frame per move:")
        print(f"{'model':<6} {'moves':>5} {'median':>9} {'p95':>9} {'max':>9} "
              f"{'points/frame (median)':>22}  target")
        ok = True
        for model in MODELS:
            window.session.set_model(model)
            tab.model_field.set_value(model)
            tab.plane_field.set_value("V-e")
            for key, value in GRID.items():
                tab.form[key].set_value(value)
            press(app, tab, "routh")
            lat, pts = drag(app, tab, moves)
            med, p95 = statistics.median(lat), pct(lat, 95)
            verdict = ""
            if model == "1dof":
                met = med < TARGET_MEDIAN_S and p95 < TARGET_P95_S
                ok &= met
                verdict = f"median < 100 ms, p95 < 200 ms: {'met' if met else 'MISSED'}"
            print(f"{model:<6} {len(lat):>5} {med * 1e3:>7.1f} ms {p95 * 1e3:>6.1f} ms "
                  f"{max(lat) * 1e3:>6.1f} ms {int(statistics.median(pts)):>22,}  {verdict}")
            tab.live.forget()

        print("\nButton → map and exact boundary drawn (median of 3):")
        print(f"{'model':<6} {'method':<14} {'image (now)':>12} {'pcolormesh (before)':>20} "
              f"{'ratio':>7}")
        for model in ("1dof", "2dof"):
            window.session.set_model(model)
            tab.model_field.set_value(model)
            for key, value in GRID.items():
                tab.form[key].set_value(value)
            for method in ("routh", "eigen"):
                now = statistics.median(press(app, tab, method) for _ in range(3))
                stable_region_module.draw_stability_map = pcolormesh_map  # type: ignore[assignment]
                try:
                    before = statistics.median(press(app, tab, method) for _ in range(3))
                finally:
                    stable_region_module.draw_stability_map = map_plots.draw_stability_map
                print(f"{model:<6} {method:<14} {now * 1e3:>9.0f} ms {before * 1e3:>17.0f} ms "
                      f"{before / now:>6.2f}×")
        window.session.reset()
        tab.reset()

    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
