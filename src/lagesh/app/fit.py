"""Refining a gear's parameters from its tests: the use case behind ``lagesh fit`` and the
Test data tab.

From what a shell collects — record files each with its operating point, an
optional modal file, the free parameters, their bounds, the fixed values —
:func:`fit_request` builds the core's
:class:`~lagesh.analysis.fit.estimate.FitRequest` (reading and checking the
files), :func:`iter_fit_files` runs it (a progress generator), and beside the
result:

* :func:`fitted_parameters` — the fitted model's parameters (fixed values with
  the estimates put in);
* :func:`fitted_modes` — the fitted model's modes along V, with the measured
  modal points matched to them (what the plot draws, and the modal residuals);
* :func:`residual_rows` / :func:`write_residuals_csv` — measured, fitted and
  residual per sample and signal (atomic);
* :func:`save_fit_project` — the fitted values into a project file (atomic).

Nothing here imports Qt, the GUI or the CLI.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.fit.data import ModalPoint, Record, read_modal, read_record
from lagesh.analysis.fit.estimate import LOSSES, FitRequest, FitResult, iter_fit
from lagesh.analysis.progress import Work
from lagesh.analysis.stability.mode_tracks import ModeSweep, ModeTrack, mode_tracks
from lagesh.errors import LageshError, LageshInputError
from lagesh.models import GearModel, GearParameters, parse_assignment
from lagesh.project import Project, atomic_text_file, load_project, save_project

Array = NDArray[np.float64]

#: Values of V the fitted modes are drawn at (besides the modal points' own).
MODE_CURVE_POINTS = 200
#: Header of the residuals CSV.
RESIDUAL_HEADER = ("record", "signal", "t", "V", "measured", "fitted", "residual")


@dataclass(frozen=True)
class RecordInput:
    """One ``--record FILE`` with the operating point its ``--at`` options give."""

    path: str
    at: dict[str, float]


def parse_at(text: str, model: GearModel) -> tuple[str, float]:
    """``NAME=VALUE`` of an operating point (``--at V=30``): a parameter of ``model``."""
    name, value = parse_assignment(text, model.spec_map)
    model.check_uses(name)
    return name, value


def parse_free(texts: Sequence[str], model: GearModel) -> tuple[str, ...]:
    """The free parameters from ``"k_psi,c_psi"`` texts (repeatable), in order, each once."""
    names: list[str] = []
    for text in texts:
        for raw in text.split(","):
            name = raw.strip()
            if not name:
                continue
            if name not in model.parameter_names:
                raise LageshInputError(
                    f"--free {name}: the {model.name} model has no parameter {name!r}; allowed: "
                    f"{', '.join(model.parameter_names)}")
            if name in names:
                raise LageshInputError(f"--free {name} is given twice; name each parameter once")
            names.append(name)
    if not names:
        raise LageshInputError("--free names no parameter; give e.g. --free k_psi,c_psi,sigma")
    return tuple(names)


def parse_bounds(text: str, model: GearModel) -> tuple[str, tuple[float, float]]:
    """``NAME=LO:HI`` (``--bounds c_psi=1:500``), LO < HI, both finite and allowed."""
    name, sep, rng = text.partition("=")
    name = name.strip()
    lo_text, colon, hi_text = rng.partition(":")
    if not sep or not name or not colon:
        raise LageshInputError(f"--bounds {text!r} is not NAME=LO:HI, e.g. c_psi=1:500")
    if name not in model.parameter_names:
        raise LageshInputError(f"--bounds {text}: the {model.name} model has no parameter "
                               f"{name!r}; allowed: {', '.join(model.parameter_names)}")
    s = model.spec(name)
    values = []
    for what, raw in (("LO", lo_text), ("HI", hi_text)):
        try:
            v = float(raw)
        except ValueError:
            raise LageshInputError(f"--bounds {text}: {what} {raw.strip()!r} is not a number"
                                   ) from None
        if not math.isfinite(v):
            raise LageshInputError(f"--bounds {text}: {what} must be finite")
        if not s.allows(v):
            unit = f" ({s.unit})" if s.unit else ""
            raise LageshInputError(f"--bounds {text}: {what} = {v:g} is outside what {name} "
                                   f"allows: {s.allowed}{unit}")
        values.append(v)
    lo, hi = values
    if not lo < hi:
        raise LageshInputError(f"--bounds {text}: LO must be < HI, got {lo:g} ≥ {hi:g}")
    return name, (lo, hi)


def read_inputs(model: GearModel, params: GearParameters, records: Sequence[RecordInput],
                modal: str | os.PathLike[str] | None) -> tuple[tuple[Record, ...],
                                                               tuple[ModalPoint, ...]]:
    """Read and check the record files (each at its operating point, the other parameters
    ``params``) and the modal file."""
    read = tuple(read_record(r.path, model, r.at, params) for r in records)
    names = [r.name for r in read]
    for name in names:
        if names.count(name) > 1:
            raise LageshInputError(f"two records are named {name!r}; give the files "
                                   "different names")
    points = read_modal(modal, model) if modal is not None else ()
    return read, points


def fit_request(model: GearModel, params: GearParameters, records: Sequence[RecordInput],
                free: Sequence[str], *, modal: str | os.PathLike[str] | None = None,
                bounds: Mapping[str, tuple[float, float]] | None = None,
                starts: int = 4, loss: str = "linear", seed: int = 0) -> FitRequest:
    """The :class:`FitRequest` of a fit from files.

    Parameters
    ----------
    model
        The model whose parameters are estimated.
    params
        The fixed values (the model's defaults, a project's, ``--set``); each
        record's operating point (``at``) replaces them for that record.
    records
        The record files, each with its operating point.
    free
        The parameters to estimate (each a parameter of ``model``).
    modal
        A modal file (``V,frequency_hz,damping_ratio[,mode]``), or None.
    bounds
        Bounds of some free parameters (the others: the core's defaults).
    starts, loss, seed
        Multi-start count, least-squares loss (one of :data:`LOSSES`), seed.

    Raises
    ------
    LageshInputError
        No data, a bound of a parameter that is not free, a free parameter that is
        also an operating point, bad files (the core's one-line messages).
    """
    free = tuple(free)
    bounds = dict(bounds or {})
    for name in bounds:
        if name not in free:
            raise LageshInputError(f"--bounds {name}=...: {name} is not free; add it to --free "
                                   "or drop its bounds")
    for r in records:
        for name in r.at:
            if name in free:
                raise LageshInputError(f"{name} is free (--free) and also given by --at for "
                                       f"{r.path}; an operating point is known, not estimated")
    if not records and modal is None:
        raise LageshInputError("no data: give at least one --record FILE (with --at) or "
                               "--modal FILE")
    if loss not in LOSSES:
        raise LageshInputError(f"loss {loss!r}; allowed: {', '.join(LOSSES)}")
    if not 0 <= int(starts) <= 1000:
        raise LageshInputError(f"starts = {starts}; allowed: an integer from 0 to 1000")
    read, points = read_inputs(model, params, records, modal)
    return FitRequest(model=model, params=model.bind(params), free=free, bounds=bounds,
                      records=read, modal=points, starts=int(starts), loss=loss, seed=int(seed))


def iter_fit_files(model: GearModel, params: GearParameters, records: Sequence[RecordInput],
                   free: Sequence[str], **options: object) -> Work[FitResult]:
    """Read the files (:func:`fit_request`, same arguments) and run the fit, yielding the
    fraction done."""
    req = fit_request(model, params, records, free, **options)  # type: ignore[arg-type]
    return (yield from iter_fit(req))


# -- what the result gives -------------------------------------------------------------


def fitted_parameters(result: FitResult) -> GearParameters:
    """The fixed parameters of the fit with the estimated values put in."""
    req = result.request
    return req.params.replace(**{n: e.value for n, e in result.parameters.items()})


def record_parameters(result: FitResult, record: Record) -> GearParameters:
    """The fitted parameters at ``record``'s operating point."""
    return fitted_parameters(result).replace(**record.at)


def fitted_columns(result: FitResult, record: Record) -> dict[str, Array]:
    """The fitted model's signals on ``record``'s times, by the record's column names."""
    fitted = result.fitted.get(record.name)
    names = list(record.columns)
    if fitted is None:
        return {}
    if isinstance(fitted, Mapping):
        return {n: np.asarray(fitted[n], dtype=float) for n in names if n in fitted}
    a = np.asarray(fitted, dtype=float)
    if a.ndim == 1:  # a record of one column
        return {names[0]: a}
    return {n: a[j] for j, n in enumerate(names[:a.shape[0]])}  # (columns, m)


@dataclass(frozen=True)
class ModalMatch:
    """A measured modal point and the fitted model's mode it is compared with."""

    point: ModalPoint
    track: str | None  #: the fitted mode's name; None: no oscillatory mode there
    frequency_hz: float  #: the fitted mode's frequency at the point's V (nan: none)
    damping_ratio: float


@dataclass(frozen=True)
class FittedModes:
    """The fitted model's modes along V and the measured points matched to them."""

    sweep: ModeSweep
    matches: tuple[ModalMatch, ...]


def fitted_modes(result: FitResult, v_range: tuple[float, float] | None = None,
                 points: int = MODE_CURVE_POINTS) -> FittedModes | None:
    """The fitted model's mode tracks along V (over the modal points' speeds, a little
    wider, or ``v_range``), each modal point matched to a track: by its ``mode`` name, else
    the oscillatory mode nearest in frequency at its V. None if the model has no V or no
    modal point and no ``v_range`` is given."""
    req = result.request
    model = req.model
    if not model.uses("V"):
        return None
    vs = np.array([p.V for p in req.modal], dtype=float)
    if v_range is None:
        if vs.size == 0:
            return None
        lo, hi = float(vs.min()), float(vs.max())
        pad = 0.1 * (hi - lo) if hi > lo else 0.1 * max(abs(lo), 1.0)
        v_range = (max(lo - pad, 0.5 * lo), hi + pad)
    grid = np.union1d(np.linspace(v_range[0], v_range[1], points), vs)
    sweep = mode_tracks(model, fitted_parameters(result), "V", grid)
    matches = []
    for p in req.modal:
        k = int(np.searchsorted(sweep.values, p.V))
        track = _matching_track(sweep, p, k)
        if track is None:
            matches.append(ModalMatch(p, None, math.nan, math.nan))
        else:
            matches.append(ModalMatch(p, track.name, float(track.frequency_hz[k]),
                                      float(track.damping_ratio[k])))
    return FittedModes(sweep, tuple(matches))


def _matching_track(sweep: ModeSweep, p: ModalPoint, k: int) -> ModeTrack | None:
    osc = [t for t in sweep.tracks if t.oscillatory[k]]
    if p.mode:
        named = [t for t in osc if t.name == p.mode]
        if named:
            return named[0]
    if not osc:
        return None
    return min(osc, key=lambda t: abs(float(t.frequency_hz[k]) - p.frequency_hz))


def residual_rows(result: FitResult, modes: FittedModes | None = None
                  ) -> list[tuple[str, str, float, float, float, float, float]]:
    """One row per record sample and signal (t given, V the record's if it has one) and per
    modal point and quantity (V given, t nan): record, signal, t, V, measured, fitted,
    measured − fitted."""
    rows: list[tuple[str, str, float, float, float, float, float]] = []
    for rec in result.request.records:
        fitted = fitted_columns(result, rec)
        v = float(rec.at.get("V", math.nan))
        for name, measured in rec.columns.items():
            f = fitted.get(name)
            if f is None:
                continue
            for t, m, y in zip(rec.t.tolist(), np.asarray(measured).tolist(), f.tolist()):
                rows.append((rec.name, name, t, v, m, y, m - y))
    if result.request.modal:
        modes = modes or fitted_modes(result)
        for match in modes.matches if modes else ():
            p = match.point
            for name, m, y in (("frequency_hz", p.frequency_hz, match.frequency_hz),
                               ("damping_ratio", p.damping_ratio, match.damping_ratio)):
                rows.append(("modal", name, math.nan, p.V, m, y, m - y))
    return rows


def write_residuals_csv(path: str | os.PathLike[str], result: FitResult,
                        modes: FittedModes | None = None) -> None:
    """The residuals (:func:`residual_rows`) as CSV with a header row, atomically; empty
    cells where a row has no t or V."""
    def cell(x: float) -> str:
        return "" if math.isnan(x) else f"{x:.12g}"

    try:
        with atomic_text_file(path) as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(RESIDUAL_HEADER)
            for rec, sig, t, v, m, y, r in residual_rows(result, modes):
                w.writerow([rec, sig, cell(t), cell(v), cell(m), cell(y), cell(r)])
    except OSError as exc:
        raise LageshInputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def check_save_project(path: str | os.PathLike[str], model: GearModel) -> Project | None:
    """Refuse a project file ``path`` the fit of ``model`` cannot be saved in (before any
    work): its folder missing, a folder, an existing file that is no project or one of another
    model. Returns the existing project, or None for a new file."""
    target = Path(path)
    if not target.parent.is_dir():
        raise LageshInputError(f"--save-project {path}: folder {str(target.parent)!r} does not "
                               "exist")
    if target.is_dir():
        raise LageshInputError(f"--save-project {path}: is a folder; give a file name")
    if not target.exists():
        return None
    try:
        old = load_project(target)
    except LageshError as exc:
        raise LageshInputError(f"--save-project {path}: exists and is not a LaGeSh project "
                               f"({exc}); give a new file name") from None
    if old.model != model.name:
        raise LageshInputError(f"--save-project {path}: is a project of the {old.model} "
                               f"model, not {model.name}; give a new file name")
    return old


def save_fit_project(result: FitResult, path: str | os.PathLike[str]) -> Project:
    """Write the fitted model's parameters (the fit's fixed values with the estimates) into
    the project file ``path``, atomically, and return the project written.

    An existing project of the same model keeps its GUI settings (only its parameters
    change); an existing file that is no project, or one of another model, is refused
    rather than overwritten.
    """
    model = result.request.model
    old = check_save_project(path, model)
    settings = dict(old.settings) if old is not None else {}
    project = Project(parameters=fitted_parameters(result), settings=settings, model=model.name)
    try:
        save_project(path, project)
    except LageshError as exc:
        raise LageshInputError(str(exc)) from None
    return project
