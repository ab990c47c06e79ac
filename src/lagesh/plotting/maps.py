"""Maps: stable regions, their exact boundaries, and the parameter study's grid of small maps.

Every function draws a core result onto Axes (or into a Figure) it is given
and never touches pyplot.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from lagesh.analysis.stability.boundary import StabilityBoundary
from lagesh.analysis.stability.maps import StabilityMap
from lagesh.analysis.stability.study import ParameterStudy
from lagesh.models import MODEL_TITLES, spec
from lagesh.plotting.figures import (
    BISTABLE_COLOR,
    BISTABLE_LABEL,
    METHOD_TITLES,
    STABLE_COLOR,
    UNSTABLE_COLOR,
    axis_label,
    fixed_caption,
    set_title,
)

if TYPE_CHECKING:  # a map without --bistable must not load the integrators
    from lagesh.analysis.dynamics.bistable import BistableRegion


#: Points where the model has no equilibrium (Newton did not converge).
UNANALYSABLE_COLOR = "#9E9E9E"
#: Stable points whose cycles no continuation settled (a bistable region's gaps).
UNDETERMINED_COLOR = "#D9D9D9"
FOLD_COLOR = "#5B1A4E"


def draw_stability_map(ax: Axes, result: StabilityMap,
                       bistable: BistableRegion | None = None) -> None:
    """Stable/unstable regions of ``result`` with legend, labels, share and caption; with
    ``bistable``, the stable points where a large disturbance shimmies in a third colour."""
    xs, ys = result.x_values, result.y_values
    # 0 unstable, 1 stable, 2 no equilibrium (not analysable; grey, only if there are any),
    # 3 stable but bistable
    codes = result.stable.astype(float)
    if result.n_unanalysable:
        codes = np.where(result.unstable_roots < 0, 2.0, codes)
    if bistable is not None:
        codes = np.where(bistable.mask, 3.0, codes)
        codes = np.where(bistable.undetermined, 4.0, codes)
    cmap = ListedColormap([UNSTABLE_COLOR, STABLE_COLOR, UNANALYSABLE_COLOR, BISTABLE_COLOR,
                           UNDETERMINED_COLOR])
    ax.pcolormesh(xs, ys, codes, cmap=cmap, vmin=0, vmax=4, shading="nearest", rasterized=True)
    ax.set_xlabel(axis_label(result.x.name, result.model))
    ax.set_ylabel(axis_label(result.y.name, result.model))
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    handles = [Patch(color=STABLE_COLOR, label="stable"),
               Patch(color=UNSTABLE_COLOR, label="unstable (shimmy)")]
    if bistable is not None:
        handles.append(Patch(color=BISTABLE_COLOR,
                             label=f"{BISTABLE_LABEL} ({bistable.bistable_percent:.2f} %)"))
        if bistable.undetermined.any():
            handles.append(Patch(color=UNDETERMINED_COLOR,
                                 label=f"stable; cycles not determined "
                                       f"({bistable.undetermined_percent:.2f} %)"))
        for c in bistable.curves:
            ax.plot(c.x, c.y, color=FOLD_COLOR, lw=1.4, ls="-.")
        if bistable.curves:
            handles.append(Line2D([], [], color=FOLD_COLOR, lw=1.4, ls="-.",
                                  label="fold of cycles (continued)"))
    if result.n_unanalysable:
        handles.append(Patch(color=UNANALYSABLE_COLOR,
                             label=f"no equilibrium found ({result.n_unanalysable:,} points)"))
    ax.legend(handles=handles, loc="upper right", framealpha=0.9)
    set_title(ax,
        f"{MODEL_TITLES[result.model]} — {METHOD_TITLES[result.method]}: "
        f"stable {result.stable_percent:.2f} % of {result.n_points:,} points\n"
        + fixed_caption(result.fixed, model=result.model),
        fontsize=9,
    )


#: Curve colours by kind (dark, so they read on both map colours).
KIND_COLORS = {"hopf": "#1B1B1B", "divergence": "#7B2CBF"}


KIND_TITLES = {"hopf": "Hopf boundary (exact)", "divergence": "divergence boundary (exact)"}


MODE_TITLES = {"hopf": "Hopf crossing of a further mode (already unstable)",
               "divergence": "divergence of a further root (already unstable)"}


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
            set_title(ax, title, fontsize=8)
            ax.tick_params(labelsize=7)
            drawn.append(ax)
    for k in range(nr * nc, gr * gc):
        grid[k // gc, k % gc].set_visible(False)
    for ax in grid[-1, :]:
        ax.set_xlabel(f"{result.x.name} ({spec(result.x.name, result.model).unit})", fontsize=8)
    for ax in grid[:, 0]:
        ax.set_ylabel(f"{result.y.name} ({spec(result.y.name, result.model).unit})", fontsize=8)
    cols = "" if result.cols is None else f" × columns {result.cols.name} ({result.cols.unit})"
    fig.suptitle(
        f"{MODEL_TITLES[result.model]} — {METHOD_TITLES[result.method]} parameter study\n"
        f"rows {result.rows.name} ({result.rows.unit}){cols}; {result.x.name}–{result.y.name} "
        f"plane, {result.x.n} × {result.y.n} points per map\n"
        + fixed_caption(result.fixed, 4 if gc < 3 else 6, result.model),
        fontsize=9,
    )
    fig.legend(handles=[Line2D([], [], color=STABLE_COLOR, lw=6, label="stable"),
                        Line2D([], [], color=UNSTABLE_COLOR, lw=6, label="unstable (shimmy)")],
               loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return drawn
