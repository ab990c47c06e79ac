"""Pole placement: the state feedback that puts the closed-loop poles where asked.

``ct.place`` (scipy's Tits–Yang algorithm) normally; Ackermann's formula
for repeated poles, which Tits–Yang cannot place on one input. A mode the
actuator moment cannot move stays where it is (:func:`place_gain`); when
such a mode is unstable no pole set can help (:func:`placement_refusal`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.controllability import (
    uncontrollable_modes,
    unstable_uncontrollable_modes,
)
from lagesh.analysis.control.controller_design import (
    ControllerDesign,
    plant_at,
    pole_distance,
    poles_text,
    python_control,
    sort_poles,
    state_feedback_design,
)
from lagesh.analysis.control.settings import DEFAULT_PLACE_DAMPING
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters

#: Achieved poles must match the requested ones to this relative accuracy
#: (looser for repeated poles, whose sensitivity is ~ eps^(1/multiplicity)).
PLACE_RTOL = 1e-6
PLACE_RTOL_REPEATED = 1e-3
#: A mode the input cannot move counts as kept when a requested pole is this close to it
#: (relative to its modulus; pole sets are typed with a few digits).
KEPT_MODE_RTOL = 1e-4


def parse_poles(text: str) -> tuple[complex, ...]:
    """Parse ``"-50+300j,-50-300j,-400"`` (``i`` accepted for ``j``) into poles."""
    items = [t.strip().replace(" ", "") for t in text.split(",") if t.strip()]
    out = []
    for item in items:
        try:
            p = complex(item.replace("i", "j"))
        except ValueError:
            raise LageshInputError(
                f"pole {item!r} is not a number; write poles as a+bj, e.g. -50+300j,-50-300j,-400"
            ) from None
        out.append(p)
    if not out:
        raise LageshInputError("no poles given; write them as a+bj, e.g. -50+300j,-50-300j,-400")
    return tuple(out)


def _multiplicities(p: NDArray[np.complex128], rtol: float = 1e-9) -> NDArray[np.int64]:
    scale = max(1.0, float(np.max(np.abs(p))))
    d = np.abs(p[:, None] - p[None, :]) <= rtol * scale
    return d.sum(axis=1)


def check_poles(n: int, poles: ArrayLike) -> NDArray[np.complex128]:
    """Validate a requested pole set for an n-state plant; return it conjugate-exact.

    Raises for the wrong count, non-finite values, or complex poles without
    their conjugate partner (a real gain can only give conjugate pairs).
    """
    p = np.asarray(poles, dtype=complex).reshape(-1)
    if p.size != n:
        raise LageshInputError(f"pole placement needs exactly {n} poles for this model, got {p.size}")
    if not np.all(np.isfinite(p)):
        raise LageshInputError("poles must be finite numbers")
    scale = max(1.0, float(np.max(np.abs(p))))
    tol = 1e-9 * scale
    real = np.abs(p.imag) <= tol
    upper, lower = sort_poles(p[~real & (p.imag > 0)]), sort_poles(p[~real & (p.imag < 0)])
    if upper.size != lower.size or np.any(np.abs(upper - np.conj(lower)) > tol):
        raise LageshInputError(
            "complex poles must come in conjugate pairs (a real gain can give no other), "
            f"got {poles_text(p)}"
        )
    return sort_poles(np.concatenate([p[real].real.astype(complex), upper, np.conj(upper)]))


def place_gain(A: ArrayLike, B: ArrayLike, poles: ArrayLike) -> tuple[NDArray[np.float64], str]:
    """State-feedback gain K (n,) with eig(A − BK) = ``poles``, and the method used.

    ``ct.place`` (Tits–Yang) normally; Ackermann's formula (``ct.acker``)
    when a pole is repeated, which Tits–Yang cannot do on a single input.
    A mode the input cannot move (e.g. dst7's fore-aft bending) stays where
    it is: it must be among ``poles`` unchanged (to :data:`KEPT_MODE_RTOL`),
    and the others are placed on the controllable part of the plant. The
    achieved poles are checked against the request.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    p = check_poles(A.shape[0], poles)
    bad = uncontrollable_modes(A, B)
    to_place, kept = p, np.zeros(0, dtype=complex)
    if bad.size:
        to_place, kept = _without_kept_modes(p, bad)
    repeated = bool(np.any(_multiplicities(to_place) > 1))
    method = "ackermann" if repeated else "tits-yang"
    ct = python_control()
    Vc = _controllable_basis(A, bad) if bad.size else np.eye(A.shape[0])
    A1, B1 = Vc.T @ A @ Vc, Vc.T @ B
    try:
        K1 = ct.acker(A1, B1, to_place) if repeated else ct.place(A1, B1, to_place)
    except (ValueError, np.linalg.LinAlgError, ct.ControlArgument) as exc:
        raise LageshInputError(f"pole placement failed: {exc}") from None
    gain = (np.asarray(K1, dtype=float).reshape(1, -1) @ Vc.T).reshape(-1)
    achieved = sort_poles(np.linalg.eigvals(A - B @ gain[None, :]))
    rtol = PLACE_RTOL_REPEATED if repeated else PLACE_RTOL
    wanted = sort_poles(np.concatenate([to_place, kept]))
    if not np.all(np.isfinite(gain)) or \
            pole_distance(achieved, wanted) > rtol * max(1.0, float(np.max(np.abs(wanted)))):
        raise LageshInputError(
            "the requested poles cannot be placed accurately at this point (the problem is "
            f"ill-conditioned: asked {poles_text(p)}, got {poles_text(achieved)})"
        )
    return gain, method


def _without_kept_modes(p: NDArray[np.complex128], bad: NDArray[np.complex128],
                        ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """(the poles to place, the uncontrollable modes) once each such mode is found in ``p``."""
    rest = list(p)
    for lam in bad:
        k = min(range(len(rest)), key=lambda i: abs(rest[i] - lam), default=None)
        if k is None or abs(rest[k] - lam) > KEPT_MODE_RTOL * max(1.0, abs(lam)):
            raise LageshInputError(
                "the actuator moment cannot move the mode(s) at "
                f"{poles_text(bad)} 1/s: keep them among the poles unchanged "
                "(the others can be placed)")
        del rest[k]
    return sort_poles(np.array(rest, dtype=complex)), bad


def _controllable_basis(A: NDArray[np.float64], bad: NDArray[np.complex128]) -> NDArray[np.float64]:
    """An orthonormal basis (n, n − m) of the controllable subspace: the states no left
    eigenvector of an uncontrollable mode sees (that subspace is A-invariant and holds B)."""
    n = A.shape[0]
    cols = []
    for lam in bad:
        if lam.imag < 0:
            continue  # its conjugate gives the same real pair
        _u, _s, Vh = np.linalg.svd((A - lam * np.eye(n)).conj().T)
        w = Vh[-1].conj()  # (A − λI)ᴴ w ≈ 0: wᴴ A = λ wᴴ
        cols += [w.real, w.imag] if abs(lam.imag) > 0 else [w.real]
    W = np.array(cols).T
    U, sv, _ = np.linalg.svd(W, full_matrices=True)
    rank = int(np.sum(sv > 1e-8 * sv[0]))
    return U[:, rank:]


def default_poles(model: GearModel, params: GearParameters,
                  damping: float = DEFAULT_PLACE_DAMPING) -> tuple[complex, ...]:
    """A gentle default pole set: damp every weak mode, keep its natural frequency.

    Each open-loop oscillatory pair with damping ratio below ``damping`` is
    moved to exactly ``damping`` at its own natural frequency |p|; real poles
    in the right half-plane are mirrored into the left; everything else
    stays, and so does a mode the actuator moment cannot move. Moving poles
    as little as this keeps the actuator moment modest.
    """
    if not 0 < damping < 1:
        raise LageshInputError(f"damping ratio {damping:g}; allowed: 0 < ζ < 1")
    A, B = plant_at(model, params)
    stuck = uncontrollable_modes(A, B)
    out: list[complex] = []
    for p in sort_poles(np.linalg.eigvals(A)):
        wn = abs(p)
        if stuck.size and np.min(np.abs(stuck - p)) <= KEPT_MODE_RTOL * max(1.0, wn):
            out.append(p)  # the actuator cannot move it: it stays
            continue
        if abs(p.imag) > 1e-9 * max(1.0, wn):
            if -p.real / wn < damping:
                p = complex(-damping * wn, np.sign(p.imag) * wn * np.sqrt(1 - damping**2))
        elif p.real >= 0:
            p = complex(-max(abs(p.real), 1.0), 0.0)
        out.append(p)
    return tuple(complex(v) for v in sort_poles(np.array(out)))


def design_place(model: GearModel, params: GearParameters,
                 poles: Sequence[complex] | None = None) -> ControllerDesign:
    """State feedback placing the closed-loop poles at ``poles`` (1/s).

    Parameters
    ----------
    model, params
        The plant at one operating point.
    poles
        n poles (3 for 1-DOF, 5 for 2-DOF), complex ones in conjugate pairs;
        default :func:`default_poles`.

    Raises
    ------
    LageshInputError
        Wrong count, a non-conjugate set, an uncontrollable plant, or a set
        that cannot be placed accurately.
    """
    A, B = plant_at(model, params)
    requested = default_poles(model, params) if poles is None else tuple(poles)
    gain, method = place_gain(A, B, requested)
    return state_feedback_design(model, "place", params, A, B, gain, {
        "requested_poles": [[float(p.real), float(p.imag)] for p in
                            check_poles(A.shape[0], requested)],
        "method": method, "default": poles is None,
    })


def placement_refusal(model: GearModel, params: GearParameters) -> str | None:
    """Why pole placement cannot help on ``model`` at ``params`` (an unstable mode the
    actuator moment cannot move), or None if it can. A stable mode it cannot move (dst7's
    fore-aft bending) simply stays where it is."""
    A, B = plant_at(model, params)
    stuck = unstable_uncontrollable_modes(A, B)
    if not stuck.size:
        return None
    return ("the actuator moment cannot move the unstable mode(s) at " + poles_text(stuck)
            + " 1/s, so no pole set can stabilise this plant")
