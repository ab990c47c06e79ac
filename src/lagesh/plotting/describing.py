"""Limit cycles predicted by describing functions, alone or over continuation's branches."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes

from lagesh.analysis.dynamics.describing_sweep import DescribingResult
from lagesh.plotting.figures import axis_label, legend_below, set_title
from lagesh.plotting.plot import Plot, drawn, existing

DESCRIBING_COLOR = "#9467BD"


def predicted_curves(result: DescribingResult) -> list[tuple[bool, np.ndarray, np.ndarray]]:
    """The predicted cycles as curves over the sweep: (stable, values, amplitudes) — the k-th
    smallest cycle of each stability at every value, NaN where there is none (a break)."""
    curves = []
    for stable in (True, False):
        per = [sorted(c.amplitude for c in p.cycles if c.stable == stable) for p in result.points]
        for k in range(max((len(a) for a in per), default=0)):
            amp = np.array([a[k] if len(a) > k else np.nan for a in per])
            curves.append((stable, result.values, amp))
    return curves


def draw_describing(ax: Axes, result: DescribingResult, continuation: Any = None,
                    difference: str = "", *, overlay: bool = False) -> Plot:
    """Predicted ψ amplitude against the swept parameter: stable cycles solid, unstable
    dashed (describing function, purple, a dot at each sweep value). With ``continuation``
    its branches are drawn first (:func:`~lagesh.plotting.continuation.draw_continuation`)
    and ``difference`` (the measured difference) is the title's second line. With
    ``overlay`` the axes already hold a diagram (the Bifurcation tab's): only the predicted
    cycles are added and the legend redone (labels, limits and title are left as they are)."""
    before = existing(ax)
    if continuation is not None:
        from lagesh.plotting.continuation import draw_continuation

        draw_continuation(ax, continuation)
    labelled = {True: False, False: False}
    for stable, v, amp in predicted_curves(result):
        ax.plot(v, amp, color=DESCRIBING_COLOR, ls="-" if stable else "--", lw=1.4,
                marker="." if stable else "x", ms=4, zorder=4,
                label=None if labelled[stable] else
                f"{'stable' if stable else 'unstable'} cycles (describing function)")
        labelled[stable] = True
    for k, (v, a) in enumerate(result.folds()):
        ax.plot(v, a, "D", color=DESCRIBING_COLOR, mfc="w", ms=6, zorder=5,
                label="fold (describing function)" if k == 0 else None)
    if overlay:
        handles, labels = ax.get_legend_handles_labels()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        legend_below(ax, handles, labels)
        return drawn([ax], before)
    model = result.model
    ax.set_xlabel(axis_label(result.name, model))
    ax.set_ylabel("ψ amplitude (rad)")
    ax.set_xlim(result.values[0], result.values[-1])
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    title = f"{model.title}: limit cycles by describing function"
    if continuation is not None:
        title = f"{model.title}: describing function against continuation"
    set_title(ax, title + (f"\n{difference}" if difference else ""), fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    legend_below(ax, handles, labels)
    return drawn([ax], before)


# -- over a plane ------------------------------------------------------------------------------
#: The points without a stable predicted cycle (none of these is in the amplitude's colours).
DECAYS_COLOR = "#DCDCDC"
UNSTABLE_ONLY_COLOR = "#FFBB78"
GROWS_COLOR = "#E377C2"
NOT_CONVERGED_COLOR = "#8C8C8C"
NO_MODE_COLOR = "#8C564B"
#: The outline of the predicted bistable region.
BISTABLE_EDGE_COLOR = "#D62728"


def describing_map_title(result: Any) -> str:
    from lagesh.plotting.figures import PACKED, PACKED_WIDTH, fixed_caption

    s = result.settings
    return (f"{result.model.title}: limit cycles predicted by describing function (one "
            f"harmonic, ψ amplitudes {s.amplitude_lo:g}–{s.amplitude_hi:g} rad; "
            f"{result.n_points:,} points, {int(result.bistable.sum()):,} bistable)\n"
            + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH))


def draw_describing_map(ax: Axes, result: Any, boundary: Any = None) -> Plot:
    """The largest stable predicted ψ amplitude (first harmonic, °) over the plane of a
    :class:`~lagesh.analysis.dynamics.describing_map.DescribingMap`, with a colour bar;
    points without a stable predicted cycle in neutral or marked colours (each in the
    legend, with its count); the predicted bistable region (equilibrium stable, a stable
    cycle predicted) outlined in red; with ``boundary`` (the linear model's exact stability
    boundary on the same plane) its curves. The Plot's ``image`` is the amplitude's."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from lagesh.analysis.dynamics.describing_map import (
        DECAYS,
        GROWS,
        NO_MODE,
        NOT_CONVERGED,
        UNSTABLE_ONLY,
    )
    from lagesh.plotting.amplitude import classes_and_degrees
    from lagesh.plotting.maps import draw_boundaries, map_legend

    before = existing(ax)
    colors = {DECAYS: DECAYS_COLOR, UNSTABLE_ONLY: UNSTABLE_ONLY_COLOR, GROWS: GROWS_COLOR,
              NOT_CONVERGED: NOT_CONVERGED_COLOR, NO_MODE: NO_MODE_COLOR}
    image, bar = classes_and_degrees(
        ax, result, result.code, colors, np.degrees(result.amplitude),
        "largest stable predicted amplitude of ψ, first harmonic (°)")
    counts = result.counts()
    s = result.settings
    handles: list[Any] = [
        Patch(color=DECAYS_COLOR, label=f"no cycle: every oscillation of {s.amplitude_lo:g}–"
                                         f"{s.amplitude_hi:g} rad decays ({counts['decays']:,})")]
    if counts["unstable cycle only"]:
        handles.append(Patch(color=UNSTABLE_ONLY_COLOR, label="only an unstable cycle predicted "
                             f"({counts['unstable cycle only']:,})"))
    if counts["grows"]:
        handles.append(Patch(color=GROWS_COLOR, label=f"grows at every amplitude up to "
                             f"{s.amplitude_hi:g} rad ({counts['grows']:,})"))
    if counts["not converged"]:
        handles.append(Patch(color=NOT_CONVERGED_COLOR,
                             label=f"not converged ({counts['not converged']:,})"))
    if counts["no oscillatory mode"]:
        handles.append(Patch(color=NO_MODE_COLOR, label="no oscillatory mode: no prediction "
                             f"({counts['no oscillatory mode']:,})"))
    bistable = result.bistable
    if bistable.any():
        ax.contour(result.x.values, result.y.values, bistable.astype(float), levels=[0.5],
                   colors=BISTABLE_EDGE_COLOR, linewidths=1.8, linestyles="--")
        handles.append(Line2D([], [], color=BISTABLE_EDGE_COLOR, lw=1.8, ls="--",
                              label=f"predicted bistable: equilibrium stable, a stable cycle "
                                    f"predicted ({int(bistable.sum()):,})"))
    if result.linear_stable.all():
        handles.append(Patch(facecolor="none", edgecolor="none",
                             label="linear: stable everywhere (no boundary)"))
    map_legend(ax, handles, [str(h.get_label()) for h in handles])
    if boundary is not None:
        draw_boundaries(ax, boundary)
    set_title(ax, describing_map_title(result), fontsize=9)
    return drawn([ax], before, image=image, colorbar=bar)
