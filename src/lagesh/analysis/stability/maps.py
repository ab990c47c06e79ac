"""Stability maps over any two parameters.

A map is computed in chunks of grid rows, each chunk one vectorised call, so
memory stays bounded whatever the resolution. :func:`iter_stability_map` is
a generator that yields the fraction done after each chunk (a point where
the GUI's worker can cancel) and returns the :class:`StabilityMap`;
:func:`stability_map` just runs it.

Methods: ``routh`` only where Routh–Hurwitz is trustworthy for the request
(:mod:`.trust`; elsewhere it is refused with one line), ``eigen`` always;
no method (None) means routh where trustworthy and eigen otherwise, the
map's ``extras["method_note"]`` saying so. Eigenvalue maps of models of
:data:`~.certified.CERTIFIED_MIN_STATES` states or more (and grids of
:data:`~.certified.CERTIFIED_MIN_POINTS` points or more) are decided by the
certified block method (:mod:`.certified`: the eigenvalues' verdict at every
point, eigen-decompositions only near the curves where a root crosses the
axis); their ``max_real`` is exact where eigenvalues were computed
(``extras["max_real_exact"]``) and NaN where the verdict was certified by a
bound.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.progress import run
from lagesh.analysis.stability.certified import iter_certified_grid, uses_certified
from lagesh.analysis.stability.routh import first_column_sign_changes
from lagesh.analysis.stability.trust import PREVIEW_SAMPLES, choose_method, routh_trust_for
from lagesh.analysis.stability.verdict import grid_stability
from lagesh.analysis.sweep import GridAxis, check_axis, check_plane, plane, row_chunks
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

#: Largest grid accepted (points). The result arrays then take ≈ 250 MB.
MAX_MAP_POINTS = 25_000_000
#: Points per vectorised chunk. The Routh path keeps a few dozen arrays of
#: this length alive; at 2¹⁵ points (256 KiB each) they stay in the CPU cache,
#: which makes it ≈ 2× faster than one chunk of a million. The eigenvalue path
#: needs ≈ 1 KiB per point (bounding its working memory to ≈ 100 MB).
CHUNK_POINTS = {"routh": 1 << 15, "eigen": 1 << 17}


@dataclass(frozen=True)
class StabilityMap:
    """Stability over a grid: rows follow ``y``, columns follow ``x``."""

    model: GearModel
    method: str
    x: GridAxis
    y: GridAxis
    fixed: dict[str, float]  #: every other parameter's value
    stable: NDArray[np.bool_]  #: (ny, nx)
    unstable_roots: NDArray[np.int16]  #: (ny, nx)
    #: (ny, nx), eigen method only; NaN where a certified map did not compute eigenvalues
    #: (``extras["max_real_exact"]`` marks where it did)
    max_real: NDArray[np.float64] | None
    extras: dict[str, object] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return int(self.stable.size)

    @property
    def n_unanalysable(self) -> int:
        """Points with no equilibrium (Newton did not converge) or no finite linearisation:
        counted as not stable, and never called unstable either."""
        return int(np.count_nonzero(self.unstable_roots < 0))

    @property
    def stable_percent(self) -> float:
        return float(100.0 * np.count_nonzero(self.stable) / self.stable.size)

    @property
    def x_values(self) -> NDArray[np.float64]:
        return self.x.values

    @property
    def y_values(self) -> NDArray[np.float64]:
        return self.y.values


def check_map_request(x: GridAxis, y: GridAxis) -> None:
    """Refuse a map with the same axis twice or too many points."""
    check_plane(x, y, MAX_MAP_POINTS)


def map_parameters(model: GearModel, params: GearParameters, x: GridAxis,
                   y: GridAxis, what: str = "a map") -> GearParameters:
    """``model``'s scalar parameters for a map over ``x`` × ``y`` (raises
    :class:`LageshInputError` for a request no map can answer)."""
    check_map_request(x, y)
    check_axis(model, x)
    check_axis(model, y)
    params = model.bind(params)
    if params.shape != ():
        raise LageshInputError(f"the fixed parameters of {what} must be scalars")
    return params


def iter_stability_map(
    model: GearModel,
    params: GearParameters,
    x: GridAxis,
    y: GridAxis,
    method: str | None = None,
) -> Generator[float, None, StabilityMap]:
    """Compute a stability map chunk by chunk, yielding the fraction done.

    ``method``: "routh" (refused where not trustworthy), "eigen", or None — routh where
    trustworthy, eigen otherwise (see the module doc).
    """
    params = map_parameters(model, params, x, y)
    method, note = choose_method(model, params, x, y, method)
    fixed = fixed_values(model, params, (x.name, y.name))
    extras: dict[str, object] = {"method_note": note} if note else {}
    if method == "eigen" and uses_certified(model, x.n * y.n):
        res = yield from iter_certified_grid(model, params, x, y)
        extras |= {"max_real_exact": res.exact,
                   "certified": {"eigen_points": res.eigen_points, "direct": res.direct,
                                 "centres": res.centres, "by_block": dict(res.certified)}}
        return StabilityMap(model, method, x, y, fixed, res.stable, res.unstable_roots,
                            res.max_real, extras)
    stable = np.empty((y.n, x.n), dtype=bool)
    roots = np.empty((y.n, x.n), dtype=np.int16)
    max_real = np.empty((y.n, x.n)) if method == "eigen" else None
    for rows in row_chunks(x, y, CHUNK_POINTS[method]):
        g = grid_stability(model, plane(params, x, y, rows), method, trusted=True)
        stable[rows] = g.stable
        roots[rows] = g.unstable_roots
        if max_real is not None and g.max_real is not None:
            max_real[rows] = g.max_real
        yield rows.stop / y.n
    return StabilityMap(model, method, x, y, fixed, stable, roots, max_real, extras)


#: Points per vectorised chunk of :func:`quick_stability_map` (its recurrence keeps
#: fewer arrays alive than the full test's).
QUICK_CHUNK_POINTS = 1 << 16


def quick_grid_stability(model: GearModel, grid: GearParameters, *, trusted: bool = False,
                         ) -> tuple[NDArray[np.bool_], NDArray[np.int16]]:
    """(stable, right-half-plane roots; −1 where not analysable) of every point held in
    ``grid`` by the plain Routh recurrence (see :func:`quick_stability_map`) — by the
    eigenvalues where Routh–Hurwitz is not trustworthy (:mod:`.trust`; ``trusted``: the
    caller checked)."""
    if not trusted and not routh_trust_for(model, grid).trusted:
        g = grid_stability(model, grid, "eigen")
        return g.stable, g.unstable_roots
    cols = [np.broadcast_to(c, grid.shape) for c in model.characteristic_columns(grid)]
    changes, decided = first_column_sign_changes(cols)
    valid = np.logical_and.reduce([np.isfinite(c) for c in cols])
    count = np.where(decided, changes, np.maximum(changes, 1))
    return decided & (changes == 0), np.where(valid, count, -1).astype(np.int16)


def quick_stability_map(model: GearModel, params: GearParameters, x: GridAxis,
                        y: GridAxis) -> StabilityMap:
    """A Routh–Hurwitz map by the plain recurrence, for a live preview while a parameter moves.

    The same verdict and right-half-plane root counts as the full test
    everywhere but exactly on the stability boundary (where a first-column
    entry is zero: such a point is counted not stable, with one root on the
    axis). About six times faster than :func:`stability_map` on the thesis
    models; ``extras["preview"]`` marks it, and the exact map replaces it
    when the parameter comes to rest.

    Where Routh–Hurwitz is not trustworthy for the model (:mod:`.trust`) the
    preview is an eigenvalue map instead (``method`` "eigen", certified for
    large models), costlier per point: the caller's frame budget coarsens it.
    ``extras["method_note"]`` says so.
    """
    params = map_parameters(model, params, x, y)
    fixed = fixed_values(model, params, (x.name, y.name))
    trust = routh_trust_for(model, params, x, y, PREVIEW_SAMPLES)
    if not trust.trusted:
        _, note = choose_method(model, params, x, y, None)
        if uses_certified(model, x.n * y.n):
            res = run(iter_certified_grid(model, params, x, y))
            stable, roots = res.stable, res.unstable_roots
        else:
            g = grid_stability(model, plane(params, x, y), "eigen")
            stable, roots = g.stable, g.unstable_roots
        return StabilityMap(model, "eigen", x, y, fixed, stable, roots, None,
                            {"preview": True, "method_note": note})
    stable = np.empty((y.n, x.n), dtype=bool)
    roots = np.empty((y.n, x.n), dtype=np.int16)
    for rows in row_chunks(x, y, QUICK_CHUNK_POINTS):
        stable[rows], roots[rows] = quick_grid_stability(model, plane(params, x, y, rows),
                                                         trusted=True)
    return StabilityMap(model, "routh", x, y, fixed, stable, roots, None, {"preview": True})


def stability_map(
    model: GearModel,
    params: GearParameters,
    x: GridAxis,
    y: GridAxis,
    method: str | None = None,
) -> StabilityMap:
    """Stability map of ``model`` over ``x`` × ``y`` with the other parameters fixed."""
    return run(iter_stability_map(model, params, x, y, method))
