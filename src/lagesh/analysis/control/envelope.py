"""The controller's envelope: is a gain designed at one point safe everywhere else?

:func:`iter_envelope_map` designs a controller once at the base point (the
fixed parameters, including the base values of the two swept ones), holds
it fixed, and maps closed-loop stability over the plane. The closed-loop
matrices of the whole grid are built by broadcasting (plant A, B over the
grid, controller fixed), then classified

* ``method="routh"`` — by Routh–Hurwitz on their characteristic
  polynomials: the plant's det(sI − A) and adj(sI − A)·B come from one
  batched Faddeev–LeVerrier pass (after an exact power-of-two balancing),
  and the fixed controller enters through the matrix determinant lemma
  (:func:`closed_loop_polynomials`), or
* ``method="eigen"`` — by batched eigenvalues,

in bounded chunks, with no Python loop over points. The open-loop map is
computed beside it the usual way. Routh–Hurwitz is used only where the
stability package's rule trusts it (:mod:`lagesh.analysis.stability.trust`):
a plant it does not trust is refused for ``routh`` (a live preview judges
it by eigenvalues instead), and a closed loop of more states than
:data:`~lagesh.analysis.stability.trust.ROUTH_MAX_STATES` (a 7-state plant
with a PID's two) is judged by its eigenvalues.

:func:`iter_scheduled_map` is the comparison: an LQR re-designed at every
point (gain scheduling). That needs one Riccati solution per point, so its
grid is capped at :data:`MAX_SCHEDULED_POINTS`.

Both are progress generators (yield the fraction done, return the result),
like :func:`lagesh.analysis.stability.maps.iter_stability_map`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.controller_design import ControllerDesign
from lagesh.analysis.control.designs import design_controller
from lagesh.analysis.control.lqr import check_weights, lqr_gain
from lagesh.analysis.control.settings import (
    CONTROLLER_LABELS,
    ENVELOPE_KINDS,
    MAX_SCHEDULED_POINTS,
    ControllerSettings,
)
from lagesh.analysis.dynamics.simulation import LinearFeedback
from lagesh.analysis.progress import Work, run
from lagesh.analysis.stability.maps import StabilityMap, map_parameters, quick_grid_stability
from lagesh.analysis.stability.routh import first_column_sign_changes, routh_hurwitz
from lagesh.analysis.stability.trust import PREVIEW_SAMPLES, ROUTH_MAX_STATES, routh_trust_for
from lagesh.analysis.stability.verdict import check_method, grid_stability, marginal_band
from lagesh.analysis.sweep import GridAxis, plane, row_chunks
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.charpoly import characteristic_polynomials, faddeev_leverrier
from lagesh.models.values import fixed_values

#: Points per vectorised chunk of closed-loop matrices (≤ 7 × 7 each).
CHUNK_POINTS = {"routh": 1 << 16, "eigen": 1 << 14}
#: Largest fixed-gain envelope grid (closed-loop matrices are built per chunk).
MAX_ENVELOPE_POINTS = 4_000_000

#: Region codes of :attr:`EnvelopeMap.regions`.
UNSTABLE_BOTH, DESTABILISED, STABILISED, STABLE_BOTH = 0, 1, 2, 3
REGION_LABELS: dict[int, str] = {
    STABLE_BOTH: "stable with and without controller",
    STABILISED: "stabilised by the controller",
    DESTABILISED: "destabilised by the controller",
    UNSTABLE_BOTH: "unstable with the controller (shimmy either way)",
}

T = TypeVar("T")


class _OfClosedLoop(Generic[T]):
    """An attribute of an envelope read from its closed-loop map (the model, the grid and
    the fixed values both maps share)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    def __get__(self, envelope: EnvelopeMap, owner: type | None = None) -> T:
        value: T = getattr(envelope.closed_loop, self._name)
        return value


@dataclass(frozen=True)
class EnvelopeMap:
    """Open- and closed-loop stability over a plane for one controller.

    ``closed_loop`` and ``open_loop`` are ordinary :class:`StabilityMap`s
    over the same grid (rows follow ``y``, columns ``x``); ``model``, ``x``,
    ``y``, ``fixed`` and ``n_points`` are theirs.
    """

    kind: str  #: "lqr", "place", "pid" or "scheduled-lqr"
    settings: ControllerSettings
    base: dict[str, float]  #: base (design) values of the two swept parameters
    design: ControllerDesign | None  #: the fixed design (None when scheduled)
    open_loop: StabilityMap
    closed_loop: StabilityMap
    not_designable: NDArray[np.bool_] | None = None  #: scheduled: no LQR exists there
    extras: dict[str, object] = field(default_factory=dict)

    model = _OfClosedLoop[GearModel]()
    x = _OfClosedLoop[GridAxis]()
    y = _OfClosedLoop[GridAxis]()
    fixed = _OfClosedLoop[dict[str, float]]()
    n_points = _OfClosedLoop[int]()
    stable_percent = _OfClosedLoop[float]()  #: closed-loop stable share of the grid (%)

    @property
    def method(self) -> str:
        """The requested method (the open-loop map's; the closed loop may use eigen, see
        the module doc)."""
        return self.open_loop.method

    @property
    def label(self) -> str:
        if self.kind == "scheduled-lqr":
            return "gain-scheduled LQR"
        return f"fixed {CONTROLLER_LABELS[self.kind]}"

    @property
    def open_loop_stable_percent(self) -> float:
        """Open-loop (uncontrolled) stable share of the grid (%)."""
        return self.open_loop.stable_percent

    @property
    def regions(self) -> NDArray[np.int8]:
        """Per point: 2·closed-loop stable + open-loop stable (see :data:`REGION_LABELS`)."""
        return (2 * self.closed_loop.stable.astype(np.int8) + self.open_loop.stable).astype(np.int8)

    def region_percent(self) -> dict[int, float]:
        """Share of the grid (%) of each region code."""
        r = self.regions
        return {code: float(100.0 * np.count_nonzero(r == code) / r.size) for code in REGION_LABELS}

    @property
    def base_in_grid(self) -> bool:
        bx, by = self.base[self.x.name], self.base[self.y.name]
        return bool(self.x.lo <= bx <= self.x.hi and self.y.lo <= by <= self.y.hi)


def check_envelope_kind(kind: str) -> str:
    if kind not in ENVELOPE_KINDS:
        raise LageshInputError(f"unknown controller {kind!r}; allowed: {', '.join(ENVELOPE_KINDS)}")
    return kind


# --- batched characteristic polynomials -------------------------------------------


def _pmul(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Product of broadcast polynomial arrays (…, a) × (…, b) → (…, a+b−1)."""
    a, b = p.shape[-1], q.shape[-1]
    lead = np.broadcast_shapes(p.shape[:-1], q.shape[:-1])
    out = np.zeros(lead + (a + b - 1,))
    for i in range(a):
        out[..., i : i + b] += p[..., i : i + 1] * q
    return out


def _padd(*polys: NDArray[np.float64]) -> NDArray[np.float64]:
    n = max(p.shape[-1] for p in polys)
    lead = np.broadcast_shapes(*(p.shape[:-1] for p in polys))
    out = np.zeros(lead + (n,))
    for p in polys:
        out[..., n - p.shape[-1] :] += p
    return out


def closed_loop_polynomials(feedback: LinearFeedback, A: ArrayLike, B: ArrayLike) -> NDArray[np.float64]:
    """det(sI − A_cl) of a fixed linear feedback law over a grid of plants, (…, n+m+1).

    With N(s) = adj(sI − A)·B (the plant's input numerators), χ = det(sI − A)
    and, for the controller, χ_a = det(sI − a) and P(s) = Kz·adj(sI − a)·b:

        det(sI − A_cl) = χ_a·χ + χ_a·Kx·N + P·N

    (the matrix determinant lemma on the rank-one input). Only the plant
    varies over the grid; the controller's polynomials are computed once,
    exactly, so a stiff derivative filter costs no accuracy.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = feedback.n_plant, feedback.n_controller
    chi, adj = faddeev_leverrier(A)
    # N_i(s): coefficients (…, n_states, n) highest power first
    N = np.moveaxis(adj @ B[..., None, :, :], -3, -2)[..., 0]  # (…, n, n)
    kx, kz = feedback.gain[:n], feedback.gain[n:]
    if m == 0:
        return _padd(chi, np.einsum("i,...ik->...k", kx, N))
    chi_a, adj_a = faddeev_leverrier(feedback.a)
    # P_i(s) = Σ_j kz_j [adj(sI − a) b]_{j i}: (n, m) coefficients
    P = np.einsum("j,kjl,li->ik", kz, adj_a, feedback.b)
    KN = np.einsum("i,...ik->...k", kx, N)
    PN = sum(_pmul(P[i], N[..., i, :]) for i in range(n))
    return _padd(_pmul(chi_a, chi), _pmul(chi_a, KN), PN)


def classify(Acl: NDArray[np.float64], method: str) -> tuple[NDArray[np.bool_], NDArray[np.int16], NDArray[np.float64] | None]:
    """(stable, unstable-root count, largest real part or None) of stacked matrices."""
    if method == "routh":
        return classify_polynomials(characteristic_polynomials(Acl))
    ev = np.linalg.eigvals(Acl)
    band = marginal_band(ev)[..., None]
    unstable = np.sum(ev.real >= -band, axis=-1).astype(np.int16)
    return unstable == 0, unstable, ev.real.max(axis=-1)


def classify_polynomials(coeffs: NDArray[np.float64], preview: bool = False,
                         ) -> tuple[NDArray[np.bool_], NDArray[np.int16], None]:
    """Routh–Hurwitz verdict of characteristic polynomials (…, N+1); ``preview``: by the
    plain recurrence (:func:`first_column_sign_changes`: the same verdict off the boundary,
    a point on it not stable)."""
    if preview:
        columns = [coeffs[..., k] for k in range(coeffs.shape[-1])]
        changes, decided = first_column_sign_changes(columns)
        finite = np.all(np.isfinite(coeffs), axis=-1)
        roots = np.where(decided, changes, np.maximum(changes, 1))
        return decided & (changes == 0), np.where(finite, roots, -1).astype(np.int16), None
    r = routh_hurwitz(coeffs)
    return r.stable, (r.rhp_roots + (r.zero_row | r.zero_pivot)).astype(np.int16), None


# --- maps -----------------------------------------------------------------------


def _envelope_parameters(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                         method: str, limit: int, what: str) -> GearParameters:
    """``model``'s scalar base point for an envelope over ``x`` × ``y`` of at most
    ``limit`` points (raises for a request no envelope can answer)."""
    check_method(method)
    params = map_parameters(model, params, x, y, what)
    if x.n * y.n > limit:
        raise LageshInputError(
            f"grid of {x.n} × {y.n} = {x.n * y.n:,} points is too large for {what}; "
            f"allowed: at most {limit:,} points"
        )
    return params


def closed_loop_method(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                       method: str, order: int, preview: bool = False) -> str:
    """How the closed loop of ``order`` states is classified for a ``method`` envelope:
    "routh" only where the trust rule allows (:mod:`lagesh.analysis.stability.trust`),
    else "eigen". A plant not trusted for a full ``routh`` map is refused
    (:class:`~lagesh.analysis.stability.trust.RouthUntrusted`)."""
    if method == "eigen":
        return "eigen"
    if not preview:
        routh_trust_for(model, params, x, y).require()
    elif not routh_trust_for(model, params, x, y, PREVIEW_SAMPLES).trusted:
        return "eigen"
    return "routh" if order <= ROUTH_MAX_STATES else "eigen"


def _envelope_result(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                     ) -> tuple[dict[str, float], dict[str, float]]:
    """(fixed values, base values of the swept two) of an envelope at ``params``."""
    fixed = fixed_values(model, params, (x.name, y.name))
    return fixed, {x.name: float(getattr(params, x.name)), y.name: float(getattr(params, y.name))}


def iter_envelope_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                      settings: ControllerSettings | None = None, method: str = "routh",
                      preview: bool = False) -> Work[EnvelopeMap]:
    """Fixed-gain envelope: design at ``params``, map closed-loop stability over x × y.

    Parameters
    ----------
    model, params
        The plant and the base (design) point; ``params`` also fixes every
        parameter not swept.
    x, y
        The swept axes.
    settings
        The controller (default LQR with the thesis weights).
    method
        "routh" (characteristic polynomials + Routh–Hurwitz, where trusted; see the
        module doc) or "eigen".
    preview
        With "routh": the plain Routh recurrence for both loops (a live preview while a
        parameter moves, about twice as fast; the same verdicts off the boundary), marked
        ``extras["preview"]``.

    Yields the fraction done after each chunk; returns an :class:`EnvelopeMap`. A design
    refused at the base point raises
    :class:`~lagesh.analysis.control.controller_design.DesignRefused` naming its type.
    """
    s = settings or ControllerSettings()
    params = _envelope_parameters(model, params, x, y, method, MAX_ENVELOPE_POINTS,
                                  "an envelope map")
    design = design_controller(model, params, s)
    fb = design.feedback
    cl_method = closed_loop_method(model, params, x, y, method, fb.n_plant + fb.n_controller,
                                   preview)
    quick = preview and method == "routh"
    cl = _Maps(y.n, x.n, cl_method)
    ol = _Maps(y.n, x.n, method)
    for rows in row_chunks(x, y, CHUNK_POINTS[method]):
        grid = plane(params, x, y, rows)
        A, B = model.state_matrices(grid)
        if cl_method == "routh":
            cl.put(rows, *classify_polynomials(closed_loop_polynomials(fb, A, B), quick))
        else:
            cl.put(rows, *classify(fb.closed_loop_matrix(A, B), "eigen"))
        if quick:
            ol.put(rows, *quick_grid_stability(model, grid), None)
        else:
            g = grid_stability(model, grid, method, trusted=True)
            ol.put(rows, g.stable, g.unstable_roots, g.max_real)
        yield rows.stop / y.n
    fixed, base = _envelope_result(model, params, x, y)
    marks = {"preview": True} if quick else {}
    return EnvelopeMap(
        kind=s.kind, settings=s, base=base, design=design,
        open_loop=ol.result(model, method, x, y, fixed, dict(marks)),
        closed_loop=cl.result(model, cl_method, x, y, fixed, {"controller": s.kind, **marks}),
        extras=dict(marks),
    )


def envelope_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                 settings: ControllerSettings | None = None, method: str = "routh") -> EnvelopeMap:
    """Run :func:`iter_envelope_map` to completion."""
    return run(iter_envelope_map(model, params, x, y, settings, method))


def iter_scheduled_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                       q: ArrayLike | None = None, r: float | None = None,
                       method: str = "routh") -> Work[EnvelopeMap]:
    """Gain-scheduled LQR: re-designed at every grid point, closed-loop stability mapped.

    Points where no LQR exists (the plant is not stabilisable there, or the
    Riccati equation has no stabilising solution) count as closed-loop
    unstable and are flagged in ``not_designable``. ``method`` applies to the
    open-loop map; the closed loop is judged by its eigenvalues. At most
    :data:`MAX_SCHEDULED_POINTS` points (one Riccati solution each). Yields
    the fraction done after each grid row.
    """
    qd, rr = check_weights(model, q, r)
    params = _envelope_parameters(model, params, x, y, method, MAX_SCHEDULED_POINTS,
                                  "a gain-scheduled LQR map (one Riccati solution per point)")
    if method == "routh":
        routh_trust_for(model, params, x, y).require()
    n = qd.size
    cl = _Maps(y.n, x.n, "eigen")
    ol = _Maps(y.n, x.n, method)
    failed = np.zeros((y.n, x.n), dtype=bool)
    for i in range(y.n):
        row = slice(i, i + 1)
        grid = params.replace(**{x.name: x.values, y.name: y.values[i]})
        A, B = model.state_matrices(grid)
        A = np.broadcast_to(A, (x.n, n, n))
        B = np.broadcast_to(B, (x.n, n, 1))
        K = np.zeros((x.n, n))
        for j in range(x.n):
            try:
                K[j] = lqr_gain(A[j], B[j], qd, rr)
            except LageshInputError:
                failed[i, j] = True
        stable, unstable, max_real = classify(A - B * K[:, None, :], "eigen")
        cl.put(row, stable & ~failed[i], np.where(failed[i], n, unstable), max_real)
        g = grid_stability(model, grid, method, trusted=True)
        ol.put(row, g.stable, g.unstable_roots, g.max_real)
        yield (i + 1) / y.n
    fixed, base = _envelope_result(model, params, x, y)
    s = ControllerSettings(kind="lqr", q=tuple(qd.tolist()), r=rr)
    return EnvelopeMap(
        kind="scheduled-lqr", settings=s, base=base, design=None,
        open_loop=ol.result(model, method, x, y, fixed),
        closed_loop=cl.result(model, "eigen", x, y, fixed, {"controller": "scheduled-lqr"}),
        not_designable=failed,
    )


def scheduled_map(model: GearModel, params: GearParameters, x: GridAxis, y: GridAxis,
                  q: ArrayLike | None = None, r: float | None = None,
                  method: str = "routh") -> EnvelopeMap:
    """Run :func:`iter_scheduled_map` to completion."""
    return run(iter_scheduled_map(model, params, x, y, q, r, method))


def iter_controller_envelope(model: GearModel, params: GearParameters, x: GridAxis,
                             y: GridAxis, kind: str, settings: ControllerSettings | None = None,
                             method: str = "routh") -> Work[EnvelopeMap]:
    """One entry point for the selector: ``kind`` in :data:`ENVELOPE_KINDS`.

    "scheduled-lqr" takes Q and R from ``settings``; the others design
    ``settings`` (its ``kind`` replaced by ``kind``) once at the base point.
    """
    check_envelope_kind(kind)
    s = settings or ControllerSettings()
    if kind == "scheduled-lqr":
        return (yield from iter_scheduled_map(model, params, x, y, s.q, s.r, method))
    if s.kind != kind:
        s = dataclasses.replace(s, kind=kind)
    return (yield from iter_envelope_map(model, params, x, y, s, method))


class _Maps:
    """Accumulates one map's arrays chunk by chunk."""

    def __init__(self, ny: int, nx: int, method: str) -> None:
        self.stable = np.empty((ny, nx), dtype=bool)
        self.roots = np.empty((ny, nx), dtype=np.int16)
        self.max_real = np.empty((ny, nx)) if method == "eigen" else None

    def put(self, rows: slice, stable: NDArray[np.bool_], roots: NDArray[np.int16],
            max_real: NDArray[np.float64] | None) -> None:
        self.stable[rows] = stable
        self.roots[rows] = roots
        if self.max_real is not None and max_real is not None:
            self.max_real[rows] = max_real

    def result(self, model: GearModel, method: str, x: GridAxis, y: GridAxis,
               fixed: dict[str, float], extras: dict[str, object] | None = None) -> StabilityMap:
        return StabilityMap(model, method, x, y, fixed, self.stable, self.roots, self.max_real,
                            extras or {})
