"""Every tab's figures fit the window: at 1024×640 and at 1280×860, after drawing, no title,
axis label or tick label leaves the canvas, the labels of neighbouring axes do not overlap,
no legend covers a plotted curve, marker or map, nor any label, and a plot's own text labels
(a root locus's mode names, its critical speeds) overlap neither each other nor the markers.

The checks read matplotlib's renderer (``get_window_extent`` of every text and legend,
the display coordinates of every plotted point), so they see what the user sees.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.text import Text
from matplotlib.transforms import Bbox
from PySide6.QtWidgets import QApplication

from lagesh.gui import MainWindow
from lagesh.gui.tabs import AnalysisTab

SIZES = [(1024, 640), (1280, 860)]
#: Pixels a box may poke out of the canvas or into another (anti-aliasing, rounding).
SLACK = 1.5


def _shrunk(b: Bbox, by: float = SLACK) -> Bbox:
    return Bbox.from_extents(b.x0 + by, b.y0 + by, b.x1 - by, b.y1 - by)


def _overlap(a: Bbox, b: Bbox) -> bool:
    a, b = _shrunk(a), _shrunk(b)
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _shown(t: Text) -> bool:
    return t.get_visible() and bool(t.get_text().strip()) and t.get_alpha() != 0


def _furniture(ax: Axes, renderer) -> list[tuple[str, Bbox]]:  # type: ignore[no-untyped-def]
    """(name, box) of the axes' title, axis labels and tick labels as drawn."""
    out: list[tuple[str, Bbox]] = []
    for where, t in (("title", ax.title), ("left title", ax._left_title),
                     ("right title", ax._right_title),
                     ("x label", ax.xaxis.label), ("y label", ax.yaxis.label)):
        if _shown(t):
            out.append((f"{where} {t.get_text()[:40]!r}", t.get_window_extent(renderer)))
    for axis, name in ((ax.xaxis, "x tick"), (ax.yaxis, "y tick")):
        for tick in axis.get_major_ticks() + axis.get_minor_ticks():
            for t in (tick.label1, tick.label2):
                if _shown(t) and tick.get_visible():
                    box = t.get_window_extent(renderer)
                    # ticks outside the view are not drawn
                    loc = tick.get_loc()
                    lo, hi = sorted(axis.get_view_interval())
                    if loc is not None and lo - 1e-9 * abs(hi - lo) <= loc <= hi + 1e-9 * abs(hi - lo):
                        out.append((f"{name} {t.get_text()!r}", box))
    return out


def _points(artist, renderer) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Display coordinates of a data artist's points (a curve densely sampled)."""
    if isinstance(artist, Line2D):
        xy = artist.get_xydata()
        if xy is None or len(xy) == 0:
            return np.empty((0, 2))
        pts = artist.get_transform().transform(np.asarray(xy, dtype=float))
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if artist.get_linestyle() not in ("None", "none", "", " ") and len(pts) > 1:
            # points every 2 px along each segment, so that a segment crossing a box counts
            seg = np.diff(pts, axis=0)
            steps = np.maximum(1, (np.hypot(*seg.T) / 2).astype(int))
            steps = np.minimum(steps, 2000)
            parts = [pts[:-1][i] + seg[i] * np.linspace(0, 1, s, endpoint=False)[:, None]
                     for i, s in enumerate(steps)]
            pts = np.vstack([*parts, pts[-1:]])
        return pts
    if isinstance(artist, PathCollection):
        offsets = artist.get_offsets()
        if len(offsets) == 0:
            return np.empty((0, 2))
        pts = artist.get_offset_transform().transform(np.asarray(offsets, dtype=float))
        return pts[np.all(np.isfinite(pts), axis=1)]
    return np.empty((0, 2))


def _data_artists(ax: Axes) -> Iterator[tuple[str, object]]:
    for line in ax.lines:
        # (axvline/axhline span the axes in one coordinate: grid-like, not data)
        if line.get_visible() and line.get_transform() == ax.transData:
            yield f"curve {line.get_label()!r}", line
    for coll in ax.collections:
        if isinstance(coll, PathCollection) and coll.get_visible():
            yield f"markers {coll.get_label()!r}", coll


def _in_box(pts: np.ndarray, box: Bbox) -> bool:
    b = _shrunk(box)
    if len(pts) == 0:
        return False
    inside = (pts[:, 0] > b.x0) & (pts[:, 0] < b.x1) & (pts[:, 1] > b.y0) & (pts[:, 1] < b.y1)
    return bool(inside.any())


def _clipped(pts: np.ndarray, ax: Axes) -> np.ndarray:
    """The points inside the axes (the rest are not drawn)."""
    b = ax.get_window_extent()
    keep = (pts[:, 0] >= b.x0) & (pts[:, 0] <= b.x1) & (pts[:, 1] >= b.y0) & (pts[:, 1] <= b.y1)
    return pts[keep]


def layout_problems(fig: Figure) -> list[str]:
    """Everything drawn out of place in ``fig`` (as it is now drawn)."""
    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)  # (a figure of the CLI's, on no canvas yet)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    canvas = fig.bbox
    problems: list[str] = []
    axes = [ax for ax in fig.axes if ax.get_visible()]
    # 1. Inside the canvas: the figure's titles and legends, every axes' labels and ticks.
    boxes: list[tuple[int, str, Bbox]] = []  # (axes index or -1, name, box)
    for t in (fig._suptitle, fig._supxlabel, fig._supylabel):
        if t is not None and _shown(t):
            boxes.append((-1, f"figure title {t.get_text()[:40]!r}", t.get_window_extent(renderer)))
    for i, ax in enumerate(axes):
        for name, box in _furniture(ax, renderer):
            boxes.append((i, name, box))
    legends: list[tuple[int, Legend]] = [(-1, lg) for lg in fig.legends if lg.get_visible()]
    legends += [(i, ax.get_legend()) for i, ax in enumerate(axes)
                if ax.get_legend() is not None and ax.get_legend().get_visible()]
    for owner, lg in legends:
        boxes.append((owner, "legend", lg.get_window_extent(renderer)))
    for owner, name, box in boxes:
        if (box.x0 < canvas.x0 - SLACK or box.y0 < canvas.y0 - SLACK
                or box.x1 > canvas.x1 + SLACK or box.y1 > canvas.y1 + SLACK):
            problems.append(f"{name} (axes {owner}) leaves the canvas: {box.extents.round()} "
                            f"not in {canvas.extents.round()}")
    # 2. Labels of different axes (and legends against any label) do not overlap.
    for k, (i, a_name, a) in enumerate(boxes):
        for j, b_name, b in boxes[k + 1:]:
            if "tick" in a_name and "tick" in b_name and i == j and a_name[0] != b_name[0]:
                continue  # (an x and a y tick label at the axes' corner: apart in fact)
            if i == j and "legend" not in (a_name, b_name) and "title" not in a_name + b_name:
                continue
            if _overlap(a, b):
                problems.append(f"{a_name} (axes {i}) overlaps {b_name} (axes {j})")
    # 3. No legend over plotted data (curves, markers, images) of any axes.
    for owner, lg in legends:
        box = lg.get_window_extent(renderer)
        for i, ax in enumerate(axes):
            for name, artist in _data_artists(ax):
                if _in_box(_clipped(_points(artist, renderer), ax), box):
                    problems.append(f"legend of axes {owner} covers {name} of axes {i}")
            for im in ax.images:
                if isinstance(im, AxesImage) and im.get_visible() and \
                        _overlap(im.get_window_extent(renderer), box):
                    problems.append(f"legend of axes {owner} covers the image of axes {i}")
    # 4. A plot's own text labels: inside the canvas, apart, and off the markers.
    for i, ax in enumerate(axes):
        texts = [t for t in ax.texts if _shown(t)]
        tboxes = [(t.get_text()[:30], t.get_window_extent(renderer)) for t in texts]
        for k, (a_name, a) in enumerate(tboxes):
            if not canvas.contains(a.x0 + SLACK, a.y0 + SLACK) or \
                    not canvas.contains(a.x1 - SLACK, a.y1 - SLACK):
                problems.append(f"text {a_name!r} of axes {i} leaves the canvas")
            for b_name, b in tboxes[k + 1:]:
                if _overlap(a, b):
                    problems.append(f"text {a_name!r} overlaps text {b_name!r} in axes {i}")
            for _, lg in legends:
                if _overlap(a, lg.get_window_extent(renderer)):
                    problems.append(f"text {a_name!r} of axes {i} is under a legend")
            for name, artist in _data_artists(ax):
                if isinstance(artist, Line2D) and artist.get_marker() in (None, "None", "none", ""):
                    continue
                if isinstance(artist, Line2D):
                    pts = artist.get_transform().transform(
                        np.asarray(artist.get_xydata(), dtype=float))
                else:
                    pts = _points(artist, renderer)
                if len(pts) <= 50 and _in_box(_clipped(pts, ax), a):
                    problems.append(f"text {a_name!r} of axes {i} covers a marker of {name}")
    return problems


def assert_fits(tab: AnalysisTab, what: str) -> None:
    """``tab``: anything with a ``plot`` (a tab, the cycle dialog)."""
    for _ in range(3):
        QApplication.instance().processEvents()
    problems = layout_problems(tab.plot.figure)
    size = tab.plot.canvas.width(), tab.plot.canvas.height()
    name = getattr(tab, "title", type(tab).__name__)
    assert not problems, f"{name}, {what}, canvas {size}:\n  " + "\n  ".join(problems)


@pytest.fixture(params=SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def sized(request, window: MainWindow, qtbot) -> MainWindow:  # type: ignore[no-untyped-def]
    window.resize(*request.param)
    qtbot.waitUntil(lambda: (window.width(), window.height()) == request.param, timeout=5000)
    return window


def show(window: MainWindow, key: str) -> AnalysisTab:
    tab = window.tab(key)
    window.tab_widget.setCurrentWidget(tab)
    QApplication.instance().processEvents()
    return tab


def test_the_checks_see_a_legend_over_a_curve_and_a_clipped_title() -> None:
    """The checks can fail: a legend in the middle of a curve, a title wider than the figure."""
    from lagesh.plotting.figures import new_figure

    fig = new_figure(4, 3)
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="diagonal")
    ax.legend(loc="center")
    problems = layout_problems(fig)
    assert any("covers curve 'diagonal'" in p for p in problems), problems
    fig = new_figure(4, 3)
    fig.add_subplot().set_title("a title far wider than a figure four inches wide " * 2)
    assert any("leaves the canvas" in p for p in layout_problems(fig))
    fig = new_figure(4, 3)
    a, b = fig.subplots(1, 2)
    a.set_ylabel("left")
    b.set_ylabel("a y label that reaches into the left axes " * 2, rotation=0)
    assert any("overlaps" in p for p in layout_problems(fig))


@pytest.mark.parametrize("width", [60, 90, 120, 160, 200, 260])
def test_titles_wrap_between_numbers_never_inside_one(width: float) -> None:
    """A number keeps its unit, an item its value: "+0.0191 1/s", "0.5 %", "k_psi = 100000"."""
    from lagesh.plotting.figures import wrap_text

    text = ("open loop unstable (largest real part +0.0191 1/s), closed loop stable; start "
            "ψ0 = 0.1 rad, settled to 0.5 %; stable 76.45 % (-12.2 % vs k_psi = 100000)")
    lines = wrap_text(text, width, 9).split("\n")
    assert len(lines) > 1
    joined = "\n".join(lines)
    for whole in ("+0.0191 1/s", "0.5 %", "76.45 %", "-12.2 %", "k_psi = 100000", "0.1 rad"):
        assert whole in joined, (whole, lines)


def test_stable_region(qtbot, ui, sized: MainWindow) -> None:
    tab = show(sized, "stable_region")
    tab.form["e_n"].set_value(101)
    tab.form["V_n"].set_value(80)
    ui.press(tab, tab.routh_button)
    assert_fits(tab, "Routh–Hurwitz map")
    ui.press(tab, tab.eigen_button)
    tab.pick(0.13, 100.0)
    assert_fits(tab, "eigenvalue map with its boundary and a clicked point")
    exact = tab.plot.figure.axes[0].get_window_extent().extents
    tab.live.choice.set_value("k_psi")
    for u in (0.45, 0.4):
        tab.live.set_position(u, held=True)
        qtbot.waitUntil(lambda: not tab.loop.pending, timeout=20_000)
    assert_fits(tab, "live preview")
    # The preview's headline and caption take the exact map's title lines: the map stays put.
    live = tab.plot.figure.axes[0].get_window_extent().extents
    assert np.abs(live - exact).max() <= 6, (exact, live)
    tab.live.set_position(0.4, held=False)
    tab.live.forget()
    tab.reset()


def test_stable_region_bistable(qtbot, ui, sized: MainWindow) -> None:
    sized.session.set_model("1dof-friction")
    sized.session.set_value("Fz", 10000.0)
    sized.session.set_value("M_f", 2.0)
    tab = show(sized, "stable_region")
    tab.model_field.set_value("1dof-friction")
    tab.form["e_n"].set_value(41)
    tab.form["V_n"].set_value(40)
    ui.press(tab, tab.routh_button)
    ui.press(tab, tab.bistable_button, timeout=300_000)
    assert_fits(tab, "bistable region")
    tab.reset()
    sized.session.reset()


def test_stability(qtbot, ui, sized: MainWindow) -> None:
    tab = show(sized, "stability")
    ui.press(tab, tab.run_button)
    assert_fits(tab, "time history")
    tab.live.choice.set_value("k_psi")  # a live frame freezes the layout …
    tab.live.set_position(0.1, held=True)
    qtbot.waitUntil(lambda: not tab.loop.pending, timeout=20_000)
    assert_fits(tab, "time history, live frame")
    ui.type_into(tab.psi0_field, "0.2")  # … and the out-of-date note takes height from it
    qtbot.waitUntil(tab.stale_note.isVisible, timeout=5000)
    assert_fits(tab, "time history, out of date after a live frame")
    for u in (0.15, 0.2):  # frames after the new layout: the y labels stay on the figure
        tab.live.set_position(u, held=True)
        qtbot.waitUntil(lambda: not tab.loop.pending, timeout=20_000)
    assert_fits(tab, "time history, live frames after the out-of-date note")
    for ax in tab.plot.figure.axes:
        assert ax.get_ylabel()
        assert ax.yaxis.label.get_window_extent().x1 < ax.get_window_extent().x0
    tab.live.set_position(0.2, held=False)
    tab.live.forget()
    qtbot.waitUntil(lambda: not tab.runner.busy and not tab.loop.pending, timeout=30_000)
    tab.model_field.set_value("2dof")
    tab.point.set_values({"e": 0.1325, "Fz": 10000.0})
    ui.press(tab, tab.modes_button)
    assert_fits(tab, "modes of the 2-DOF gear")
    tab.reset()


@pytest.mark.parametrize("key", ["controller_1dof", "controller_2dof"])
def test_controller_views(qtbot, ui, sized: MainWindow, key: str) -> None:
    tab = show(sized, key)
    for view in ("start", "roots", "moment"):
        ui.press(tab, tab.view_buttons[view])
        assert_fits(tab, f"LQR, {view}")
    tab.type_field.set_value("pid")
    ui.press(tab, tab.view_buttons["start"])
    assert_fits(tab, "PID, start")
    tab.type_field.set_value("place")
    ui.press(tab, tab.view_buttons["roots"])
    assert_fits(tab, "pole placement, roots")
    tab.reset()


def test_controller_compare_and_envelope(qtbot, ui, sized: MainWindow) -> None:
    tab = show(sized, "controller_1dof")
    tab.moment_limit_field.set_value(2000.0)
    ui.press(tab, tab.compare_button)
    assert_fits(tab, "compare")
    tab.moment_limit_field.set_value(3500.0)
    tab.envelope_inputs.plane_field.set_value("V-Fz")
    ui.press(tab, tab.envelope_button, timeout=120_000)
    assert_fits(tab, "envelope")
    (star,) = [line for line in tab.plot.figure.axes[0].lines if line.get_marker() == "*"]
    tab.live.choice.set_value("k_psi")
    for u in (0.45, 0.42, 0.4):
        tab.live.set_position(u, held=True)
        qtbot.waitUntil(lambda: not tab.loop.pending, timeout=30_000)
        # The design point's star is drawn over each frame's pixels (white, as on the exact
        # map), not hidden under them.
        ax = tab.plot.figure.axes[0]
        x, y = ax.transData.transform(star.get_xydata()[0])
        pixels = np.asarray(tab.plot.canvas.buffer_rgba())
        centre = pixels[int(round(pixels.shape[0] - y)), int(round(x))][:3]
        assert tuple(centre) == (255, 255, 255), f"frame at {u}: {centre}"
    assert_fits(tab, "envelope preview")
    tab.live.set_position(0.45, held=False)
    tab.live.forget()
    qtbot.waitUntil(lambda: not tab.runner.busy and not tab.loop.pending, timeout=120_000)
    tab.reset()


def test_study(qtbot, ui, sized: MainWindow) -> None:
    sized.session.set_value("Fz", 10000.0)
    tab = show(sized, "study")
    tab.x_axis.n.set_value(51)
    tab.y_axis.n.set_value(40)
    ui.press(tab, tab.run_button)
    assert_fits(tab, "four maps")
    tab.reset()
    sized.session.reset()


def test_bifurcation(qtbot, ui, sized: MainWindow) -> None:
    sized.session.set_value("Fz", 10000.0)
    tab = show(sized, "bifurcation")
    tab.point.set_values({"e": 0.1325})
    for field, value in ((tab.sweep.min, 1.0), (tab.sweep.max, 200.0), (tab.sweep.n, 11)):
        field.set_value(value)
    ui.press(tab, tab.run_button, timeout=120_000)
    assert_fits(tab, "sweep")
    ui.press(tab, tab.continue_button, timeout=120_000)
    assert_fits(tab, "continued branches")
    branch = tab.continued.relevant_branches[0]
    tab.show_cycle(branch.points[len(branch.points) // 2])
    dialog = tab.cycle_dialog
    qtbot.waitExposed(dialog)
    assert_fits(dialog, "one cycle and its multipliers")
    dialog.close()
    for axis, (lo, hi, n) in ((tab.amp_x, (0.05, 0.25, 6)), (tab.amp_y, (60.0, 180.0, 6))):
        axis.min.set_value(lo)
        axis.max.set_value(hi)
        axis.n.set_value(n)
    ui.press(tab, tab.amplitude_button, timeout=120_000)
    assert_fits(tab, "amplitude map")
    tab.reset()
    sized.session.reset()


def test_uncertainty(qtbot, ui, sized: MainWindow) -> None:
    sized.session.set_value("Fz", 10000.0)
    sized.session.set_value("e", 0.1325)
    tab = show(sized, "uncertainty")
    tab.samples_field.set_value(64)
    tab.sweep.n.set_value(60)
    ui.press(tab, tab.run_button, timeout=120_000)
    assert_fits(tab, "robust sweep")
    tab.reset()
    sized.session.reset()
