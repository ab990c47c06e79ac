"""Which modes of the plant the actuator moment can move (the PBH test).

A design cannot move a mode the input does not reach: LQR needs every
unstable mode reachable (:func:`check_stabilisable`), pole placement keeps
the unreachable ones where they are, and no pole set helps when one of them
is unstable (:func:`unstable_uncontrollable_modes`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.controller_design import poles_text, sort_poles
from lagesh.analysis.stability.verdict import marginal_band
from lagesh.errors import LageshInputError

#: A mode counts as uncontrollable when the PBH matrix [A − λI, B] (B scaled
#: to ‖A‖) has a smallest singular value below this fraction of ‖A‖.
UNCONTROLLABLE_RTOL = 1e-10


def uncontrollable_modes(A: ArrayLike, B: ArrayLike) -> NDArray[np.complex128]:
    """Eigenvalues of A the input cannot move (PBH test), sorted.

    λ is uncontrollable when [A − λI, B] loses rank; B is scaled to ‖A‖
    first so the test is independent of the input's units.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)))
    Bs = B * (scale / max(float(np.linalg.norm(B)), np.finfo(float).tiny))
    out = []
    for lam in np.linalg.eigvals(A):
        s = scipy.linalg.svdvals(np.hstack([A - lam * np.eye(n), Bs]))
        if s[-1] <= UNCONTROLLABLE_RTOL * scale:
            out.append(lam)
    return sort_poles(np.array(out, dtype=complex))


def unstable_uncontrollable_modes(A: ArrayLike, B: ArrayLike) -> NDArray[np.complex128]:
    """The unstable (or marginal) modes of A the input cannot move, sorted: no feedback
    of the actuator moment can stabilise a plant that has one."""
    A = np.asarray(A, dtype=float)
    bad = uncontrollable_modes(A, B)
    return bad[bad.real >= -marginal_band(np.linalg.eigvals(A))]


def check_stabilisable(A: ArrayLike, B: ArrayLike) -> None:
    """Raise if an unstable (or marginal) mode of A cannot be moved by the input."""
    bad = unstable_uncontrollable_modes(A, B)
    if bad.size:
        raise LageshInputError(
            "the plant is not stabilisable at this point: the actuator moment cannot move "
            f"the mode(s) at {poles_text(bad)} 1/s"
        )
