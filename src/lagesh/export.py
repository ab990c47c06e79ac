"""CSV export of results (shared by the CLI and the GUI). Writes are atomic."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import LageshInputError
from lagesh.project import write_atomic

if TYPE_CHECKING:  # annotations only: exporting must not import the integrators
    from lagesh.analysis.control.envelope import EnvelopeMap
    from lagesh.analysis.dynamics.limit_cycle import Bifurcation
    from lagesh.analysis.dynamics.simulation import Simulation
    from lagesh.analysis.stability.maps import StabilityMap


def write_table(path: str | os.PathLike[str], header: Sequence[str], columns: Sequence[NDArray]) -> None:
    """Write equal-length columns as CSV with a header row (integers stay integers)."""
    cols = [np.asarray(c) for c in columns]
    fmt = ["%d" if np.issubdtype(c.dtype, np.integer) or c.dtype == bool else "%.12g" for c in cols]
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([c.astype(float) for c in cols]), delimiter=",",
               fmt=fmt, header=",".join(header), comments="")
    try:
        write_atomic(path, buf.getvalue())
    except OSError as exc:
        raise LageshInputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def map_columns(result: StabilityMap) -> tuple[list[str], list[NDArray]]:
    """One row per grid point: x, y, stable (0/1), unstable_roots[, max_real]."""
    X, Y = np.meshgrid(result.x_values, result.y_values)
    header = [result.x.name, result.y.name, "stable", "unstable_roots"]
    cols: list[NDArray] = [X.ravel(), Y.ravel(), result.stable.ravel().astype(int),
                           result.unstable_roots.ravel().astype(int)]
    if result.max_real is not None:
        header.append("max_real")
        cols.append(result.max_real.ravel())
    return header, cols


def write_map_csv(path: str | os.PathLike[str], result: StabilityMap) -> None:
    header, cols = map_columns(result)
    write_table(path, header, cols)


def simulation_columns(sim: Simulation) -> tuple[list[str], list[NDArray]]:
    """Columns t, one per state (psi, dpsi, y1 / psi, dpsi, delta, ddelta, y1)[, M]."""
    header = ["t", *sim.state_names]
    cols: list[NDArray] = [sim.t, *sim.states.T]
    if sim.moment is not None:
        header.append("M")
        cols.append(sim.moment)
    return header, cols


def write_simulation_csv(path: str | os.PathLike[str], sim: Simulation) -> None:
    header, cols = simulation_columns(sim)
    write_table(path, header, cols)


def write_bifurcation_csv(path: str | os.PathLike[str], result: Bifurcation) -> None:
    """One line per sweep point: value, status, amplitude, frequency, last amplitude, run time."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([result.sweep.name, "status", "amplitude_rad", "frequency_hz",
                "last_amplitude_rad", "t_run", "linear_stable"])
    for v, p in zip(result.values, result.points):
        w.writerow([f"{v:.12g}", p.status, f"{p.amplitude:.12g}", f"{p.frequency_hz:.12g}",
                    f"{p.last_amplitude:.12g}", f"{p.t_run:g}", int(p.linear_stable)])
    try:
        write_atomic(path, buf.getvalue())
    except OSError as exc:
        raise LageshInputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def write_envelope_csv(path: str | os.PathLike[str], result: EnvelopeMap) -> None:
    """One row per grid point: x, y, open_loop_stable, closed_loop_stable, region code."""
    X, Y = np.meshgrid(result.x.values, result.y.values)
    write_table(path, [result.x.name, result.y.name, "open_loop_stable", "closed_loop_stable",
                       "region"],
                [X.ravel(), Y.ravel(), result.open_loop.stable.ravel().astype(int),
                 result.closed_loop.stable.ravel().astype(int), result.regions.ravel().astype(int)])
