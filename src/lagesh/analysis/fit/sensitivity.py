"""A model's response at the samples of test runs, with its exact sensitivities.

:class:`Sensitivities` integrates, for a batch of runs at once, the model's
equations with their variational equations

    x' = f(x, θ),   W' = J W + [0 | ∂f/∂θ],   W(t₀) = [I | 0],

W = ∂x/∂(x₀, θ): the sensitivity to the initial state (the identity at t₀)
and to the free parameters θ. Every run of the batch is one block of a single
``solve_ivp`` system (DOP853 under
:data:`~lagesh.analysis.integration.settings.TIME_HISTORY`'s tolerances, the
time of each run scaled to [0, 1]), and f, J and ∂f/∂θ of all of them are one
call of numpy code generated from the model's expressions: a step costs the
same Python work for five runs as for one. The solution is sampled at each
run's own times by quintic Hermite interpolation between the integrator's
steps — through x, x' and x'' (and W, W', W''), where x'' = J f and
W'' = J W' + J' W + [0 | (∂f/∂θ)'] come from the exact second derivatives
∂J/∂x, ∂(∂f/∂θ)/∂x (generated once): its error (≈ (ωh)⁶/46080 of the
amplitude, ~10⁻⁸ at the ≈ 1.7 ms steps of a 50 Hz mode) is below the
integration's own, and it costs no extra stage.

The same generated code gives ∂J/∂θ, for the eigenvalue derivatives of
:mod:`~lagesh.analysis.fit.modal`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from lagesh.analysis.integration import TIME_HISTORY, IntegrationSettings, integrate
from lagesh.models import GearModel
from lagesh.models.codegen import generate
from lagesh.models.expression_dag import ExpressionDag

__all__ = ["Run", "Sensitivities", "SensitivityParts"]

Array = NDArray[np.float64]


class SensitivityParts:
    """Generated numpy code for one model and one set of free parameters (built once):
    :meth:`first` → f, J (row by row), ∂f/∂θ (column by column); :meth:`second` → ∂J/∂x
    (n·n·n, [i, j, k] = ∂J_ij/∂x_k), ∂(∂f/∂θ)/∂x (p·n·n, [a, i, k]) and ∂J/∂θ (p·n·n)."""

    def __init__(self, model: GearModel, free: Sequence[str]) -> None:
        c = model.compiled
        self.n, self.p = model.n_states, len(free)
        self.names = tuple(c.parameters)
        self.free = tuple(free)
        self.index = [self.names.index(nm) for nm in free]
        xs = [sp.Symbol(s, real=True) for s in c.states]
        ps = [sp.Symbol(s, real=True) for s in c.parameters]
        args = [*xs, *ps, sp.Symbol(c.input or "_no_input", real=True)]
        f = [c.expressions[s] for s in c.states]
        J = c._jacobian_entries()
        by_theta = ExpressionDag([sp.Symbol(nm, real=True) for nm in free])
        F = [by_theta.derivative(fi, a) for a in range(self.p) for fi in f]  # [a, i]
        by_x = ExpressionDag(xs)
        dJdx = [by_x.derivative(Jij, k) for Jij in J for k in range(self.n)]
        dFdx = [by_x.derivative(Fai, k) for Fai in F for k in range(self.n)]
        dJdth = [by_theta.derivative(Jij, a) for a in range(self.p) for Jij in J]
        self.math_first = c.flow_parts(self.free)  #: f, J, ∂f/∂θ on floats
        self.math_rhs = c.rhs_scalar
        self._first = generate(args, [*f, *J, *F], "numpy", small=c.small, where=True)
        self._second = generate(args, [*dJdx, *dFdx, *dJdth], "numpy", small=c.small,
                                where=True)

    @staticmethod
    def _stack(values: list[Any], shape: tuple[int, ...]) -> Array:
        out = np.empty((len(values), *shape))
        for i, v in enumerate(values):
            out[i] = v
        return out

    def first(self, x: Array, args: Sequence[Any]) -> tuple[Array, Array, Array]:
        """f (n, …), J (n, n, …), ∂f/∂θ (p, n, …) at states x (n, …) and parameter values
        ``args`` (each broadcasting with x[0])."""
        n, p = self.n, self.p
        shape = np.shape(x[0])
        with np.errstate(all="ignore"):
            out = self._stack(self._first(*x, *args, 0.0), shape)
        return (out[:n], out[n:n + n * n].reshape(n, n, *shape),
                out[n + n * n:].reshape(p, n, *shape))

    def second(self, x: Array, args: Sequence[Any]) -> tuple[Array, Array, Array]:
        n, p = self.n, self.p
        shape = np.shape(x[0])
        with np.errstate(all="ignore"):
            out = self._stack(self._second(*x, *args, 0.0), shape)
        a, b = n ** 3, n ** 3 + p * n * n
        return (out[:a].reshape(n, n, n, *shape), out[a:b].reshape(p, n, n, *shape),
                out[b:].reshape(p, n, n, *shape))


@dataclass(frozen=True)
class Run:
    """One run of a batch: its sample times, its parameter values (all of the model's, in
    its order; the free ones are replaced by θ) and the states measured."""

    t: Array
    values: tuple[float, ...]
    measured: tuple[int, ...]  #: indices of the measured states


class Sensitivities:
    """Responses and sensitivities of a batch of runs (see the module doc)."""

    def __init__(self, parts: SensitivityParts, runs: Sequence[Run],
                 settings: IntegrationSettings = TIME_HISTORY) -> None:
        self.parts = parts
        self.runs = tuple(runs)
        self.settings = settings
        self.B = len(self.runs)
        self.span = np.array([r.t[-1] - r.t[0] for r in self.runs])
        self.base = np.array([r.values for r in self.runs]).T  # (all parameters, B)
        self.integrations = 0

    def _args(self, theta: Array) -> list[Array]:
        """Every parameter's values over the batch, θ (B, p) in place of the free ones."""
        vals = list(self.base)
        for a, i in enumerate(self.parts.index):
            vals[i] = theta[:, a]
        return vals

    def evaluate(self, theta: Array, x0: Array, sensitivities: bool = True,
                 ) -> list[tuple[Array, Array | None]]:
        """Per run: the measured states at its samples (k, m), and with ``sensitivities``
        their derivatives (k, m, n + p) by (x₀, θ). ``theta`` (B, p) or (p,), ``x0`` (B, n).

        Raises :class:`~lagesh.errors.IntegrationError` if the integration fails.
        """
        n, p, B = self.parts.n, self.parts.p, self.B
        theta = np.broadcast_to(np.asarray(theta, dtype=float), (B, p))
        args = self._args(theta)
        args = [np.broadcast_to(np.asarray(a, dtype=float), (B,)) for a in args] + [np.zeros(B)]
        q = n + p
        width = n + n * q if sensitivities else n
        span = self.span
        parts = self.parts

        # One call of the math code per run and stage (on floats, several times cheaper than
        # numpy on arrays this short), then one einsum for the whole batch.
        vals = np.array(args, dtype=float).T.tolist() if B else []
        fn = parts.math_first if sensitivities else parts.math_rhs
        nn = n + n * n

        # (f, J, ∂f/∂θ scaled by the span before the matmul, which writes straight into
        # the result: a few numpy calls per evaluation, no temporaries of the W size.)
        span_col = span[:, None].copy()
        size = B * (nn + p * n) if sensitivities else B * n

        def rhs(_tau: float, y: Array) -> Array:
            Y = y.reshape(B, width)
            out = np.fromiter(chain.from_iterable([fn(*x, *v) for x, v in
                                                   zip(Y[:, :n].tolist(), vals)]),
                              float, size).reshape(B, -1)
            out *= span_col
            if not sensitivities:
                return out.ravel()
            dY = np.empty((B, width))
            dY[:, :n] = out[:, :n]
            dW = dY[:, n:].reshape(B, n, q)  # a view (the last axis split)
            np.matmul(out[:, n:nn].reshape(B, n, n), Y[:, n:].reshape(B, n, q), out=dW)
            dW[:, :, n:] += out[:, nn:].reshape(B, p, n).transpose(0, 2, 1)
            return dY.ravel()

        Y0 = np.zeros((B, width))
        Y0[:, :n] = x0
        if sensitivities:
            W0 = np.zeros((B, n, q))
            W0[:, :, :n] = np.eye(n)
            Y0[:, n:] = W0.reshape(B, n * q)
        s = self.settings
        longest = float(span.max())
        tau_settings = IntegrationSettings(
            rtol=s.rtol, atol=s.atol,
            max_step=min(0.1, max(1e-6, s.max_step / longest)) if math.isfinite(s.max_step)
            else math.inf)
        sol = integrate(rhs, (0.0, 1.0), Y0.ravel(), tau_settings)
        self.integrations += 1
        tau = sol.t
        Ys = sol.y.reshape(B, width, tau.size)
        return [self._sample(k, tau, Ys[k], args, sensitivities) for k in range(B)]

    def _sample(self, k: int, tau: Array, Yk: Array, args: list[Array],
                sensitivities: bool) -> tuple[Array, Array | None]:
        """Run k's measured states (and sensitivities) at its samples, by quintic Hermite
        interpolation between the steps (values, first and second derivatives in t)."""
        run = self.runs[k]
        n, p = self.parts.n, self.parts.p
        q = n + p
        t_steps = run.t[0] + tau * self.span[k]
        x = Yk[:n]
        a_k = [float(a[k]) for a in args[:-1]]
        f, J, F = self.parts.first(x, a_k)  # (n, S), (n, n, S), (p, n, S)
        xdd = np.einsum("ijs,js->is", J, f)
        rows = list(run.measured)
        values = [x[rows]]
        d1 = [f[rows]]
        d2 = [xdd[rows]]
        if sensitivities:
            W = Yk[n:].reshape(n, q, -1)
            dW = np.einsum("ijs,jks->iks", J, W)
            dW[:, n:] += F.transpose(1, 0, 2)
            dJdx, dFdx, _ = self.parts.second(x, a_k)
            Jdot = np.einsum("ijks,ks->ijs", dJdx, f)
            Fdot = np.einsum("aiks,ks->ais", dFdx, f)
            ddW = np.einsum("ijs,jks->iks", J, dW) + np.einsum("ijs,jks->iks", Jdot, W)
            ddW[:, n:] += Fdot.transpose(1, 0, 2)
            values.append(W[rows].reshape(len(rows) * q, -1))
            d1.append(dW[rows].reshape(len(rows) * q, -1))
            d2.append(ddW[rows].reshape(len(rows) * q, -1))
        out = _hermite5(t_steps, np.vstack(values), np.vstack(d1), np.vstack(d2), run.t)
        m = run.t.size
        k_rows = len(rows)
        y = out[:k_rows]
        S = out[k_rows:].reshape(k_rows, q, m).transpose(0, 2, 1) if sensitivities else None
        return y, S


def _hermite5(ts: Array, y: Array, d1: Array, d2: Array, t: Array) -> Array:
    """The quintic Hermite interpolant through values, first and second derivatives at the
    steps ``ts`` (rows of y, d1, d2 over the steps), at times ``t`` (within [ts₀, ts₋₁])."""
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 2)
    h = ts[i + 1] - ts[i]
    s = (t - ts[i]) / h
    s2, s3 = s * s, s * s * s
    h00 = 1 - 10 * s3 + 15 * s3 * s - 6 * s3 * s2
    h10 = (s - 6 * s3 + 8 * s3 * s - 3 * s3 * s2) * h
    h20 = (0.5 * s2 - 1.5 * s3 + 1.5 * s3 * s - 0.5 * s3 * s2) * h * h
    h01 = 10 * s3 - 15 * s3 * s + 6 * s3 * s2
    h11 = (-4 * s3 + 7 * s3 * s - 3 * s3 * s2) * h
    h21 = (0.5 * s3 - s3 * s + 0.5 * s3 * s2) * h * h
    return (h00 * y[:, i] + h10 * d1[:, i] + h20 * d2[:, i]
            + h01 * y[:, i + 1] + h11 * d1[:, i + 1] + h21 * d2[:, i + 1])


def response(parts: SensitivityParts, runs: Sequence[Run], theta: Array, x0: Array,
             ) -> list[Array]:
    """The measured states of each run at its samples (no sensitivities)."""
    return [y for y, _ in Sensitivities(parts, runs).evaluate(theta, x0, sensitivities=False)]


