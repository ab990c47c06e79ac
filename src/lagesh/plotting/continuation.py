"""Continued limit cycles: the bifurcation diagram by continuation.

Draws a :class:`~lagesh.analysis.dynamics.continuation.Continuation` (alone, or
over a simulation sweep) and one continued cycle with its Floquet multipliers.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from lagesh.analysis.dynamics.continuation import (
    FLOQUET_BAND,
    Branch,
    Continuation,
    CyclePoint,
    Orbit,
    SpecialPoint,
)
from lagesh.plotting.figures import (
    BISTABLE_COLOR,
    BISTABLE_LABEL,
    CRITICAL_COLOR,
    CYCLE_COLOR,
    PACKED,
    PACKED_WIDTH,
    STABLE_COLOR,
    STATE_LABELS,
    UNSTABLE_COLOR,
    axis_label,
    fixed_caption,
    legend_below,
    set_title,
)
from lagesh.plotting.plot import Plot, drawn, existing

UNSTABLE_CYCLE_COLOR = "#D62728"
SPECIAL_MARKERS = {"fold": "D", "period-doubling": "v", "torus": "*", "branch-point": "X"}
HOPF_MARKERS = {"supercritical": "o", "subcritical": "s", "degenerate": "P"}


def drawn_branches(result: Continuation) -> list[Branch]:
    """The branches to draw: each once, those with a cycle in the range."""
    return list(result.relevant_branches)


def _runs(points: Sequence[CyclePoint], special: Sequence[SpecialPoint] = (),
          ) -> list[tuple[bool, list[CyclePoint]]]:
    """Consecutive points of equal stability, each run sharing its first point with the
    previous run's last so the line is unbroken — or, where a located special point lies
    in the step between them (the stability changes there), both runs meeting at it."""
    runs: list[tuple[bool, list[CyclePoint]]] = []
    at = {sp.after: sp for sp in special if sp.located}
    k = 0
    for stable, group in itertools.groupby(points, key=lambda c: c.stable):
        pts = list(group)
        if runs:
            sp = at.get(k - 1)
            if sp is not None:
                joint = CyclePoint(sp.value, sp.period, sp.amplitude, stable, sp.multipliers,
                                   sp.x0)
                runs[-1][1].append(joint)
                pts.insert(0, joint)
            else:
                pts.insert(0, runs[-1][1][-1])
        k += len(list(pts)) - (1 if runs else 0)
        runs.append((stable, pts))
    return runs


def _beside(branch: Branch, hopf: float, point: CyclePoint, span: float) -> bool:
    """Whether ``point`` is a small cycle just beside the Hopf point ``hopf`` (within 2 % of
    the range, a quarter of the branch's largest amplitude): only then is the stretch
    between them the normal form's square root."""
    top = max(c.amplitude for c in branch.points)
    return abs(point.value - hopf) <= 0.02 * abs(span) and point.amplitude <= 0.25 * top


def _from_hopf(hopf: float, first: CyclePoint, samples: int = 16
               ) -> tuple[list[float], list[float]]:
    """From a Hopf point (amplitude 0) to the branch's cycle ``first`` beside it: the
    amplitude grows as √|p − p_H| (the normal form's leading order), ending exactly on
    ``first``."""
    u = np.linspace(0.0, 1.0, samples) ** 2  # dense where the root is steep
    v = hopf + u * (first.value - hopf)
    return list(v), list(first.amplitude * np.sqrt(u))


def draw_continuation(ax: Axes, result: Continuation, *, over_simulation: bool = False) -> Plot:
    """Cycle amplitude of ψ against the swept parameter, by continuation.

    The equilibrium on zero (solid where stable, dotted where it shimmies),
    each branch of cycles (solid where the cycles are stable, dashed where
    unstable), Hopf points (circle: supercritical, square: subcritical),
    special points of the branches (fold ◆, period doubling ▼, torus ★,
    branch point ✕), each labelled with its value, and the bistable stretches
    shaded in the third colour; a period-doubled branch (from a period doubling ▼) is
    marked with its period over the base branch's ("period ×2"). With ``over_simulation`` the axes already
    hold a simulation sweep (:func:`~lagesh.plotting.dynamics.draw_bifurcation`):
    only the continuation's own layers are added (the Plot's artists are those).
    """
    before = existing(ax)
    lo, hi = result.lo, result.hi
    unstable = result.critical.unstable_intervals
    for k, (a, b) in enumerate(result.bistable):
        ax.axvspan(a, b, color=BISTABLE_COLOR, alpha=0.18, lw=0,
                   label=BISTABLE_LABEL if k == 0 else None)
    if not over_simulation:
        for k, (a, b) in enumerate(unstable):
            ax.axvspan(a, b, color=UNSTABLE_COLOR, alpha=0.12, lw=0,
                       label="equilibrium unstable (shimmy)" if k == 0 else None)
        # The equilibrium: solid where stable, dotted where unstable.
        edges = sorted({lo, hi, *(v for iv in unstable for v in iv)})
        shown = {True: False, False: False}
        for a, b in itertools.pairwise(edges):
            bad = any(u <= 0.5 * (a + b) <= v for u, v in unstable)
            ax.plot([a, b], [0, 0], color="0.2", lw=2.0 if not bad else 1.2,
                    ls=":" if bad else "-",
                    label=None if shown[bad] else
                    ("equilibrium, unstable" if bad else "equilibrium, stable"))
            shown[bad] = True
    labelled = {True: False, False: False}
    for branch in drawn_branches(result):
        runs = _runs(branch.points + branch.points[:1] if branch.closed else branch.points,
                     branch.special)
        for k, (stable, pts) in enumerate(runs):
            v = [c.value for c in pts]
            amp = [c.amplitude for c in pts]
            # The branch starts at its Hopf point (and may end at another): the cycles
            # there are born at zero amplitude, growing as the square root of the distance
            # (the Hopf normal form) — drawn so, not cut off at the first cycle computed.
            if k == 0 and branch.hopf is not None and \
                    _beside(branch, branch.hopf.value, pts[0], hi - lo):
                hv, ha = _from_hopf(branch.hopf.value, pts[0])
                v, amp = [*hv, *v[1:]], [*ha, *amp[1:]]
            if k == len(runs) - 1 and branch.ends_at is not None and \
                    _beside(branch, branch.ends_at, pts[-1], hi - lo):
                hv, ha = _from_hopf(branch.ends_at, pts[-1])
                v, amp = [*v[:-1], *hv[::-1]], [*amp[:-1], *ha[::-1]]
            ax.plot(v, amp, color=CYCLE_COLOR if stable else UNSTABLE_CYCLE_COLOR,
                    ls="-" if stable else "--", lw=1.8 if stable else 1.4,
                    label=None if labelled[stable] else
                    ("stable cycles (continuation)" if stable else
                     "unstable cycles (continuation)"))
            labelled[stable] = True
        if branch.doubled_from is not None:  # which branch: its period, in the base's
            inside = [c for c in branch.points if result.in_range(c.value)]
            if inside:
                end = inside[len(inside) // 2]
                ax.annotate(f"period ×{branch.multiple}", (end.value, end.amplitude),
                            xytext=(0, -10), textcoords="offset points", fontsize=7,
                            ha="center", color="0.25")
        for sp in branch.special:
            ax.plot(sp.value, sp.amplitude, SPECIAL_MARKERS.get(sp.kind, "o"), color="k",
                    ms=7, mfc="w" if not sp.located else "k", zorder=5)
            ax.annotate(f"{sp.kind} {sp.value:.4g}", (sp.value, sp.amplitude),
                        xytext=(5, 5), textcoords="offset points", fontsize=7)
    for h in result.hopf:
        if not result.in_range(h.value):
            continue
        marker = HOPF_MARKERS[h.criticality]
        color = STABLE_COLOR if h.criticality == "supercritical" else UNSTABLE_CYCLE_COLOR
        ax.plot(h.value, 0, marker, color=color, mec="k", ms=8, zorder=6,
                label=f"Hopf, {h.criticality}")
        if not over_simulation:  # the sweep labels its exact stability changes already
            ax.annotate(f"{h.value:.4g}\n{h.frequency_hz:.1f} Hz", (h.value, 0),
                        xytext=(4, 6), textcoords="offset points", fontsize=7,
                        color=CRITICAL_COLOR)
    if over_simulation:
        _dedupe_legend(ax)
        return drawn([ax], before)
    ax.set_xlim(lo, hi)
    top = max((c.amplitude for b in drawn_branches(result) for c in b.points
               if result.in_range(c.value)), default=0.0)
    ax.set_ylim(-0.04 * (top or 0.1), 1.12 * (top or 0.1))
    ax.set_xlabel(axis_label(result.name, result.model))
    ax.set_ylabel("cycle amplitude of ψ: max ψ − ψ at the equilibrium (rad)")
    sec = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
    sec.set_ylabel("amplitude of ψ (°)")
    ax.grid(True, alpha=0.3)
    _dedupe_legend(ax)
    set_title(ax,
              f"{result.model.title} — limit cycles by continuation\n"
              + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH), fontsize=9)
    return drawn([ax], before)


def _dedupe_legend(ax: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    seen: dict[str, object] = {}
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    legend_below(ax, list(seen.values()), list(seen.keys()), most=3)


def draw_cycle(fig: Figure, orbit: Orbit, name: str, unit: str) -> Plot:
    """One continued cycle: ψ over a period, and its Floquet multipliers against the unit
    circle."""
    cycle = orbit.cycle
    a1, a2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    a1.plot(orbit.t * 1e3, orbit.states[orbit.yaw], color=CYCLE_COLOR if cycle.stable else
            UNSTABLE_CYCLE_COLOR, lw=1.6)
    a1.set_xlabel("time over one period (ms)")
    a1.set_ylabel(STATE_LABELS.get(orbit.state_names[orbit.yaw], "ψ (rad)"))
    a1.grid(True, alpha=0.3)
    set_title(a1, f"{'stable' if cycle.stable else 'unstable'} cycle at {name} = "
                  f"{cycle.value:.6g} {unit}: period {cycle.period * 1e3:.4g} ms, "
                  f"amplitude {cycle.amplitude:.4g} rad", fontsize=9)
    th = np.linspace(0, 2 * np.pi, 361)
    a2.plot(np.cos(th), np.sin(th), color="0.5", lw=1)
    mu = cycle.multipliers
    a2.plot(mu[:1].real, mu[:1].imag, "o", mfc="none", mec="k", ms=9, label="trivial (≈ 1)")
    rest = mu[1:]
    outside = np.abs(rest) > 1 + FLOQUET_BAND
    a2.plot(rest[~outside].real, rest[~outside].imag, "o", color=CYCLE_COLOR, label="inside")
    if np.any(outside):
        a2.plot(rest[outside].real, rest[outside].imag, "o", color=UNSTABLE_CYCLE_COLOR,
                label="outside: unstable")
    lim = max(1.15, 1.05 * float(np.max(np.abs(mu))))
    a2.set_xlim(-lim, lim)
    a2.set_ylim(-lim, lim)
    a2.set_aspect("equal")
    a2.grid(True, alpha=0.3)
    a2.set_ylabel("Im μ")
    set_title(a2, "Floquet multipliers", fontsize=9)
    listed = sorted(rest, key=lambda z: -abs(z))[:4]
    text = "\n".join(f"|μ| = {abs(z):.6f}" + (f", arg {np.degrees(np.angle(z)):.1f}°"
                                               if abs(z.imag) > 1e-9 else "")
                     for z in listed)
    a2.set_xlabel("Re μ\n\nlargest non-trivial multipliers:\n" + text, fontsize=8)
    legend_below(a2, *a2.get_legend_handles_labels(), fontsize=7, most=2)  # (under the label)
    return drawn([a1, a2])
