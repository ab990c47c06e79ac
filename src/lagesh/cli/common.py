"""Argument helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NoReturn, TextIO, TypeVar

import numpy as np

from lagesh.analysis.progress import Work, run
from lagesh.errors import LageshInputError
from lagesh.models import (
    MODELS,
    GearModel,
    GearParameters,
    check_used_by,
    get_model,
    parse_assignment,
)
from lagesh.project import load_project

T = TypeVar("T")


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2), no usage dump."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(2)


def add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=None, metavar="NAME|FILE",
                   help=f"a bundled model ({', '.join(MODELS)}; see lagesh models) or the path "
                        "of a model file (.toml); default: the --params project's model, else 1dof")
    p.add_argument("--airframe", default=None, metavar="FILE.csv",
                   help="the airframe's modes at the gear's attachment for a model with an "
                        "airframe (nlg-airframe): a CSV table with the header frequency_hz, "
                        "damping_ratio, modal_mass_kg, lateral_shape, yaw_shape, one row per "
                        "mode (default: the model's own)")


def add_parameters(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE",
                   help="set one parameter (repeatable), e.g. --set Fz=10000")
    p.add_argument("--params", metavar="FILE",
                   help="read parameters from a LaGeSh project file (--set wins)")


def add_scheduler(p: argparse.ArgumentParser) -> None:
    """``--scheduler tcp://HOST:PORT``: run the pieces of the work on a Dask cluster."""
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on the Dask distributed cluster of this scheduler (pip install "
                        "\"lagesh[cluster]\"; its workers need LaGeSh installed); default: "
                        "local processes")


def scheduler_of(args: argparse.Namespace) -> str | None:
    """The checked ``--scheduler`` address, or None (raises :class:`LageshInputError`)."""
    address = getattr(args, "scheduler", None)
    if address is None:
        return None
    from lagesh.analysis.parallel import check_scheduler

    return check_scheduler(address)


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_run_options(p: argparse.ArgumentParser, t_end: float = 1.0) -> None:
    """--psi0 and --t-end of a time simulation."""
    p.add_argument("--psi0", type=float, default=0.1, metavar="RAD",
                   help="initial yaw angle in rad (default 0.1)")
    p.add_argument("--t-end", type=float, default=t_end, metavar="S",
                   help=f"run time in s (default {t_end:g})")


def resolve_model(args: argparse.Namespace) -> None:
    """Settle ``args.model`` (the :class:`GearModel` every command passes on) and
    ``args.project`` before a command runs.

    The model is ``--model`` (a name, or a model file, which is opened and
    checked now), else the ``--params`` project's, else 1dof. A project of
    another model than ``--model`` is refused: its parameters are that
    model's (a version-1 project's belong to both thesis models). ``--airframe
    FILE.csv`` then replaces the model's airframe modes
    (:func:`lagesh.models.airframe_swap.with_airframe`; the model is named MODEL+STEM).
    """
    project = load_project(args.params) if getattr(args, "params", None) else None
    for note in project.notes if project else ():
        sys.stderr.write(f"lagesh: note: {note}\n")
    chosen = get_model(args.model) if args.model else get_model(project.model if project else "1dof")
    if project is not None and chosen.name != project.model:
        thesis = {"1dof", "2dof"}
        if not ({chosen.name, project.model} <= thesis and project.version == 1):
            raise LageshInputError(
                f"--params {args.params} is a project of the {project.model} model, not "
                f"{chosen.name}; drop --model to use it, or give --model {project.model}")
    if getattr(args, "airframe", None):
        from lagesh.models.airframe_swap import with_airframe

        chosen = with_airframe(chosen, args.airframe)
    args.model = chosen
    args.project = project


def parameters_from(args: argparse.Namespace) -> GearParameters:
    """The model's defaults, then the project file's parameters, then each --set."""
    model: GearModel = args.model
    project = getattr(args, "project", None)
    base = model.bind(project.parameters) if project is not None else model.defaults()
    changes = dict(parse_assignment(a, model.spec_map) for a in args.assignments)
    check_used_by(model, *changes)
    return base.replace(**changes)


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse an unwritable --png/--csv before any work is done.

    The figure format follows the suffix; both files need an existing folder.
    Writing itself is still checked (and atomic) when the result is ready.
    """
    for option in ("png", "csv"):
        path = getattr(args, option, None)
        if not path:
            continue
        target = Path(path)
        if option == "png":
            from lagesh.plotting.figures import FIGURE_FORMATS  # matplotlib only for a figure

            suffix = target.suffix.lower().lstrip(".")
            if suffix not in FIGURE_FORMATS:
                raise LageshInputError(
                    f"--png {path}: unknown figure format {suffix!r}; "
                    f"allowed: {', '.join('.' + f for f in FIGURE_FORMATS)}"
                )
        folder = target.parent
        if not folder.is_dir():
            raise LageshInputError(f"--{option} {path}: folder {str(folder)!r} does not exist")
        if target.is_dir():
            raise LageshInputError(f"--{option} {path}: is a folder; give a file name")
        if target.exists() and not target.is_file():
            raise LageshInputError(f"--{option} {path}: is not a regular file (a device or "
                                   "special file); give the name of a normal file")
        problem = folder_refuses_files(folder)
        if problem:
            raise LageshInputError(f"--{option} {path}: {problem}; choose another folder")


def folder_refuses_files(folder: Path) -> str | None:
    """Why no file can be created in ``folder`` (files are saved atomically, through a
    temporary file beside the target), or None if one can."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".lagesh-check.", dir=folder)
    except OSError as exc:
        return f"folder {str(folder)!r} does not accept new files ({exc.strerror or exc})"
    os.close(fd)
    os.unlink(tmp)
    return None


#: Progress appears on a terminal only for work that has already taken this long (s) ...
PROGRESS_AFTER = 1.0
#: ... and is redrawn at most this often (s).
PROGRESS_EVERY = 0.2


def drive(work: Work[T], label: str, stream: TextIO | None = None) -> T:
    """Run a core progress generator to its result; on a terminal, show how far it is.

    The CLI's one driver (:func:`lagesh.analysis.progress.run` with a display).
    Nothing is printed for work done within :data:`PROGRESS_AFTER` or when
    stderr is not a terminal (pipes, logs, ``--json`` consumers). Interrupting
    (Ctrl+C) closes the generator, which stops its worker processes.
    """
    out = sys.stderr if stream is None else stream
    show = out.isatty()
    start = last = time.monotonic()
    drawn = False

    def display(frac: float) -> None:
        nonlocal last, drawn
        now = time.monotonic()
        if show and now - start >= PROGRESS_AFTER and now - last >= PROGRESS_EVERY:
            out.write(f"\r{label}… {100 * float(frac):3.0f} % ({now - start:.0f} s)")
            out.flush()
            last, drawn = now, True

    try:
        return run(work, display)
    finally:
        if drawn:
            out.write("\r\033[K")
            out.flush()


def float_list(text: str, what: str) -> list[float]:
    """Parse ``"1,2,3"`` into floats."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise LageshInputError(f"{what} {text!r} must be comma-separated numbers, e.g. 100,300,100") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise LageshInputError(f"{what} {text!r} must be finite comma-separated numbers")
    return values


def complex_pairs(values: Iterable[complex]) -> list[list[float]]:
    """Poles as JSON-friendly [re, im] pairs."""
    return [[float(np.real(v)), float(np.imag(v))] for v in values]


def emit_json(doc: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(doc, allow_nan=True) + "\n")


def finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def format_poles(poles: Sequence[complex]) -> str:
    return "\n".join(f"  {p.real:+.6g} {p.imag:+.6g}j" for p in poles)


def save_plane_png(path: str, draw: Any, result: Any, model: Any, params: GearParameters,
                   x: Any, y: Any) -> None:
    """``--png`` of a result over an x × y plane: ``draw(ax, result, boundary)`` with the
    linear model's exact stability boundary on the same plane, for reference."""
    from lagesh.analysis.stability.boundary import map_boundary
    from lagesh.analysis.stability.maps import stability_map
    from lagesh.plotting.figures import new_figure, save_figure

    boundary = map_boundary(stability_map(model, params, x, y))
    fig = new_figure(9, 6.5)
    draw(fig.add_subplot(), result, boundary)
    save_figure(fig, path)
