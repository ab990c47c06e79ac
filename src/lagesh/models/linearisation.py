"""Equilibria and linearisations of a model over a grid of parameter values.

A :class:`~lagesh.models.model.GearModel` asks one of two strategies for its
equilibrium, its state matrices and its characteristic polynomial, both with
the methods of :class:`LinearisationPath`:

* :class:`SymbolicPath` — from the model file's compiled equations
  (:mod:`lagesh.models.symbolic`): a vectorised Newton iteration from the
  origin or the file's guesses (a point where Newton does not converge is
  reported as such, NaN, never guessed), the exact Jacobian there, and the
  characteristic polynomial from its symbolic form or Faddeev–LeVerrier;
* a closed form (:class:`lagesh.models.closed_form.ClosedForm`) — the
  thesis models' hand-derived matrices, attached to their bundled files as
  the fast path.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from lagesh.models.parameters import GearParameters

if TYPE_CHECKING:
    from lagesh.models.symbolic import CompiledModel

Array = NDArray[np.float64]

#: Newton stops when every step is below this, relative to 1 + |x| ...
NEWTON_XTOL = 1e-12
#: ... and accepts the point when every residual is below this, relative to the size
#: of the change a relative perturbation of x makes in it (Σ_j |J_ij|·(1 + |x_j|)).
NEWTON_FTOL = 1e-9
MAX_NEWTON = 40


@dataclass(frozen=True)
class Equilibrium:
    """The equilibrium at every point of a grid: ``x[..., i]`` is state i; NaN where none."""

    x: Array  #: (…, n)
    found: NDArray[np.bool_]  #: (…)
    iterations: int  #: Newton iterations the hardest point took


@dataclass(frozen=True)
class Linearisation:
    """Equilibrium and Jacobian at every point of a grid of shape ``shape``."""

    shape: tuple[int, ...]
    x: Array  #: (…, n) equilibrium states, NaN where none was found
    found: NDArray[np.bool_]  #: (…)
    iterations: int
    jacobian: list[Any]  #: n·n entries ∂f_i/∂x_j (row by row), each broadcasting to shape
    input_column: list[Any]  #: n entries ∂f_i/∂M

    def matrix(self) -> Array:
        """A as one (…, n, n) array."""
        n = len(self.input_column)
        return stack(self.jacobian, self.shape, (n, n))

    def input_matrix(self) -> Array:
        """B as one (…, n, 1) array."""
        n = len(self.input_column)
        return stack(self.input_column, self.shape, (n, 1))

    def equilibrium(self) -> Equilibrium:
        return Equilibrium(self.x, self.found, self.iterations)


class LinearisationPath(Protocol):
    """What a model asks its strategy for; ``params`` hold exactly the model's parameters
    (:meth:`lagesh.models.model.GearModel.bind`)."""

    @property
    def coordinates(self) -> dict[str, str]: ...

    def linearise(self, params: GearParameters) -> Linearisation: ...

    def equilibrium(self, params: GearParameters) -> Equilibrium: ...

    def state_matrices(self, params: GearParameters) -> tuple[Array, Array]: ...

    def characteristic_columns(self, params: GearParameters) -> list[Any]: ...


class SymbolicPath:
    """The linearisation from a model file's compiled equations (see the module doc).

    ``compiled`` returns the compiled model (compiling it on first use);
    ``guess`` is Newton's start (the file's ``[equilibrium]``, other states 0).
    """

    def __init__(self, compiled: Callable[[], CompiledModel], guess: Array) -> None:
        self._compiled = compiled
        self.guess = guess

    @property
    def coordinates(self) -> dict[str, str]:
        return dict(self._compiled().coordinates)

    def linearise(self, params: GearParameters) -> Linearisation:
        """Equilibrium and Jacobian entries at every point held in ``params``.

        Newton runs on as small a grid as it can: with one grid axis collapsed
        to its first value (a map over V and Fz: the sag depends on Fz only),
        and the result is accepted only where it is verified on the full grid
        (residual, see :data:`NEWTON_FTOL`); elsewhere Newton runs per point.
        The Jacobian of that verification is the one returned: computed once.
        """
        shape = params.shape
        c = self._compiled()
        n = len(c.states)
        values = [np.asarray(v, dtype=float) for v in params.as_dict().values()]
        guess = self.guess
        # The guess itself (the origin, usually) may be the equilibrium everywhere, exactly.
        with np.errstate(all="ignore"):
            at_guess = c.rhs(*guess, *values, 0.0)
        if all(np.all(np.asarray(v) == 0) for v in at_guess):
            x = np.broadcast_to(guess, shape + (n,))
            return self._evaluate(x, values, shape, np.ones(shape, dtype=bool), 0)
        for axis in sorted(range(len(shape)), key=lambda k: -shape[k]):
            if shape[axis] == 1:
                continue
            pick = tuple(slice(0, 1) if k == axis else slice(None) for k in range(len(shape)))
            sub = tuple(1 if k == axis else s for k, s in enumerate(shape))
            reduced = [np.broadcast_to(v, shape)[pick].reshape(-1) for v in values]
            xr, okr, it = newton(c, reduced, guess, int(np.prod(sub)))
            if not np.all(okr):
                continue
            x = np.broadcast_to(xr.reshape(sub + (n,)), shape + (n,))
            lin = self._verify(x, values, shape, it)
            if lin is not None:
                return lin
        N = int(np.prod(shape))
        flat = [np.broadcast_to(v, shape).reshape(-1) for v in values]
        x, ok, it = newton(c, flat, guess, N)
        x = x.reshape(shape + (n,))
        return self._evaluate(x, values, shape, ok.reshape(shape), it)

    def _evaluate(self, x: Array, values: list[Array], shape: tuple[int, ...],
                  found: NDArray[np.bool_], iterations: int) -> Linearisation:
        c = self._compiled()
        args = [x[..., i] for i in range(len(c.states))] + list(values) + [0.0]
        with np.errstate(all="ignore"):
            jac = [np.asarray(v, dtype=float) for v in c.jacobian(*args)]
            col = [np.asarray(v, dtype=float) for v in c.input_column(*args)]
        if not np.all(found):
            jac = [np.where(found, np.broadcast_to(v, shape), np.nan) for v in jac]
            col = [np.where(found, np.broadcast_to(v, shape), np.nan) for v in col]
        return Linearisation(shape, x, found, iterations, jac, col)

    def _verify(self, x: Array, values: list[Array], shape: tuple[int, ...],
                iterations: int) -> Linearisation | None:
        """The linearisation at ``x`` if x is an equilibrium at every point, else None."""
        c = self._compiled()
        n = len(c.states)
        args = [x[..., i] for i in range(n)] + list(values) + [0.0]
        with np.errstate(all="ignore"):
            F = [np.asarray(v, dtype=float) for v in c.rhs(*args)]
            lin = self._evaluate(x, values, shape, np.ones(shape, dtype=bool), iterations)
            for i in range(n):
                scale = sum(np.abs(lin.jacobian[i * n + j]) * (1 + np.abs(x[..., j]))
                            for j in range(n))
                if not np.all(np.abs(F[i]) <= NEWTON_FTOL * np.maximum(scale, 1e-300)):
                    return None
        return lin

    def equilibrium(self, params: GearParameters) -> Equilibrium:
        return self.linearise(params).equilibrium()

    def state_matrices(self, params: GearParameters) -> tuple[Array, Array]:
        lin = self.linearise(params)
        return lin.matrix(), lin.input_matrix()

    def characteristic_columns(self, params: GearParameters) -> list[Any]:
        """From the symbolic characteristic polynomial in A's entries when the model has
        one (evaluated on the entries as computed, contiguous arrays), or the
        Faddeev–LeVerrier recurrence on A."""
        lin = self.linearise(params)
        c = self._compiled()
        n = len(c.states)
        if c.charpoly is not None:
            with np.errstate(all="ignore"):
                cols = c.charpoly(*(lin.jacobian[i * n + j] for i, j in c.charpoly_entries))
            return [np.ones(lin.shape)] + [np.broadcast_to(np.asarray(v, dtype=float), lin.shape)
                                            for v in cols]
        from lagesh.models.charpoly import faddeev_leverrier

        coeffs = faddeev_leverrier(lin.matrix())[0]
        return [coeffs[..., k] for k in range(n + 1)]


def stack(entries: Iterable[Any], lead: tuple[int, ...], tail: tuple[int, ...]) -> Array:
    """Generated entries (arrays or Python numbers), each of shape ``lead``, as one array
    of shape ``lead + tail``."""
    flat = [np.broadcast_to(np.asarray(v, dtype=float), lead) for v in entries]
    return np.stack(flat, axis=-1).reshape(lead + tail)


def newton(c: CompiledModel, values: list[Array], guess: Array,
           size: int) -> tuple[Array, NDArray[np.bool_], int]:
    """Vectorised Newton from ``guess`` at ``size`` points: (x (size, n), found, iterations)."""
    n = len(c.states)
    x = np.tile(guess, (size, 1))
    active = np.arange(size)
    found = np.zeros(size, dtype=bool)
    iterations = 0
    with np.errstate(all="ignore"):
        for it in range(MAX_NEWTON + 1):
            if active.size == 0:
                break
            vals = [v if v.size == 1 else v[active] for v in values]
            xa = x[active]
            F = np.stack(np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in
                                               c.rhs(*xa.T, *vals, 0.0)]), axis=-1)
            F = np.broadcast_to(F, (active.size, n))
            if it == 0:
                zero = np.all(F == 0, axis=-1)  # at the guess exactly (the origin, usually)
                found[active[zero]] = True
                active, xa, F = active[~zero], xa[~zero], F[~zero]
                vals = [v if v.size == 1 else v[~zero] for v in vals]
                if active.size == 0:
                    break
            J = stack(c.jacobian(*xa.T, *vals, 0.0), (active.size,), (n, n))
            ok = np.all(np.isfinite(J), axis=(1, 2)) & np.all(np.isfinite(F), axis=1)
            step = np.full_like(xa, np.nan)
            if np.any(ok):
                try:
                    step[ok] = np.linalg.solve(J[ok], -F[ok][..., None])[..., 0]
                except np.linalg.LinAlgError:
                    step[ok] = _safe_solve(J[ok], -F[ok])
            xa = xa + step
            x[active] = xa
            small = np.all(np.abs(step) <= NEWTON_XTOL * (1 + np.abs(xa)), axis=1)
            bad = ~np.all(np.isfinite(xa), axis=1)
            iterations = it + 1
            if np.any(small):
                idx = active[small]
                good = _verified(c, x[idx], [v if v.size == 1 else v[active][small] for v in values])
                found[idx[good]] = True
                bad[np.flatnonzero(small)[~good]] = True
            keep = ~(small | bad)
            active = active[keep]
    x[~found] = np.nan
    return x, found, iterations


def _safe_solve(J: Array, F: Array) -> Array:
    out = np.full_like(F, np.nan)
    for k in range(J.shape[0]):
        try:
            out[k] = np.linalg.solve(J[k], F[k])
        except np.linalg.LinAlgError:
            pass
    return out


def _verified(c: CompiledModel, x: Array, values: list[Array]) -> NDArray[np.bool_]:
    """Where x (N, n) satisfies f = 0 to NEWTON_FTOL of the size of its terms' changes."""
    n = len(c.states)
    with np.errstate(all="ignore"):
        F = np.stack(np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in
                                           c.rhs(*x.T, *values, 0.0)]), axis=-1)
        F = np.broadcast_to(F, x.shape)
        J = stack(c.jacobian(*x.T, *values, 0.0), (x.shape[0],), (n, n))
        scale = np.einsum("kij,kj->ki", np.abs(J), 1 + np.abs(x))
    return np.all(np.isfinite(F) & (np.abs(F) <= NEWTON_FTOL * np.maximum(scale, 1e-300)),
                  axis=1)
