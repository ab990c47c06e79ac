"""What every controller design is: the result object and the plant it acts on.

Every controller is a linear feedback law on the plant state x and (for
dynamic controllers) its own state z, the commanded actuator moment being
M = −gain·[x; z] (see :class:`~lagesh.analysis.dynamics.simulation.LinearFeedback`).
:class:`ControllerDesign` is the common result of the three designs
(:mod:`.lqr`, :mod:`.placement`, :mod:`.pid`): gain, controller dynamics,
open- and closed-loop poles, and the closed-loop matrix at any (grid of)
operating points. The helpers here are what the designs share: the plant's
matrices at one operating point, pole sorting and printing, python-control.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.settings import CONTROLLER_LABELS
from lagesh.analysis.dynamics.simulation import LinearFeedback
from lagesh.analysis.stability.verdict import marginal_band
from lagesh.errors import LageshInputError
from lagesh.models import GearModel, GearParameters


class DesignRefused(LageshInputError):
    """The core refused to design a controller type from its inputs (its message kept;
    ``kind`` says which type, for the editor that holds those inputs)."""

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class ControllerDesign:
    """A controller designed at one operating point, and the poles it gives.

    The commanded moment is M = −gain·[x; z] (Nm), x the plant state
    (``model.states``), z the controller state (``controller_state_names``;
    empty for state feedback) with z' = controller_a·z + controller_b·x and
    z(0) = controller_init·x(0).
    """

    model: GearModel
    kind: str  #: "lqr", "place" or "pid"
    params: GearParameters
    gain: NDArray[np.float64]  #: (n + m,), Nm per state unit
    open_loop_poles: NDArray[np.complex128]  #: plant poles, sorted
    closed_loop_poles: NDArray[np.complex128]  #: (n + m) poles of the augmented loop, sorted
    settings: dict[str, object]  #: the design inputs (Q, R / poles / kp, ki, kd, tf)
    controller_a: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    controller_b: NDArray[np.float64] | None = None  #: (m, n); None: no controller states
    controller_init: NDArray[np.float64] | None = None  #: (m, n)
    controller_state_names: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """Human-readable controller type ("LQR", "pole placement", "PID")."""
        return CONTROLLER_LABELS.get(self.kind, self.kind)

    @property
    def n_plant(self) -> int:
        return self.model.n_states

    @property
    def feedback(self) -> LinearFeedback:
        """The feedback law, as :func:`~lagesh.analysis.dynamics.simulation.simulate` takes it."""
        n = self.n_plant
        if self.controller_b is None:
            return LinearFeedback.state_feedback(self.gain)
        init = self.controller_init if self.controller_init is not None else np.zeros_like(self.controller_b)
        return LinearFeedback(self.gain, self.controller_a, self.controller_b.reshape(-1, n), init,
                              self.controller_state_names)

    @property
    def plant_gain(self) -> NDArray[np.float64]:
        """The part of the gain acting on the plant state x (n,)."""
        return self.gain[: self.n_plant]

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the closed-loop state [x; z]."""
        return self.model.states + self.controller_state_names

    def closed_loop_matrices(self, params: GearParameters | None = None) -> NDArray[np.float64]:
        """The closed-loop matrix with this (fixed) controller, (…, n+m, n+m).

        ``params`` defaults to the design point; with array-valued
        parameters the plant is built over the whole grid by broadcasting.
        """
        A, B = self.model.state_matrices(self.params if params is None else params)
        return self.feedback.closed_loop_matrix(A, B)

    @property
    def closed_loop_matrix(self) -> NDArray[np.float64]:
        """The closed-loop matrix at the design point."""
        return self.closed_loop_matrices()

    @property
    def closed_loop_stable(self) -> bool:
        return poles_stable(self.closed_loop_poles)

    @property
    def open_loop_stable(self) -> bool:
        return poles_stable(self.open_loop_poles)


def poles_stable(p: NDArray[np.complex128]) -> bool:
    """Every pole clear of the imaginary axis on the left (by the marginal band)."""
    return bool(np.all(p.real < -marginal_band(p)))


def python_control() -> ModuleType:
    """python-control, imported on first use: it takes about a second to import
    (and loads matplotlib.pyplot), which maps, simulations and start-up never need."""
    import control

    return control


def sort_poles(p: ArrayLike) -> NDArray[np.complex128]:
    """Poles sorted by real part (largest first), then imaginary part (largest first)."""
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((-p.imag, -p.real))]


def pole_text(p: complex) -> str:
    """``"-50+300j"`` — one pole in messages (6 significant digits, as pole fields take it)."""
    return f"{p.real:.6g}{p.imag:+.6g}j" if p.imag else f"{p.real:.6g}"


def poles_text(poles: ArrayLike) -> str:
    """Poles in messages, comma-separated (:func:`pole_text`)."""
    return ", ".join(pole_text(complex(p)) for p in np.asarray(poles, dtype=complex).reshape(-1))


def plant_at(model: GearModel,
             params: GearParameters) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A (n, n) and B (n, 1) of ``model`` at one operating point, checked for a design:
    the model has an input, the point is scalar and the matrices are finite."""
    if model.input is None:
        raise LageshInputError(f"the {model.name} model has no input ([model] input in its file): "
                               "there is no actuator moment to design a controller for")
    params = model.bind(params)
    if params.shape != ():
        raise LageshInputError("a controller is designed at one operating point (scalar parameters)")
    with np.errstate(all="ignore"):  # an overflow is caught just below, in one line
        A, B = model.state_matrices(params)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise LageshInputError("the gear's state matrices at this operating point are not finite "
                               "numbers (a parameter of extreme magnitude): no controller can "
                               "be designed there")
    return A, B


def pole_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Largest distance between two equally long pole sets, optimally paired."""
    a = np.asarray(a, dtype=complex).reshape(-1)
    b = np.asarray(b, dtype=complex).reshape(-1)
    d = np.abs(a[:, None] - b[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(d)
    return float(d[rows, cols].max()) if a.size else 0.0


def state_feedback_design(model: GearModel, kind: str, params: GearParameters,
                          A: NDArray[np.float64], B: NDArray[np.float64],
                          gain: NDArray[np.float64], settings: dict[str, object]) -> ControllerDesign:
    """A design M = −gain·x (no controller states) with its open- and closed-loop poles."""
    return ControllerDesign(
        model=model,
        kind=kind,
        params=params,
        gain=gain,
        open_loop_poles=sort_poles(np.linalg.eigvals(A)),
        closed_loop_poles=sort_poles(np.linalg.eigvals(A - B @ gain[None, :])),
        settings=settings,
    )
