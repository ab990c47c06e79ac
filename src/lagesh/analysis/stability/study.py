"""Parameter studies: the thesis's tables of stable share, automated.

A study computes one stability map over the same x–y plane for every
combination of a *row* parameter's values and (optionally) a *column*
parameter's values, e.g. rows k_psi = 100000, 75000, 50000, 25000 and
columns Fz = 5000, 10000 over the e–V plane. The result holds the stable
share of each map as a rows × columns table, the change between
neighbouring rows, and the maps themselves (for a grid of small plots).

:func:`iter_parameter_study` is a generator yielding the fraction done (a
cancel point for the GUI's worker) and returning the
:class:`ParameterStudy`; :func:`parameter_study` runs it.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.parallel import check_scheduler, run_pieces
from lagesh.analysis.progress import forward, run
from lagesh.analysis.stability.maps import (
    MAX_MAP_POINTS,
    StabilityMap,
    check_map_request,
    iter_stability_map,
    map_parameters,
)
from lagesh.analysis.stability.trust import check_method, choose_method
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import check_used_by, fixed_values

#: Most maps (rows × columns) one study may hold.
MAX_STUDY_MAPS = 400


@dataclass(frozen=True)
class StudyAxis:
    """A parameter taking a list of values (a study's rows or columns)."""

    name: str
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.values:
            raise LageshInputError(f"{self.name} needs at least one value")
        if not all(math.isfinite(v) for v in self.values):
            raise LageshInputError(f"{self.name} values must be finite")
        if len(set(self.values)) != len(self.values):
            raise LageshInputError(f"{self.name} values repeat; allowed: distinct values")

    def check(self, model: GearModel) -> None:
        """Refuse a parameter ``model`` does not have, or values it may not take."""
        check_used_by(model, self.name)
        model.spec(self.name).check(np.asarray(self.values, dtype=float))

    @classmethod
    def parse(cls, text: str) -> StudyAxis:
        """Parse ``NAME=v1,v2,...``."""
        name, sep, raw = text.partition("=")
        name = name.strip()
        if not sep or not name or not raw.strip():
            raise LageshInputError(f"{text!r} is not NAME=v1,v2,... (e.g. k_psi=100000,75000)")
        try:
            values = tuple(float(v) for v in raw.split(","))
        except ValueError:
            raise LageshInputError(
                f"{text!r}: values must be comma-separated numbers (e.g. k_psi=100000,75000)"
            ) from None
        if not all(math.isfinite(v) for v in values):
            raise LageshInputError(f"{text!r}: values must be finite")
        return cls(name, values)

    def text(self) -> str:
        return f"{self.name}={','.join(f'{v:g}' for v in self.values)}"


@dataclass(frozen=True)
class ParameterStudy:
    """Stable share of one plane for each (row value, column value)."""

    model: GearModel
    method: str
    x: GridAxis
    y: GridAxis
    rows: StudyAxis
    cols: StudyAxis | None  #: None: a single column at the fixed parameters
    fixed: dict[str, float]  #: every parameter not on an axis, a row or a column
    maps: tuple[tuple[StabilityMap, ...], ...]  #: [row][col]
    method_note: str = ""  #: why the default method is eigen (Routh–Hurwitz not trusted)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.maps), len(self.maps[0])

    @property
    def stable_percent(self) -> NDArray[np.float64]:
        """(rows, cols) stable share of each map, %."""
        return np.array([[m.stable_percent for m in row] for row in self.maps])

    @property
    def row_change_points(self) -> NDArray[np.float64]:
        """(rows − 1, cols): share of row i+1 minus share of row i, percentage points."""
        return np.diff(self.stable_percent, axis=0)

    @property
    def row_change_percent(self) -> NDArray[np.float64]:
        """(rows − 1, cols): relative change from row i to row i+1, % of row i's share.

        nan where row i's share is 0.
        """
        s = self.stable_percent
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(s[:-1] > 0, 100.0 * (s[1:] - s[:-1]) / s[:-1], np.nan)

    @property
    def row_unit(self) -> str:
        """The unit of the rows' parameter."""
        return self.model.spec(self.rows.name).unit

    @property
    def col_unit(self) -> str:
        """The unit of the columns' parameter ("" for a single column)."""
        return "" if self.cols is None else self.model.spec(self.cols.name).unit

    @property
    def col_labels(self) -> list[str]:
        if self.cols is None:
            return ["fixed"]
        return [f"{self.cols.name} = {v:g} {self.col_unit}" for v in self.cols.values]

    @property
    def row_labels(self) -> list[str]:
        return [f"{self.rows.name} = {v:g} {self.row_unit}" for v in self.rows.values]

    def as_dict(self) -> dict[str, object]:
        def nan_none(a: NDArray[np.float64]) -> list[list[float | None]]:
            return [[None if math.isnan(v) else float(v) for v in row] for row in a]

        return {
            "model": self.model.name,
            "method": self.method,
            "x": {"name": self.x.name, "min": self.x.lo, "max": self.x.hi, "n": self.x.n},
            "y": {"name": self.y.name, "min": self.y.lo, "max": self.y.hi, "n": self.y.n},
            "rows": {"name": self.rows.name, "values": list(self.rows.values)},
            "cols": (None if self.cols is None
                     else {"name": self.cols.name, "values": list(self.cols.values)}),
            "stable_percent": self.stable_percent.tolist(),
            "row_change_percent": nan_none(self.row_change_percent),
            "row_change_points": self.row_change_points.tolist(),
            "fixed": self.fixed,
        } | ({"method_note": self.method_note} if self.method_note else {})


def check_study_request(x: GridAxis, y: GridAxis, rows: StudyAxis, cols: StudyAxis | None) -> None:
    """Refuse repeated parameters and studies too large for bounded memory and time."""
    check_map_request(x, y)
    names = [x.name, y.name, rows.name] + ([cols.name] if cols else [])
    if len(set(names)) != len(names):
        raise LageshInputError(
            "x, y, rows and columns must be four different parameters, got " + ", ".join(names)
        )
    n_maps = len(rows.values) * (len(cols.values) if cols else 1)
    if n_maps > MAX_STUDY_MAPS:
        raise LageshInputError(
            f"{n_maps} maps requested; allowed: at most {MAX_STUDY_MAPS} row × column combinations"
        )
    if n_maps * x.n * y.n > MAX_MAP_POINTS:
        raise LageshInputError(
            f"{n_maps} maps of {x.n} × {y.n} points = {n_maps * x.n * y.n:,} points; "
            f"allowed: at most {MAX_MAP_POINTS:,} in one study"
        )


def _map_changes(rows: StudyAxis, cols: StudyAxis | None) -> list[dict[str, float]]:
    """What each map of a study sets, row by row (each row's columns in order)."""
    return [{rows.name: rv} | ({cols.name: cv} if cols else {})
            for rv in rows.values for cv in (cols.values if cols else (None,))]


def iter_parameter_study(
    model: GearModel,
    params: GearParameters,
    x: GridAxis,
    y: GridAxis,
    rows: StudyAxis,
    cols: StudyAxis | None = None,
    method: str | None = None,
    scheduler: str | None = None,
) -> Generator[float, None, ParameterStudy]:
    """Compute a study map by map (chunk by chunk), yielding the fraction done.

    ``method``: "routh" (refused unless trustworthy for every map of the study),
    "eigen", or None — routh if it is trustworthy for every map, else eigen for all.
    With ``scheduler`` (``tcp://HOST:PORT``) every map is a task of that Dask cluster
    (:func:`lagesh.analysis.parallel.run_pieces`), the same computation as here.
    """
    if method is not None:
        check_method(method)
    check_study_request(x, y, rows, cols)
    params = map_parameters(model, params, x, y, "a study")
    for axis in (rows, *([cols] if cols else [])):
        axis.check(model)
    changes = _map_changes(rows, cols)
    # One method for every map: routh only if it is trustworthy for each of them.
    note = ""
    for c in changes:
        chosen, why = choose_method(model, params.replace(**c), x, y, method)
        if chosen == "eigen" and method is None:
            method, note = "eigen", why
    method = method or "routh"
    total = len(changes)
    flat: list[StabilityMap] = []
    if scheduler is not None:
        pieces = [(model, params.replace(**c), x, y, method) for c in changes]
        found: list[StabilityMap | None] = [None] * total
        gen = run_pieces(_study_map, pieces, scheduler=check_scheduler(scheduler))
        try:
            for done, (k, one) in enumerate(gen, start=1):
                found[k] = one
                yield done / total
        finally:
            gen.close()  # a cancel: the cluster's tasks are cancelled
        flat = [f for f in found if f is not None]
    else:
        for done, c in enumerate(changes):
            flat.append((yield from forward(
                iter_stability_map(model, params.replace(**c), x, y, method),
                done / total, (done + 1) / total)))
    nc = len(cols.values) if cols else 1
    maps = tuple(tuple(flat[i * nc:(i + 1) * nc]) for i in range(len(rows.values)))
    used = {x.name, y.name, rows.name} | ({cols.name} if cols else set())
    fixed = fixed_values(model, params, used)
    return ParameterStudy(model, method, x, y, rows, cols, fixed, maps, note)


def parameter_study(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                    rows: StudyAxis, cols: StudyAxis | None = None, method: str | None = None,
                    scheduler: str | None = None) -> ParameterStudy:
    """Stable share of the x–y plane for every (row, column) value; see the module doc."""
    return run(iter_parameter_study(model, params, x, y, rows, cols, method, scheduler))


def _study_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
               method: str) -> StabilityMap:
    """One map of a study (a task on a cluster: a module-level, pure function)."""
    return run(iter_stability_map(model, params, x, y, method))


def study_table(result: ParameterStudy) -> tuple[list[str], list[NDArray[np.float64]]]:
    """Long-format columns for CSV: row value, column value, stable %, change from the row above."""
    s = result.stable_percent
    change = np.vstack([np.full((1, s.shape[1]), np.nan), result.row_change_percent])
    points = np.vstack([np.full((1, s.shape[1]), np.nan), result.row_change_points])
    nr, nc = s.shape
    rv = np.repeat(np.asarray(result.rows.values, dtype=float), nc)
    header = [result.rows.name]
    cols: list[NDArray[np.float64]] = [rv]
    if result.cols is not None:
        header.append(result.cols.name)
        cols.append(np.tile(np.asarray(result.cols.values, dtype=float), nr))
    header += ["stable_percent", "row_change_percent", "row_change_points"]
    cols += [s.ravel(), change.ravel(), points.ravel()]
    return header, cols
