"""Every mode against a swept parameter: damping, frequency and the root locus (the V–g plot).

Every draw function draws a :class:`~lagesh.analysis.stability.mode_tracks.ModeSweep`
onto Axes it is given, never touches pyplot, and returns the
:class:`~lagesh.plotting.plot.Plot` of what it drew; :func:`draw_mode_sweep` lays
the three panels out in a Figure (the CLI's ``--png``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.axis import XAxis, YAxis
from matplotlib.collections import PathCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from lagesh.analysis.stability.mode_tracks import ModeSweep, ModeTrack
from lagesh.plotting.figures import (
    CRITICAL_COLOR,
    UNSTABLE_COLOR,
    asinh_ticks,
    axis_label,
    fixed_caption,
    legend_columns,
    set_suptitle,
    set_title,
)
from lagesh.plotting.plot import Plot, drawn, existing

#: One colour per mode, in the order of the sweep's tracks (least damped first).
MODE_COLORS = ("#1F77B4", "#D62728", "#2CA02C", "#9467BD", "#8C564B", "#E377C2", "#7F7F7F",
               "#BCBD22", "#17BECF", "#FF7F0E")
PARAMETER_CMAP = "viridis"
UNSTABLE_LABEL = "unstable side (the mode grows)"
#: Labels of stability changes closer than this fraction of the axis are staggered.
LABEL_GAP = 0.08
#: Labels of stability changes are drawn over the curves and the legend, on a light box.
LABEL_BOX = {"boxstyle": "square,pad=0.15", "fc": "w", "ec": "none", "alpha": 0.85}
#: The damping axis is linear within about ±ZETA_LINEAR and logarithmic beyond (an asinh
#: scale, which has no kink): the small
#: damping that decides shimmy (|ζ| ~ 0.01) stays readable beside the heavily damped
#: low-speed end (ζ ~ 0.5).
ZETA_LINEAR = 0.02
ZETA_TICKS = (-1.0, -0.5, -0.2, -0.1, -0.05, -0.02, -0.01, 0.0, 0.01, 0.02, 0.05, 0.1, 0.2,
              0.5, 1.0)
#: The root locus's real axis is linear within about ±RE_LINEAR (1/s) and logarithmic beyond, so
#: that the poles near the axis are not squeezed by a fast tyre pole (−700 1/s).
RE_LINEAR = 5.0
RE_TICKS = (-3000.0, -1000.0, -300.0, -100.0, -30.0, -10.0, -3.0, 0.0, 3.0, 10.0, 30.0, 100.0,
            300.0, 1000.0)


def mode_color(result: ModeSweep, track: ModeTrack) -> str:
    """The colour of ``track`` in every panel."""
    return MODE_COLORS[result.tracks.index(track) % len(MODE_COLORS)]


def _ticks(axis: XAxis | YAxis, ticks: tuple[float, ...], lo: float, hi: float,
           linear_width: float) -> None:
    """Fixed, plainly written ticks within [lo, hi] on an asinh axis, as many as stay apart
    at the axes' size."""
    which = "x" if isinstance(axis, XAxis) else "y"
    axis.set_ticks(asinh_ticks(axis.axes, which, list(ticks), linear_width, lo, hi))
    axis.set_major_formatter("{x:g}")
    axis.set_minor_locator(NullLocator())


def _oscillatory(track: ModeTrack, values: np.ndarray) -> np.ndarray:
    """``values`` where the track is a pair, nan elsewhere (a gap in the line)."""
    return np.where(track.oscillatory, values, np.nan)


def _mark_changes(ax: Axes, result: ModeSweep, *, label: bool) -> None:
    """Dashed vertical lines at the exact stability changes, labelled with value and mode
    (a label close to the previous one is set lower, so that the two stay legible)."""
    span = result.values[-1] - result.values[0]
    level, last = 0, -math.inf
    for k, c in enumerate(result.changes):
        ax.axvline(c.value, color=CRITICAL_COLOR, ls="--", lw=1.0,
                   label="stability change (exact)" if k == 0 and label else None)
        if not label:
            continue
        level = level + 1 if c.value - last < LABEL_GAP * span else 0
        last = c.value
        text = f"{c.value:.4g} {result.unit}"
        if c.kind == "hopf" and math.isfinite(c.frequency_hz):
            text += f"\n{c.frequency_hz:.1f} Hz"
        text += f"\n{c.mode or 'mode?'}"
        ax.annotate(text, (c.value, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(3, -3 - 30 * level), textcoords="offset points", va="top",
                    fontsize=7, color=CRITICAL_COLOR, zorder=6, bbox=LABEL_BOX)


def draw_damping(ax: Axes, result: ModeSweep, legend: bool = True) -> Plot:
    """Damping ratio ζ of every oscillatory mode against the parameter; ζ < 0 shaded."""
    before = existing(ax)
    v = result.values
    zs = []
    for t in result.tracks:
        z = _oscillatory(t, t.damping_ratio)
        if np.all(np.isnan(z)):
            continue
        zs.append(z)
        ax.plot(v, z, color=mode_color(result, t), lw=1.6, label=t.name)
    low = min([-0.5 * ZETA_LINEAR] + [1.3 * float(np.nanmin(z)) for z in zs])
    high = min(1.05, max([2 * ZETA_LINEAR] + [1.3 * float(np.nanmax(z)) for z in zs]))
    ax.set_yscale("asinh", linear_width=ZETA_LINEAR)
    _ticks(ax.yaxis, ZETA_TICKS, low, high, ZETA_LINEAR)
    ax.axhspan(-2.0, 0, color=UNSTABLE_COLOR, alpha=0.15, lw=0, label="ζ < 0: " + UNSTABLE_LABEL)
    ax.axhline(0, color="k", lw=0.8)
    _mark_changes(ax, result, label=True)
    ax.set_xlim(v[0], v[-1])
    ax.set_ylim(low, high)
    ax.set_ylabel("damping ratio ζ", fontsize=8)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize=8, framealpha=0.9)
    return drawn([ax], before)


def draw_frequency(ax: Axes, result: ModeSweep) -> Plot:
    """Damped frequency |Im λ|/2π of every oscillatory mode against the parameter."""
    before = existing(ax)
    v = result.values
    for t in result.tracks:
        f = _oscillatory(t, t.frequency_hz)
        if np.all(np.isnan(f)):
            continue
        ax.plot(v, f, color=mode_color(result, t), lw=1.6, label=t.name)
    _mark_changes(ax, result, label=False)
    for c in result.changes:
        if c.kind == "hopf" and math.isfinite(c.frequency_hz):
            ax.plot(c.value, c.frequency_hz, "o", mfc="w", mec="k", ms=6, zorder=5)
    ax.set_xlim(v[0], v[-1])
    ax.set_xlabel(axis_label(result.name, result.model))
    ax.set_ylabel("|Im λ|/2π (Hz)", fontsize=8)
    ax.grid(True, alpha=0.3)
    return drawn([ax], before)


def draw_root_locus(ax: Axes, result: ModeSweep, legend: bool = True) -> Plot:
    """Every mode's pole in the upper half-plane, coloured by the parameter; Re λ > 0 shaded.

    Real poles lie on the real axis. The poles are scatters among the Plot's
    artists (:func:`draw_mode_sweep` adds a colour bar of the parameter).
    """
    before = existing(ax)
    _root_locus(ax, result, legend)
    return drawn([ax], before)


def _root_locus(ax: Axes, result: ModeSweep, legend: bool) -> PathCollection | None:
    """Draw :func:`draw_root_locus`'s picture; the last scatter of poles (for a colour bar),
    or None if nothing could be drawn."""
    v = result.values
    norm = Normalize(v[0], v[-1])
    cmap = colormaps[PARAMETER_CMAP]
    points = None
    for t in result.tracks:
        ok = t.exists
        if not np.any(ok):
            continue
        ax.plot(t.real, t.poles.imag, color=mode_color(result, t), lw=1.0, alpha=0.8,
                label=t.name)
        points = ax.scatter(t.real[ok], t.poles.imag[ok], c=v[ok], cmap=cmap, norm=norm, s=7,
                            zorder=3, linewidths=0)
        k = int(np.flatnonzero(ok)[0])  # the name at the start of the sweep
        ax.annotate(t.name, (t.real[k], t.poles.imag[k]), xytext=(-4, 6),
                    textcoords="offset points", ha="right", fontsize=8,
                    color=mode_color(result, t))
    ax.set_xscale("asinh", linear_width=RE_LINEAR)
    ax.axvline(0, color="k", lw=0.8)
    right = max([RE_LINEAR] + [float(np.nanmax(t.real)) for t in result.tracks
                               if np.any(t.exists)])
    ax.axvspan(0, 2 * right, color=UNSTABLE_COLOR, alpha=0.15, lw=0,
               label="Re λ > 0: " + UNSTABLE_LABEL)
    ax.set_xlim(right=1.5 * right)
    _ticks(ax.xaxis, RE_TICKS, *ax.get_xlim(), RE_LINEAR)
    top = max([1.0] + [float(np.nanmax(t.poles.imag)) for t in result.tracks
                       if np.any(t.exists)])
    # Each stability change: a star on the imaginary axis, its value to the left of it (the
    # stars all lie on Re λ = 0, so no label covers one); labels of close crossings are
    # stacked upwards a label's height apart, so that they stay legible.
    level, last = 0, -math.inf
    fig = ax.get_figure()
    height_pt = ax.get_position().height * fig.get_figheight() * 72 if fig is not None else 300.0
    for c in sorted(result.changes, key=lambda c: c.frequency_hz if c.kind == "hopf" else 0):
        w = 2 * np.pi * c.frequency_hz if c.kind == "hopf" else 0.0
        close = (w - last) / max(top, 1e-12) * height_pt < 14.0 * (level + 1)
        level = level + 1 if close else 0
        last = w if not close else last
        ax.plot(0, w, "*", color="k", ms=10, zorder=6)
        ax.annotate(f"{result.name} = {c.value:.4g} {result.unit}", (0, w),
                    xytext=(-8, 14 * level), textcoords="offset points", fontsize=7,
                    ha="right", va="bottom" if level else "center",
                    color=CRITICAL_COLOR, zorder=6, bbox=LABEL_BOX)
    ax.set_ylim(bottom=-0.03 * max(1.0, ax.get_ylim()[1]))
    ax.set_xlabel(f"real part Re λ (1/s)\nlog beyond ±{RE_LINEAR:g}", fontsize=9)
    ax.set_ylabel("imaginary part Im λ (rad/s)")
    sec = ax.secondary_yaxis("right", functions=(lambda w: w / (2 * np.pi),
                                                 lambda f: 2 * np.pi * f))
    sec.set_ylabel("frequency (Hz)")
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    return points


def draw_mode_sweep(fig: Figure, result: ModeSweep) -> Plot:
    """The three panels: damping (top left), frequency (bottom left, same parameter axis)
    and the root locus with its colour bar (right): the Plot's Axes are (damping,
    frequency, locus), its legend the figure's, under the panels."""
    grid = fig.add_gridspec(2, 2, width_ratios=(1.15, 1))
    damping = fig.add_subplot(grid[0, 0])
    frequency = fig.add_subplot(grid[1, 0], sharex=damping)
    locus = fig.add_subplot(grid[:, 1])
    draw_damping(damping, result, legend=False)
    draw_frequency(frequency, result)
    damping.tick_params(labelbottom=False)
    points = _root_locus(locus, result, legend=False)
    bar = None
    if points is not None:
        bar = fig.colorbar(points, ax=locus, label=axis_label(result.name, result.model), pad=0.1)
    _titles(fig, [damping, frequency, locus], result)
    # One legend for the three panels, under them: inside a panel it hides the crossings.
    handles: dict[str, Artist] = {}
    for ax in (damping, locus):
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    ncols = legend_columns(list(handles), 8, 0.96 * fig.get_figwidth() * 72, handle=2.0,
                           spacing=2.0)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center",
               ncols=ncols, fontsize=8, frameon=False)
    return drawn([damping, frequency, locus], colorbar=bar)


def _titles(fig: Figure, axes: Sequence[Axes], result: ModeSweep) -> None:
    # The caption wrapped to the figure's width (the GUI's canvas, or the --png size).
    set_suptitle(fig, f"{result.model.title} — every mode against {result.name}\n"
                 + fixed_caption(result.fixed, result.model, 8, width=400), fontsize=9)
    set_title(axes[0], f"damping ratio of each oscillatory mode (linear within "
                       f"±{ZETA_LINEAR:g}, log beyond) and its damped frequency", fontsize=9)
    set_title(axes[2], f"root locus (upper half-plane; colour: {result.name})", fontsize=9)


def redraw_mode_sweep(plot: Plot, result: ModeSweep) -> Plot:
    """Draw ``result`` again into the panels of the ``plot`` :func:`draw_mode_sweep` made
    (same parameter and range: the colour bar holds), for a live frame: the layout stays,
    the contents are new — and so is the Plot of them returned (with the figure's legend
    and colour bar, which stay)."""
    axes = plot.axes
    damping, frequency, locus = axes
    for ax in axes:
        ax.clear()
    draw_damping(damping, result, legend=False)
    draw_frequency(frequency, result)
    damping.tick_params(labelbottom=False)
    _root_locus(locus, result, legend=False)  # (the figure's legend stays)
    fig = locus.get_figure()
    assert isinstance(fig, Figure)
    _titles(fig, axes, result)
    return replace(drawn(list(axes)), colorbar=plot.colorbar)


#: Width and height (inches) of the figure :func:`draw_mode_sweep` fills.
MODE_SWEEP_SIZE = (13.0, 7.5)
