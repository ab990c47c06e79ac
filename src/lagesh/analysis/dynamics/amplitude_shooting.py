"""Many periodic orbits at once, for the tracking amplitude map: Newton on (x₀, T) by shooting.

:class:`CycleShooter` corrects a batch of guessed cycles (one per operating
point, parameters fixed, unknown period, the phase plane through an anchor
normal to the flow there) and returns each converged cycle's Floquet
multipliers, its ψ amplitude and the state where ψ is largest (the next phase
plane's anchor). Two ways, chosen by what the model has:

* **compiled** (the model has numba kernels, :mod:`lagesh.models.kernels`):
  every point's orbit by the adaptive compiled DOP853 under the
  :data:`~lagesh.analysis.integration.settings.SHOOTING` tolerances, with its
  variational equations — the exact monodromy matrix, the kinks of the
  saturating tyre resolved by the step control — so Newton converges
  quadratically; the amplitude from :data:`AMPLITUDE_SAMPLES` samples of the
  dense output over the period;
* **numpy** (no kernels): a fixed-step DOP853 over one period of every point
  and of its n perturbed copies in one batch (the monodromy matrix by
  forward differences); at the tyre's kinks its difference Jacobian is a few
  % off, Newton converges linearly, and the trivial multiplier's distance
  from 1 bounds the error of the others.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from lagesh.analysis.integration.amplitude import peak_amplitudes
from lagesh.analysis.integration.dopri import _STAGES, _WEIGHTS, BatchIntegrator, _combine
from lagesh.analysis.integration.settings import SHOOTING, IntegrationSettings
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.models import GearModel

Array = NDArray[np.float64]

#: Fixed DOP853 steps over one period in the shooting (τ = t/T): ≈ 1e-9 of the cycle.
STEPS_PER_PERIOD = 64
#: Newton: converged when the scaled step is below this (≈ 1e-7 of the cycle: the difference
#: Jacobian of the fixed-step map is a few % off where the tyre saturates, so Newton converges
#: linearly, by ≈ 0.2 an iteration); at most this many iterations.
TRACK_TOL = 1e-6
#: The same with the exact monodromy matrix (compiled path): Newton converges quadratically, so
#: after a step this small what is left is of its square's order (≈ 1e-10 of the cycle) — one
#: iteration fewer than waiting for the next step to show it.
TRACK_TOL_EXACT = 1e-5
TRACK_ITERATIONS = 10
#: Relative perturbation of x₀ for the difference monodromy matrix.
FD_EPS = 1e-7
#: Relative tolerance of the compiled shooting: a cycle of a map to ≈ 1e-9 (SHOOTING's 1e-10
#: takes a third more steps for digits a map does not show).
TRACK_RTOL = 1e-9
#: Samples of the dense output over one converged period (compiled path), for its amplitude
#: and the state where ψ is largest.
AMPLITUDE_SAMPLES = 257


class CycleShooter:
    """Newton on the cycles of many points at once (see the module doc: compiled where the
    model has kernels, else the fixed-step numpy batch with a difference monodromy)."""

    def __init__(self, model: GearModel, rule: SettleRule, settings: IntegrationSettings,
                 steps: int, workers: int = 1) -> None:
        self.integ = BatchIntegrator(model, rule, settings)
        self.n = model.n_states
        self.yaw = self.integ.yaw
        self.steps = steps
        from lagesh.analysis.dynamics.shooting import flow_kernels

        #: (f, (f, J)) as numba kernels, or None: the numpy batch
        self.kernels = flow_kernels(model, ())
        self.workers = workers  #: threads of the compiled shooting
        self.rtol = TRACK_RTOL  #: of the compiled shooting (its atol: SHOOTING's)
        self.iterations = 0  #: Newton iterations so far, summed over the points

    def rhs(self, x: Array, work: list[Any]) -> Array:
        return self.integ.rhs(x, work)

    def flow(self, x0: Array, T: Array, work: list[Any], psi: bool = False,
             ) -> tuple[Array, Array | None]:
        """φ(T) of every column of x0 (n, P) with its own period T (P,) and, with ``psi``,
        the states at the ``steps`` + 1 nodes (steps + 1, n, P)."""
        h = T / self.steps
        y = x0.copy()
        out = [y.copy()] if psi else None
        with np.errstate(all="ignore"):
            for _ in range(self.steps):
                K = [self.rhs(y, work)]
                for s in range(1, len(_STAGES)):
                    K.append(self.rhs(_combine(K, _STAGES[s], h, y), work))
                y = _combine(K, _WEIGHTS, h, y)
                if out is not None:
                    out.append(y.copy())
        return y, (np.array(out) if out is not None else None)

    def correct(self, x0: Array, T: Array, anchor: Array, args: list[Any],
                ) -> tuple[Array, Array, NDArray[np.bool_], Array, Array]:
        """Newton on (x₀, T) of every column: φ(T; x₀) = x₀ and normal·(x₀ − anchor) = 0
        (normal: the flow at ``anchor``). Returns (x₀ moved to where ψ is largest on the
        cycle — the next phase plane's anchor, as :meth:`BranchFollower.at_peak
        <lagesh.analysis.dynamics.branch.BranchFollower.at_peak>` —, T, converged,
        multipliers (P, n), amplitude)."""
        n, P = self.n, x0.shape[1]
        work = self.integ.arguments(args)
        rep = self.integ.arguments([np.tile(a, n + 1) if np.ndim(a) else a for a in args])
        with np.errstate(all="ignore"):
            normal = self.rhs(anchor, work)
            normal = normal / np.linalg.norm(normal, axis=0)
        x0, T = x0.copy(), T.copy()
        T_guess = T.copy()
        done = np.zeros(P, dtype=bool)
        ok = np.ones(P, dtype=bool)
        mono = np.full((P, n, n), np.nan)
        prev = np.full(P, np.inf)
        eps = FD_EPS * (1.0 + np.abs(x0))  # (n, P)
        matrix = self._parameter_rows(args, P) if self.kernels is not None else None
        for k in range(TRACK_ITERATIONS):
            act = np.flatnonzero(ok & ~done)
            if act.size == 0:
                break
            m = act.size
            self.iterations += m
            xa = x0[:, act]
            if matrix is not None:
                base, M = self._monodromy_compiled(xa, T[act], matrix[act])
            else:
                base, M = self._monodromy_differences(xa, T[act], eps[:, act], act, rep)
            wa = [a[act] if np.ndim(a) else a for a in work]
            with np.errstate(all="ignore"):
                fT = self.rhs(base, wa)
            J = np.zeros((m, n + 1, n + 1))
            J[:, :n, :n] = M - np.eye(n)
            J[:, :n, n] = fT.T
            J[:, n, :n] = normal[:, act].T
            G = np.concatenate([(base - xa).T, (normal[:, act] * (xa - anchor[:, act])).sum(0)[:, None]],
                               axis=1)
            finite = np.all(np.isfinite(J), axis=(1, 2)) & np.all(np.isfinite(G), axis=1)
            dX = np.full((m, n + 1), np.nan)
            if np.any(finite):
                try:
                    dX[finite] = np.linalg.solve(J[finite], -G[finite][:, :, None])[:, :, 0]
                except np.linalg.LinAlgError:  # one singular matrix: solve one by one
                    for i in np.flatnonzero(finite):
                        try:
                            dX[i] = np.linalg.solve(J[i], -G[i])
                        except np.linalg.LinAlgError:
                            pass
            size = np.max(np.abs(dX[:, :n].T) / (1.0 + np.abs(xa)), axis=0)
            size = np.maximum(size, np.abs(dX[:, n]) / T[act])
            bad = ~np.isfinite(size) | ((k >= 2) & (size > 0.9 * prev[act]))
            x0[:, act] += np.where(bad, 0.0, dX[:, :n].T)
            T[act] += np.where(bad, 0.0, dX[:, n])
            # A period that left [T/2, 2T] of its guess is another orbit, or none (and an
            # adaptive integration over a runaway period would take without bound).
            bad |= ~((T[act] > 0.5 * T_guess[act]) & (T[act] < 2.0 * T_guess[act]))
            ok[act[bad]] = False
            prev[act] = size
            conv = ~bad & (size < (TRACK_TOL_EXACT if matrix is not None else TRACK_TOL))
            done[act[conv]] = True
            mono[act[conv]] = M[conv]
        ok &= done
        mult = np.full((P, n), np.nan + 0j)
        amp = np.full(P, np.nan)
        good = np.flatnonzero(ok)
        if good.size:
            mult[good] = np.linalg.eigvals(mono[good])
            if matrix is not None:
                nodes = self._nodes_compiled(x0[:, good], T[good], matrix[good])
            else:
                _, nodes = self.flow(x0[:, good], T[good], _subset(work, good), psi=True)
            assert nodes is not None
            psi = nodes[:, self.yaw, :].T  # (P, nodes): the first and the last the same point
            periodic = np.concatenate([psi[:, :-1], psi[:, :3]], axis=1)  # wrap round one period
            amp[good] = peak_amplitudes(periodic)
            top = np.argmax(psi[:, :-1], axis=1)
            x0[:, good] = nodes[top, :, np.arange(good.size)].T
        return x0, T, ok, mult, amp

    def _monodromy_differences(self, xa: Array, Ta: Array, ea: Array, act: NDArray[np.intp],
                               rep: list[Any]) -> tuple[Array, Array]:
        """φ(T) (n, m) and the monodromy matrices (m, n, n) by forward differences: every
        point and its n perturbed copies through the fixed-step batch."""
        n, m = self.n, xa.shape[1]
        big = np.tile(xa, n + 1)
        for j in range(n):
            big[j, (j + 1) * m:(j + 2) * m] += ea[j]
        Tb = np.tile(Ta, n + 1)
        w = [a[np.tile(act, n + 1)] if np.ndim(a) else a for a in rep]
        yT, _ = self.flow(big, Tb, w)
        base = yT[:, :m]
        M = np.empty((m, n, n))
        for j in range(n):
            M[:, :, j] = ((yT[:, (j + 1) * m:(j + 2) * m] - base) / ea[j]).T
        return base, M

    @staticmethod
    def _parameter_rows(args: list[Any], size: int) -> Array:
        """The kernels' parameter vector of every point (P, parameters + the input 0)."""
        matrix = np.zeros((size, len(args) + 1))
        for k, a in enumerate(args):
            matrix[:, k] = a
        return matrix

    def _monodromy_compiled(self, xa: Array, Ta: Array, rows: Array) -> tuple[Array, Array]:
        """φ(T) (n, m) and the exact monodromy matrices (m, n, n): the variational equations by
        the compiled adaptive DOP853 (nan where an integration failed)."""
        from lagesh.analysis.integration import compiled

        assert self.kernels is not None
        n, m = self.n, xa.shape[1]
        Y0 = np.zeros((m, n + n * n))
        Y0[:, :n] = xa.T
        Y0[:, n:] = np.eye(n).ravel()
        Y, _, status = compiled.shoot_batch(self.kernels[1], 1, n, 0, Y0, Ta, rows, self.rtol,
                                            SHOOTING.atol, SHOOTING.max_step, 0,
                                            np.zeros(0, dtype=np.int64), self.workers)
        Y[status != compiled.REACHED] = np.nan
        return Y[:, :n].T, Y[:, n:].reshape(m, n, n)

    def _nodes_compiled(self, x0: Array, T: Array, rows: Array) -> Array:
        """The states at :data:`AMPLITUDE_SAMPLES` evenly spaced times over each period
        (samples, n, P), from the compiled DOP853's dense output."""
        from lagesh.analysis.integration import compiled

        assert self.kernels is not None
        n = self.n
        _, samples, status = compiled.shoot_batch(
            self.kernels[0], 0, n, 0, x0.T, T, rows, self.rtol, SHOOTING.atol,
            SHOOTING.max_step, AMPLITUDE_SAMPLES, np.arange(n, dtype=np.int64), self.workers)
        samples[status != compiled.REACHED] = np.nan
        return np.transpose(samples, (2, 1, 0))


def _subset(args: list[Any], idx: NDArray[np.intp]) -> list[Any]:
    return [a[idx] if np.ndim(a) else a for a in args]
