"""A point clicked on a stability map: the grid point nearest to it, its verdict by the
eigenvalues, and the critical values through it along both axes, with their words."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagesh.analysis.stability.maps import StabilityMap
from lagesh.analysis.stability.verdict import PointStability, point_stability
from lagesh.app.maps import CriticalLine, critical_lines
from lagesh.models import GearModel


@dataclass(frozen=True)
class PointReport:
    """A grid point of a map, with its eigen-analysis and the critical values through it."""

    model: GearModel
    values: dict[str, float]  #: the two axis parameters at the grid point
    grid_stable: bool  #: the map's verdict at that point
    stability: PointStability
    critical: tuple[CriticalLine, ...]

    @property
    def where(self) -> str:
        """"e = 0.1325 m, V = 85 m/s"."""
        return ", ".join(f"{k} = {v:.6g} {self.model.spec(k).unit}".rstrip()
                         for k, v in self.values.items())

    @property
    def verdict_text(self) -> str:
        """"stable — largest real part -1.2 1/s, <modes>" (and a note on the boundary)."""
        ps = self.stability
        verdict = "stable" if ps.stable else "unstable (shimmy)"
        text = f"{verdict} — largest real part {ps.max_real:+.4g} 1/s, {ps.describe_modes()}."
        if ps.stable != self.grid_stable:
            text += " (On the boundary: the map's method classified it the other way.)"
        return text


def nearest_point(result: StabilityMap, x: float, y: float) -> tuple[dict[str, float], bool]:
    """The grid point of ``result`` nearest to (x, y): its axis values and the map's verdict."""
    ix = int(np.argmin(np.abs(result.x_values - x)))
    iy = int(np.argmin(np.abs(result.y_values - y)))
    values = {result.x.name: float(result.x_values[ix]), result.y.name: float(result.y_values[iy])}
    return values, bool(result.stable[iy, ix])


def point_report(result: StabilityMap, values: dict[str, float],
                 grid_stable: bool | None = None) -> PointReport:
    """The report of the point ``values`` (both axes of ``result``) on the map ``result``;
    ``grid_stable``: the map's verdict there (None: that of the nearest grid point)."""
    if grid_stable is None:
        grid_stable = nearest_point(result, values[result.x.name], values[result.y.name])[1]
    m = result.model
    ps = point_stability(m, m.defaults(**{**result.fixed, **values}))
    return PointReport(m, dict(values), grid_stable, ps, tuple(critical_lines(result, values)))


def clicked_point(result: StabilityMap, x: float, y: float) -> PointReport:
    """The report of the grid point nearest to a click at (x, y) on the map ``result``."""
    values, grid_stable = nearest_point(result, x, y)
    return point_report(result, values, grid_stable)
