"""When a Routh–Hurwitz verdict can be trusted: one rule for every consumer of
characteristic polynomials.

Routh–Hurwitz decides stability from the coefficients of det(sI − A). That
is exact arithmetic's answer, but in floating point the coefficients carry
rounding errors, and the roots of a polynomial can be extremely sensitive
to them: a gear whose modes span 1–60 Hz has coefficients spanning many
decades, and at 10 or more states a relative error of 1e-16 in them moves
the low-frequency roots by more than their damping. A map drawn from such
coefficients is quietly wrong.

The rule, one for every request (:func:`routh_trust_for`: a map, a study, a
boundary, a sweep's samples) and for one operating point
(:func:`point_trust_note`):

* models of more than :data:`ROUTH_MAX_STATES` states are not trusted;
* each root r's sensitivity to its coefficients' rounding,
  Σ_k |c_k|·|r|^(n−k) / |p'(r)| (:func:`coefficient_sensitivity`), must
  stay clear of its distance from the imaginary axis.

For one operating point (its eigenvalues and their error bounds at hand,
:mod:`.spectra`) that sensitivity times :data:`ROUTH_SAFETY`·eps must stay
below |Re r|, and no root may lie within its error bound of the axis. For a
request:

* the thesis's closed forms (``model.closed``) are trusted;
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
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.stability.routh import routh_hurwitz_columns
from lagesh.analysis.stability.spectra import EPS, marginal_band
from lagesh.analysis.sweep import GridAxis
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

Method = Literal["eigen", "routh"]
METHODS: tuple[Method, ...] = ("eigen", "routh")
#: Routh–Hurwitz is trusted only up to this many states (beyond it the characteristic
#: polynomial of a gear whose modes span decades cannot be judged in double precision).
ROUTH_MAX_STATES = 8
#: At one operating point, each root's real part must exceed this many times the rounding
#: error its coefficients allow (:func:`point_trust_note`).
ROUTH_SAFETY = 1e3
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


def check_method(method: str) -> Method:
    """Return ``method`` if known, else raise with the allowed list."""
    if method not in METHODS:
        raise LageshInputError(f"unknown method {method!r}; allowed: {', '.join(METHODS)}")
    return method  # type: ignore[return-value]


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


def coefficient_sensitivity(coeffs: NDArray[np.float64],
                            roots: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Σ_k |c_k|·|r|^(n−k) / |p'(r)| for each root r (…, n) of p(s) = Σ c_k s^(n−k)
    (coefficients (…, n+1), highest power first), p'(r) = c_0·Π_{j≠i}(r_i − r_j): how far
    a relative rounding of every coefficient moves the root, per unit of that rounding
    (inf where p'(r) = 0: a multiple root)."""
    c = np.asarray(coeffs, dtype=float)
    n = roots.shape[-1]
    with np.errstate(all="ignore"):
        size = np.zeros(roots.shape)
        for k in range(n + 1):  # Horner on |c| at |r|
            size = size * np.abs(roots) + np.abs(c[..., k:k + 1])
        diff = roots[..., :, None] - roots[..., None, :]
        diff[..., np.arange(n), np.arange(n)] = 1.0
        dp = np.abs(np.prod(diff, axis=-1)) * np.abs(c[..., :1])
        return np.where(dp > 0, size / dp, np.inf)


def point_trust_note(coeffs: NDArray[np.float64], poles: NDArray[np.complex128],
                     err: NDArray[np.float64]) -> str | None:
    """Why Routh–Hurwitz on ``coeffs`` cannot be trusted at one operating point (None: it can).

    ``poles`` and ``err`` are its eigenvalues and their error bounds
    (:func:`~.spectra.eigen_bounds`). A root r moves by up to
    eps·:func:`coefficient_sensitivity` when each coefficient is rounded; where
    that (times :data:`ROUTH_SAFETY`) reaches |Re r| for some root r, no
    coefficient test can tell the root's side; above :data:`ROUTH_MAX_STATES`
    states the eigenvalues are used whatever the check says.
    """
    n = poles.size
    if n > ROUTH_MAX_STATES:
        return (f"{n} states: above {ROUTH_MAX_STATES} a characteristic polynomial is too "
                "badly conditioned for a coefficient test; the eigenvalues decide")
    c = np.asarray(coeffs, dtype=float)
    if not np.all(np.isfinite(c)):
        return "the characteristic polynomial's coefficients overflow; the eigenvalues decide"
    if np.any(np.abs(poles.real) <= err):
        return "a root is within its rounding error of the axis: no test can decide"
    with np.errstate(all="ignore"):
        moved = ROUTH_SAFETY * EPS * coefficient_sensitivity(c, poles)
    bad = ~(moved < np.abs(poles.real))
    if np.any(bad):
        k = int(np.argmax(np.where(bad, np.abs(poles), -1.0)))
        return (f"the characteristic polynomial cannot resolve the root {_root(poles[k])} "
                "(its coefficients' rounding moves it across the axis); the eigenvalues decide")
    return None


def _root(z: complex) -> str:
    return f"{z.real:+.4g}" + (f"{z.imag:+.4g}j" if z.imag else "") + " 1/s"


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


def spread_indices(n: int, count: int) -> NDArray[np.intp]:
    """At most ``count`` of the indices 0…n−1, evenly spread (first and last included)."""
    return np.unique(np.linspace(0, n - 1, min(n, count)).round().astype(np.intp))


def _flat_sample(params: GearParameters, count: int) -> GearParameters:
    """At most ``count`` points of the (broadcast) grid held in ``params``, evenly spread
    over its flat index (first and last included), as a 1-D grid."""
    shape = params.shape
    size = int(np.prod(shape)) if shape else 1
    idx = spread_indices(size, count)
    values = {}
    for name, v in params.as_dict().items():
        a = np.asarray(v, dtype=float)
        values[name] = a if a.ndim == 0 else np.broadcast_to(a, shape).reshape(-1)[idx]
    return params.replace(**values)


def _grid_sample(params: GearParameters, x: GridAxis, y: GridAxis,
                 samples: int = TRUST_SAMPLES) -> GearParameters:
    xs, ys = x.values[spread_indices(x.n, samples)], y.values[spread_indices(y.n, samples)]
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


def conditioning_check(m: GearModel, sample: GearParameters) -> RouthTrust:
    """The conditioning check on the points of ``sample`` (see the module doc)."""
    n = m.n_states
    with np.errstate(all="ignore"):
        A = np.asarray(m.state_matrices(sample)[0], dtype=float).reshape(-1, n, n)
        cols = [np.broadcast_to(np.asarray(c, dtype=float), sample.shape).reshape(-1)
                for c in m.characteristic_columns(sample)]
    coeffs = np.stack(cols, axis=-1)
    valid = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(coeffs), axis=1)
    if not np.any(valid):
        return RouthTrust(True, samples=0)  # nothing analysable here: no verdict to protect
    A, coeffs = A[valid], coeffs[valid]
    with np.errstate(all="ignore"):
        lam = np.linalg.eigvals(A)
        absl = np.abs(lam)
        est = COEFFICIENT_EPS * coefficient_sensitivity(coeffs, lam)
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
    clear = np.all(np.abs(lam.real) > err + marginal_band(lam)[:, None], axis=1)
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
            A = np.asarray(m.state_matrices(one)[0], dtype=float).reshape(-1, n, n)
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


def routh_trust_for(model: GearModel, params: GearParameters, x: GridAxis | None = None,
                    y: GridAxis | None = None, samples: int | None = None) -> RouthTrust:
    """Whether Routh–Hurwitz is trustworthy for ``model`` on a request.

    With ``x`` and ``y`` the request is a map of that plane at the scalar
    ``params`` (``samples`` per axis, :data:`TRUST_SAMPLES` by default);
    without, ``params`` holds the request's points (a grid: ``samples`` of
    them, :data:`GRID_SAMPLES` by default).
    """
    m = model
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
    verdict = (_too_large(m, sample) if m.n_states > ROUTH_MAX_STATES
               else conditioning_check(m, sample))
    if key is not None:
        _cache[key] = verdict
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return verdict


def require_routh(model: GearModel, params: GearParameters, x: GridAxis | None = None,
                  y: GridAxis | None = None) -> None:
    """Raise :class:`RouthUntrusted` unless Routh–Hurwitz is trustworthy for the request."""
    routh_trust_for(model, params, x, y).require()


def choose_method(model: GearModel, params: GearParameters, x: GridAxis | None,
                  y: GridAxis | None, method: str | None) -> tuple[Method, str]:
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
    why = ("its characteristic polynomial is too badly conditioned"
           if model.n_states <= ROUTH_MAX_STATES else f"{model.n_states} states")
    return "eigen", f"method: eigen (Routh–Hurwitz not trustworthy for {why})"
