"""Every mode of a gear along a swept parameter, followed as a continuous curve (the V–g plot).

Sorted by size or by frequency at each value, the eigenvalues of a sweep
swap places wherever two modes' frequencies cross: the yaw mode's curve
would jump onto the lateral mode's. Here the eigenvalues of step k+1 are
matched to each track's position *predicted* from steps k−1 and k (a linear
extrapolation) by a minimum-cost assignment on the distances
(``scipy.optimize.linear_sum_assignment``), so each track is one continuous
eigenvalue curve λ(p).

**What a track is.** The complex eigenvalues of a real state matrix come in
conjugate pairs, and a pair is one oscillatory mode. A track follows one
*representative* eigenvalue: the upper member (Im λ > 0) of a pair, or a real
pole. The thesis's 2-DOF model (5 states) has 3 tracks over V = 1…200 m/s —
the yaw and lateral pairs (2 eigenvalues each) and the tyre pole (1): all five
eigenvalues; the 1-DOF model has 2, the DST 7th-order gear 4.

**A pair that meets the real axis** becomes two real poles (and two real poles
that meet become a pair): the number of representatives changes by one. The
track then continues as the real pole nearer to its prediction, and the other
real pole starts a track of its own — one that ended earlier if there is one,
so there are never more tracks than states. Where two real poles merge into a
pair, the one nearer to the pair's position continues and the other ends. A
track may thus be oscillatory over part of the sweep and a real pole
(frequency 0, ζ = ±1) elsewhere; where it has no eigenvalue, its arrays hold
nan. Which of two meeting real poles continues which is not decided by
continuity (at a real double root the two are one): that is a convention, and
it only ever concerns real poles of the same collision.

**No silent swaps.** A matching is trusted when every eigenvalue lies closer
to its prediction than :data:`TRUST` × the smallest distance between two
candidates (then the nearest candidate is the right one; two real poles are
exempt, see above). An interval where it is not trusted is subdivided — all
such intervals at once, one ``eigvals`` call per round — until it is, or until
it is narrower than :data:`MIN_STEP` of the range (or the work reaches
:data:`MAX_REFINED` × the values); what still is not is listed in
:attr:`ModeSweep.ambiguous`, never passed over: there two modes are too close
to be told apart (a double eigenvalue). Values with no equilibrium (a model
file's Newton iteration failing) are skipped, listed in
:attr:`ModeSweep.unanalysable`, and the tracks continue across them.

**Stability changes** come from :func:`~.critical.critical_values` (the exact
crossing search) and are attributed to the track whose real part changes sign
across each one, probed just below and above; its pole at the crossing is the
one nearest the axis point (jω for Hopf, 0 for divergence).

**Names** come from :func:`~.modes.identify_modes` (participation factors) at
every value: "yaw", "lateral", "tyre", ... A track whose character changes
along the sweep — two coupled modes *veer* instead of crossing, and the curve
that starts as the lateral mode ends as the yaw mode — is named by its
characters in order, "lateral→yaw"; a name that would still repeat gets a
number ("tyre 2"). Its ``coordinate`` is the one where it is least damped.

A sweep of a few hundred values takes milliseconds (plus the exact crossing
search, a second at most), so this is a plain function, as
:func:`~.critical.critical_values` is, not a progress generator.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from itertools import groupby, pairwise

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from lagesh.analysis.stability.critical import CriticalValues, Crossing, critical_values
from lagesh.analysis.stability.modes import (
    COORDINATE_NAMES,
    OSCILLATORY_RTOL,
    Mode,
    _damping_key,
    _groups,
)
from lagesh.analysis.sweep import check_sweep_range
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters
from lagesh.models.values import fixed_values

Array = NDArray[np.float64]
Complex = NDArray[np.complex128]

#: A matching is trusted when every eigenvalue is within this fraction of the
#: smallest distance between two candidates from its prediction (< 1/2 makes the
#: nearest candidate the right one; 1/4 leaves a margin for the prediction's error).
TRUST = 0.25
#: Sub-intervals an untrusted interval is cut into, per round.
SUBDIVIDE = 8
#: Narrowest interval (fraction of the range) subdivided; narrower untrusted ones are reported.
MIN_STEP = 1e-9
#: At most this many times the sweep's values are followed through (a pair that stays
#: coincident over a stretch, which no subdivision can resolve, must not grow the work
#: without bound).
MAX_REFINED = 20
#: Where (fraction of the range) each crossing is probed on either side ...
PROBE = 1e-6
#: ... at most this fraction of the distance to the next crossing or end.
PROBE_GAP = 0.25
#: A track's stretch of one character shorter than this fraction of it does not name it.
MIN_RUN = 0.1
#: Most values of one sweep.
MAX_VALUES = 20_000


@dataclass(frozen=True)
class ModeTrack:
    """One mode followed along the sweep: its representative pole at every value."""

    name: str  #: "yaw", "lateral", "tyre", ... (unique within its sweep)
    coordinate: str  #: the dominant state group where it is least damped (see :mod:`.modes`)
    participation: float  #: that group's share of the participation factors there (0…1)
    poles: Complex  #: (N,) 1/s: the upper member of a pair, or a real pole; nan: no eigenvalue

    @property
    def real(self) -> Array:
        """Re λ (1/s): positive where the mode grows."""
        return self.poles.real

    @property
    def frequency_hz(self) -> Array:
        """Damped frequency |Im λ|/2π (Hz); 0 where the track is a real pole."""
        return np.abs(self.poles.imag) / (2 * np.pi)

    @property
    def damping_ratio(self) -> Array:
        """ζ = −Re λ/|λ|: negative where the mode grows; ±1 for a real pole."""
        r = np.abs(self.poles)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(r > 0, -self.poles.real / r, np.nan)

    @property
    def exists(self) -> NDArray[np.bool_]:
        return ~np.isnan(self.poles)

    @property
    def oscillatory(self) -> NDArray[np.bool_]:
        return self.exists & (np.nan_to_num(self.poles.imag) > 0)

    @property
    def eigenvalue_count(self) -> NDArray[np.intp]:
        """Eigenvalues of A the track stands for at each value: 2 (a pair), 1 (real) or 0."""
        return np.where(self.oscillatory, 2, self.exists.astype(np.intp))

    @property
    def kind(self) -> str:
        """"oscillatory", "real", or "mixed" (a pair over part of the sweep)."""
        osc = self.oscillatory[self.exists]
        return "oscillatory" if osc.all() else "real" if not osc.any() else "mixed"

    def least_damped(self) -> int:
        """Index of the value where ζ is smallest (ties: the largest real part)."""
        z = np.where(self.exists, np.nan_to_num(self.damping_ratio, nan=-np.inf), np.inf)
        re = np.where(self.exists, self.real, -np.inf)
        return int(np.lexsort((-re, z))[0])

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "coordinate": self.coordinate, "kind": self.kind,
                "participation": self.participation,
                "frequency_hz": _listed(self.frequency_hz),
                "damping_ratio": _listed(self.damping_ratio), "real": _listed(self.real)}


@dataclass(frozen=True)
class StabilityChange(Crossing):
    """A crossing of :func:`~.critical.critical_values`, with the mode that crosses."""

    mode: str | None = None  #: the track's name; None if no track's real part changes sign

    @classmethod
    def of(cls, crossing: Crossing, mode: str | None) -> StabilityChange:
        return cls(crossing.value, crossing.kind, crossing.frequency_hz,
                   crossing.unstable_before, crossing.unstable_after, mode)

    def as_dict(self) -> dict[str, object]:
        f = self.frequency_hz
        return {"value": self.value, "kind": self.kind, "mode": self.mode,
                "frequency_hz": None if math.isnan(f) else f, "direction": self.direction}


@dataclass(frozen=True)
class ModeSweep:
    """Every mode of ``model`` at each value of parameter ``name``, least damped first."""

    model: GearModel
    name: str
    values: Array  #: (N,) ascending, the parameter's unit
    fixed: dict[str, float]  #: every other parameter's value
    n_states: int
    tracks: tuple[ModeTrack, ...]
    changes: tuple[StabilityChange, ...]  #: ascending; stability changes and further crossings
    critical: CriticalValues
    ambiguous: tuple[float, ...]  #: values where two tracks could not be told apart
    unanalysable: NDArray[np.bool_]  #: (N,) no equilibrium (or no finite A) there
    internal_points: int  #: values the tracks were followed through (≥ N)

    @property
    def unit(self) -> str:
        return self.model.spec(self.name).unit

    def track(self, name: str) -> ModeTrack:
        for t in self.tracks:
            if t.name == name:
                return t
        raise KeyError(name)

    def eigenvalues(self) -> Complex:
        """(N, n) every eigenvalue of A rebuilt from the tracks (pairs with their conjugates),
        sorted by real part then imaginary part; nan where a value is unanalysable."""
        out = np.full((self.values.size, self.n_states), np.nan + 0j)
        for k in range(self.values.size):
            ev = [z for t in self.tracks if t.exists[k]
                  for z in ((t.poles[k], np.conj(t.poles[k])) if t.oscillatory[k] else
                            (t.poles[k],))]
            if ev:
                out[k, :len(ev)] = np.sort_complex(np.array(ev))
        return out

    def as_dict(self) -> dict[str, object]:
        return {"model": self.model.name, "parameter": self.name, "unit": self.unit,
                "values": self.values.tolist(), "n_eigenvalues": self.n_states,
                "modes": [t.as_dict() for t in self.tracks],
                "stability_changes": [c.as_dict() for c in self.changes],
                "ambiguous": list(self.ambiguous),
                "unanalysable": self.values[self.unanalysable].tolist(),
                "fixed": self.fixed}


def describe_structure(result: ModeSweep) -> str:
    """E.g. "3 modes for all 5 eigenvalues: 2 oscillatory pairs and 1 real pole"."""
    pairs = sum(t.oscillatory.astype(int) for t in result.tracks)
    real = sum((t.exists & ~t.oscillatory).astype(int) for t in result.tracks)
    ok = ~result.unanalysable
    n = len(result.tracks)
    head = f"{n} mode{'s' if n != 1 else ''} for all {result.n_states} eigenvalues"
    if not np.any(ok):
        return head
    p0, p1, r0, r1 = (int(f(a[ok])) for a in (pairs, real) for f in (np.min, np.max))
    if (p0, r0) == (p1, r1):
        parts = [f"{c} {what}{'s' if c != 1 else ''}"
                 for c, what in ((p0, "oscillatory pair"), (r0, "real pole")) if c]
        return f"{head}: {' and '.join(parts)}"
    return (f"{head}: {p0}–{p1} oscillatory pairs and {r0}–{r1} real poles (a pair splits "
            "into two real poles over part of the range)")


def _listed(a: Array) -> list[float | None]:
    return [None if math.isnan(x) else float(x) for x in a.tolist()]


def mode_tracks(model: GearModel, params: GearParameters, name: str,
                values: ArrayLike) -> ModeSweep:
    """Follow every mode of ``model`` as parameter ``name`` runs through ``values``.

    Parameters
    ----------
    model
        The model.
    params
        The other parameters (scalars); ``name``'s own value is ignored.
    name, values
        The swept parameter and its values (its unit; at least 2, strictly increasing).

    Returns
    -------
    ModeSweep
        One :class:`ModeTrack` per mode (least damped first), the stability
        changes with the mode that crosses, and any value where tracking stayed
        ambiguous (see the module doc).
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise LageshInputError(f"{name} needs at least 2 values, got {v.size}")
    if v.size > MAX_VALUES:
        raise LageshInputError(f"{v.size} values of {name}; allowed: at most {MAX_VALUES}")
    if not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
        raise LageshInputError(f"the values of {name} must be finite and strictly increasing")
    check_sweep_range(name, float(v[0]), float(v[-1]), model)
    params = model.bind(params)
    if params.shape != ():
        raise LageshInputError("the fixed parameters of a sweep must be scalars")
    crit = critical_values(model, params, name, float(v[0]), float(v[-1]))
    crossings = sorted(crit.crossings + crit.mode_crossings, key=lambda c: c.value)
    probes = _probes(np.array([c.value for c in crossings]), float(v[0]), float(v[-1]))
    grid = np.union1d(v, np.concatenate([[c.value for c in crossings], probes.ravel()]))

    def eigen(x: Array) -> tuple[Array, Complex]:
        A = np.broadcast_to(model.state_matrices(params.replace(**{name: x}))[0],
                            (x.size, model.n_states, model.n_states))
        ok = np.all(np.isfinite(A), axis=(1, 2))
        ev = np.linalg.eigvals(np.where(ok[:, None, None], A, 0.0))
        return A, np.where(ok[:, None], ev, np.nan)

    A, ev = eigen(grid)
    min_width = MIN_STEP * (v[-1] - v[0])
    while True:
        poles, doubtful = _follow(grid, ev)
        split = doubtful[np.diff(grid)[doubtful] > min_width]
        if split.size == 0 or grid.size + split.size * (SUBDIVIDE - 1) > MAX_REFINED * v.size:
            break  # what is left untrusted is reported as ambiguous
        t = np.arange(1, SUBDIVIDE) / SUBDIVIDE
        new = (grid[split, None] + np.diff(grid)[split, None] * t).ravel()
        A_new, ev_new = eigen(new)
        order = np.argsort(np.concatenate([grid, new]), kind="stable")
        grid = np.concatenate([grid, new])[order]
        A, ev = np.concatenate([A, A_new])[order], np.concatenate([ev, ev_new])[order]
    ambiguous = tuple(float(0.5 * (grid[k] + grid[k + 1])) for k in doubtful)
    at = np.searchsorted(grid, v)
    kept = [i for i in range(poles.shape[0]) if np.any(~np.isnan(poles[i, at]))]
    tracks = _named_tracks(poles[kept][:, at], A[at], model)
    name_of = {kept[i]: t.name for i, t in enumerate(tracks)}
    tracks = sorted(tracks, key=lambda t: _damping_key(_mode_at(t, t.least_damped())))
    changes = tuple(
        StabilityChange.of(c, name_of.get(_crossing_track(c, grid, poles, pb, pa)))
        for c, (pb, pa) in zip(crossings, probes))
    return ModeSweep(model, name, v, fixed_values(model, params, (name,)), model.n_states,
                     tuple(tracks),
                     changes, crit, ambiguous, np.isnan(ev[at]).any(axis=1), grid.size)


def _representatives(ev: Complex) -> Complex:
    """The upper member of each pair and each real pole (snapped to Im = 0), as
    :func:`~.modes.identify_modes` counts them."""
    tol = OSCILLATORY_RTOL * max(1.0, float(np.max(np.abs(ev))))
    keep = ev[ev.imag >= -tol]
    return np.where(np.abs(keep.imag) <= tol, keep.real + 0j, keep)


def _follow(x: Array, ev: Complex) -> tuple[Complex, NDArray[np.intp]]:
    """Tracks (T, M) through the eigenvalues ``ev`` (M, n) at ``x``, and the intervals
    k (x[k]…x[k+1]) whose matching is not trusted. Unanalysable points (nan) are skipped."""
    M, n = ev.shape
    poles = np.full((n, M), np.nan + 0j)
    valid = np.flatnonzero(~np.isnan(ev).any(axis=1))
    doubtful: list[int] = []
    if valid.size == 0:
        return poles[:0], np.zeros(0, np.intp)
    first = _representatives(ev[valid[0]])
    poles[:first.size, valid[0]] = first
    alive, used = list(range(first.size)), first.size
    for k0, k1 in pairwise(valid):
        cur = poles[alive, k0]
        if k0 > 0:  # the linear predictor; a track without a previous point stays put
            prev = poles[alive, k0 - 1]
            pred = cur + (cur - prev) * ((x[k1] - x[k0]) / (x[k0] - x[k0 - 1]))
            pred = np.where(np.isnan(prev), cur, pred)
        else:
            pred = cur
        cand = _representatives(ev[k1])
        cost = np.abs(cand[None, :] - pred[:, None])
        rows, cols = linear_sum_assignment(cost)
        nxt = []
        for i, j in zip(rows, cols):
            poles[alive[i], k1] = cand[j]
            nxt.append(alive[i])
        for j in sorted(set(range(cand.size)) - set(cols)):  # born: a pair split
            free = [t for t in range(used) if t not in nxt and t not in alive]
            tid = free[0] if free else used
            used = max(used, tid + 1)
            poles[tid, k1] = cand[j]
            nxt.append(tid)
        if k1 == k0 + 1 and not _trusted(cost[rows, cols], cand):
            doubtful.append(int(k0))
        alive = nxt
    return poles[:used], np.array(doubtful, dtype=np.intp)


def _trusted(distance: Array, cand: Complex) -> bool:
    """Whether each candidate is surely its own prediction's (see :data:`TRUST`)."""
    if cand.size < 2 or distance.size == 0:
        return True
    gap = np.abs(cand[:, None] - cand[None, :])
    real = cand.imag == 0
    gap[real[:, None] & real[None, :]] = np.inf  # meeting real poles: no order to keep
    np.fill_diagonal(gap, np.inf)
    return bool(distance.max() <= TRUST * gap.min())


def _probes(values: Array, lo: float, hi: float) -> Array:
    """(k, 2) values just below and above each crossing, closer than any other crossing."""
    if values.size == 0:
        return np.zeros((0, 2))
    span = hi - lo
    edges = np.concatenate([[lo], values, [hi]])
    gaps = np.diff(edges)
    d = np.minimum(PROBE * span, PROBE_GAP * np.minimum(gaps[:-1], gaps[1:]))
    return np.stack([np.clip(values - d, lo, hi), np.clip(values + d, lo, hi)], axis=1)


def _crossing_track(c: Crossing, grid: Array, poles: Complex, below: float,
                    above: float) -> int | None:
    """The track whose real part changes sign across ``c``, nearest the axis point there."""
    k, kb, ka = np.searchsorted(grid, [c.value, below, above])
    rb, ra = poles[:, kb].real, poles[:, ka].real
    sign_change = ~np.isnan(rb) & ~np.isnan(ra) & (np.sign(rb) != np.sign(ra))
    if c.kind == "hopf":
        sign_change &= np.nan_to_num(poles[:, k].imag) > 0
        target = 2j * np.pi * c.frequency_hz
    else:
        sign_change &= poles[:, k].imag == 0
        target = 0.0
    found = np.flatnonzero(sign_change)
    if found.size == 0:
        return None
    return int(found[np.argmin(np.abs(poles[found, k] - target))])


def _named_tracks(poles: Complex, A: Array, m: GearModel) -> list[ModeTrack]:
    """Tracks (T, N) named by what moves in them, from the participation factors at every value.

    A track that changes character along the sweep (two coupled modes veer: the
    curve that starts as the lateral mode ends as the yaw mode) is named by its
    characters in order, "lateral→yaw"; stretches shorter than :data:`MIN_RUN`
    of the track do not count. Its ``coordinate`` is the one where it is least damped.
    """
    T, N = poles.shape
    coord = np.full((T, N), "", dtype=object)
    share = np.zeros((T, N))
    ok = np.all(np.isfinite(A), axis=(1, 2)) & np.any(~np.isnan(poles), axis=0)
    if np.any(ok):
        # identify_modes' participation factors, for every value at once (one batched eig)
        ev, vectors = np.linalg.eig(A[ok])
        share_all = _batched_participation(vectors)  # (K, n states, n eigenvalues)
        groups = _groups(m.coordinates, m.states, A.shape[-1])
        names = list(groups)
        weights = np.stack([share_all[:, idx, :].sum(axis=1) for idx in groups.values()],
                           axis=1)  # (K, groups, eigenvalues)
        best = np.argmax(weights, axis=1)  # (K, eigenvalues)
        top = np.max(weights, axis=1)
        cols = np.flatnonzero(ok)
        for i in range(T):
            have = ~np.isnan(poles[i, cols])
            if not np.any(have):
                continue
            # the eigenvalue a track's representative is (its nearest; a pair's upper member)
            j = np.argmin(np.abs(ev[have] - poles[i, cols[have], None]), axis=1)
            rows = np.flatnonzero(have)
            coord[i, cols[have]] = [names[g] for g in best[rows, j]]
            share[i, cols[have]] = top[rows, j]
    names = []
    for i in range(T):
        seq = [c for c in coord[i] if c]
        runs = [(c, len(list(g))) for c, g in groupby(seq)]
        long = [c for c, g in groupby(c for c, n in runs if n >= MIN_RUN * len(seq))]
        k = ModeTrack("", "", 0.0, poles[i]).least_damped()
        names.append("→".join(COORDINATE_NAMES.get(c, c) for c in long or [coord[i, k]]))
    out = []
    for i, nm in enumerate(_unique(names)):
        k = ModeTrack("", "", 0.0, poles[i]).least_damped()
        out.append(ModeTrack(nm, str(coord[i, k]), float(share[i, k]), poles[i]))
    return out


def _batched_participation(vectors: Complex) -> Array:
    """:func:`~.modes._participation` for a stack of eigenvector matrices (K, n, n)."""
    cond = np.linalg.cond(vectors)
    good = np.isfinite(cond) & (cond < 1e12)
    left = np.zeros_like(vectors)
    if np.any(good):
        left[good] = np.linalg.inv(vectors[good])
    p = np.where(good[:, None, None], np.abs(vectors * np.swapaxes(left, -1, -2)),
                 np.abs(vectors))
    total = p.sum(axis=1, keepdims=True)
    return p / np.where(total > 0, total, 1.0)


def _mode_at(t: ModeTrack, k: int) -> Mode:
    return Mode(complex(t.poles[k]), t.coordinate, t.participation)


def _unique(names: list[str]) -> list[str]:
    """Repeated names numbered from the second on: "tyre", "tyre 2"."""
    seen: Counter[str] = Counter()
    out = []
    for nm in names:
        seen[nm] += 1
        out.append(nm if seen[nm] == 1 else f"{nm} {seen[nm]}")
    return out
