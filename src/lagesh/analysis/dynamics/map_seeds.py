"""Seeds from an amplitude map: its limit cycles along one line start the continuation's runs.

An amplitude map (:mod:`~lagesh.analysis.dynamics.amplitude_map`, either
method) has found, point by point over a whole plane, where a disturbance ψ₀
settles on a limit cycle — far more values of the swept parameter than the
continuation's own search samples (8 by default). Its **line** through the
continuation's value of the map's other axis (the nearest grid line, at most
half a grid step away) gives, at every value of the swept parameter in the
range where the map has a cycle, two runs: from the map's own ψ₀ (on the
map's line itself, the map's own start, run under the search's settle rule)
and from the cycle's amplitude. The
runs (one batch, the search's settle rule) give seeds as the search's do
(:mod:`~lagesh.analysis.dynamics.seeds`): corrected by Newton, merged with
the branches already known, followed both ways. A map keeps amplitudes and
frequencies, not states on its cycles, so the short runs are what put a seed
on its cycle.

The map must be of the same model at the same fixed values (its two axes
aside): a map of another load says nothing about this one, and is refused with
the difference named. :class:`MapLine` is built from the map's JSON form
(:meth:`~lagesh.analysis.dynamics.amplitude_map.AmplitudeMap.as_dict`, what
``lagesh amplitude-map --json`` prints; the command line reads that file,
:func:`lagesh.cli.dynamics.read_map_line`), so the window and the command line
take the same path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.seeds import Coverage, SeedSearch, coverage_of, search_threads
from lagesh.analysis.integration.batched import iter_advance, start_points
from lagesh.analysis.integration.points import PointSet
from lagesh.analysis.integration.verdict import VERDICTS
from lagesh.analysis.progress import Work
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]

#: Fixed values of the map and of the continuation are the same when within this (relative).
SAME_VALUE_RTOL = 1e-9
#: A run's ψ₀ is at most this in size (rad; the settle rule's bound): a map's own ψ₀ is within
#: it, a cycle's amplitude as a run's ψ₀ is clipped to it.
MAX_PSI0 = math.pi / 4


@dataclass(frozen=True)
class MapLine:
    """An amplitude map's limit cycles along the swept parameter, on one grid line."""

    name: str  #: the swept parameter (one of the map's axes)
    other: str  #: the map's other axis
    other_value: float  #: the line's value of ``other``
    wanted: float  #: the continuation's value of ``other``
    psi0: float  #: rad, the map's initial disturbance
    values: tuple[float, ...]  #: of ``name``, in the range, where the line has a limit cycle
    amplitudes: tuple[float, ...]  #: rad, the map's amplitude at those values
    points: int  #: the line's points in the range
    method: str  #: how the map was computed ("simulate", "track")

    def text(self) -> str:
        where = (f"{self.other} = {self.other_value:.6g}" if self.other_value == self.wanted
                 else f"{self.other} = {self.other_value:.6g}, its nearest to {self.wanted:.6g}")
        return (f"the amplitude map's line {where} ({self.method}): {len(self.values)} of its "
                f"{self.points} points in the range have a limit cycle")

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "other": self.other, "other_value": self.other_value,
                "wanted": self.wanted, "psi0": self.psi0, "values": list(self.values),
                "amplitudes": list(self.amplitudes), "points": self.points,
                "method": self.method}


def refuse(what: str) -> LageshInputError:
    return LageshInputError(f"cannot seed from the amplitude map: {what}")


def _axis(data: Mapping[str, Any], key: str) -> tuple[str, Array]:
    ax = data.get(key)
    if not isinstance(ax, Mapping) or not isinstance(ax.get("name"), str):
        raise refuse(f"its {key!r} axis is missing (expected the JSON of "
                      "`lagesh amplitude-map --json`)")
    try:
        values = np.asarray(ax.get("values"), dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise refuse(f"its {key} values are not numbers") from None
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise refuse(f"its {key} values are not a list of finite numbers")
    return ax["name"], values


def map_line(data: Mapping[str, Any], model: GearModel, params: GearParameters, name: str,
             lo: float, hi: float) -> MapLine:
    """The line of the map ``data`` (its JSON form) along ``name`` through the value of its
    other axis in ``params``, with its cycles in [lo, hi]. Refuses (:class:`LageshInputError`,
    saying what differs) a map of another model, without ``name`` as an axis, at other fixed
    values, or whose grid does not reach the continuation's value of its other axis."""
    if not isinstance(data, Mapping):
        raise refuse("it is not a JSON object (expected `lagesh amplitude-map --json`)")
    if data.get("model") != model.name:
        raise refuse(f"it is of model {data.get('model')!r}, the continuation of "
                      f"{model.name!r}")
    (xn, xv), (yn, yv) = _axis(data, "x"), _axis(data, "y")
    if xn == yn:
        raise refuse(f"both its axes are {xn}")
    if name not in (xn, yn):
        raise refuse(f"its axes are {xn} and {yn}; the continuation sweeps {name}")
    try:
        status = np.asarray(data["status"], dtype=str)
        amplitude = np.asarray([[math.nan if v is None else v for v in row]
                                for row in data["amplitude"]], dtype=float)
        psi0 = float(data["psi0"])
    except (KeyError, TypeError, ValueError, OverflowError):
        raise refuse("its status, amplitude or psi0 is missing or malformed") from None
    if not (math.isfinite(psi0) and 0.0 < abs(psi0) <= MAX_PSI0):
        raise refuse(f"its psi0 = {psi0:g} rad is not a disturbance (allowed: 0 < |psi0| ≤ π/4)")
    if status.shape != (yv.size, xv.size) or amplitude.shape != status.shape:
        raise refuse(f"its arrays are not {yv.size} × {xv.size} (its axes' points)")
    if not set(np.unique(status)) <= set(VERDICTS):
        raise refuse("its status holds words other than verdicts")
    fixed = data.get("fixed")
    if not isinstance(fixed, Mapping):
        raise refuse("its fixed values are missing")
    ours = fixed_values(model, params, ())
    lacking = sorted(set(ours) - set(fixed) - {xn, yn})
    if lacking:
        raise refuse(f"its fixed values lack {', '.join(lacking)} (its gear cannot be compared)")
    for key, value in fixed.items():
        if key in (xn, yn) or key not in ours:
            continue
        try:
            theirs = float(value)
        except (TypeError, ValueError, OverflowError):
            raise refuse(f"its fixed value of {key} is not a number") from None
        if not math.isclose(theirs, ours[key], rel_tol=SAME_VALUE_RTOL, abs_tol=1e-12):
            raise refuse(f"it was computed at {key} = {theirs:g}, the continuation is at "
                          f"{key} = {ours[key]:g}")
    other, ov = (yn, yv) if name == xn else (xn, xv)
    if other not in ours:
        raise refuse(f"its axis {other} is not a parameter of {model.name!r}")
    wanted = ours[other]
    k = int(np.argmin(np.abs(ov - wanted)))
    step = float(np.min(np.diff(np.sort(ov)))) if ov.size > 1 else 0.0
    if abs(ov[k] - wanted) > 0.5 * step + SAME_VALUE_RTOL * max(abs(wanted), 1e-12):
        raise refuse(f"the continuation's {other} = {wanted:g} is not on its grid "
                      f"({other} {ov.min():g}…{ov.max():g}, {ov.size} points)")
    if name == xn:
        along, st, amp = xv, status[k, :], amplitude[k, :]
    else:
        along, st, amp = yv, status[:, k], amplitude[:, k]
    inside = (along >= lo) & (along <= hi)
    cyc = inside & (st == VERDICTS[0]) & np.isfinite(amp) & (amp > 0)
    return MapLine(name, other, float(ov[k]), float(wanted), psi0,
                   tuple(float(v) for v in along[cyc]), tuple(float(a) for a in amp[cyc]),
                   int(np.count_nonzero(inside)), str(data.get("method", "simulate")))


def iter_map_seeds(model: GearModel, params: GearParameters, line: MapLine,
                   search: SeedSearch) -> Work[Coverage]:
    """Runs from the map's ψ₀ and from each cycle's amplitude at every value of ``line`` (one
    batch, ``search``'s settle rule and length); yields the fraction done after each window and
    returns the :class:`~lagesh.analysis.dynamics.seeds.Coverage` (its seeds, ``source`` the
    line)."""
    values = np.asarray(line.values, dtype=float)
    psi0 = [line.psi0] * values.size + [min(a, MAX_PSI0) for a in line.amplitudes]
    at = np.concatenate([values, values])
    if at.size == 0:
        return coverage_of(search, (), np.zeros(0), np.zeros(0), None, source=line)
    sets = [start_points(model, params.replace(**{line.name: np.array([v])}),
                         search.rule(float(a))) for v, a in zip(at, psi0)]
    pts: PointSet = PointSet.concat(sets)
    pts = yield from iter_advance(model, pts, search.rule(float(psi0[0])),
                                  threads=search_threads())
    return coverage_of(search, tuple(float(v) for v in values), at, np.asarray(psi0), pts,
                       source=line)


__all__ = ["MapLine", "iter_map_seeds", "map_line"]
