"""Nonlinear amplitude maps: the settled limit-cycle amplitude of ψ over a plane.

Draws a core :class:`~lagesh.analysis.dynamics.amplitude_map.AmplitudeMap`
onto Axes it is given (with a colour bar in the Axes' figure), never touches
pyplot, and returns the :class:`~lagesh.plotting.plot.Plot` of what it drew.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.patches import Patch
from numpy.typing import NDArray

from lagesh.analysis.dynamics.amplitude_map import AmplitudeMap
from lagesh.analysis.integration.verdict import (
    DECAYED,
    DIVERGED,
    LIMIT_CYCLE,
    NO_EQUILIBRIUM,
    NOT_SETTLED,
)
from lagesh.analysis.stability.boundary import StabilityBoundary
from lagesh.analysis.sweep import GridAxis
from lagesh.plotting.figures import (
    BISTABLE_LABEL,
    PACKED,
    PACKED_WIDTH,
    UNSETTLED_COLOR,
    axis_label,
    fixed_caption,
    set_title,
)
from lagesh.plotting.maps import draw_boundaries, image_extent, map_legend
from lagesh.plotting.plot import Plot, drawn, existing

#: The cycle amplitude's colour map (perceptually uniform, colour-blind safe).
AMPLITUDE_CMAP = "viridis"
#: The points without a cycle: neutral where the motion decays, marked where it does not
#: settle or diverges (none of these colours is in the amplitude's colour map).
DECAYED_COLOR = "#DCDCDC"
NOT_SETTLED_COLOR = UNSETTLED_COLOR
DIVERGED_COLOR = "#E377C2"
NO_EQUILIBRIUM_COLOR = "#8C8C8C"
#: Hatching over the cycles where the linear model is stable (a large disturbance shimmies).
BISTABLE_HATCH = "////"
_CLASS_COLORS = {DECAYED: DECAYED_COLOR, NOT_SETTLED: NOT_SETTLED_COLOR,
                 DIVERGED: DIVERGED_COLOR, NO_EQUILIBRIUM: NO_EQUILIBRIUM_COLOR}


def amplitude_title(result: AmplitudeMap) -> str:
    counts = ", ".join(f"{n:,} {k}" for k, n in result.counts().items() if n)
    return (f"{result.model.title}, nonlinear tyre — settled amplitude of ψ from "
            f"ψ0 = {result.rule.psi0:g} rad ({counts} of {result.n_points:,} points)\n"
            + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH))


def classes_and_degrees(ax: Axes, result: Any, code: Any, colors: dict[Any, str], degrees: Any,
                        label: str) -> tuple[Any, Any]:
    """The picture of an amplitude over a plane (``result`` has x, y and model): the points
    of each code in ``colors`` in its colour, ``degrees`` (nan elsewhere) over them in
    :data:`AMPLITUDE_CMAP` from 0 to its largest, a colour bar labelled ``label``, the axes
    labelled and limited to the plane. Returns (the amplitude's image, its colour bar)."""

    extent = image_extent(result.x, result.y)
    kinds = sorted(colors)
    index = np.full(code.shape, np.nan)  # the points without an amplitude, by kind
    for i, k in enumerate(kinds):
        index[code == k] = i
    ax.imshow(np.ma.masked_invalid(index), cmap=ListedColormap([colors[k] for k in kinds]),
              vmin=-0.5, vmax=len(kinds) - 0.5, origin="lower", aspect="auto",
              interpolation="nearest", extent=extent)
    top = float(np.nanmax(degrees)) if np.isfinite(degrees).any() else 1.0
    image = ax.imshow(np.ma.masked_invalid(degrees), cmap=AMPLITUDE_CMAP,
                      norm=Normalize(0.0, top), origin="lower", aspect="auto",
                      interpolation="nearest", extent=extent)
    fig = ax.get_figure()
    assert fig is not None
    bar = fig.colorbar(image, ax=ax, fraction=0.05, pad=0.02)
    bar.set_label(label)
    ax.set_xlabel(axis_label(result.x.name, result.model))
    ax.set_ylabel(axis_label(result.y.name, result.model))
    ax.set_xlim(result.x.lo, result.x.hi)
    ax.set_ylim(result.y.lo, result.y.hi)
    return image, bar


def draw_amplitude_map(ax: Axes, result: AmplitudeMap,
                       boundary: StabilityBoundary | None = None) -> Plot:
    """The cycle amplitude of ψ in degrees over the plane, with a colour bar.

    Points where the motion decays are neutral grey; points that do not
    settle by t_max (red) or diverge (pink), and points with no equilibrium
    (dark grey), are marked in colours outside the amplitude's map, each
    with a legend entry — none of them is given an amplitude. With
    ``boundary`` (the linear model's exact stability boundary on the same
    plane) its curves are drawn for reference. The Plot's ``image`` is the
    amplitude's (its other image the points without a cycle), with its colour bar.
    """
    before = existing(ax)
    code = result.code
    degrees = np.degrees(np.where(code == LIMIT_CYCLE, result.amplitude, np.nan))
    image, bar = classes_and_degrees(ax, result, code, _CLASS_COLORS, degrees,
                                     "limit-cycle amplitude of ψ, half peak-to-peak (°)")
    counts = result.counts()
    handles = [Patch(color=DECAYED_COLOR, label=f"decays to rest ({counts['decayed']:,})"),
               Patch(color=NOT_SETTLED_COLOR,
                     label=f"not settled by {result.rule.t_max:g} s ({counts['not settled']:,})"),
               Patch(color=DIVERGED_COLOR,
                     label=f"diverged, |ψ − ψ*| > π/2 ({counts['diverged']:,})")]
    if counts.get("no equilibrium"):
        handles.append(Patch(color=NO_EQUILIBRIUM_COLOR,
                             label=f"no equilibrium found ({counts['no equilibrium']:,})"))
    bistable = (code == LIMIT_CYCLE) & result.cycles.linear_stable
    if np.any(bistable):
        _hatch_cells(ax, result, bistable)
        handles.append(Patch(facecolor="#7F7F7F", hatch=BISTABLE_HATCH, edgecolor="white",
                             label=f"cycle where the linear model is stable: {BISTABLE_LABEL} "
                                   f"({int(bistable.sum()):,})"))
    map_legend(ax, handles, [str(h.get_label()) for h in handles])
    if boundary is not None:
        draw_boundaries(ax, boundary)
    set_title(ax, amplitude_title(result), fontsize=9)
    return drawn([ax], before, image=image, colorbar=bar)


def _hatch_cells(ax: Axes, result: AmplitudeMap, mask: NDArray[np.bool_]) -> None:
    """Hatch exactly the grid cells of ``mask``: one filled contour of the mask sampled just
    inside each cell's edges (so its level crosses at the edges), a single artist however
    many cells."""
    def edges(axis: GridAxis) -> NDArray[np.float64]:
        half = 0.5 * (axis.hi - axis.lo) / (axis.n - 1) * (1 - 1e-6)
        return np.column_stack([axis.values - half, axis.values + half]).ravel()

    cells = np.repeat(np.repeat(mask.astype(float), 2, axis=0), 2, axis=1)
    hatched = ax.contourf(edges(result.x), edges(result.y), cells, levels=[0.5, 1.5],
                          colors="none", hatches=[BISTABLE_HATCH])
    hatched.set_edgecolor("white")  # the hatching's colour
    hatched.set_linewidth(0)
