"""CSV export of results, shared by the CLI and the GUI.

Every writer is a progress generator (``iter_write_…``: yields the fraction
written, a cancel point for the GUI's worker) with a plain function beside
it that runs it (``write_…``). Writes are atomic: the file appears complete
or not at all, also when an export is cancelled halfway, with the
permissions a plain write would give it (an existing file's own, else 0666
less the umask; see :func:`lagesh.project.atomic_text_file`).

Grids (maps, envelopes) are written row block by row block from string
tables of their axis values and small integer codes — several times faster
than formatting every number, and never the whole text in memory.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Generator, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, TextIO

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.progress import run
from lagesh.errors import LageshInputError
from lagesh.project import atomic_text_file

if TYPE_CHECKING:  # annotations only: exporting must not import the integrators
    from lagesh.analysis.control.envelope import EnvelopeMap
    from lagesh.analysis.dynamics.amplitude_map import AmplitudeMap
    from lagesh.analysis.dynamics.continuation import Continuation
    from lagesh.analysis.dynamics.limit_cycle import Bifurcation
    from lagesh.analysis.dynamics.simulation import Simulation
    from lagesh.analysis.stability.maps import StabilityMap
    from lagesh.analysis.stability.mode_tracks import ModeSweep
    from lagesh.analysis.uncertainty.robust import RobustSweep

Progress = Generator[float, None, None]
#: Rows formatted per block (a progress step).
BLOCK_ROWS = 200_000
#: Integer codes below this are written through a string table.
TABLE_CODES = 64


def iter_write_table(path: str | os.PathLike[str], header: Sequence[str],
                     columns: Sequence[NDArray]) -> Progress:
    """Equal-length columns as CSV with a header row (integers stay integers)."""
    cols = [np.asarray(c) for c in columns]
    fmt = ["%d" if np.issubdtype(c.dtype, np.integer) or c.dtype == bool else "%.12g" for c in cols]
    n = cols[0].size if cols else 0
    with _atomic(path) as fh:
        fh.write(",".join(header) + "\n")
        for start in range(0, n, BLOCK_ROWS):
            stop = min(n, start + BLOCK_ROWS)
            block = np.column_stack([c[start:stop].astype(float) for c in cols])
            np.savetxt(fh, block, delimiter=",", fmt=fmt)
            yield stop / n


def write_table(path: str | os.PathLike[str], header: Sequence[str],
                columns: Sequence[NDArray]) -> None:
    run(iter_write_table(path, header, columns))


def iter_write_grid_csv(path: str | os.PathLike[str], x: tuple[str, NDArray],
                        y: tuple[str, NDArray], columns: Sequence[tuple[str, NDArray]]) -> Progress:
    """One row per grid point (x varying fastest): x, y, then each (ny, nx) column.

    Columns of small non-negative integers (flags, counts, region codes) go
    through string tables; any other column makes the block fall back to
    formatting every number.
    """
    (x_name, xs), (y_name, ys) = x, y
    arrays = [np.asarray(a) for _, a in columns]
    ny, nx = ys.size, xs.size
    coded = all(_small_codes(a) for a in arrays)
    rows = max(1, BLOCK_ROWS // max(nx, 1))
    sdt = np.dtypes.StringDType()
    x_text = np.array([f"{v:.12g}," for v in xs], dtype=sdt)
    y_text = np.array([f"{v:.12g}" for v in ys], dtype=sdt)
    codes = np.array([f",{k}" for k in range(TABLE_CODES)], dtype=sdt)
    with _atomic(path) as fh:
        fh.write(",".join([x_name, y_name, *(name for name, _ in columns)]) + "\n")
        for start in range(0, ny, rows):
            stop = min(ny, start + rows)
            if coded:
                text = np.strings.add(x_text[None, :], y_text[start:stop, None])
                for a in arrays:
                    text = np.strings.add(text, codes[a[start:stop].astype(np.intp)])
                fh.write("\n".join(text.ravel().tolist()) + "\n")
            else:
                X, Y = np.meshgrid(xs, ys[start:stop])
                block = np.column_stack([X.ravel(), Y.ravel(),
                                         *(a[start:stop].ravel().astype(float) for a in arrays)])
                fmt = ["%.12g", "%.12g"] + ["%d" if _integral(a) else "%.12g" for a in arrays]
                np.savetxt(fh, block, delimiter=",", fmt=fmt)
            yield stop / ny


def _integral(a: NDArray) -> bool:
    return bool(np.issubdtype(a.dtype, np.integer) or a.dtype == bool)


def _small_codes(a: NDArray) -> bool:
    return _integral(a) and (a.size == 0 or (int(a.min()) >= 0 and int(a.max()) < TABLE_CODES))


@contextmanager
def _atomic(path: str | os.PathLike[str]) -> Iterator[TextIO]:
    """:func:`lagesh.project.atomic_text_file`, with OS errors in the user's words."""
    try:
        with atomic_text_file(path) as fh:
            yield fh
    except OSError as exc:
        raise LageshInputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def iter_write_map_csv(path: str | os.PathLike[str], result: StabilityMap,
                       bistable: NDArray | None = None) -> Progress:
    """One row per grid point: the x and y values (columns named after the two parameters,
    e.g. ``e,V``), stable (0/1), unstable_roots[, max_real][, bistable (0/1: stable, but a
    large disturbance shimmies)]."""
    columns: list[tuple[str, NDArray]] = [("stable", result.stable.astype(np.int8)),
                                          ("unstable_roots", result.unstable_roots)]
    if result.max_real is not None:
        columns.append(("max_real", result.max_real))
    if bistable is not None:
        columns.append(("bistable", (bistable & result.stable).astype(np.int8)))
    yield from iter_write_grid_csv(path, (result.x.name, result.x_values),
                                   (result.y.name, result.y_values), columns)


def write_map_csv(path: str | os.PathLike[str], result: StabilityMap,
                  bistable: NDArray | None = None) -> None:
    run(iter_write_map_csv(path, result, bistable))


def iter_write_envelope_csv(path: str | os.PathLike[str], result: EnvelopeMap) -> Progress:
    """One row per grid point: x, y, open_loop_stable, closed_loop_stable, region code."""
    yield from iter_write_grid_csv(
        path, (result.x.name, result.x.values), (result.y.name, result.y.values),
        [("open_loop_stable", result.open_loop.stable.astype(np.int8)),
         ("closed_loop_stable", result.closed_loop.stable.astype(np.int8)),
         ("region", result.regions)])


def write_envelope_csv(path: str | os.PathLike[str], result: EnvelopeMap) -> None:
    run(iter_write_envelope_csv(path, result))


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


def mode_column(name: str) -> str:
    """A mode's name as a column prefix: "lateral→yaw" → "lateral_to_yaw", "tyre 2" → "tyre_2"."""
    return name.replace("→", "_to_").replace(" ", "_")


def mode_sweep_columns(result: ModeSweep) -> tuple[list[str], list[NDArray]]:
    """Columns: the parameter, then per mode ``<mode>_frequency_hz``, ``<mode>_damping_ratio``
    and ``<mode>_real`` (1/s); nan where the mode has no eigenvalue."""
    header, cols = [result.name], [result.values]
    for t in result.tracks:
        prefix = mode_column(t.name)
        header += [f"{prefix}_frequency_hz", f"{prefix}_damping_ratio", f"{prefix}_real"]
        cols += [t.frequency_hz, t.damping_ratio, t.real]
    return header, cols


def write_modes_csv(path: str | os.PathLike[str], result: ModeSweep) -> None:
    """One row per swept value (see :func:`mode_sweep_columns`)."""
    write_table(path, *mode_sweep_columns(result))


def write_bifurcation_csv(path: str | os.PathLike[str], result: Bifurcation) -> None:
    """One line per sweep point: value, status, amplitude, frequency, last amplitude, run time."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([result.sweep.name, "status", "amplitude_rad", "frequency_hz",
                "last_amplitude_rad", "t_run", "linear_stable"])
    for v, p in zip(result.values, result.points):
        w.writerow([f"{v:.12g}", p.status, f"{p.amplitude:.12g}", f"{p.frequency_hz:.12g}",
                    f"{p.last_amplitude:.12g}", f"{p.t_run:g}", int(p.linear_stable)])
    with _atomic(path) as fh:
        fh.write(buf.getvalue())


def write_continuation_csv(path: str | os.PathLike[str], result: Continuation) -> None:
    """One line per continued cycle (kind "cycle") and per special point (fold, …): the
    branch's Hopf value (empty for a family not born at a Hopf point, e.g. an isola), the
    period doubling it was switched on at and its period multiple (empty and 1 for a branch
    of period 1), the swept value, amplitude, period, and the cycle's stability."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["from_hopf", "from_period_doubling", "period_multiple", "kind", result.name,
                "amplitude_rad", "period_s", "stable"])
    for b in result.relevant_branches:
        origin = ["" if b.hopf is None else f"{b.hopf.value:.12g}",
                  "" if b.doubled_from is None else f"{b.doubled_from.value:.12g}", b.multiple]
        for c in b.points:
            w.writerow([*origin, "cycle", f"{c.value:.12g}",
                        f"{c.amplitude:.12g}", f"{c.period:.12g}", int(c.stable)])
        for sp in b.special:
            w.writerow([*origin, sp.kind, f"{sp.value:.12g}",
                        f"{sp.amplitude:.12g}", f"{sp.period:.12g}", ""])
    with _atomic(path) as fh:
        fh.write(buf.getvalue())


def robust_columns(result: RobustSweep) -> tuple[list[str], list[NDArray]]:
    """One row per swept value: probability and its interval, the worst sample, the
    deterministic verdict, and each uncertain parameter's Sobol' indices there."""
    names = [d.name for d in result.varied]
    conf = result.confidence
    header = [result.name, "probability_unstable", "ci_low", "ci_high", "unstable_samples",
              "samples", "worst_max_real", *[f"worst_{n}" for n in names],
              "deterministic_stable", "deterministic_max_real",
              *[f"first_order_{n}" for n in names], *[f"total_{n}" for n in names]]
    columns = [result.values, result.probability, conf[:, 0], conf[:, 1], result.unstable,
               np.full(result.values.size, result.n_probability), result.worst_real,
               *[result.worst_parameters[:, j] for j in range(len(names))],
               result.nominal_stable, result.nominal_max_real,
               *[result.first_order[:, j] for j in range(len(names))],
               *[result.total[:, j] for j in range(len(names))]]
    return header, columns


def write_robust_csv(path: str | os.PathLike[str], result: RobustSweep) -> None:
    """``lagesh robust --csv`` and the Uncertainty tab's data export."""
    write_table(path, *robust_columns(result))


def _numbers(a: NDArray, fmt: str = "{:.12g}") -> list[str]:
    """Numbers as text, empty where nan (no value)."""
    return ["" if math.isnan(v) else fmt.format(v) for v in a.tolist()]


#: The columns after x and y of :func:`iter_write_amplitude_map_csv`.
AMPLITUDE_MAP_COLUMNS = ("status", "amplitude_rad", "amplitude_deg", "frequency_hz", "t_run_s",
                         "last_amplitude_rad", "linear_stable")


def iter_write_amplitude_map_csv(path: str | os.PathLike[str], result: AmplitudeMap) -> Progress:
    """One line per grid point (x varying fastest): x, y, status, the cycle's amplitude of ψ
    (rad and degrees; 0 where the motion decays, empty where it does not settle), its
    frequency (Hz), the run (s), the last window's amplitude (rad) and whether the linear
    model is stable there (0/1)."""
    xs, ys = result.x.values, result.y.values
    c = result.cycles
    status = result.status
    rows = max(1, BLOCK_ROWS // max(xs.size, 1))
    x_text = [f"{v:.12g}" for v in xs]
    with _atomic(path) as fh:
        header = [result.x.name, result.y.name, *AMPLITUDE_MAP_COLUMNS]
        fh.write(",".join(header) + "\n")
        for start in range(0, ys.size, rows):
            stop = min(ys.size, start + rows)
            block = slice(start, stop)
            amp = c.amplitude[block].ravel()
            columns = [
                [x for _ in range(start, stop) for x in x_text],
                [f"{v:.12g}" for v in ys[block] for _ in x_text],
                status[block].ravel().tolist(),
                _numbers(amp), _numbers(np.degrees(amp)),
                _numbers(c.frequency_hz[block].ravel()),
                _numbers(c.t_run[block].ravel(), "{:g}"),
                _numbers(c.last_amplitude[block].ravel()),
                [str(int(v)) for v in c.linear_stable[block].ravel().tolist()],
            ]
            fh.write("".join(",".join(line) + "\n" for line in zip(*columns)))
            yield stop / ys.size


def write_amplitude_map_csv(path: str | os.PathLike[str], result: AmplitudeMap) -> None:
    run(iter_write_amplitude_map_csv(path, result))
