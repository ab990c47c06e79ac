"""Uncertain parameters: probability of shimmy along a sweep and over a plane, sensitivities.

Every draw function draws a core result (:class:`~lagesh.analysis.uncertainty.robust.RobustSweep`,
:class:`~lagesh.analysis.uncertainty.probability_map.ProbabilityMap`) onto Axes or
into a Figure it is given, never touches pyplot, and returns the
:class:`~lagesh.plotting.plot.Plot` of what it drew.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from lagesh.analysis.stability.boundary import StabilityBoundary
from lagesh.analysis.uncertainty.probability_map import ProbabilityMap
from lagesh.analysis.uncertainty.robust import RobustSweep
from lagesh.plotting.figures import (
    CRITICAL_COLOR,
    LEGEND_HANDLE,
    LEGEND_SPACING,
    PACKED,
    PACKED_WIDTH,
    STABLE_COLOR,
    UNSTABLE_COLOR,
    asinh_ticks,
    axes_width_pt,
    axis_label,
    fixed_caption,
    legend_columns,
    set_suptitle,
    set_title,
    wrap_text,
)
from lagesh.plotting.maps import draw_boundaries, image_extent
from lagesh.plotting.plot import Plot, drawn, existing

PROBABILITY_COLOR = "#B8336A"
NOMINAL_COLOR = "0.2"
TOTAL_COLOR = "#9E9E9E"
#: Probability 0 (stable) → 1 (shimmy): the maps' stable and unstable colours, through a
#: light grey, so that "certainly stable" and "certainly shimmies" read as on the maps.
PROBABILITY_CMAP = LinearSegmentedColormap.from_list(
    "lagesh_probability", [STABLE_COLOR, "#F2F2F2", UNSTABLE_COLOR])
LABEL_BOX = {"boxstyle": "square,pad=0.15", "fc": "w", "ec": "none", "alpha": 0.85}
#: The real-part axis is linear within about ±RE_LINEAR (1/s), logarithmic beyond.
RE_LINEAR = 2.0
RE_TICKS = (-3000.0, -1000.0, -300.0, -100.0, -30.0, -10.0, -3.0, -1.0, 0.0, 1.0, 3.0, 10.0,
            30.0, 100.0, 300.0, 1000.0, 3000.0)
#: Width and height (inches) of the figure :func:`draw_robust_sweep` fills.
ROBUST_SWEEP_SIZE = (13.0, 7.5)


def varied_text(result: RobustSweep | ProbabilityMap) -> str:
    """``"k_psi = pm:20%, C_f_alpha = pm:10%"``."""
    return ", ".join(f"{d.name} = {d.text}" for d in result.varied)


def _mark_critical(ax: Axes, result: RobustSweep, *, label: bool) -> None:
    """The deterministic critical values: dashed lines; with ``label``, their values and
    shading where the gear shimmies at its current values."""
    crit = result.critical
    if crit is None:
        return
    for k, (lo, hi) in enumerate(crit.unstable_intervals if label else ()):
        ax.axvspan(lo, hi, color=UNSTABLE_COLOR, alpha=0.10, lw=0,
                   label="deterministic: unstable" if k == 0 else None)
    for k, c in enumerate(crit.crossings):
        ax.axvline(c.value, color=CRITICAL_COLOR, ls="--", lw=1.0,
                   label="deterministic critical value (exact)" if k == 0 else None)
        if label:
            text = f"{c.value:.4g} {result.unit}"
            if c.kind == "hopf" and math.isfinite(c.frequency_hz):
                text += f"\n{c.frequency_hz:.1f} Hz"
            ax.annotate(text, (c.value, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(3, -3), textcoords="offset points", va="top", fontsize=7,
                        color=CRITICAL_COLOR, zorder=6, bbox=LABEL_BOX)


def draw_probability(ax: Axes, result: RobustSweep) -> Plot:
    """Probability of linear instability against the swept value, with its 95 % band."""
    before = existing(ax)
    v = result.values
    conf = result.confidence
    _mark_critical(ax, result, label=True)
    ax.fill_between(v, conf[:, 0], conf[:, 1], color=PROBABILITY_COLOR, alpha=0.25, lw=0,
                    label="95 % confidence (Wilson)")
    ax.plot(v, result.probability, color=PROBABILITY_COLOR, lw=1.6,
            label=f"probability ({result.n_probability:,} samples per value)")
    ax.set_xlim(v[0], v[-1])
    ax.set_ylim(-0.02, 1.1)
    ax.set_ylabel("probability")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    return drawn([ax], before)


def draw_worst_case(ax: Axes, result: RobustSweep) -> Plot:
    """Worst case over the samples — the largest real part of the eigenvalues — and the
    deterministic one, against the swept value; the unstable side (> 0) shaded."""
    before = existing(ax)
    v = result.values
    _mark_critical(ax, result, label=False)
    ax.plot(v, result.worst_real, color=PROBABILITY_COLOR, lw=1.6, label="worst sample")
    ax.plot(v, result.nominal_max_real, color=NOMINAL_COLOR, lw=1.2, ls="-.",
            label="current values (deterministic)")
    ax.set_yscale("asinh", linear_width=RE_LINEAR)
    finite = np.concatenate([x[np.isfinite(x)] for x in (result.worst_real,
                                                          result.nominal_max_real)])
    low = float(finite.min()) if finite.size else -1.0
    high = float(finite.max()) if finite.size else 1.0
    pad = 0.1 * (high - low) + 0.5
    low, high = min(low - pad, -0.5), max(high + pad, 0.5)
    ax.set_ylim(low, high)
    ax.yaxis.set_ticks(asinh_ticks(ax, "y", list(RE_TICKS), RE_LINEAR, low, high))
    ax.yaxis.set_major_formatter("{x:g}")
    ax.yaxis.set_minor_locator(NullLocator())
    ax.axhspan(0, 1e9, color=UNSTABLE_COLOR, alpha=0.12, lw=0, label="Re λ > 0: shimmy grows")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlim(v[0], v[-1])
    ax.set_xlabel(axis_label(result.name, result.model))
    ax.set_ylabel(f"largest Re λ (1/s)\nlog beyond ±{RE_LINEAR:g}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    return drawn([ax], before)


def draw_sensitivity(ax: Axes, result: RobustSweep) -> Plot:
    """Bar chart of the Sobol' indices over the sweep: first-order (with its 95 % half-width)
    and total, largest first-order on top."""
    before = existing(ax)
    ranked = list(result.sensitivity)
    y = np.arange(len(ranked))[::-1]
    first = np.array([s.first_order for s in ranked])
    total = np.array([s.total for s in ranked])
    ci = np.array([s.first_order_ci for s in ranked])
    labels = []
    for s in ranked:
        d = next(d for d in result.varied if d.name == s.name)
        labels.append(f"{s.name}\n{d.text}")
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xlim(0, 1.05)
    ax.set_ylim(-0.7, len(ranked) - 0.3)
    ax.set_xlabel(wrap_text(f"Sobol' index (weighted over {result.name})",
                            max(120.0, axes_width_pt(ax)), 9), fontsize=9)
    ax.grid(True, axis="x", alpha=0.3)
    if not np.any(np.isfinite(first)):
        ax.text(0.5, 0.5, "undefined: every sample has the same verdict\nat every "
                f"{result.name} (no variance to explain)", transform=ax.transAxes,
                ha="center", va="center", fontsize=9)
        return drawn([ax], before)
    ax.barh(y + 0.18, np.nan_to_num(total), height=0.34, color="none", edgecolor=TOTAL_COLOR,
            hatch="//", label="total index (with interactions)")
    ax.barh(y - 0.18, np.clip(np.nan_to_num(first), 0, None), height=0.34,
            color=PROBABILITY_COLOR, xerr=np.nan_to_num(ci), capsize=3,
            error_kw={"lw": 1.0, "ecolor": "0.25"},
            label="first-order index, 95 % interval")
    for yy, f, t in zip(y, first, total):
        ax.annotate(f"{f:.2f}", (max(f, 0.0), yy - 0.18), xytext=(4, -6),
                    textcoords="offset points", fontsize=7, va="center")
        ax.annotate(f"{t:.2f}", (t, yy + 0.18), xytext=(4, 0), textcoords="offset points",
                    fontsize=7, va="center", color="0.35")
    ax.legend(loc="lower right", fontsize=7, framealpha=0.9)
    return drawn([ax], before)


def draw_robust_sweep(fig: Figure, result: RobustSweep) -> Plot:
    """Probability (top left), worst case (bottom left, same axis) and sensitivity (right):
    the Plot's Axes are (probability, worst case, sensitivity); its legend, the figure's,
    is that of all three, under them."""
    grid = fig.add_gridspec(2, 2, width_ratios=(1.9, 1))
    prob = fig.add_subplot(grid[0, 0])
    worst = fig.add_subplot(grid[1, 0], sharex=prob)
    sens = fig.add_subplot(grid[:, 1])
    draw_probability(prob, result)
    draw_worst_case(worst, result)
    prob.tick_params(labelbottom=False)
    draw_sensitivity(sens, result)
    # One legend for the three panels, under them (inside a panel it would cover them).
    handles, labels = [], []
    for ax in (prob, worst, sens):
        for h, text in zip(*ax.get_legend_handles_labels()):
            if text not in labels:
                handles.append(h)
                labels.append(text)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    size = 7 if fig.get_figheight() * 72 < 400 else 8
    width_pt = 0.97 * fig.get_figwidth() * 72
    ncols = legend_columns(labels, size, width_pt)
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize=size,
               frameon=False, handlelength=LEGEND_HANDLE, columnspacing=LEGEND_SPACING, labelspacing=0.3)
    set_suptitle(fig, f"{result.model.title} — robust stability against {result.name}: "
                      f"{varied_text(result)}; N = {result.samples:,} Sobol' points (seed "
                      f"{result.seed})\n" + fixed_caption(result.fixed, result.model, 8, width=400),
                 fontsize=9)
    set_title(prob, "probability of linear instability", fontsize=9)
    set_title(worst, "worst case over the samples", fontsize=9)
    set_title(sens, "what drives it: Sobol' indices", fontsize=9)
    return drawn([prob, worst, sens])


def draw_probability_map(ax: Axes, result: ProbabilityMap,
                         boundary: StabilityBoundary | None = None) -> Plot:
    """The probability of shimmy over the plane (0…1, with a colour bar), and the
    deterministic boundary (exact, at the current values) if given."""
    before = existing(ax)
    image = ax.imshow(result.probability, cmap=PROBABILITY_CMAP, vmin=0.0, vmax=1.0,
                      origin="lower", aspect="auto", interpolation="nearest",
                      extent=image_extent(result.x, result.y))
    ax.set_xlabel(axis_label(result.x.name, result.model))
    ax.set_ylabel(axis_label(result.y.name, result.model))
    ax.set_xlim(result.x.lo, result.x.hi)
    ax.set_ylim(result.y.lo, result.y.hi)
    fig = ax.get_figure()
    bar = None
    if isinstance(fig, Figure):
        bar = fig.colorbar(image, ax=ax, label="probability of shimmy (linear instability)")
    if boundary is not None:
        draw_boundaries(ax, boundary)
        legend = ax.get_legend()
        if legend is not None:
            legend.set_title("deterministic boundary (current values)", prop={"size": 8})
    zero, between, one = result.shares()
    set_title(ax, f"{result.model.title} — probability of shimmy: {varied_text(result)}"
                  f"; N = {result.samples:,} Sobol' points per point (seed {result.seed})\n"
                  f"P = 0 at {zero:.1f} %, 0 < P < 1 at {between:.1f} %, P = 1 at {one:.1f} % "
                  f"of {result.n_points:,} points; deterministic: "
                  f"{result.deterministic.stable_percent:.2f} % stable\n"
                  + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH),
              fontsize=9)
    return drawn([ax], before, image=image, colorbar=bar)
