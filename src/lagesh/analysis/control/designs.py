"""Active shimmy control: three controller types behind one interface.

Every controller is a linear feedback law on the plant state x and (for
dynamic controllers) its own state z, the commanded actuator moment being
M = −gain·[x; z] (see :class:`~lagesh.analysis.dynamics.simulation.LinearFeedback`):

* **LQR** (:func:`design_lqr`) — state feedback minimising ∫ xᵀQx + R·M² dt,
  through python-control with the Riccati solver pinned to scipy
  (``method="scipy"``), so results are the same with or without slycot;
* **pole placement** (:func:`design_place`) — state feedback placing the
  closed-loop poles (``ct.place``, scipy's Tits–Yang algorithm; Ackermann's
  formula for repeated poles, which Tits–Yang cannot place on one input);
* **PID on the yaw angle** (:func:`design_pid`) —
  M = −(kp·ψ + ki·∫ψ dt + kd·ψ̇_f) with the filtered derivative
  ψ̇_f = s/(tf·s + 1)·ψ. Its two states are the integral ∫ψ dt and the
  filtered angle ψ_f (ψ̇_f = (ψ − ψ_f)/tf); the closed loop is the augmented
  (n + 2)-state linear system, and poles, simulations and moments all come
  from it.

:class:`ControllerDesign` is the common result: gain, controller dynamics,
open- and closed-loop poles, and the closed-loop matrix at any (grid of)
operating points. :func:`controlled_response` simulates a design (linear or
nonlinear plant, with actuator limits) against the uncontrolled gear.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.control.settings import (
    CONTROLLER_LABELS,
    DEFAULT_PID,
    DEFAULT_PLACE_DAMPING,
    DEFAULT_R,
    MAX_LQR_Q,
    MAX_LQR_R,
    MAX_PID_GAIN,
    MIN_LQR_R,
    PID_STATE_NAMES,
    ControllerSettings,
    default_q,
)
from lagesh.analysis.dynamics.simulation import (
    SAMPLE_DT,
    Actuator,
    LinearFeedback,
    Simulation,
    iter_simulate,
    yaw_index,
)
from lagesh.analysis.progress import forward, run
from lagesh.analysis.stability.verdict import marginal_band
from lagesh.errors import LageshInputError
from lagesh.models import STATE_NAMES, GearParameters, check_model, get_model, state_matrices

#: A mode counts as uncontrollable when the PBH matrix [A − λI, B] (B scaled
#: to ‖A‖) has a smallest singular value below this fraction of ‖A‖.
UNCONTROLLABLE_RTOL = 1e-10
#: Achieved poles must match the requested ones to this relative accuracy
#: (looser for repeated poles, whose sensitivity is ~ eps^(1/multiplicity)).
PLACE_RTOL = 1e-6
PLACE_RTOL_REPEATED = 1e-3
MAX_PID_TF = 1.0  # s


@dataclass(frozen=True)
class ControllerDesign:
    """A controller designed at one operating point, and the poles it gives.

    The commanded moment is M = −gain·[x; z] (Nm), x the plant state
    (:data:`~lagesh.models.STATE_NAMES`), z the controller state
    (``controller_state_names``; empty for state feedback) with
    z' = controller_a·z + controller_b·x and z(0) = controller_init·x(0).
    """

    model: str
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
        return len(STATE_NAMES[self.model])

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
        return STATE_NAMES[self.model] + self.controller_state_names

    def closed_loop_matrices(self, params: GearParameters | None = None) -> NDArray[np.float64]:
        """The closed-loop matrix with this (fixed) controller, (…, n+m, n+m).

        ``params`` defaults to the design point; with array-valued
        parameters the plant is built over the whole grid by broadcasting.
        """
        A, B = state_matrices(self.model, self.params if params is None else params)
        return self.feedback.closed_loop_matrix(A, B)

    @property
    def closed_loop_matrix(self) -> NDArray[np.float64]:
        """The closed-loop matrix at the design point."""
        return self.closed_loop_matrices()

    @property
    def closed_loop_stable(self) -> bool:
        p = self.closed_loop_poles
        return bool(np.all(p.real < -marginal_band(p)))

    @property
    def open_loop_stable(self) -> bool:
        p = self.open_loop_poles
        return bool(np.all(p.real < -marginal_band(p)))






def _control() -> ModuleType:
    """python-control, imported on first use: it takes about a second to import
    (and loads matplotlib.pyplot), which maps, simulations and start-up never need."""
    import control

    return control



def design_controller(model: str, params: GearParameters,
                      settings: ControllerSettings | None = None) -> ControllerDesign:
    """Design the controller ``settings`` describes at one operating point."""
    s = settings or ControllerSettings()
    if s.kind == "lqr":
        return design_lqr(model, params, s.q, s.r)
    if s.kind == "place":
        return design_place(model, params, s.poles)
    return design_pid(model, params, kp=s.kp, ki=s.ki, kd=s.kd, tf=s.tf)


# --- helpers ------------------------------------------------------------------


def sort_poles(p: ArrayLike) -> NDArray[np.complex128]:
    """Poles sorted by real part (largest first), then imaginary part (largest first)."""
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((-p.imag, -p.real))]



def _point(model: str, params: GearParameters) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    m = get_model(model)
    if m.input is None:
        raise LageshInputError(f"the {m.name} model has no input ([model] input in its file): "
                               "there is no actuator moment to design a controller for")
    params = m.bind(params)
    if params.shape != ():
        raise LageshInputError("a controller is designed at one operating point (scalar parameters)")
    with np.errstate(all="ignore"):  # an overflow is caught just below, in one line
        A, B = state_matrices(model, params)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise LageshInputError("the gear's state matrices at this operating point are not finite "
                               "numbers (a parameter of extreme magnitude): no controller can "
                               "be designed there")
    return A, B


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


def check_stabilisable(A: ArrayLike, B: ArrayLike) -> None:
    """Raise if an unstable (or marginal) mode of A cannot be moved by the input."""
    bad = uncontrollable_modes(A, B)
    bad = bad[bad.real >= -marginal_band(np.linalg.eigvals(np.asarray(A, dtype=float)))]
    if bad.size:
        raise LageshInputError(
            "the plant is not stabilisable at this point: the actuator moment cannot move "
            f"the mode(s) at {', '.join(_fmt(p) for p in bad)} 1/s"
        )


def pole_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Largest distance between two equally long pole sets, optimally paired."""
    a = np.asarray(a, dtype=complex).reshape(-1)
    b = np.asarray(b, dtype=complex).reshape(-1)
    d = np.abs(a[:, None] - b[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(d)
    return float(d[rows, cols].max()) if a.size else 0.0


def _fmt(p: complex) -> str:
    return f"{p.real:.6g}{p.imag:+.6g}j" if p.imag else f"{p.real:.6g}"


# --- LQR ----------------------------------------------------------------------


def check_weights(model: str, q: ArrayLike | None, r: float | None) -> tuple[NDArray[np.float64], float]:
    """The Q diagonal and R to use (thesis defaults for ``None``), validated."""
    states = STATE_NAMES[check_model(model)]
    n = len(states)
    qd = np.asarray(default_q(states) if q is None else q, dtype=float).reshape(-1)
    if qd.size != n:
        raise LageshInputError(
            f"Q needs {n} diagonal entries for the {model} model "
            f"({', '.join(STATE_NAMES[model])}), got {qd.size}"
        )
    if not np.all(np.isfinite(qd)) or np.any(qd < 0):
        raise LageshInputError("Q entries must be finite and ≥ 0")
    if np.any(qd > MAX_LQR_Q):
        raise LageshInputError(f"Q entry {qd.max():g}; allowed: 0 ≤ each entry ≤ {MAX_LQR_Q:g}")
    rr = DEFAULT_R if r is None else float(r)
    if not np.isfinite(rr) or rr <= 0:
        raise LageshInputError(f"R = {rr:g}; allowed: a finite value > 0")
    if not MIN_LQR_R <= rr <= MAX_LQR_R:
        raise LageshInputError(f"R = {rr:g}; allowed: {MIN_LQR_R:g} ≤ R ≤ {MAX_LQR_R:g}")
    return qd, rr


def lqr_gain(A: ArrayLike, B: ArrayLike, q: ArrayLike, r: float) -> NDArray[np.float64]:
    """LQR gain K = R⁻¹BᵀP (n,) of x' = Ax + BM for diagonal Q = diag(q), scalar R.

    Raises :class:`LageshInputError` for an unstabilisable plant or a
    Riccati equation without a stabilising solution (e.g. an unstable mode
    that Q does not see on the imaginary axis).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    check_stabilisable(A, B)
    ct = _control()
    try:
        K, _, _ = ct.lqr(A, B, np.diag(np.asarray(q, dtype=float)), np.array([[float(r)]]),
                         method="scipy")
    except (ValueError, np.linalg.LinAlgError, ct.ControlArgument) as exc:
        raise LageshInputError(f"LQR design failed at this point: {exc}") from None
    return np.asarray(K, dtype=float).reshape(-1)


def design_lqr(
    model: str, params: GearParameters, q: ArrayLike | None = None, r: float | None = None
) -> ControllerDesign:
    """LQR gain K = R⁻¹BᵀP minimising ∫ xᵀQx + R·M² dt (Q diagonal).

    Parameters
    ----------
    model, params
        The plant at one operating point.
    q
        Q's diagonal, one weight per state (default: the thesis's, :func:`default_q`).
    r
        The input weight R > 0 (default 0.025).
    """
    qd, rr = check_weights(model, q, r)
    A, B = _point(model, params)
    gain = lqr_gain(A, B, qd, rr)
    return _state_feedback_design(model, "lqr", params, A, B, gain,
                                  {"Q": qd.tolist(), "R": rr})


def _state_feedback_design(model: str, kind: str, params: GearParameters, A: NDArray[np.float64],
                           B: NDArray[np.float64], gain: NDArray[np.float64],
                           settings: dict[str, object]) -> ControllerDesign:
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


# --- pole placement -------------------------------------------------------------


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
            f"got {', '.join(_fmt(v) for v in p)}"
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
    ct = _control()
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
            f"ill-conditioned: asked {', '.join(_fmt(v) for v in p)}, "
            f"got {', '.join(_fmt(v) for v in achieved)})"
        )
    return gain, method


#: A mode the input cannot move counts as kept when a requested pole is this close to it
#: (relative to its modulus; pole sets are typed with a few digits).
KEPT_MODE_RTOL = 1e-4


def _without_kept_modes(p: NDArray[np.complex128], bad: NDArray[np.complex128],
                        ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """(the poles to place, the uncontrollable modes) once each such mode is found in ``p``."""
    rest = list(p)
    for lam in bad:
        k = min(range(len(rest)), key=lambda i: abs(rest[i] - lam), default=None)
        if k is None or abs(rest[k] - lam) > KEPT_MODE_RTOL * max(1.0, abs(lam)):
            raise LageshInputError(
                "the actuator moment cannot move the mode(s) at "
                f"{', '.join(_fmt(v) for v in bad)} 1/s: keep them among the poles unchanged "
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


def default_poles(model: str, params: GearParameters,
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
    A, B = _point(model, params)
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


def design_place(model: str, params: GearParameters,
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
    A, B = _point(model, params)
    requested = default_poles(model, params) if poles is None else tuple(poles)
    gain, method = place_gain(A, B, requested)
    return _state_feedback_design(model, "place", params, A, B, gain, {
        "requested_poles": [[float(p.real), float(p.imag)] for p in
                            check_poles(A.shape[0], requested)],
        "method": method, "default": poles is None,
    })


# --- PID ----------------------------------------------------------------------


def pid_feedback(model: str, kp: float, ki: float, kd: float, tf: float) -> LinearFeedback:
    """The PID M = −(kp·ψ + ki·∫ψ + kd·ψ̇_f) as an augmented linear feedback law.

    Controller state z = [∫ψ dt, ψ_f] with ψ_f' = (ψ − ψ_f)/tf, so
    ψ̇_f = (ψ − ψ_f)/tf = s/(tf·s + 1)·ψ and
    M = −[(kp + kd/tf)·ψ + ki·∫ψ − (kd/tf)·ψ_f]. The filter starts at rest on
    the initial angle (ψ_f(0) = ψ(0)), the integral at 0, so the start
    carries no derivative kick. A state whose gain is zero is left out
    (ki = 0: no integrator, kd = 0: no filter): it would only add a pole
    the loop cannot move (at 0 for the integrator).
    """
    for name, v, unit in (("kp", kp, "Nm/rad"), ("ki", ki, "Nm/(rad s)"), ("kd", kd, "Nm s/rad")):
        if not np.isfinite(v):
            raise LageshInputError(f"PID gain {name} = {v:g}; allowed: a finite number")
        if abs(v) > MAX_PID_GAIN:
            raise LageshInputError(f"PID gain {name} = {v:g} {unit}; allowed: |{name}| ≤ "
                                   f"{MAX_PID_GAIN:g} {unit}")
    if not (np.isfinite(tf) and 0 < tf <= MAX_PID_TF):
        raise LageshInputError(
            f"derivative filter time constant tf = {tf:g} s; allowed: 0 < tf ≤ {MAX_PID_TF:g} s"
        )
    if abs(kd) > MAX_PID_GAIN * tf:
        raise LageshInputError(
            f"kd/tf = {kd / tf:g} Nm/rad (the filtered derivative's gain at high frequency, "
            f"kd = {kd:g} Nm s/rad, tf = {tf:g} s); allowed: |kd/tf| ≤ {MAX_PID_GAIN:g} Nm/rad")
    n = len(STATE_NAMES[check_model(model)])
    yaw = yaw_index(model)
    kx = np.zeros(n)
    kx[yaw] = kp
    names: list[str] = []
    gains: list[float] = []
    a_diag: list[float] = []
    b_rows: list[float] = []
    init: list[float] = []
    if ki != 0:
        names.append(PID_STATE_NAMES[0])
        gains.append(ki)
        a_diag.append(0.0)
        b_rows.append(1.0)
        init.append(0.0)
    if kd != 0:
        kx[yaw] += kd / tf
        names.append(PID_STATE_NAMES[1])
        gains.append(-kd / tf)
        a_diag.append(-1.0 / tf)
        b_rows.append(1.0 / tf)
        init.append(1.0)
    m = len(names)
    b = np.zeros((m, n))
    b[:, yaw] = b_rows
    ini = np.zeros((m, n))
    ini[:, yaw] = init
    return LinearFeedback(np.concatenate([kx, gains]), np.diag(a_diag).reshape(m, m), b, ini,
                          tuple(names))


def design_pid(
    model: str,
    params: GearParameters,
    *,
    kp: float = DEFAULT_PID["kp"],
    ki: float = DEFAULT_PID["ki"],
    kd: float = DEFAULT_PID["kd"],
    tf: float = DEFAULT_PID["tf"],
) -> ControllerDesign:
    """PID on the yaw angle with a filtered derivative (see :func:`pid_feedback`).

    Parameters
    ----------
    kp, ki, kd
        Proportional (Nm/rad), integral (Nm/(rad s)) and derivative
        (Nm s/rad) gains; defaults :data:`DEFAULT_PID`.
    tf
        Derivative filter time constant (s), default 1 ms.

    Nothing here guarantees stability: ``closed_loop_stable`` says whether
    these gains stabilise the gear at this point.
    """
    A, B = _point(model, params)
    fb = pid_feedback(model, kp, ki, kd, tf)
    Acl = fb.closed_loop_matrix(A, B)
    return ControllerDesign(
        model=model,
        kind="pid",
        params=params,
        gain=fb.gain,
        open_loop_poles=sort_poles(np.linalg.eigvals(A)),
        closed_loop_poles=sort_poles(np.linalg.eigvals(Acl)),
        settings={"kp": float(kp), "ki": float(ki), "kd": float(kd), "tf": float(tf)},
        controller_a=fb.a,
        controller_b=fb.b,
        controller_init=fb.init,
        controller_state_names=fb.state_names,
    )


# --- closed-loop response -------------------------------------------------------


@dataclass(frozen=True)
class ControlledResponse:
    """The same start without and with the controller, and the moment it costs."""

    design: ControllerDesign
    open_loop: Simulation
    closed_loop: Simulation
    actuator: Actuator = field(default_factory=Actuator)

    @property
    def moment(self) -> NDArray[np.float64]:
        """Delivered actuator moment (Nm) at every sample."""
        assert self.closed_loop.moment is not None
        return self.closed_loop.moment

    @property
    def commanded_moment(self) -> NDArray[np.float64]:
        """What the controller asked for, before saturation and rate limit (Nm)."""
        assert self.closed_loop.commanded_moment is not None
        return self.closed_loop.commanded_moment

    @property
    def peak_index(self) -> int:
        return int(np.argmax(np.abs(self.moment)))

    @property
    def peak_moment(self) -> float:
        """Largest delivered |M| over the run (Nm)."""
        return float(abs(self.moment[self.peak_index]))

    @property
    def peak_time(self) -> float:
        return float(self.closed_loop.t[self.peak_index])

    @property
    def peak_rate(self) -> float:
        """Largest |dM/dt| of the delivered moment between samples (Nm/s)."""
        t, m = self.closed_loop.t, self.moment
        return float(np.max(np.abs(np.diff(m) / np.diff(t)))) if t.size > 1 else 0.0

    @property
    def limit_reached(self) -> bool:
        """The commanded moment hit the moment limit (saturation was active)."""
        lim = self.actuator.moment_limit
        return lim is not None and bool(np.any(np.abs(self.commanded_moment) >= lim))

    @property
    def rate_limit_reached(self) -> bool:
        """The actuator slewed at its rate limit at some sample."""
        a = self.actuator
        if a.rate_limit is None:
            return False
        free = (saturate_to(self.commanded_moment, a.moment_limit) - self.moment) / a.time_constant
        return bool(np.any(np.abs(free) >= a.rate_limit))


def saturate_to(m: NDArray[np.float64], limit: float | None) -> NDArray[np.float64]:
    return m if limit is None else np.clip(m, -limit, limit)


#: Fastest oscillation a controlled run can show (Hz): the Nyquist frequency of its samples,
#: 1/(2·SAMPLE_DT). A faster closed-loop mode would be aliased in the response, its
#: settling time and its peak moment.
MAX_SIMULATED_HZ = 1.0 / (2.0 * SAMPLE_DT)
#: Fastest closed-loop pole (1/s) a controlled run follows: the integrated runs (nonlinear
#: plant, actuator limits) take steps of about 1/|p|: at 10⁵ 1/s a 1 s nonlinear run took
#: about a minute here, at this limit seconds.
MAX_SIMULATED_RATE = 2e4


#: What to change when a design is too fast to simulate, by controller type.
_SLOWER = {"lqr": "a larger R or smaller Q", "place": "slower poles",
           "pid": "smaller gains or a longer tf"}


def check_simulable(design: ControllerDesign) -> None:
    """Refuse a design whose closed loop the simulation cannot resolve: an oscillatory mode
    above :data:`MAX_SIMULATED_HZ` or a pole faster than :data:`MAX_SIMULATED_RATE`."""
    p = np.asarray(design.closed_loop_poles, dtype=complex)
    plant = np.asarray(design.open_loop_poles, dtype=complex)
    if not np.all(np.isfinite(plant)):
        raise LageshInputError("the gear at this operating point has poles that are not finite "
                               "numbers: choose parameters of a smaller magnitude")
    if plant.size and (
            np.max(np.abs(plant.imag)) / (2.0 * np.pi) > MAX_SIMULATED_HZ
            or np.max(np.abs(plant)) > MAX_SIMULATED_RATE):
        fastest = plant[np.argmax(np.abs(plant))]
        raise LageshInputError(
            f"the gear at this operating point already has a pole at {_fmt(fastest)} 1/s "
            f"({abs(fastest.imag) / (2.0 * np.pi):.4g} Hz), before any controller; the "
            f"simulation resolves modes up to {MAX_SIMULATED_HZ:g} Hz and poles up to "
            f"|p| = {MAX_SIMULATED_RATE:g} 1/s: choose parameters within that")
    if not np.all(np.isfinite(p)):
        raise LageshInputError(f"the {design.label} closed loop has poles that are not finite "
                               "numbers: smaller gains")
    hz = np.abs(p.imag) / (2.0 * np.pi)
    if hz.size and hz.max() > MAX_SIMULATED_HZ:
        raise LageshInputError(
            f"the {design.label} closed loop has a mode at {hz.max():.4g} Hz; the simulation "
            f"(samples {SAMPLE_DT * 1e3:g} ms apart) resolves modes up to "
            f"{MAX_SIMULATED_HZ:g} Hz: allowed are designs whose closed-loop modes all stay "
            f"below it ({_SLOWER.get(design.kind, 'smaller gains')})")
    fastest = p[np.argmax(np.abs(p))] if p.size else 0
    if abs(fastest) > MAX_SIMULATED_RATE:
        raise LageshInputError(
            f"the {design.label} closed loop has a pole at {_fmt(fastest)} 1/s; the simulation "
            f"follows poles up to |p| = {MAX_SIMULATED_RATE:g} 1/s: allowed are designs whose "
            f"closed-loop poles all stay within it ({_SLOWER.get(design.kind, 'smaller gains')})")


def controlled_response(design: ControllerDesign, **options: Any) -> ControlledResponse:
    """Run :func:`iter_controlled_response` to completion (same arguments)."""
    return run(iter_controlled_response(design, **options))


def iter_controlled_response(
    design: ControllerDesign,
    *,
    psi0: float = 0.1,
    t_end: float = 1.0,
    x0: ArrayLike | None = None,
    nonlinear: bool = False,
    moment_limit: float | None = None,
    rate_limit: float | None = None,
    actuator: Actuator | None = None,
) -> Generator[float, None, ControlledResponse]:
    """Simulate ``design``'s plant from the same start without and with the controller.

    Yields the fraction done (the run without the controller is the first
    half, the one with it the second) and returns the :class:`ControlledResponse`.

    Parameters
    ----------
    psi0, x0, t_end
        Initial yaw angle (rad) or full plant state, and run time (s).
    nonlinear
        Run both against the nonlinear plant (the design stays linear).
    moment_limit, rate_limit
        Actuator saturation (Nm) and slew-rate limit (Nm/s); ``None``: none.
    actuator
        Alternatively a full :class:`Actuator` (e.g. another time constant).
    """
    if actuator is None:
        actuator = Actuator(moment_limit=moment_limit, rate_limit=rate_limit)
    elif moment_limit is not None or rate_limit is not None:
        raise LageshInputError("give either the limits or an actuator, not both")
    check_simulable(design)
    common = {"psi0": psi0, "t_end": t_end, "x0": x0, "nonlinear": nonlinear}
    open_loop = yield from forward(iter_simulate(design.model, design.params, **common), 0.0, 0.5)
    closed = yield from forward(iter_simulate(design.model, design.params,
                                              feedback=design.feedback, actuator=actuator,
                                              **common), 0.5, 1.0)
    return ControlledResponse(design, open_loop, closed, actuator)
