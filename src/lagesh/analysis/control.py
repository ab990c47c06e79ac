"""Active shimmy control: LQR state feedback M = −K·x through python-control.

The Riccati solver is pinned to scipy (``method="scipy"``) so results are
the same whether or not slycot is installed.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.simulation import Simulation, simulate
from lagesh.analysis.stability import marginal_band
from lagesh.errors import LageshInputError
from lagesh.models import STATE_NAMES, GearParameters, check_model, state_matrices

#: The thesis's weights (DESIGN.md §5).
DEFAULT_Q: dict[str, tuple[float, ...]] = {
    "1dof": (100.0, 300.0, 100.0),
    "2dof": (100.0, 300.0, 100.0, 100.0, 100.0),
}
DEFAULT_R = 0.025
#: The actuator moment the thesis judges available on the market (Nm).
MARKET_MOMENT = 3500.0


@dataclass(frozen=True)
class StateFeedbackDesign:
    """A state-feedback gain M = −gain·x and the poles it gives."""

    model: str
    kind: str  #: "lqr" (issue 5 adds others)
    params: GearParameters
    gain: NDArray[np.float64]  #: (n,), Nm per state unit
    open_loop_poles: NDArray[np.complex128]
    closed_loop_poles: NDArray[np.complex128]
    settings: dict[str, object]  #: the design inputs (Q, R, ...)

    @property
    def closed_loop_stable(self) -> bool:
        p = self.closed_loop_poles
        return bool(np.all(p.real < -marginal_band(p)))

    @property
    def open_loop_stable(self) -> bool:
        p = self.open_loop_poles
        return bool(np.all(p.real < -marginal_band(p)))


def _sorted(p: NDArray[np.complex128]) -> NDArray[np.complex128]:
    return p[np.lexsort((-p.imag, -p.real))]


def check_weights(model: str, q: ArrayLike | None, r: float | None) -> tuple[NDArray[np.float64], float]:
    """The Q diagonal and R to use (thesis defaults for ``None``), validated."""
    n = len(STATE_NAMES[check_model(model)])
    qd = np.asarray(DEFAULT_Q[model] if q is None else q, dtype=float).reshape(-1)
    if qd.size != n:
        raise LageshInputError(
            f"Q needs {n} diagonal entries for the {model} model "
            f"({', '.join(STATE_NAMES[model])}), got {qd.size}"
        )
    if not np.all(np.isfinite(qd)) or np.any(qd < 0):
        raise LageshInputError("Q entries must be finite and ≥ 0")
    rr = DEFAULT_R if r is None else float(r)
    if not np.isfinite(rr) or rr <= 0:
        raise LageshInputError(f"R = {rr:g}; allowed: a finite value > 0")
    return qd, rr


def design_lqr(
    model: str, params: GearParameters, q: ArrayLike | None = None, r: float | None = None
) -> StateFeedbackDesign:
    """LQR gain K = R⁻¹BᵀP minimising ∫ xᵀQx + R·M² dt (Q diagonal)."""
    qd, rr = check_weights(model, q, r)
    if params.shape != ():
        raise LageshInputError("a controller is designed at one operating point (scalar parameters)")
    A, B = state_matrices(model, params)
    try:
        K, _, _ = ct.lqr(A, B, np.diag(qd), np.array([[rr]]), method="scipy")
    except (ValueError, np.linalg.LinAlgError, ct.ControlArgument) as exc:
        raise LageshInputError(f"LQR design failed at this point: {exc}") from None
    gain = np.asarray(K, dtype=float).reshape(-1)
    return StateFeedbackDesign(
        model=model,
        kind="lqr",
        params=params,
        gain=gain,
        open_loop_poles=_sorted(np.linalg.eigvals(A)),
        closed_loop_poles=_sorted(np.linalg.eigvals(A - B @ gain[None, :])),
        settings={"Q": qd.tolist(), "R": rr},
    )


@dataclass(frozen=True)
class ControlledResponse:
    """The same start without and with the controller, and the moment it costs."""

    design: StateFeedbackDesign
    open_loop: Simulation
    closed_loop: Simulation

    @property
    def moment(self) -> NDArray[np.float64]:
        assert self.closed_loop.moment is not None
        return self.closed_loop.moment

    @property
    def peak_index(self) -> int:
        return int(np.argmax(np.abs(self.moment)))

    @property
    def peak_moment(self) -> float:
        """Largest |M| over the run (Nm)."""
        return float(abs(self.moment[self.peak_index]))

    @property
    def peak_time(self) -> float:
        return float(self.closed_loop.t[self.peak_index])


def controlled_response(
    design: StateFeedbackDesign,
    *,
    psi0: float = 0.1,
    t_end: float = 1.0,
    x0: ArrayLike | None = None,
    nonlinear: bool = False,
    moment_limit: float | None = None,
) -> ControlledResponse:
    """Simulate ``design``'s plant from the same start without and with feedback."""
    common = {"psi0": psi0, "t_end": t_end, "x0": x0, "nonlinear": nonlinear}
    open_loop = simulate(design.model, design.params, **common)  # type: ignore[arg-type]
    closed = simulate(
        design.model, design.params, gain=design.gain, moment_limit=moment_limit, **common  # type: ignore[arg-type]
    )
    return ControlledResponse(design, open_loop, closed)
