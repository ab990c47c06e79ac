"""Shooting on the flow: φ(T; x₀, p) with its derivatives, and the Newton step that uses them.

:class:`Flow` integrates a model's equations over a time T from x₀ at given
values of one or two parameters — with the variational equations, the
monodromy matrix M = ∂φ/∂x₀ and the sensitivity ∂φ/∂p — under the
:data:`~lagesh.analysis.integration.settings.SHOOTING` settings. Both the
continuation of cycles (:mod:`~lagesh.analysis.dynamics.branch`) and of
folds of cycles (:mod:`~lagesh.analysis.dynamics.bistable`) correct their
guesses with :func:`newton_update`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.integration import SHOOTING, integrate
from lagesh.analysis.integration.amplitude import yaw_index
from lagesh.errors import IntegrationError
from lagesh.models import GearModel, GearParameters

Array = NDArray[np.float64]

#: Newton: converged when the scaled step is below this.
NEWTON_TOL = 1e-7
MAX_NEWTON = 8
#: Samples of ψ over a cycle, for its amplitude.
AMPLITUDE_SAMPLES = 129


class Flow:
    """φ(T; x₀, p) with its monodromy matrix and its sensitivity to the parameters
    ``names`` (one for a branch of cycles, two for a curve of folds)."""

    def __init__(self, model: GearModel, params: GearParameters, *names: str) -> None:
        self.model = model
        self.c = model.compiled
        self.n = model.n_states
        self.names = list(model.parameter_names)
        self.indices = [self.names.index(nm) for nm in names]
        self.values = [float(v) for v in params.as_dict(self.names).values()]
        self.f = self.c.rhs_scalar
        self.J = self.c.jacobian_scalar
        self.fps = [self.c.parameter_column(nm) for nm in names]
        self.parts = self.c.flow_parts(tuple(names))  #: f, J and the ∂f/∂p in one call
        self.yaw = yaw_index(model)
        #: f and (f, J, ∂f/∂p) compiled by numba for the compiled DOP853 (None: the math
        #: path with scipy's DOP853 — the same steps, the same results to rounding)
        self.kernels = flow_kernels(model, tuple(names))

    def args(self, p: float | Sequence[float]) -> list[float]:
        v = list(self.values)
        for i, val in zip(self.indices, np.atleast_1d(np.asarray(p, dtype=float))):
            v[i] = float(val)
        return v

    def rhs(self, x: Array, p: float | Sequence[float]) -> Array:
        return np.array(self.f(*x, *self.args(p), 0.0))

    def jacobian(self, x: Array, p: float | Sequence[float]) -> Array:
        return np.array(self.J(*x, *self.args(p), 0.0)).reshape(self.n, self.n)

    def shoot(self, x0: Array, T: float, p: float | Sequence[float], variational: bool,
              samples: int = 0) -> tuple[Array, Array | None, Array | None, Array | None]:
        """(φ(T), M, ∂φ/∂p, ψ at ``samples`` evenly spaced times over [0, T]); ∂φ/∂p is
        (n,) for one parameter, (n, k) for k."""
        n, k = self.n, len(self.fps)
        a = self.args(p)
        if self.kernels is not None:
            return self._shoot_compiled(x0, T, a, variational, samples)
        f, parts = self.f, self.parts
        nn = n + n * n
        if variational:
            def rhs(_t: float, y: Array) -> Array:
                # Python floats: math's functions take them twice as fast as numpy scalars.
                out = np.array(parts(*y[:n].tolist(), *a, 0.0))
                Jx = out[n:nn].reshape(n, n)
                dW = Jx @ y[n:].reshape(n, n + k)
                dW[:, n:] += out[nn:].reshape(k, n).T
                return np.concatenate([out[:n], dW.ravel()])

            W0 = np.zeros((n, n + k))
            W0[:, :n] = np.eye(n)
            y0 = np.concatenate([x0, W0.ravel()])
        else:
            def rhs(_t: float, y: Array) -> Array:
                return np.array(f(*y.tolist(), *a, 0.0))

            y0 = np.asarray(x0, dtype=float)
        t_eval = np.linspace(0.0, T, samples) if samples else None
        try:
            sol = integrate(rhs, (0.0, T), y0, SHOOTING, t_eval=t_eval)
        except IntegrationError as exc:
            raise NoConvergence(str(exc)) from None
        if not np.all(np.isfinite(sol.y[:, -1])):
            raise NoConvergence(f"integration failed: {sol.message}")
        yT = sol.y[:, -1]
        psi = sol.y[self.yaw] if samples else None
        if not variational:
            return yT, None, None, psi
        W = yT[n:].reshape(n, n + k)
        sens = W[:, n] if k == 1 else W[:, n:]
        return yT[:n], W[:, :n], sens, psi


    def _shoot_compiled(self, x0: Array, T: float, a: list[float], variational: bool,
                        samples: int) -> tuple[Array, Array | None, Array | None, Array | None]:
        """:meth:`shoot` by the compiled DOP853 (:mod:`lagesh.analysis.integration.compiled`)."""
        from lagesh.analysis.integration import compiled

        assert self.kernels is not None
        n, k = self.n, len(self.fps)
        rhs, parts = self.kernels
        x0 = np.asarray(x0, dtype=float)
        if variational:
            W0 = np.zeros((n, n + k))
            W0[:, :n] = np.eye(n)
            y0 = np.concatenate([x0, W0.ravel()])
        else:
            y0 = np.array(x0, dtype=float)
        t_eval = np.linspace(0.0, T, samples) if samples else np.empty(0)
        psi = np.empty((1, t_eval.size))
        y, status, _ = compiled.dop853(
            parts if variational else rhs, 1 if variational else 0, n, k, y0, 0.0, float(T),
            np.array([*a, 0.0], dtype=float), SHOOTING.rtol, SHOOTING.atol,
            SHOOTING.max_step, t_eval, np.array([self.yaw], dtype=np.int64), psi)
        if status != compiled.REACHED or not np.all(np.isfinite(y)):
            raise NoConvergence(f"integration failed: {compiled.STATUS_WORDS.get(status, status)}")
        ps = psi[0] if samples else None
        if not variational:
            return y, None, None, ps
        W = y[n:].reshape(n, n + k)
        sens = W[:, n] if k == 1 else W[:, n:]
        return y[:n], W[:, :n], sens, ps


def flow_kernels(model: GearModel, names: tuple[str, ...]) -> tuple[Any, Any] | None:
    """The model's f and (f, J, ∂f/∂p for ``names``) as numba kernels, or None where there
    are none (:mod:`lagesh.models.kernels`; ``LAGESH_NO_KERNELS=1`` turns them off)."""
    from lagesh.models.kernels import flow_kernel, rhs_kernel

    parts = flow_kernel(model.compiled, names)
    rhs = rhs_kernel(model.compiled) if parts is not None else None
    return None if rhs is None or parts is None else (rhs, parts)


class NoConvergence(Exception):
    """A Newton correction or integration that did not converge (the step is retried)."""



def newton_update(J: Array, residual: Array, weights: Array, iteration: int,
                  previous: float) -> tuple[Array, float]:
    """The Newton step dX solving J·dX = −residual, and its weighted size max |w·dX|.

    Raises :class:`NoConvergence` if J is singular, or if from the second iteration
    on the step is not at most half the ``previous`` one (a shorter continuation step
    will converge).
    """
    try:
        dX = np.linalg.solve(J, -residual)
    except np.linalg.LinAlgError:
        raise NoConvergence("singular Newton matrix") from None
    size = float(np.max(np.abs(weights * dX)))
    if iteration >= 1 and size > 0.5 * previous:
        raise NoConvergence("Newton is not converging")
    return dX, size
