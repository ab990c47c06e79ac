"""Describing-function predictions over a plane of two parameters (issue 21, item 3).

At every point of an x × y grid (rows follow y, columns follow x, as every map of LaGeSh)
the limit cycles are predicted exactly as along a sweep
(:mod:`lagesh.analysis.dynamics.describing`, :mod:`~lagesh.analysis.dynamics.describing_sweep`):
the critical eigenvalue λ(a) of the quasi-linear system at every ψ amplitude of the grid
(harmonic balance of one harmonic, Newton's method warm-started along the amplitude), a cycle
where Re λ(a) crosses zero — stable where it falls — each crossing refined to the same
tolerance. The whole grid is one vectorised problem: the grid's points are flattened and
solved together in chunks of at most :data:`CHUNK_ELEMENTS` array elements (to bound the
memory; no loop over points), the amplitudes one after the other; the chunks are
independent, and run in parallel worker processes (or on a Dask cluster) when asked.

What is kept per point: whether any cycle is predicted, the **largest stable** predicted
amplitude and its frequency, the smallest unstable one (the threshold a disturbance must
pass when the equilibrium is stable), the numbers of stable and unstable cycles, and why
there is none ("decays" at every amplitude searched, "grows" at every one — a cycle, if
any, is larger — not converged, or no oscillatory mode: a linearisation with real eigenvalues
only has no oscillation to follow, and no prediction is made there). The equilibrium's linear stability is the stability
map's (:func:`lagesh.analysis.stability.maps.stability_map`: Routh–Hurwitz or eigenvalues,
whichever the model trusts) on the same grid; a point is **bistable** where the equilibrium
is stable and a stable cycle is predicted (a large disturbance starts a shimmy that does not
stop).

Limits: those of the describing function (one harmonic, mean kept at the equilibrium, the
linearisation's oscillatory mode of largest real part followed; see the modules above), and
of the amplitude grid — a pair of cycles closer together than one grid step of amplitude
(just inside a fold) is not seen, so the predicted bistable region may end up to one sweep
step of the parameter short of a fold.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.dynamics.describing import (
    DEFAULT_SETTINGS,
    Array,
    DescribingSettings,
    model_arguments,
    quasi_linear_eigen,
)
from lagesh.analysis.dynamics.describing_sweep import _refine
from lagesh.analysis.dynamics.point import scalar_point
from lagesh.analysis.parallel import check_workers, iter_pieces
from lagesh.analysis.progress import Work, forward, run
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis, check_axis, check_plane
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

__all__ = [
    "DECAYS", "GROWS", "MAX_DESCRIBING_MAP_POINTS", "NOT_CONVERGED", "NO_MODE", "STABLE_CYCLE",
    "UNSTABLE_ONLY", "DescribingMap", "check_describing_map_request", "describing_map",
    "iter_describing_map",
]

#: Most points a describing-function map may have (500 × 500: ~20 min on 1dof at the
#: default 80 amplitudes × 256 samples on two loaded cores; 100 × 100 takes ~1 min).
MAX_DESCRIBING_MAP_POINTS = 250_000
#: Largest array (elements) of a chunk's Jacobian evaluation: points × 2(n − 1) × n × samples.
#: 2²¹ float64 = 16 MiB; a few such arrays are alive at once.
CHUNK_ELEMENTS = 1 << 21

#: Fewest points in a chunk run by a worker process (smaller ones cost more per point).
PARALLEL_MIN_POINTS = 256

#: Status codes of a point (:attr:`DescribingMap.code`).
STABLE_CYCLE, UNSTABLE_ONLY, DECAYS, GROWS, NOT_CONVERGED, NO_MODE = 0, 1, 2, 3, 4, 5
STATUS = {STABLE_CYCLE: "stable cycle", UNSTABLE_ONLY: "unstable cycle only",
          DECAYS: "decays", GROWS: "grows", NOT_CONVERGED: "not converged",
          NO_MODE: "no oscillatory mode"}


@dataclass(frozen=True)
class DescribingMap:
    """Predicted limit cycles over a grid: arrays (ny, nx), rows follow ``y``."""

    model: GearModel
    x: GridAxis
    y: GridAxis
    fixed: dict[str, float]  #: every other parameter's value
    settings: DescribingSettings
    code: NDArray[np.int8]  #: :data:`STATUS` of each point
    amplitude: Array  #: largest stable predicted ψ amplitude (rad, first harmonic); NaN: none
    frequency_hz: Array  #: of that cycle
    unstable_amplitude: Array  #: smallest unstable predicted amplitude (rad); NaN: none
    n_stable: NDArray[np.int16]  #: stable cycles predicted
    n_unstable: NDArray[np.int16]  #: unstable cycles predicted
    linear_real: Array  #: Re λ of the linearisation's critical oscillatory mode (1/s)
    linear_stable: NDArray[np.bool_]  #: the stability map's verdict on the equilibrium
    linear_method: str  #: the stability map's method ("routh" or "eigen")
    unconverged: int = 0  #: grid × amplitude points where Newton did not converge (left out)
    partial: int = 0  #: grid points with some (not all) amplitudes not converged
    seconds: float = 0.0
    notes: dict[str, object] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return int(self.code.size)

    @property
    def predicted(self) -> NDArray[np.bool_]:
        """Points with any predicted cycle (stable or not)."""
        return (self.n_stable + self.n_unstable) > 0

    @property
    def bistable(self) -> NDArray[np.bool_]:
        """The equilibrium stable and a stable cycle predicted."""
        return self.linear_stable & (self.n_stable > 0)

    def counts(self) -> dict[str, int]:
        return {name: int(np.count_nonzero(self.code == c)) for c, name in STATUS.items()}

    def counts_text(self) -> str:
        """The counts in words ("12 points with a stable cycle, 30 where every oscillation
        decays"), the empty ones left out."""
        words = {"stable cycle": "with a stable cycle", "unstable cycle only":
                 "with only an unstable cycle", "decays": "where every oscillation decays",
                 "grows": "where oscillations grow at every amplitude",
                 "not converged": "not converged",
                 "no oscillatory mode": "where the linearisation has no oscillatory mode "
                                        "(no prediction)"}
        parts = [f"{n:,} {words[k]}" for k, n in self.counts().items() if n]
        return (f"{parts[0].split(' ', 1)[0]} points {parts[0].split(' ', 1)[1]}"
                + "".join(", " + p for p in parts[1:]))

    def amplitude_range(self) -> tuple[float, float] | None:
        a = self.amplitude[np.isfinite(self.amplitude)]
        return (float(a.min()), float(a.max())) if a.size else None

    def table(self) -> list[list[object]]:
        """A header and one row per grid point (x, y, status, the arrays; "" where none):
        what ``--csv`` writes."""
        rows: list[list[object]] = [[
            self.x.name, self.y.name, "status", "amplitude_rad", "frequency_hz",
            "unstable_amplitude_rad", "n_stable", "n_unstable", "linear_real",
            "linear_stable", "bistable"]]
        b = self.bistable
        for i, yv in enumerate(self.y.values.tolist()):
            for j, xv in enumerate(self.x.values.tolist()):
                rows.append([xv, yv, STATUS[int(self.code[i, j])]] + [
                    "" if not math.isfinite(v) else v for v in (
                        float(self.amplitude[i, j]), float(self.frequency_hz[i, j]),
                        float(self.unstable_amplitude[i, j]))]
                    + [int(self.n_stable[i, j]), int(self.n_unstable[i, j]),
                       float(self.linear_real[i, j]), int(self.linear_stable[i, j]),
                       int(b[i, j])])
        return rows

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: every array as rows × columns (null where none)."""
        def grid(a: Array) -> list[list[float | None]]:
            return [[None if math.isnan(v) else float(v) for v in row] for row in a.tolist()]

        s = self.settings
        rng = self.amplitude_range()
        names = np.array(list(STATUS.values()))
        return {
            "model": self.model.name,
            "method": "describing function (harmonic balance, one harmonic)",
            "x": {"name": self.x.name, "values": self.x.values.tolist()},
            "y": {"name": self.y.name, "values": self.y.values.tolist()},
            "fixed": self.fixed,
            "amplitude_range": [s.amplitude_lo, s.amplitude_hi], "amplitudes": s.amplitudes,
            "samples": s.samples, "residual_tolerance": s.residual_tolerance,
            "counts": self.counts(), "bistable_points": int(np.count_nonzero(self.bistable)),
            "stable_amplitude_range_rad": None if rng is None else list(rng),
            "status": names[self.code].tolist(),
            "amplitude": grid(self.amplitude), "frequency_hz": grid(self.frequency_hz),
            "unstable_amplitude": grid(self.unstable_amplitude),
            "n_stable": self.n_stable.tolist(), "n_unstable": self.n_unstable.tolist(),
            "linear_real": grid(self.linear_real),
            "linear_stable": self.linear_stable.tolist(), "linear_method": self.linear_method,
            "bistable": self.bistable.tolist(),
            "unconverged_points": self.unconverged, "partly_unconverged_grid_points": self.partial,
            "seconds": self.seconds,
        }


def check_describing_map_request(x: GridAxis, y: GridAxis) -> None:
    """Refuse the same axis twice or a grid beyond :data:`MAX_DESCRIBING_MAP_POINTS`."""
    check_plane(x, y, MAX_DESCRIBING_MAP_POINTS, " for a describing-function map",
                " (e.g. 500 × 500)")


def chunk_points(model: GearModel, settings: DescribingSettings) -> int:
    """Points solved together: a Jacobian evaluation of at most :data:`CHUNK_ELEMENTS`."""
    n = model.n_states
    return max(16, CHUNK_ELEMENTS // (max(1, 2 * (n - 1)) * n * settings.samples))


def _per_point(P: int, i: NDArray[np.intp], a: Array, f: Array, stable: NDArray[np.bool_]
               ) -> tuple[Array, Array, Array, NDArray[np.int16], NDArray[np.int16]]:
    """Over the crossings (point i, amplitude a, frequency f, stable): each point's largest
    stable amplitude and its frequency, smallest unstable amplitude, the two counts."""
    amp, freq, thr = np.full(P, np.nan), np.full(P, np.nan), np.full(P, np.nan)
    n_s = np.bincount(i[stable], minlength=P).astype(np.int16)
    n_u = np.bincount(i[~stable], minlength=P).astype(np.int16)
    if np.any(stable):
        ii, aa, ff = i[stable], a[stable], f[stable]
        order = np.lexsort((aa, ii))  # by point, then amplitude: the last of each is largest
        ii, aa, ff = ii[order], aa[order], ff[order]
        last = np.flatnonzero(np.r_[ii[1:] != ii[:-1], True])
        amp[ii[last]], freq[ii[last]] = aa[last], ff[last]
    if np.any(~stable):
        ii, aa = i[~stable], a[~stable]
        order = np.lexsort((aa, ii))
        ii, aa = ii[order], aa[order]
        first = np.flatnonzero(np.r_[True, ii[1:] != ii[:-1]])
        thr[ii[first]] = aa[first]
    return amp, freq, thr, n_s, n_u


def _chunk(model: GearModel, params: GearParameters, settings: DescribingSettings
           ) -> Work[dict[str, Any]]:
    """The prediction at the points of ``params`` (arrays (P,)): per-point arrays."""
    grid = settings.grid
    k = model.states.index("psi") if "psi" in model.states else 0
    lam, vs, lam0, x_eq, ok = yield from forward(quasi_linear_eigen(model, params, grid,
                                                                    settings), 0.0, 0.95)
    P = lam.shape[0]
    re = lam.real
    s0, s1 = np.sign(re[:, :-1]), np.sign(re[:, 1:])
    i, j = np.nonzero((s0 * s1 < 0) & np.isfinite(s0) & np.isfinite(s1))
    a_c = np.empty(0)
    lam_c = np.empty(0, dtype=complex)
    if i.size:
        args = model_arguments(model, params, 1)
        a_c, lam_c = _refine(model, args, x_eq, grid, lam, vs, i, j, settings, k)
    slope = (re[i, j + 1] - re[i, j]) / (grid[j + 1] - grid[j])
    # the linearisation without an oscillatory mode: nothing to follow, no prediction
    no_mode = ~(lam0.imag > 1e-9)
    good = np.isfinite(a_c) & np.isfinite(lam_c) & ~no_mode[i]
    i, a_c, lam_c, slope = i[good], a_c[good], lam_c[good], slope[good]
    amp, freq, thr, n_s, n_u = _per_point(P, i, a_c, lam_c.imag / (2 * np.pi), slope < 0)
    finite = np.isfinite(re)
    code = np.where(n_s > 0, STABLE_CYCLE, np.where(n_u > 0, UNSTABLE_ONLY, np.where(
        ~finite.any(-1), NOT_CONVERGED,
        np.where(np.all(np.where(finite, re < 0, True), -1), DECAYS, GROWS))))
    code = np.where(no_mode, NO_MODE, code).astype(np.int8)
    yield 1.0
    return {"code": code, "amplitude": amp, "frequency_hz": freq, "unstable_amplitude": thr,
            "n_stable": n_s, "n_unstable": n_u, "linear_real": lam0.real,
            "unconverged": int(np.count_nonzero(~ok)),
            "partial": int(np.count_nonzero(finite.any(-1) & ~finite.all(-1)))}


def _chunk_piece(model: GearModel, params: GearParameters, settings: DescribingSettings
                 ) -> dict[str, Any]:
    """:func:`_chunk` run to the end (module level: worker processes unpickle it by name)."""
    return run(_chunk(model, params, settings))


def iter_describing_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                        settings: DescribingSettings = DEFAULT_SETTINGS, workers: int = 1,
                        scheduler: str | None = None) -> Work[DescribingMap]:
    """The describing-function prediction at every point of the x × y grid (see the module
    doc), yielding the fraction done (closing it cancels: worker processes stop at once);
    the other parameters in ``params`` are scalars. The chunks are independent: with
    ``workers`` > 1 (or a Dask ``scheduler``) they run in parallel, one chunk a piece
    (:func:`lagesh.analysis.parallel.iter_pieces`; the verdicts do not depend on it, the
    amplitudes only within the refinement's tolerance)."""
    started = time.perf_counter()
    check_describing_map_request(x, y)
    check_axis(model, x)
    check_axis(model, y)
    check_workers(workers)
    params = scalar_point(model, params, "the fixed parameters of a describing-function map "
                          "must be scalars")
    linear = stability_map(model, params, x, y)
    yield 0.02
    X = np.broadcast_to(x.values[None, :], (y.n, x.n)).ravel()
    Y = np.broadcast_to(y.values[:, None], (y.n, x.n)).ravel()
    size = chunk_points(model, settings)
    if workers > 1 or scheduler is not None:  # at least two chunks a worker, for the balance
        size = max(min(size, -(-X.size // (2 * max(workers, 2)))), PARALLEL_MIN_POINTS)
    starts = list(range(0, X.size, size))
    chunks = [params.replace(**{x.name: X[i: i + size], y.name: Y[i: i + size]})
              for i in starts]
    parallel = (workers > 1 or scheduler is not None) and len(chunks) > 1
    parts: list[dict[str, Any]] = []
    if parallel:
        parts = yield from forward(iter_pieces(_chunk_piece, [(model, p, settings)
                                                              for p in chunks],
                                               workers, scheduler), 0.02, 1.0)
    else:
        for c, p in enumerate(chunks):
            lo = 0.02 + 0.98 * c / len(chunks)
            parts.append((yield from forward(_chunk(model, p, settings), lo,
                                             lo + 0.98 / len(chunks))))

    def whole(key: str) -> Any:
        return np.concatenate([q[key] for q in parts]).reshape(y.n, x.n)

    yield 1.0
    return DescribingMap(
        model, x, y, fixed_values(model, params, (x.name, y.name)), settings, whole("code"),
        whole("amplitude"), whole("frequency_hz"), whole("unstable_amplitude"),
        whole("n_stable"), whole("n_unstable"), whole("linear_real"),
        np.asarray(linear.stable, dtype=bool), linear.method,
        sum(q["unconverged"] for q in parts), sum(q["partial"] for q in parts),
        time.perf_counter() - started,
        {"chunks": len(chunks), "chunk_points": size,
         "workers": (scheduler or workers) if parallel else 1})


def describing_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                   settings: DescribingSettings = DEFAULT_SETTINGS, workers: int = 1,
                   scheduler: str | None = None) -> DescribingMap:
    """:func:`iter_describing_map` run to the end."""
    return run(iter_describing_map(model, params, x, y, settings, workers, scheduler))
