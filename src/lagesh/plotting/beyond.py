"""Plots of the beyond-the-thesis analyses: exact boundaries, studies, bifurcation diagrams.

Like :mod:`lagesh.plotting.thesis`, every function draws a core result onto
Axes (or into a Figure) it is given and never touches pyplot.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from lagesh.analysis.boundary import StabilityBoundary
from lagesh.analysis.limit_cycle import Bifurcation, LimitCycle
from lagesh.analysis.study import ParameterStudy
from lagesh.models import MODEL_TITLES, SPECS
from lagesh.plotting.thesis import (
    METHOD_TITLES,
    STABLE_COLOR,
    UNSTABLE_COLOR,
    axis_label,
    fixed_caption,
)

#: Curve colours by kind (dark, so they read on both map colours).
KIND_COLORS = {"hopf": "#1B1B1B", "divergence": "#7B2CBF"}
KIND_TITLES = {"hopf": "Hopf boundary (exact)", "divergence": "divergence boundary (exact)"}
MODE_TITLES = {"hopf": "Hopf crossing of a further mode (already unstable)",
               "divergence": "divergence of a further root (already unstable)"}
CYCLE_COLOR = "#1F77B4"
UNSETTLED_COLOR = "#D62728"
CRITICAL_COLOR = "0.35"


def _merge_legend(ax: Axes, handles: list[Line2D], labels: list[str]) -> None:
    """Add entries to the Axes' legend, keeping any entries already there."""
    old = ax.get_legend()
    if old is not None:
        handles = list(old.legend_handles) + handles  # type: ignore[arg-type]
        labels = [t.get_text() for t in old.get_texts()] + labels
    ax.legend(handles=handles, labels=labels, loc="upper right", framealpha=0.9, fontsize=8)


def draw_boundaries(ax: Axes, boundary: StabilityBoundary, *, legend: bool = True) -> None:
    """Draw the exact boundary curves, one legend entry per kind present.

    Solid: the stable region's edge (Hopf, with its frequency range, or
    divergence). Dotted: a further mode crossing the axis inside an already
    unstable region.
    """
    handles: list[Line2D] = []
    labels: list[str] = []
    for kind in ("hopf", "divergence"):
        for bordering in (True, False):
            curves = boundary.select(kind, bordering)
            if not curves:
                continue
            style = {"color": KIND_COLORS[kind], "lw": 1.6 if bordering else 1.0,
                     "ls": "-" if bordering else ":"}
            for c in curves:
                ax.plot(c.x, c.y, **style)
            label = KIND_TITLES[kind] if bordering else MODE_TITLES[kind]
            if kind == "hopf":
                f = np.concatenate([c.frequency_hz for c in curves])
                f = f[np.isfinite(f)]
                if f.size:
                    label += f", {f.min():.0f}–{f.max():.0f} Hz" if f.max() - f.min() >= 0.5 \
                        else f", {f.mean():.0f} Hz"
            handles.append(Line2D([], [], **style))
            labels.append(label)
    if legend and handles:
        _merge_legend(ax, handles, labels)


def study_layout(result: ParameterStudy) -> tuple[int, int]:
    """(rows, columns) of small maps: the table's shape, or a near-square grid for one column."""
    nr, nc = result.shape
    if nc > 1:
        return nr, nc
    cols = math.ceil(math.sqrt(nr))
    return math.ceil(nr / cols), cols


def study_figure_size(result: ParameterStudy) -> tuple[float, float]:
    """A figure size (inches) that fits :func:`draw_study`'s grid."""
    r, c = study_layout(result)
    return max(7.0, min(16.0, 0.8 + 3.2 * c)), min(20.0, 1.9 + 2.6 * r)


def draw_study(fig: Figure, result: ParameterStudy) -> list[Axes]:
    """A grid of the study's small maps, each titled with its values and stable share.

    With columns the grid is the table itself (rows × columns); with a
    single column the maps fill a near-square grid in row order. Returns
    the Axes in table order (row by row).
    """
    nr, nc = result.shape
    gr, gc = study_layout(result)
    grid = fig.subplots(gr, gc, sharex=True, sharey=True, squeeze=False)
    cmap = ListedColormap([UNSTABLE_COLOR, STABLE_COLOR])
    share = result.stable_percent
    change = result.row_change_percent
    drawn: list[Axes] = []
    for i in range(nr):
        for j in range(nc):
            k = i * nc + j
            ax = grid[k // gc, k % gc]
            m = result.maps[i][j]
            ax.pcolormesh(m.x_values, m.y_values, m.stable.astype(float), cmap=cmap, vmin=0,
                          vmax=1, shading="nearest", rasterized=True)
            title = f"{result.rows.name} = {result.rows.values[i]:g}"
            if result.cols is not None:
                title += f", {result.cols.name} = {result.cols.values[j]:g}"
            title += f"\nstable {share[i, j]:.2f} %"
            if i > 0 and math.isfinite(change[i - 1, j]):
                title += f" ({change[i - 1, j]:+.1f} % vs {result.rows.name} = " \
                         f"{result.rows.values[i - 1]:g})"
            ax.set_title(title, fontsize=8)
            ax.tick_params(labelsize=7)
            drawn.append(ax)
    for k in range(nr * nc, gr * gc):
        grid[k // gc, k % gc].set_visible(False)
    for ax in grid[-1, :]:
        ax.set_xlabel(f"{result.x.name} ({SPECS[result.x.name].unit})", fontsize=8)
    for ax in grid[:, 0]:
        ax.set_ylabel(f"{result.y.name} ({SPECS[result.y.name].unit})", fontsize=8)
    cols = "" if result.cols is None else f" × columns {result.cols.name} ({result.cols.unit})"
    fig.suptitle(
        f"{MODEL_TITLES[result.model]} — {METHOD_TITLES[result.method]} parameter study\n"
        f"rows {result.rows.name} ({result.rows.unit}){cols}; {result.x.name}–{result.y.name} "
        f"plane, {result.x.n} × {result.y.n} points per map\n"
        + fixed_caption(result.fixed, 4 if gc < 3 else 6),
        fontsize=9,
    )
    fig.legend(handles=[Line2D([], [], color=STABLE_COLOR, lw=6, label="stable"),
                        Line2D([], [], color=UNSTABLE_COLOR, lw=6, label="unstable (shimmy)")],
               loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return drawn


def draw_bifurcation(ax: Axes, result: Bifurcation) -> None:
    """Limit-cycle amplitude of ψ against the swept parameter.

    Filled dots: settled limit cycles (joined); hollow dots on zero: the
    motion decays to rest; red crosses: not settled by t_max (plotted at the
    last window's amplitude, which is not a cycle amplitude); red triangles:
    diverged. Dashed vertical lines: the linear model's exact stability
    changes; shading: where the linear model is unstable.
    """
    v = result.values
    status = result.status
    for k, (lo, hi) in enumerate(result.critical.unstable_intervals):
        ax.axvspan(lo, hi, color=UNSTABLE_COLOR, alpha=0.15, lw=0,
                   label="linear model unstable" if k == 0 else None)
    for k, c in enumerate(result.critical.crossings):
        ax.axvline(c.value, color=CRITICAL_COLOR, ls="--", lw=1.0,
                   label="linear stability change (exact)" if k == 0 else None)
        text = f"{c.value:.4g}"
        if c.kind == "hopf" and math.isfinite(c.frequency_hz):
            text += f"\n{c.frequency_hz:.1f} Hz"
        ax.annotate(text, (c.value, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                    textcoords="offset points", va="top", fontsize=7, color=CRITICAL_COLOR)
    cyc = status == "limit cycle"
    if np.any(cyc):
        f = result.frequency_hz[cyc]
        label = f"limit cycle ({np.nanmin(f):.1f}–{np.nanmax(f):.1f} Hz)"
        ax.plot(v[cyc], result.amplitude[cyc], "o-", color=CYCLE_COLOR, ms=4, lw=1.2, label=label)
    dec = status == "decayed"
    if np.any(dec):
        ax.plot(v[dec], np.zeros(int(dec.sum())), "o", mfc="none", mec=CYCLE_COLOR, ms=4,
                label="decays to rest")
    uns = status == "not settled"
    if np.any(uns):
        ax.plot(v[uns], result.last_amplitude[uns], "x", color=UNSETTLED_COLOR, ms=7, mew=1.5,
                label=f"not settled after {result.rule.t_max:g} s (last amplitude)")
    div = status == "diverged"
    if np.any(div):
        top = np.nanmax(np.where(cyc, result.amplitude, 0.0)) * 1.1 or 0.1
        ax.plot(v[div], np.full(int(div.sum()), top), "^", color=UNSETTLED_COLOR, ms=6,
                label="diverged (|ψ| > π/2)")
    ax.set_xlim(result.sweep.lo, result.sweep.hi)
    ax.set_ylim(bottom=-0.002)
    ax.set_xlabel(axis_label(result.sweep.name))
    ax.set_ylabel("limit-cycle amplitude of ψ (rad)")
    sec = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
    sec.set_ylabel("amplitude of ψ (°)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    ax.set_title(
        f"{MODEL_TITLES[result.model]}, nonlinear tyre — bifurcation diagram "
        f"(start ψ0 = {result.rule.psi0:g} rad, settled to {100 * result.rule.tolerance:g} %)\n"
        + fixed_caption(result.fixed, 6),
        fontsize=9,
    )


def draw_limit_cycle(fig: Figure, result: LimitCycle) -> list[Axes]:
    """Two panels: ψ amplitude per window over the run, and ψ(t) over the last window."""
    a1, a2 = fig.subplots(2, 1)
    w = result.rule.window
    t_mid = w * (np.arange(result.window_amplitudes.size) + 0.5)
    a1.plot(t_mid, result.window_amplitudes, "o-", ms=3, lw=1.0, color=CYCLE_COLOR,
            label="ψ amplitude per window")
    if result.status == "limit cycle":
        a1.axhline(result.amplitude, color=CRITICAL_COLOR, ls="--", lw=0.8,
                   label=f"limit cycle {result.amplitude:.4g} rad")
    a1.set_xlabel("time t (s)")
    a1.set_ylabel("amplitude of ψ (rad)")
    a1.grid(True, alpha=0.3)
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title(f"{MODEL_TITLES[result.model]}, nonlinear tyre, start ψ0 = {result.rule.psi0:g} rad\n"
                 f"{result.describe()}", fontsize=9)
    a2.plot(result.t_last, result.psi_last, lw=0.9, color=CYCLE_COLOR)
    a2.set_xlabel("time t (s)")
    a2.set_ylabel("yaw angle ψ (rad)")
    a2.grid(True, alpha=0.3)
    a2.set_title(f"last window ({result.t_last[0]:.2f}–{result.t_last[-1]:.2f} s)", fontsize=9)
    return [a1, a2]
