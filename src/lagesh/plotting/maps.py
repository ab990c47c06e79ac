"""Maps: stable regions, their exact boundaries, and the parameter study's grid of small maps.

A map is one image of codes (:data:`MAP_COLORS`), which a preview redraws in
place while a parameter moves (:func:`show_preview`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from lagesh.analysis.stability.boundary import StabilityBoundary
from lagesh.analysis.stability.maps import StabilityMap
from lagesh.analysis.stability.study import ParameterStudy
from lagesh.analysis.sweep import GridAxis
from lagesh.plotting.figures import (
    BISTABLE_COLOR,
    BISTABLE_LABEL,
    METHOD_TITLES,
    PACKED,
    PACKED_WIDTH,
    STABLE_COLOR,
    UNSTABLE_COLOR,
    axis_label,
    fixed_caption,
    legend_below,
    set_title,
    set_title_lines,
)
from lagesh.plotting.plot import Plot, drawn, existing

if TYPE_CHECKING:  # a map without --bistable must not load the integrators
    from lagesh.analysis.dynamics.bistable import BistableRegion


#: Points where the model has no equilibrium (Newton did not converge).
UNANALYSABLE_COLOR = "#9E9E9E"
#: Curves of period doublings and tori of cycles on a bistable map: (colour, line style, label).
SPECIAL_CURVE_STYLES = {
    "period-doubling": ("#08306B", (0, (6, 2)), "period doubling of cycles (continued)"),
    "torus": ("#1B5E20", (0, (1, 1.2)), "torus (Neimark–Sacker) of cycles (continued)"),
}
#: Stable points whose cycles no continuation settled (a bistable region's gaps).
UNDETERMINED_COLOR = "#D9D9D9"
FOLD_COLOR = "#5B1A4E"


#: Preview maps: the cells where stability changes between neighbours (the boundary as
#: the grid sees it, drawn in the image itself while a parameter moves).
EDGE_COLOR = "#1B1B1B"
EDGE_LABEL = "stability boundary (preview, from the grid)"
#: Codes of a map image: index into :data:`MAP_COLORS`.
UNSTABLE, STABLE, UNANALYSABLE, BISTABLE, UNDETERMINED, EDGE = range(6)
MAP_COLORS = [UNSTABLE_COLOR, STABLE_COLOR, UNANALYSABLE_COLOR, BISTABLE_COLOR,
              UNDETERMINED_COLOR, EDGE_COLOR]


_MAP_RGBA = (np.array([to_rgba(c) for c in MAP_COLORS]) * 255).round().astype(np.uint8)


def image_extent(x: GridAxis, y: GridAxis) -> tuple[float, float, float, float]:
    """The extent of an image whose pixel centres are the grid's points."""
    dx = (x.hi - x.lo) / (x.n - 1) / 2
    dy = (y.hi - y.lo) / (y.n - 1) / 2
    return x.lo - dx, x.hi + dx, y.lo - dy, y.hi + dy


def map_codes(result: StabilityMap, bistable: BistableRegion | None = None,
              edges: bool = False) -> NDArray[np.uint8]:
    """One code per grid point (see :data:`MAP_COLORS`); ``edges``: mark the cells where
    stability differs from the next cell to the right or above."""
    codes = result.stable.astype(np.uint8)  # UNSTABLE 0, STABLE 1
    if result.n_unanalysable:
        codes[result.unstable_roots < 0] = UNANALYSABLE
    if bistable is not None:
        codes[bistable.mask] = BISTABLE
        codes[bistable.undetermined] = UNDETERMINED
    if edges:
        st = result.stable
        edge = np.zeros(st.shape, dtype=bool)
        edge[:, :-1] |= st[:, :-1] != st[:, 1:]
        edge[:-1, :] |= st[:-1, :] != st[1:, :]
        codes[edge] = EDGE
    return codes


def map_title(result: StabilityMap) -> str:
    how = METHOD_TITLES[result.method]
    if result.extras.get("preview"):
        how += " (preview while a parameter moves)"
    return (f"{result.model.title} — {how}: "
            f"stable {result.stable_percent:.2f} % of {result.n_points:,} points\n"
            + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH))


def draw_stability_map(ax: Axes, result: StabilityMap, bistable: BistableRegion | None = None,
                       *, edges: bool = False) -> Plot:
    """Stable/unstable regions of ``result`` with legend, labels, share and caption; with
    ``bistable``, the stable points where a large disturbance shimmies in a third colour;
    ``edges``: the boundary as the grid sees it, in the image (a preview's).

    The grid is uniform, so the map is one image (its pixels the grid's points, the
    Plot's ``image``); :func:`show_preview` redraws it for a new result without new
    artists.
    """
    before = existing(ax)
    cmap = ListedColormap(MAP_COLORS)
    image = ax.imshow(map_codes(result, bistable, edges), cmap=cmap, vmin=-0.5,
                      vmax=len(MAP_COLORS) - 0.5, origin="lower", aspect="auto",
                      interpolation="nearest", extent=image_extent(result.x, result.y))
    ax.set_xlabel(axis_label(result.x.name, result.model))
    ax.set_ylabel(axis_label(result.y.name, result.model))
    ax.set_xlim(result.x.lo, result.x.hi)
    ax.set_ylim(result.y.lo, result.y.hi)
    if bistable is not None:
        for c in bistable.curves:
            ax.plot(c.x, c.y, color=FOLD_COLOR, lw=1.4, ls="-.")
        for i, c in enumerate(bistable.special_curves):
            color, ls, _ = SPECIAL_CURVE_STYLES[c.kind]
            ax.plot(c.x, c.y, color=color, lw=2.0, ls=ls)
            # Which curve: its cycles' period, at a point of its own (not beside another's).
            mid = int((c.x.size - 1) * (0.5 + 0.2 * ((i % 3) - 1)))
            ax.annotate(f"T = {1e3 * c.period[mid]:.4g} ms", (c.x[mid], c.y[mid]), xytext=(3, 3),
                        textcoords="offset points", fontsize=7, color=color)
    handles = _map_handles(result, bistable, edges)
    map_legend(ax, handles, [str(h.get_label()) for h in handles])
    set_title(ax, map_title(result), fontsize=9)
    return drawn([ax], before, image=image)


def _map_handles(result: StabilityMap, bistable: BistableRegion | None,
                 edges: bool) -> list[Patch | Line2D]:
    handles: list[Patch | Line2D] = [Patch(color=STABLE_COLOR, label="stable"),
                                     Patch(color=UNSTABLE_COLOR, label="unstable (shimmy)")]
    if bistable is not None:
        handles.append(Patch(color=BISTABLE_COLOR,
                             label=f"{BISTABLE_LABEL} ({bistable.bistable_percent:.2f} %)"))
        if bistable.undetermined.any():
            handles.append(Patch(color=UNDETERMINED_COLOR,
                                 label=f"stable; cycles not determined "
                                       f"({bistable.undetermined_percent:.2f} %)"))
        if bistable.curves:
            handles.append(Line2D([], [], color=FOLD_COLOR, lw=1.4, ls="-.",
                                  label="fold of cycles (continued)"))
        for kind, (color, ls, label) in SPECIAL_CURVE_STYLES.items():
            if bistable.curves_of(kind):
                handles.append(Line2D([], [], color=color, lw=2.0, ls=ls, label=label))
    if result.n_unanalysable:
        handles.append(Patch(color=UNANALYSABLE_COLOR,
                             label=f"no equilibrium found ({result.n_unanalysable:,} points)"))
    if edges:
        handles.append(Line2D([], [], color=EDGE_COLOR, lw=1.6, label=EDGE_LABEL))
    return handles


#: Label of artists a preview keeps (a clicked point's marker); every other line goes.
KEEP_PREFIX = "_keep"


def preview_texts(result: StabilityMap, moved: str | None) -> tuple[str, str]:
    """(headline, caption) of a preview: the moved value and the share — redrawn every
    frame — and everything else that holds while the value moves."""
    model = result.model
    others = {k: v for k, v in result.fixed.items() if k != moved}
    caption = (f"{model.title} — {METHOD_TITLES[result.method]} preview while "
               f"{moved or 'a parameter'} moves\n"
               + fixed_caption(others, model, PACKED, width=PACKED_WIDTH))
    value = ""
    if moved is not None and moved in result.fixed:
        value = f"{moved} = {result.fixed[moved]:.6g} {model.spec(moved).unit}".rstrip() + ": "
    return (f"{value}stable {result.stable_percent:.2f} % of {result.n_points:,} points",
            caption)


def show_preview(plot: Plot, result: StabilityMap, moved: str | None, *,
                 first: bool) -> list[Artist]:
    """Show the preview ``result`` (same plane; any resolution) in the map ``plot`` drawn by
    :func:`draw_stability_map`, and return the artists that changed: the image and the
    headline (the moved value and the share, as the figure's suptitle) — nothing else
    needs redrawing for the next frame, and no artist is created after the first.

    ``first``: the first preview frame over this figure: the curves of an exact map
    (boundary, folds) no longer hold and go, except lines labelled ``_keep…``; the legend
    says what is shown; the axes' title becomes the caption of what stays fixed. (So
    ``plot`` holds the image as it is shown, but no longer the lines or legend it lists.)
    """
    image = plot.image
    assert image is not None  # (a map's plot holds its image)
    ax = plot.ax
    fig = ax.get_figure()
    assert fig is not None
    headline, caption = preview_texts(result, moved)
    if first:
        for line in list(ax.lines):
            if not str(line.get_label()).startswith(KEEP_PREFIX):
                line.remove()
        handles = _map_handles(result, None, True)
        map_legend(ax, handles, [str(h.get_label()) for h in handles])
        # The headline and the caption take the lines the exact map's title took, so that
        # the map stays where it was (where they can: else one line more).
        exact_lines = ax.get_title().count("\n") + 1 if ax.get_title() else 0
        first_line, rest = caption.split("\n", 1)
        set_title_lines(ax, [caption, f"{first_line}; {rest.replace(chr(10), ', ')}"],
                        max(1, exact_lines - 1), fontsize=9)
        fig.suptitle(headline, fontsize=9, fontweight="bold")
    else:
        assert fig._suptitle is not None  # (set by the first frame)
        fig._suptitle.set_text(headline)
    image.set_data(_MAP_RGBA[map_codes(result, None, True)])  # colours looked up, not mapped
    image.set_extent(image_extent(result.x, result.y))
    ax.set_xlim(result.x.lo, result.x.hi)
    ax.set_ylim(result.y.lo, result.y.hi)
    return [image, fig._suptitle]


#: Curve colours by kind (dark, so they read on both map colours).
KIND_COLORS = {"hopf": "#1B1B1B", "divergence": "#7B2CBF"}


KIND_TITLES = {"hopf": "Hopf boundary (exact)", "divergence": "divergence boundary (exact)"}


MODE_TITLES = {"hopf": "Hopf crossing of a further mode (already unstable)",
               "divergence": "divergence of a further root (already unstable)"}


def map_legend(ax: Axes, handles: Sequence[Artist], labels: Sequence[str]) -> None:
    """A map's legend: under the axes, where it hides no part of the map (and where a live
    frame need not redraw it)."""
    legend_below(ax, list(handles), list(labels))


def _merge_legend(ax: Axes, handles: list[Line2D], labels: list[str]) -> None:
    """Add entries to the Axes' legend, keeping any entries already there."""
    old = ax.get_legend()
    if old is not None:
        handles = list(old.legend_handles) + handles  # type: ignore[arg-type]
        labels = [t.get_text() for t in old.get_texts()] + labels
    map_legend(ax, handles, labels)


def draw_boundaries(ax: Axes, boundary: StabilityBoundary, *, legend: bool = True) -> Plot:
    """Draw the exact boundary curves, one legend entry per kind present.

    Solid: the stable region's edge (Hopf, with its frequency range, or
    divergence). Dotted: a further mode crossing the axis inside an already
    unstable region. The Plot holds the curves and the legend merged with the one
    already on ``ax``.
    """
    before = existing(ax)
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
    return drawn([ax], before)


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


def draw_study(fig: Figure, result: ParameterStudy) -> Plot:
    """A grid of the study's small maps, each titled with its values and stable share.

    With columns the grid is the table itself (rows × columns); with a
    single column the maps fill a near-square grid in row order. The Plot's
    Axes and images are the maps' in table order (row by row); its legend is
    the figure's.
    """
    nr, nc = result.shape
    gr, gc = study_layout(result)
    grid = fig.subplots(gr, gc, sharex=True, sharey=True, squeeze=False)
    cmap = ListedColormap([UNSTABLE_COLOR, STABLE_COLOR])
    share = result.stable_percent
    change = result.row_change_percent
    drawn_axes: list[Axes] = []
    for i in range(nr):
        for j in range(nc):
            k = i * nc + j
            ax = grid[k // gc, k % gc]
            m = result.maps[i][j]
            ax.imshow(m.stable.astype(np.uint8), cmap=cmap, vmin=0, vmax=1, origin="lower",
                      aspect="auto", interpolation="nearest", extent=image_extent(m.x, m.y))
            title = f"{result.rows.name} = {result.rows.values[i]:g}"
            if result.cols is not None:
                title += f", {result.cols.name} = {result.cols.values[j]:g}"
            title += f"\nstable {share[i, j]:.2f} %"
            if i > 0 and math.isfinite(change[i - 1, j]):
                title += f" ({change[i - 1, j]:+.1f} % vs {result.rows.name} = " \
                         f"{result.rows.values[i - 1]:g})"
            set_title(ax, title, fontsize=8)
            ax.tick_params(labelsize=7)
            drawn_axes.append(ax)
    for k in range(nr * nc, gr * gc):
        grid[k // gc, k % gc].set_visible(False)
    for ax in grid[-1, :]:
        ax.set_xlabel(f"{result.x.name} ({result.model.spec(result.x.name).unit})", fontsize=8)
    for ax in grid[:, 0]:
        ax.set_ylabel(f"{result.y.name} ({result.model.spec(result.y.name).unit})", fontsize=8)
    cols = "" if result.cols is None else f" × columns {result.cols.name} ({result.col_unit})"
    fig.suptitle(
        f"{result.model.title} — {METHOD_TITLES[result.method]} parameter study\n"
        f"rows {result.rows.name} ({result.row_unit}){cols}; {result.x.name}–{result.y.name} "
        f"plane, {result.x.n} × {result.y.n} points per map\n"
        + fixed_caption(result.fixed, result.model, 4 if gc < 3 else 6),
        fontsize=9,
    )
    fig.legend(handles=[Line2D([], [], color=STABLE_COLOR, lw=6, label="stable"),
                        Line2D([], [], color=UNSTABLE_COLOR, lw=6, label="unstable (shimmy)")],
               loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return drawn(drawn_axes)
