"""Motion over time: time histories, limit cycles and bifurcation diagrams.

A time history updates in place while a parameter moves
(:func:`update_time_history`).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from lagesh.analysis.dynamics.limit_cycle import Bifurcation, LimitCycle
from lagesh.analysis.dynamics.simulation import Simulation
from lagesh.plotting.figures import (
    CLOSED_COLOR,
    CRITICAL_COLOR,
    CYCLE_COLOR,
    PACKED,
    PACKED_WIDTH,
    STATE_LABELS,
    UNSETTLED_COLOR,
    UNSTABLE_COLOR,
    axis_label,
    fixed_caption,
    legend_below,
    set_title,
)
from lagesh.plotting.plot import Plot, drawn, existing


def _history_names(sim: Simulation) -> list[str]:
    return [n for n in ("psi", "delta", "y1") if n in sim.state_names]


def _history_title(sim: Simulation, verdict: str | None, moved: str = "") -> str:
    kind = "nonlinear" if sim.nonlinear else "linear"
    title = f"{sim.model.title}, {kind} model"
    if verdict:
        title += f" — {verdict}"
    if moved:
        title += f"\n{moved}"
    if sim.diverged:
        title += f"\n(stopped at t = {sim.t[-1]:.3g} s: the state exceeded 10⁶)"
    return title


def draw_time_history(fig: Figure, sim: Simulation, verdict: str | None = None,
                      moved: str = "") -> Plot:
    """ψ(t) (and δ(t), y₁(t) where the model has them), one axis each, shared time;
    ``moved``: a line under the title (a parameter being moved, with its value). The
    Plot's Axes and lines are the states', top to bottom."""
    names = _history_names(sim)
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names):
        ax.plot(sim.t, sim.state(name), lw=0.9, color=CLOSED_COLOR, label=name)
        ax.set_ylabel(STATE_LABELS[name])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t (s)")
    set_title(axes[0], _history_title(sim, verdict, moved), fontsize=10)
    return drawn(list(axes))


def update_time_history(plot: Plot, sim: Simulation, verdict: str | None = None,
                        moved: str = "") -> bool:
    """Show ``sim`` in the ``plot`` drawn by :func:`draw_time_history` (new data and title,
    limits rescaled, no new artist); False if it cannot hold it (other states)."""
    axes = plot.axes
    names = _history_names(sim)
    if len(names) != len(axes) or any(len(ax.lines) != 1 for ax in axes):
        return False
    for ax, name in zip(axes, names):
        ax.lines[0].set_data(sim.t, sim.state(name))
        ax.relim()
        ax.autoscale_view()
    set_title(axes[0], _history_title(sim, verdict, moved), fontsize=10)
    return True


def draw_bifurcation(ax: Axes, result: Bifurcation) -> Plot:
    """Limit-cycle amplitude of ψ against the swept parameter.

    Filled dots: settled limit cycles (joined); hollow dots on zero: the
    motion decays to rest; red crosses: not settled by t_max (plotted at the
    last window's amplitude, which is not a cycle amplitude); red triangles:
    diverged. Dashed vertical lines: the linear model's exact stability
    changes; shading: where the linear model is unstable.
    """
    before = existing(ax)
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
    ax.set_xlabel(axis_label(result.sweep.name, result.model))
    ax.set_ylabel("limit-cycle amplitude of ψ (rad)")
    sec = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
    sec.set_ylabel("amplitude of ψ (°)")
    ax.grid(True, alpha=0.3)
    legend_below(ax, *ax.get_legend_handles_labels(), most=3)  # (the curves fill the axes)
    set_title(ax,
        f"{result.model.title}, nonlinear tyre — bifurcation diagram "
        f"(start ψ0 = {result.rule.psi0:g} rad, settled to {100 * result.rule.tolerance:g} %)\n"
        + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH),
        fontsize=9,
    )
    return drawn([ax], before)


def draw_limit_cycle(fig: Figure, result: LimitCycle) -> Plot:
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
    legend_below(a1, *a1.get_legend_handles_labels(), most=2)
    set_title(a1, f"{result.model.title}, nonlinear tyre, start ψ0 = {result.rule.psi0:g} rad\n"
                 f"{result.describe()}", fontsize=9)
    a2.plot(result.t_last, result.psi_last, lw=0.9, color=CYCLE_COLOR)
    a2.set_xlabel("time t (s)")
    a2.set_ylabel("yaw angle ψ (rad)")
    a2.grid(True, alpha=0.3)
    set_title(a2, f"last window ({result.t_last[0]:.2f}–{result.t_last[-1]:.2f} s)", fontsize=9)
    return drawn([a1, a2])
