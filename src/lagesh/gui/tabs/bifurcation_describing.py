"""The Bifurcation tab's describing-function overlay (issue 21, item 3).

"Describing function" predicts the limit cycles along the tab's sweep by harmonic balance of
one harmonic (:mod:`lagesh.analysis.dynamics.describing`): no simulation, seconds. They are
drawn over the diagram (purple: stable solid, unstable dashed). When the tab shows a
continuation of the same gear and range, the describing function is also evaluated at every
continued cycle's own parameter value and the measured difference (amplitude, frequency,
Hopf points, folds) is stated in the summary
(:func:`lagesh.analysis.dynamics.describing_compare.compare_cycles`).

"Describing map" makes the same prediction at every point of the amplitude map's plane
(:mod:`lagesh.analysis.dynamics.describing_map`): the largest stable predicted amplitude,
the linear stability boundary and the predicted bistable region outlined — as
``lagesh describing-map``. It shares the amplitude map's view (its plane's inputs are the
ones that count; the settling options do not apply).
"""

from __future__ import annotations

import html
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any

import numpy as np
from PySide6.QtWidgets import QFormLayout

from lagesh.analysis.dynamics.describing import DEFAULT_SETTINGS
from lagesh.analysis.dynamics.describing_compare import (
    Comparison,
    compare_cycles,
    continuation_cycles,
)
from lagesh.analysis.dynamics.describing_map import DescribingMap, iter_describing_map
from lagesh.analysis.dynamics.describing_sweep import DescribingResult, iter_describing
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

TOOLTIP = ("Predict the limit cycles along the sweep by describing functions (the engineering "
           "method: one harmonic, each nonlinearity replaced by its first-harmonic gain, the "
           "quasi-linear eigenvalue's real part against amplitude; a cycle where it crosses "
           "zero, stable where it falls). Seconds, no simulation. With a continuation of the "
           "same gear and range shown, the difference is measured and stated")
MAP_TOOLTIP = ("Predict the limit cycles by describing functions at every point of the amplitude "
               "map's plane and map the largest stable predicted amplitude of ψ, with the "
               "linear model's stability boundary and the predicted bistable region (the "
               "equilibrium stable and a stable cycle predicted) outlined. No simulation: the "
               "whole grid at once, in chunks on the processes (or the cluster); of the "
               "settling options only the number of processes applies")


@dataclass(frozen=True)
class Described:
    """A describing-function prediction and, if a continuation was there, the comparison."""

    result: DescribingResult
    comparison: Comparison | None
    fixed: dict[str, float]


def same_case(cont: Any, model: GearModel, sweep: GridAxis, fixed: dict[str, float]) -> bool:
    """Whether a continuation is of this gear, swept parameter, range and fixed values."""
    return (cont is not None and cont.model.name == model.name and cont.name == sweep.name
            and (cont.lo, cont.hi) == (sweep.lo, sweep.hi) and cont.fixed == fixed)


def iter_described(model: GearModel, params: GearParameters, sweep: GridAxis,
                   continuation: Any = None) -> Generator[float, None, Described]:
    """The prediction along ``sweep`` and, with ``continuation``, the prediction at its
    cycles' values and the comparison; yields the fraction done."""
    share = 1.0 if continuation is None else 0.5
    gen = iter_describing(model, params, sweep.name, sweep.values)
    try:
        while True:
            yield share * next(gen)
    except StopIteration as stop:
        result: DescribingResult = stop.value
    comparison = None
    if continuation is not None:
        cycles = continuation_cycles(continuation, sweep.lo, sweep.hi)
        at = None
        if len(cycles) >= 2:
            gen = iter_describing(model, params, sweep.name,
                                  np.array(sorted({c[0] for c in cycles})))
            try:
                while True:
                    yield 0.5 + 0.5 * next(gen)
            except StopIteration as stop:
                at = stop.value
        comparison = compare_cycles(result, cycles, at, continuation)
    return Described(result, comparison, fixed_values(model, params, (sweep.name,)))


def described_summary(d: Described) -> str:
    """The summary's lines (HTML) of a prediction, the difference stated."""
    r = d.result
    unit = r.model.spec(r.name).unit
    n = len(r.cycles)
    n_stable = sum(c.stable for c in r.cycles)
    s = r.settings
    text = (f"<b>Describing function</b> (one harmonic, ψ amplitudes {s.amplitude_lo:g}–"
            f"{s.amplitude_hi:g} rad searched): {n} cycles predicted at {len(r.points)} values "
            f"({n_stable} stable, {n - n_stable} unstable)")
    folds = ", ".join(f"{v:.5g}" for v, _ in r.folds())
    if folds:
        text += f"; folds at {r.name} = {folds} {unit}"
    if d.comparison is None:
        text += "; run Continue branches (same range) first to measure the difference"
    else:
        text += "<br>Against continuation: " + html.escape(d.comparison.text(r.name, unit))
    return text


class DescribingOverlay:
    """The button, the prediction and its drawing on the host :class:`BifurcationTab`."""

    def __init__(self, tab: Any, layout: QFormLayout) -> None:
        self.tab = tab
        self.described: Described | None = None
        self.button = tab.action_button(layout, "Describing function", TOOLTIP, self.run)
        self.map: DescribingMap | None = None
        self.map_button = tab.action_button(layout, "Describing map", MAP_TOOLTIP, self.run_map)

    def run(self) -> None:
        args = self.tab.collect(self.tab.request)
        if args is None:
            return
        model, params, sweep = args[0], args[1], args[2]
        fixed = fixed_values(model, params, (sweep.name,))
        cont = self.tab.continued
        cont = cont if same_case(cont, model, sweep, fixed) else None
        self.tab.view = "sweep"
        self.tab.start(iter_described, model, params, sweep, cont,
                       label=f"describing function along {sweep.name} {sweep.lo:g}…{sweep.hi:g}",
                       on_done=self.show)

    def show(self, described: Described) -> None:
        self.described = described
        self.tab.view = "sweep"
        self.tab._redraw()
        self.tab.feedback.note(f"describing function done: {len(described.result.cycles)} "
                               "cycles predicted")
        self.tab.resultShown.emit(described.result)

    def shown(self) -> bool:
        """Whether the prediction belongs with what the tab shows (the same gear and swept
        parameter as its sweep and continuation, if any)."""
        d = self.described
        if d is None:
            return False
        r = d.result
        others = [x for x in (self.tab.result, self.tab.continued) if x is not None]
        return all(x.model.name == r.model.name and
                   getattr(x, "name", None) in (None, r.name) for x in others)

    def draw(self, ax: Any) -> None:
        if self.shown():
            from lagesh.plotting.describing import draw_describing

            assert self.described is not None
            draw_describing(ax, self.described.result, overlay=bool(ax.lines))

    def summary(self) -> str:
        return described_summary(self.described) if self.shown() and self.described else ""


    # -- over the amplitude map's plane ------------------------------------------------------
    def run_map(self) -> None:
        args = self.tab.collect(self.tab.amplitude_request)
        if args is None:
            return
        model, params, x, y, _rule, workers = args
        self.tab.view = "amplitude"  # the plane's inputs are the ones that count
        self.tab.start(iter_describing_map, model, params, x, y, DEFAULT_SETTINGS, workers,
                       self.tab.session.scheduler,
                       label=f"describing-function map, {x.n} × {y.n} points on "
                             f"{self.tab._where(workers)}",
                       on_done=self.show_map)

    def show_map(self, result: DescribingMap) -> None:
        from lagesh.analysis.stability.boundary import map_boundary
        from lagesh.analysis.stability.maps import stability_map
        from lagesh.plotting.describing import draw_describing_map

        self.map = result
        self.tab.view = "amplitude"
        boundary = map_boundary(stability_map(result.model, result.model.defaults(
            **result.fixed), result.x, result.y))
        self.tab.plot.draw(lambda fig: draw_describing_map(fig.add_subplot(), result, boundary),
                           lambda path: write_describing_map_csv(path, result))
        self.tab.summary.setText(describing_map_summary(result))
        self.tab.feedback.note(f"describing map done: {int(result.bistable.sum()):,} bistable "
                               f"of {result.n_points:,} points")
        self.tab.resultShown.emit(result)


def describing_map_summary(r: DescribingMap) -> str:
    """The summary (HTML) of a describing-function map."""
    s = r.settings
    counts = r.counts_text()
    rng = r.amplitude_range()
    amp = ("no stable cycle predicted" if rng is None else
           f"largest stable predicted amplitude {rng[0]:.4g}–{rng[1]:.4g} rad")
    b = r.bistable
    text = (f"<b>Describing function</b> over {html.escape(r.x.text())} × "
            f"{html.escape(r.y.text())} (one harmonic, ψ amplitudes {s.amplitude_lo:g}–"
            f"{s.amplitude_hi:g} rad): {counts}; <b>{amp}</b>; "
            + (f"<b>{int(b.sum()):,} bistable points</b> (the equilibrium stable and a stable "
               "cycle predicted: a large disturbance shimmies), outlined dashed" if b.any() else
               "<b>no bistable point</b> (no stable predicted cycle beside a stable "
               "equilibrium)")
            + f". Computed in {r.seconds:.1f} s; the black line is the linear model's exact "
            "stability boundary.")
    if r.unconverged:
        text += f" Not converged at {r.unconverged:,} grid × amplitude points (left out)."
    return text


def write_describing_map_csv(path: str, r: DescribingMap) -> None:
    """One line per grid point, as ``lagesh describing-map --csv``."""
    import csv

    from lagesh.project import atomic_text_file

    with atomic_text_file(path) as fh:
        csv.writer(fh).writerows(r.table())
