"""How the Bifurcation tab reports its results: the summary of a simulation sweep and of a
continuation, whether the two can be drawn together, and the window of one continued
cycle over a period with its Floquet multipliers."""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtWidgets import QDialog, QVBoxLayout, QWidget

from lagesh.analysis.dynamics.continuation import Continuation, Orbit
from lagesh.analysis.dynamics.limit_cycle import Bifurcation
from lagesh.analysis.stability.critical import describe_unstable_intervals
from lagesh.export import write_table
from lagesh.gui.canvas import PlotPanel
from lagesh.plotting.continuation import draw_cycle, drawn_branches


def bifurcation_summary(result: Bifurcation) -> str:
    """What the sweep found, in a few sentences (rich text)."""
    name, unit = result.sweep.name, result.model.spec(result.sweep.name).unit
    counts = result.counts()
    n = len(result.points)
    parts = []
    cyc = result.status == "limit cycle"
    if counts["limit cycle"]:
        amp = result.amplitude[cyc]
        freq = result.frequency_hz[cyc]
        at = result.values[cyc][int(np.argmax(amp))]
        parts.append(
            f"<b>limit cycles at {counts['limit cycle']} of {n} points</b>, ψ amplitude up to "
            f"<b>{amp.max():.4g} rad ({math.degrees(amp.max()):.2f}°)</b> at {name} = {at:.4g} "
            f"{unit}, {np.nanmin(freq):.1f}–{np.nanmax(freq):.1f} Hz")
    if counts["decayed"]:
        parts.append(f"{counts['decayed']} decay to rest")
    if counts["not settled"]:
        parts.append(f"<span style='color:#b71c1c'>{counts['not settled']} not settled after "
                     f"{result.rule.t_max:g} s</span> (no cycle claimed; raise t_max)")
    if counts["diverged"]:
        parts.append(f"<span style='color:#b71c1c'>{counts['diverged']} diverged</span> "
                     "(|ψ| > π/2)")
    return (f"<b>{result.model.title}, nonlinear tyre,</b> {result.sweep.text()}: "
            + "; ".join(parts) + ".<br><b>Linear model:</b> "
            + describe_unstable_intervals(result.critical))


def continuation_summary(result: Continuation) -> str:
    """What the continuation found, in a few sentences (rich text)."""
    name, unit = result.name, result.model.spec(result.name).unit
    parts = []
    for h in result.hopf:
        if not result.in_range(h.value):
            continue
        side = {1: "above", -1: "below", 0: ""}[h.cycle_side]
        parts.append(f"Hopf at {name} = {h.value:.4g} {unit} ({h.frequency_hz:.1f} Hz): "
                     f"<b>{h.criticality}</b>" + (f", cycles born {side}" if side else ""))
    if not parts:
        parts.append("no Hopf point in the range")
    for b in drawn_branches(result):
        n_stable = sum(c.stable for c in b.points)
        origin = (f"branch from {b.hopf.value:.4g}" if b.hopf is not None else
                  f"period-{b.multiple} branch from the period doubling at {b.start:.4g}"
                  if b.doubled_from is not None else
                  f"{'isola' if b.closed else 'family'} through {b.start:.4g} (no Hopf point)")
        text = (f"{origin}: {len(b.points)} cycles ({n_stable} stable, "
                f"{len(b.points) - n_stable} unstable)")
        for sp in b.special:
            text += f", {sp.kind} at {sp.value:.4g}"
        parts.append(text)
    if result.coverage is not None:
        parts.append("search by simulation: " + result.coverage.text(name, unit))
    if result.map_coverage is not None:
        parts.append("seeded from " + result.map_coverage.text(name, unit))
    if result.bistable:
        stretches = ", ".join(f"{a:.4g}–{b:.4g}" for a, b in result.bistable)
        parts.append(f"<span style='color:#6a1b9a'><b>bistable — stable, but a large "
                     f"disturbance shimmies — for {name} {stretches} {unit}</b></span>")
    else:
        parts.append("no stable cycle beside the stable equilibrium (not bistable)")
    return ("<b>Continuation:</b> " + "; ".join(parts)
            + ". Click a continued cycle to see it and its Floquet multipliers.")


def same_gear(sweep: Bifurcation, cont: Continuation) -> bool:
    """Whether a simulation sweep and a continuation are of the same gear and range (so they
    can be drawn together, the sweep a check of the continuation)."""
    return (sweep.model.name == cont.model.name and sweep.sweep.name == cont.name
            and (sweep.sweep.lo, sweep.sweep.hi) == (cont.lo, cont.hi)
            and sweep.fixed == cont.fixed)


class CycleDialog(QDialog):
    """One continued cycle over a period, with its Floquet multipliers (and export)."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Limit cycle")
        self.resize(900, 420)
        self.plot = PlotPanel("Click a continued cycle in the Bifurcation tab.")
        layout = QVBoxLayout(self)
        layout.addWidget(self.plot)
        self.orbit: Orbit | None = None

    def show_orbit(self, orbit: Orbit, name: str, unit: str) -> None:
        self.orbit = orbit
        c = orbit.cycle
        self.setWindowTitle(f"{'Stable' if c.stable else 'Unstable'} limit cycle at {name} = "
                            f"{c.value:.6g} {unit}")

        def data(path: str) -> None:
            write_table(path, ["t", *orbit.state_names],
                        [orbit.t, *(orbit.states[k] for k in range(orbit.states.shape[0]))])

        self.plot.draw(lambda fig: draw_cycle(fig, orbit, name, unit), data)
        self.show()
        self.raise_()
