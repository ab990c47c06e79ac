"""Measured data for a fit: time histories of test runs and modal points, read and checked.

A :class:`Record` is one test run — a drum or rig run, a taxi test: the
measured signals (by model state name) on strictly increasing times, and the
operating point of the run (``at``, e.g. ``{"V": 30.0}``). A
:class:`ModalPoint` is one measured mode: its frequency and damping ratio at
a speed. :func:`read_record` and :func:`read_modal` read them from CSV files
and refuse what cannot be right, each refusal one line naming the file, the
row or column and what is allowed (:class:`~lagesh.errors.LageshInputError`):

* unsorted or repeated times, empty or NaN cells, a row of the wrong length;
* a column that is not ``t`` or one of the model's states;
* values implausible for the model — units off by 1000: a coordinate (an
  angle, rad) beyond ±π/2, a speed outside the model's bounds, a damping
  ratio given in percent;
* a record with fewer than :data:`MIN_SAMPLES` samples, or shorter than one
  period of the model's fastest lightly damped mode at its operating point.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError, ParameterError
from lagesh.models import GearModel, GearParameters

__all__ = ["LIGHTLY_DAMPED", "MIN_SAMPLES", "ModalPoint", "Record", "check_at", "read_modal",
           "read_record", "record_params"]

Array = NDArray[np.float64]

#: Fewest samples a record may have.
MIN_SAMPLES = 20
#: A mode with a damping ratio below this is "lightly damped": a record must hold one
#: period of the fastest such mode at its operating point.
LIGHTLY_DAMPED = 0.3
#: Largest |coordinate| (rad) believed: a gear's angles are small; beyond this the file is
#: likely in degrees (or milliradians).
MAX_ANGLE = math.pi / 2
MODAL_COLUMNS = ("V", "frequency_hz", "damping_ratio")


@dataclass(frozen=True)
class Record:
    """One test run: a time history at one operating point.

    ``t`` (m,) s, strictly increasing; ``columns``: measured signals by model state name,
    each (m,) in SI units; ``at``: the run's operating point (parameter → value);
    ``x0``: the initial state if known (every state, by name), else it is estimated
    with the parameters.
    """

    name: str
    t: Array
    columns: dict[str, Array]
    at: dict[str, float]
    x0: dict[str, float] | None = field(default=None)

    @property
    def samples(self) -> int:
        return int(self.t.size)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


@dataclass(frozen=True)
class ModalPoint:
    """One measured mode: frequency (Hz) and damping ratio (fraction) at speed V (m/s);
    ``mode``: its name as :mod:`lagesh.analysis.stability.modes` calls modes ("yaw",
    "lateral", …), or None to match the model's mode nearest in frequency."""

    V: float
    frequency_hz: float
    damping_ratio: float
    mode: str | None = None


def _read_rows(path: str | Path) -> tuple[str, list[str], list[list[str]]]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise LageshInputError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise LageshInputError(f"{p}: not a text file; allowed: CSV with a header row") from None
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if not rows:
        raise LageshInputError(f"{p}: empty; allowed: CSV with a header row and data rows")
    header = [c.strip() for c in rows[0]]
    return str(p), header, rows[1:]


def _numbers(where: str, header: list[str], rows: list[list[str]],
             text_columns: tuple[str, ...] = ()) -> tuple[dict[str, Array], dict[str, list[str]]]:
    """The columns as float arrays (and the text columns as strings); a cell that is empty,
    not a number or NaN is refused naming its row (the header is row 1) and column."""
    numbers: dict[str, list[float]] = {h: [] for h in header if h not in text_columns}
    texts: dict[str, list[str]] = {h: [] for h in header if h in text_columns}
    for k, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise LageshInputError(f"{where}: row {k} has {len(row)} cells; allowed: "
                                   f"{len(header)}, one per column of the header")
        for h, cell in zip(header, row):
            cell = cell.strip()
            if h in texts:
                texts[h].append(cell)
                continue
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise LageshInputError(f"{where}: row {k}, column {h}: {cell!r} is not a finite "
                                       "number; allowed: finite numbers in every cell (no NaN "
                                       "rows)")
            numbers[h].append(v)
    return {h: np.asarray(v, dtype=float) for h, v in numbers.items()}, texts


def check_at(model: GearModel, at: Mapping[str, float], where: str = "--at") -> dict[str, float]:
    """The operating point ``at`` as floats, each a parameter of ``model`` within its bounds."""
    out: dict[str, float] = {}
    for name, value in at.items():
        if not model.uses(name):
            raise LageshInputError(f"{where}: {name!r} is not a parameter of the {model.name} "
                                   f"model; allowed: {', '.join(model.parameter_names)}")
        try:
            out[name] = float(model.spec(name).check(value))  # type: ignore[arg-type]
        except ParameterError as exc:
            raise LageshInputError(f"{where}: {exc}") from None
    return out


def record_params(model: GearModel, params: GearParameters | None,
                  at: Mapping[str, float]) -> GearParameters:
    """The model's parameters at a record's operating point: ``params`` (default: the model's
    defaults) with ``at`` applied."""
    base = model.defaults() if params is None else model.bind(params)
    return GearParameters({**base.as_dict(), **at}, specs=model.parameters)


def _fastest_light_period(model: GearModel, params: GearParameters) -> float:
    """The period (s) of the fastest lightly damped mode at ``params`` (0 if none)."""
    A, _ = model.state_matrices(params)
    A = np.asarray(A, dtype=float).reshape(model.n_states, model.n_states)
    if not np.all(np.isfinite(A)):
        return 0.0
    ev = np.linalg.eigvals(A)
    fastest = 0.0
    for lam in ev:
        if lam.imag <= 0:
            continue
        zeta = -lam.real / abs(lam)
        if zeta < LIGHTLY_DAMPED:
            fastest = max(fastest, lam.imag / (2 * math.pi))
    return 1.0 / fastest if fastest > 0 else 0.0


def read_record(path: str | Path, model: GearModel, at: Mapping[str, float],
                params: GearParameters | None = None) -> Record:
    """Read one test run from a CSV file: header ``t`` plus model state names, SI units.

    Parameters
    ----------
    path
        The CSV file (any sample rate; times in s, strictly increasing).
    model
        The model whose states name the columns.
    at
        The run's operating point (parameter → value, e.g. ``{"V": 30.0}``).
    params
        The other parameters (default: the model's defaults): the record's length is
        checked against the model's fastest lightly damped mode at this point.

    Raises
    ------
    LageshInputError
        For bad data (see the module doc), one line naming the file, row or column.
    """
    where, header, rows = _read_rows(path)
    allowed = ("t", *model.states)
    if "t" not in header:
        raise LageshInputError(f"{where}: no column t in the header; allowed columns: "
                               f"{', '.join(allowed)}")
    for h in header:
        if h not in allowed:
            raise LageshInputError(f"{where}: column {h!r} is not t or a state of the "
                                   f"{model.name} model; allowed columns: {', '.join(allowed)}")
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise LageshInputError(f"{where}: column {dup!r} appears twice; allowed: each once")
    if len(header) < 2:
        raise LageshInputError(f"{where}: only t; allowed: t and at least one of "
                               f"{', '.join(model.states)}")
    cols, _ = _numbers(where, header, rows)
    t = cols.pop("t")
    if t.size < MIN_SAMPLES:
        raise LageshInputError(f"{where}: {t.size} samples; allowed: at least {MIN_SAMPLES}")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        what = "repeated" if dt[k] == 0 else "earlier than the row before"
        raise LageshInputError(f"{where}: row {k + 3}: t = {t[k + 1]:g} s is {what}; allowed: "
                               "strictly increasing times")
    for name in model.coordinates:
        if name in cols:
            big = np.flatnonzero(np.abs(cols[name]) > MAX_ANGLE)
            if big.size:
                k = int(big[0])
                raise LageshInputError(
                    f"{where}: row {k + 2}, column {name}: {cols[name][k]:g} is implausible for "
                    f"an angle of the gear; allowed: |{name}| ≤ π/2 rad (SI units: radians, "
                    "not degrees)")
    point = check_at(model, at, f"{where} (--at)")
    period = _fastest_light_period(model, record_params(model, params, point))
    duration = float(t[-1] - t[0])
    if period > 0 and duration < period:
        raise LageshInputError(
            f"{where}: {duration:g} s long; allowed: at least one period ({period:.4g} s) of the "
            f"model's fastest lightly damped mode at this operating point (times in s)")
    return Record(Path(path).name, t, cols, point)


def read_modal(path: str | Path, model: GearModel) -> tuple[ModalPoint, ...]:
    """Read measured modes from a CSV file: ``V, frequency_hz, damping_ratio[, mode]``.

    V in m/s (within the model's bounds), frequency in Hz (> 0), damping ratio as a
    fraction (−1 < ζ < 1, not percent); ``mode`` optional, a mode name ("yaw", …).

    Raises
    ------
    LageshInputError
        For bad data, one line naming the file, row or column and what is allowed.
    """
    where, header, rows = _read_rows(path)
    allowed = (*MODAL_COLUMNS, "mode")
    for h in header:
        if h not in allowed:
            raise LageshInputError(f"{where}: column {h!r} is unknown; allowed columns: "
                                   f"{', '.join(allowed)} (mode optional)")
    for h in MODAL_COLUMNS:
        if h not in header:
            raise LageshInputError(f"{where}: no column {h}; allowed columns: "
                                   f"{', '.join(allowed)} (mode optional)")
    if not model.uses("V"):
        raise LageshInputError(f"{where}: the {model.name} model has no speed V; modal points "
                               "are given along V")
    cols, texts = _numbers(where, header, rows, text_columns=("mode",))
    if cols["V"].size == 0:
        raise LageshInputError(f"{where}: no data rows; allowed: at least one modal point")
    spec = model.spec("V")
    points = []
    for k in range(cols["V"].size):
        row = k + 2
        V, f, z = (float(cols[h][k]) for h in MODAL_COLUMNS)
        if not spec.allows(V):
            raise LageshInputError(f"{where}: row {row}, column V: {V:g} is out of range; "
                                   f"allowed: {spec.allowed} ({spec.unit})")
        if not f > 0:
            raise LageshInputError(f"{where}: row {row}, column frequency_hz: {f:g}; allowed: "
                                   "> 0 Hz")
        if not -1 < z < 1:
            raise LageshInputError(f"{where}: row {row}, column damping_ratio: {z:g}; allowed: "
                                   "−1 < ζ < 1 (a fraction, not percent)")
        mode = texts["mode"][k] if "mode" in texts and texts["mode"][k] else None
        points.append(ModalPoint(V, f, z, mode))
    return tuple(points)
