"""When a Routh–Hurwitz verdict can be trusted: one rule for every consumer of
characteristic polynomials.

Routh–Hurwitz decides stability from the coefficients of det(sI − A). That
is exact arithmetic's answer, but in floating point the coefficients carry
rounding errors, and the roots of a polynomial can be extremely sensitive
to them: a gear whose modes span 1–60 Hz has coefficients spanning many
decades, and at 10 or more states a relative error of 1e-16 in them moves
the low-frequency roots by more than their damping. A map drawn from such
coefficients is quietly wrong.

The rule (:func:`routh_trust_for`):

* the thesis's closed forms (``model.closed``) are trusted;
* models of more than :data:`ROUTH_MAX_STATES` states are not;
* otherwise the request is sampled (at most :data:`TRUST_SAMPLES` ×
  :data:`TRUST_SAMPLES` points of its grid, corners included). At every
  sample the eigenvalues λ_i of A are compared with the coefficients c_k
  the Routh test would use: each root's sensitivity to the coefficients'
  rounding, ``COEFFICIENT_EPS · Σ_k |c_k|·|λ_i|^(n−k) / |p'(λ_i)|`` with
  p'(λ_i) = Π_{j≠i}(λ_i − λ_j), and the distance from λ_i to the nearest
  root of the computed polynomial (what the coefficients actually say) give
  the root's error e_i. The test is trusted if every root's error is
  harmless — below half its distance from the imaginary axis (it cannot
  cross it) or below :data:`TRUST_RTOL` of its size (it can only cross
  within that band of the boundary) — and the Routh verdict equals the
  eigenvalues' at every sample whose roots are all clear of the axis.

Where the rule fails, the caller refuses ``routh`` with one line
(:class:`RouthUntrusted`, saying why and what to use), or uses the
eigenvalues instead when no method was asked for (:func:`choose_method`).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.sweep import GridAxis
from lagesh.analysis.stability.verdict import MARGINAL_RTOL, ROUTH_MAX_ORDER, check_method
from lagesh.errors import LageshInputError
from lagesh.models import (
    GearModel,
    GearParameters,
    ModelLike,
    characteristic_columns,
    get_model,
    state_matrices,
)

#: Largest model (states) a coefficient test is used on (the point verdict's limit too).
ROUTH_MAX_STATES = ROUTH_MAX_ORDER
#: Sample points per axis of the conditioning check of a map (corners included) ...
TRUST_SAMPLES = 16
#: ... of a live preview's (a frame's budget is 50 ms) ...
PREVIEW_SAMPLES = 6
#: ... and points of any other grid (a chunk of a map, a sweep).
GRID_SAMPLES = 32
#: A root whose error can move it by at most this fraction of its size is harmless.
TRUST_RTOL = 1e-6
#: Relative accuracy assumed for the computed coefficients (a few units of roundoff per
#: operation along a recurrence of n steps is folded into the factor per state).
COEFFICIENT_EPS = 4 * np.finfo(float).eps
#: Trust verdicts remembered (per model, grid and fixed values).
_CACHE_SIZE = 64
_cache: OrderedDict[tuple[object, ...], RouthTrust] = OrderedDict()


class RouthUntrusted(LageshInputError):
    """Routh–Hurwitz was asked for where it is not trustworthy (the message says why and
    what to use)."""


@dataclass(frozen=True)
class RouthTrust:
    """Whether Routh–Hurwitz may be used for a request, and why not."""

    trusted: bool
    reason: str = ""  #: the one-line refusal when not trusted
    worst_rtol: float = 0.0  #: largest harmful root error found, relative to the root's size
    samples: int = 0  #: sample points checked (0: decided by the model alone)

    def require(self) -> None:
        """Raise :class:`RouthUntrusted` unless trusted."""
        if not self.trusted:
            raise RouthUntrusted(self.reason)


def _mode_range(eigenvalues: NDArray[np.complex128]) -> str:
    f = np.abs(eigenvalues.imag[eigenvalues.imag > 0]) / (2 * math.pi)
    f = f[np.isfinite(f)]
    if f.size == 0:
        return ""
    lo, hi = float(f.min()), float(f.max())
    return f", modes {lo:.2g}–{hi:.2g} Hz" if hi > 1.05 * lo else f", a {lo:.2g} Hz mode"


def untrusted_message(n: int, eigenvalues: NDArray[np.complex128] | None = None,
                      detail: str = "") -> str:
    """The one line a refused Routh–Hurwitz request gets."""
    modes = "" if eigenvalues is None else _mode_range(np.asarray(eigenvalues).ravel())
    why = f"; {detail}" if detail else ""
    return (f"Routh–Hurwitz is not trustworthy for this {n}-state model: its characteristic "
            f"polynomial (degree {n}{modes}) is too badly conditioned for a coefficient "
            f"test{why}; use --method eigen")


def _flat_sample(params: GearParameters, count: int) -> GearParameters:
    """At most ``count`` points of the (broadcast) grid held in ``params``, evenly spread
    over its flat index (first and last included), as a 1-D grid."""
    shape = params.shape
    size = int(np.prod(shape)) if shape else 1
    idx = np.unique(np.linspace(0, size - 1, min(size, count)).round().astype(np.intp))
    values = {}
    for name, v in params.as_dict().items():
        a = np.asarray(v, dtype=float)
        values[name] = a if a.ndim == 0 else np.broadcast_to(a, shape).reshape(-1)[idx]
    return params.replace(**values)


def _grid_sample(params: GearParameters, x: GridAxis, y: GridAxis,
                 samples: int = TRUST_SAMPLES) -> GearParameters:
    def pick(axis: GridAxis) -> NDArray[np.float64]:
        k = np.unique(np.linspace(0, axis.n - 1, min(axis.n, samples)).round()
                      .astype(np.intp))
        return axis.values[k]

    xs, ys = pick(x), pick(y)
    return params.replace(**{x.name: np.tile(xs, ys.size), y.name: np.repeat(ys, xs.size)})


def _nearest_root_distance(coeffs: NDArray[np.float64],
                           eigenvalues: NDArray[np.complex128]) -> NDArray[np.float64]:
    """(K, n) distance from each eigenvalue to the nearest root of its computed polynomial
    (the roots: eigenvalues of the companion matrices, batched)."""
    K, n1 = coeffs.shape
    n = n1 - 1
    C = np.zeros((K, n, n))
    C[:, 0, :] = -coeffs[:, 1:] / coeffs[:, :1]
    C[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    roots = np.linalg.eigvals(C)
    return np.min(np.abs(eigenvalues[:, :, None] - roots[:, None, :]), axis=-1)


def assess(m: GearModel, sample: GearParameters) -> RouthTrust:
    """The conditioning check on the points of ``sample`` (see the module doc)."""
    from lagesh.analysis.stability.routh import routh_hurwitz_columns

    n = m.n_states
    with np.errstate(all="ignore"):
        A = np.asarray(state_matrices(m, sample)[0], dtype=float).reshape(-1, n, n)
        cols = [np.broadcast_to(np.asarray(c, dtype=float), sample.shape).reshape(-1)
                for c in characteristic_columns(m, sample)]
    coeffs = np.stack(cols, axis=-1)
    valid = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(coeffs), axis=1)
    if not np.any(valid):
        return RouthTrust(True, samples=0)  # nothing analysable here: no verdict to protect
    A, coeffs = A[valid], coeffs[valid]
    with np.errstate(all="ignore"):
        lam = np.linalg.eigvals(A)
        absl = np.abs(lam)
        # Σ_k |c_k|·|λ|^(n−k) (Horner on |c|) and p'(λ) = Π_{j≠i}(λ_i − λ_j).
        size = np.zeros(lam.shape)
        for k in range(n + 1):
            size = size * absl + np.abs(coeffs[:, k:k + 1])
        diff = lam[:, :, None] - lam[:, None, :]
        diff[:, np.arange(n), np.arange(n)] = 1.0
        dp = np.abs(np.prod(diff, axis=-1)) * np.abs(coeffs[:, :1])
        est = np.where(dp > 0, COEFFICIENT_EPS * size / dp, np.inf)
        measured = _nearest_root_distance(coeffs, lam)
        err = np.maximum(est, measured)
        rho = np.max(absl, axis=1, keepdims=True)
        scale = np.maximum(absl, 1e-6 * np.maximum(rho, 1.0))
        harmless = (err <= 0.5 * np.abs(lam.real)) | (err <= TRUST_RTOL * scale)
        rel = np.where(harmless, 0.0, err / scale)
    worst = float(np.max(rel)) if rel.size else 0.0
    if not np.all(harmless):
        k = int(np.argmax(np.max(rel, axis=1)))
        detail = f"a root can move by {worst:.1g} of its size"
        return RouthTrust(False, untrusted_message(n, lam[k], detail), worst, int(A.shape[0]))
    # The verdicts themselves, where every root is clear of the axis.
    band = MARGINAL_RTOL * np.maximum(1.0, rho[:, 0])
    clear = np.all(np.abs(lam.real) > err + band[:, None], axis=1)
    eig_stable = np.all(lam.real < 0, axis=1)
    with np.errstate(all="ignore"):
        r = routh_hurwitz_columns([coeffs[:, k] for k in range(n + 1)])
    disagree = clear & (np.asarray(r.stable) != eig_stable)
    if np.any(disagree):
        k = int(np.flatnonzero(disagree)[0])
        detail = (f"its verdict differs from the eigenvalues' at {int(disagree.sum())} of "
                  f"{int(clear.sum())} sampled points")
        return RouthTrust(False, untrusted_message(n, lam[k], detail), worst, int(A.shape[0]))
    return RouthTrust(True, "", worst, int(A.shape[0]))


def _too_large(m: GearModel, sample: GearParameters) -> RouthTrust:
    """The refusal for a model above :data:`ROUTH_MAX_STATES` (modes from one sample point)."""
    n = m.n_states
    lam = None
    try:
        one = _flat_sample(sample, 1)
        with np.errstate(all="ignore"):
            A = np.asarray(state_matrices(m, one)[0], dtype=float).reshape(-1, n, n)
        if np.all(np.isfinite(A)):
            lam = np.linalg.eigvals(A[0])
    except (LageshInputError, np.linalg.LinAlgError):  # pragma: no cover — only the text
        lam = None
    return RouthTrust(False, untrusted_message(n, lam))


def _key(m: GearModel, params: GearParameters, x: GridAxis | None,
         y: GridAxis | None, samples: int) -> tuple[object, ...] | None:
    if params.shape != () or x is None or y is None:
        return None
    # A live preview (PREVIEW_SAMPLES) is checked again when a fixed value changes in its
    # first two significant digits (frames come every few tens of ms; the exact map the
    # slider's rest brings is checked at its own values).
    digits = 2 if samples == PREVIEW_SAMPLES else 17
    fixed = tuple(sorted((k, float(f"{float(v):.{digits}g}"))
                         for k, v in params.scalar_dict().items() if k not in (x.name, y.name)))
    return (m.name, m.source.sha256, x, y, fixed, samples)


def routh_trust_for(model: ModelLike, params: GearParameters, x: GridAxis | None = None,
                    y: GridAxis | None = None, samples: int | None = None) -> RouthTrust:
    """Whether Routh–Hurwitz is trustworthy for ``model`` on a request.

    With ``x`` and ``y`` the request is a map of that plane at the scalar
    ``params`` (``samples`` per axis, :data:`TRUST_SAMPLES` by default);
    without, ``params`` holds the request's points (a grid: ``samples`` of
    them, :data:`GRID_SAMPLES` by default).
    """
    m = get_model(model)
    if m.closed is not None:
        return RouthTrust(True)
    params = m.bind(params)
    plane = x is not None and y is not None
    count = samples if samples is not None else TRUST_SAMPLES if plane else GRID_SAMPLES
    key = _key(m, params, x, y, count)
    if key is not None and key in _cache:
        _cache.move_to_end(key)
        return _cache[key]
    sample = (_grid_sample(params, x, y, count) if x is not None and y is not None
              else _flat_sample(params, count))
    verdict = _too_large(m, sample) if m.n_states > ROUTH_MAX_STATES else assess(m, sample)
    if key is not None:
        _cache[key] = verdict
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return verdict


def require_routh(model: ModelLike, params: GearParameters, x: GridAxis | None = None,
                  y: GridAxis | None = None) -> None:
    """Raise :class:`RouthUntrusted` unless Routh–Hurwitz is trustworthy for the request."""
    routh_trust_for(model, params, x, y).require()


def choose_method(model: ModelLike, params: GearParameters, x: GridAxis | None,
                  y: GridAxis | None, method: str | None) -> tuple[str, str]:
    """(method, note): ``method`` checked — ``routh`` only where trustworthy (else
    :class:`RouthUntrusted`) — or, when None, ``routh`` where trustworthy and ``eigen``
    otherwise, with a note saying so ("" when routh was chosen)."""
    if method is not None:
        check_method(method)
        if method == "routh":
            require_routh(model, params, x, y)
        return method, ""
    t = routh_trust_for(model, params, x, y)
    if t.trusted:
        return "routh", ""
    m = get_model(model)
    why = ("its characteristic polynomial is too badly conditioned"
           if m.n_states <= ROUTH_MAX_STATES else f"{m.n_states} states")
    return "eigen", f"method: eigen (Routh–Hurwitz not trustworthy for {why})"
