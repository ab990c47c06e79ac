"""A gear model: its states, parameters and equations, and everything computed from them.

A :class:`GearModel` wraps a model file (:mod:`lagesh.models.modelfile`).
Its metadata — name, title, states, input, parameters — is read without
sympy; the equations are compiled on first use (:mod:`lagesh.models.symbolic`).
Every analysis asks a model for the same few things, for a whole grid of
parameter values at once:

* :meth:`GearModel.equilibrium` — the state where f(x, p, 0) = 0, by a
  vectorised Newton iteration from the origin or the file's guesses; a
  point where Newton does not converge is reported as such (NaN), never
  guessed;
* :meth:`GearModel.state_matrices` — the exact Jacobian A = ∂f/∂x and the
  input column B = ∂f/∂M at the equilibrium;
* :meth:`GearModel.characteristic_columns` — the coefficients of
  det(sI − A), one array per power;
* :meth:`GearModel.rhs` / :meth:`GearModel.scalar_rhs` — f itself, for
  simulation.

The thesis's ``1dof`` and ``2dof`` have hand-derived closed forms of A and
of the characteristic polynomial (:mod:`lagesh.models.closed_form`), used as
their fast path; their equilibrium is the origin for every parameter value.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Generator, Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from lagesh.errors import ParameterError
from lagesh.models import closed_form
from lagesh.models.modelfile import ModelSource
from lagesh.models.parameters import GearParameters, ParameterSpec

if TYPE_CHECKING:
    from lagesh.models.symbolic import CompiledModel

Array = NDArray[np.float64]
Rhs = Callable[[float, Array, Any], Array]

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
        return _stack(self.jacobian, self.shape, (n, n))

    def input_matrix(self) -> Array:
        """B as one (…, n, 1) array."""
        n = len(self.input_column)
        return _stack(self.input_column, self.shape, (n, 1))


class GearModel:
    """One model (see the module doc). Use :func:`lagesh.models.get_model` to obtain one."""

    def __init__(self, source: ModelSource, closed: str | None = None) -> None:
        self.source = source
        self.name = source.name
        self.title = source.title
        self.states = source.states
        self.input = source.input
        self.parameters: tuple[ParameterSpec, ...] = source.parameters
        self.spec_map = {s.name: s for s in source.parameters}
        self.closed = closed  #: name of the closed form in :mod:`.closed_form`, if any
        self._compiled: CompiledModel | None = None
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"GearModel({self.name!r}, {self.source.origin})"

    def __reduce__(self) -> tuple[Any, ...]:
        # Worker processes look the model up again (its compiled code is not picklable).
        from lagesh.models.registry import _restore

        return (_restore, (self.name, self.source))

    # -- metadata --------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(self.spec_map)

    def spec(self, name: str) -> ParameterSpec:
        """The spec of parameter ``name``; another name raises with the model's list."""
        try:
            return self.spec_map[name]
        except KeyError:
            raise ParameterError(
                f"{name!r} is not a parameter of the {self.name} model; its parameters: "
                f"{', '.join(self.spec_map)}") from None

    def uses(self, name: str) -> bool:
        return name in self.spec_map

    def check_uses(self, *names: str) -> None:
        for name in names:
            self.spec(name)

    def defaults(self, **changes: object) -> GearParameters:
        """This model's parameters at their defaults (with ``changes``)."""
        return GearParameters(changes, specs=self.parameters)

    def bind(self, params: GearParameters | Mapping[str, object]) -> GearParameters:
        """This model's parameters taken from ``params`` (a superset is fine), the missing
        ones at the model's defaults, each checked against the model's bounds."""
        values = params.as_dict() if isinstance(params, GearParameters) else dict(params)
        return GearParameters({k: v for k, v in values.items() if k in self.spec_map},
                              specs=self.parameters)

    @property
    def coordinates(self) -> dict[str, str]:
        """Mechanical coordinates and their rate states (equations of the form q' = dq)."""
        if self.closed == "1dof":
            return {"psi": "dpsi"}
        if self.closed == "2dof":
            return {"psi": "dpsi", "delta": "ddelta"}
        return dict(self.compiled.coordinates)

    @property
    def compiled(self) -> CompiledModel:
        """The compiled equations (parsed and compiled on first use, once). Raises
        :class:`~lagesh.models.modelfile.ModelFileError` (one line, the file and the key)
        for a file that cannot be compiled, in bounded time (the limits in :mod:`lagesh.models.symbolic`)."""
        if self._compiled is None:
            with self._lock:
                if self._compiled is None:
                    from lagesh.models.symbolic import compile_model

                    self._compiled = compile_model(self.source)
        return self._compiled

    def iter_compile(self) -> Generator[float, None, CompiledModel]:
        """:attr:`compiled` step by step, for a caller that shows progress (the GUI, off
        its thread): yields the fraction done (0…1) between steps, returns the compiled
        model and caches it. Closing the generator cancels; nothing is cached then.
        Nothing is yielded if the model is compiled already."""
        if self._compiled is not None:
            return self._compiled
        from lagesh.models.symbolic import iter_compile_model

        compiled = yield from iter_compile_model(self.source)
        with self._lock:
            if self._compiled is None:
                self._compiled = compiled
        return self._compiled

    # -- the equilibrium and the linearisation ---------------------------------------
    def _arguments(self, params: GearParameters) -> list[Any]:
        bound = self.bind(params)
        return [bound.as_dict()[n] for n in self.spec_map]

    def _guess(self) -> Array:
        guess = np.zeros(self.n_states)
        for state, v in self.source.equilibrium:
            guess[self.states.index(state)] = v
        return guess

    def linearise(self, params: GearParameters) -> Linearisation:
        """Equilibrium and Jacobian entries at every point held in ``params``.

        Newton runs on as small a grid as it can: with one grid axis collapsed
        to its first value (a map over V and Fz: the sag depends on Fz only),
        and the result is accepted only where it is verified on the full grid
        (residual, see :data:`NEWTON_FTOL`); elsewhere Newton runs per point.
        The Jacobian of that verification is the one returned: computed once.
        """
        bound = self.bind(params)
        shape = bound.shape
        n = self.n_states
        if self.closed is not None:
            A, b = closed_form.MATRICES[self.closed](bound)
            return Linearisation(shape, np.zeros(shape + (n,)), np.ones(shape, dtype=bool), 0,
                                 [A[..., i, j] for i in range(n) for j in range(n)],
                                 [b[..., i, 0] for i in range(n)])
        c = self.compiled
        values = [np.asarray(v, dtype=float) for v in self._arguments(bound)]
        guess = self._guess()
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
            xr, okr, it = _newton(c, reduced, guess, int(np.prod(sub)))
            if not np.all(okr):
                continue
            x = np.broadcast_to(xr.reshape(sub + (n,)), shape + (n,))
            lin = self._verify(x, values, shape, it)
            if lin is not None:
                return lin
        N = int(np.prod(shape))
        flat = [np.broadcast_to(v, shape).reshape(-1) for v in values]
        x, ok, it = _newton(c, flat, guess, N)
        x = x.reshape(shape + (n,))
        lin = self._evaluate(x, values, shape, ok.reshape(shape), it)
        return lin

    def _evaluate(self, x: Array, values: list[Array], shape: tuple[int, ...],
                  found: NDArray[np.bool_], iterations: int) -> Linearisation:
        c = self.compiled
        n = self.n_states
        args = [x[..., i] for i in range(n)] + list(values) + [0.0]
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
        c = self.compiled
        n = self.n_states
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
        """The equilibrium at every point held in ``params`` (see :meth:`linearise`)."""
        lin = self.linearise(params)
        return Equilibrium(lin.x, lin.found, lin.iterations)

    def state_matrices(self, params: GearParameters) -> tuple[Array, Array]:
        """A (…, n, n) and B (…, n, 1) at the equilibrium; NaN where none was found."""
        if self.closed is not None:
            return closed_form.MATRICES[self.closed](params)
        lin = self.linearise(params)
        return lin.matrix(), lin.input_matrix()

    def characteristic_columns(self, params: GearParameters) -> list[Any]:
        """Coefficients of det(sI − A), highest power first (leading 1), one array each.

        Closed form for the thesis models; otherwise from the symbolic
        characteristic polynomial in A's entries when the model has one
        (evaluated on the entries as computed, contiguous arrays), or the
        Faddeev–LeVerrier recurrence on A.
        """
        if self.closed is not None:
            return closed_form.characteristic_columns(self.closed, params)
        lin = self.linearise(params)
        c = self.compiled
        n = self.n_states
        if c.charpoly is not None:
            with np.errstate(all="ignore"):
                cols = c.charpoly(*(lin.jacobian[i * n + j] for i, j in c.charpoly_entries))
            return [np.ones(lin.shape)] + [np.broadcast_to(np.asarray(v, dtype=float), lin.shape)
                                            for v in cols]
        from lagesh.models.charpoly import faddeev_leverrier

        coeffs = faddeev_leverrier(lin.matrix())[0]
        return [coeffs[..., k] for k in range(n + 1)]

    # -- the equations themselves ----------------------------------------------------
    def rhs(self, params: GearParameters) -> Rhs:
        """f(t, x, M) on numpy arrays: x (n,) or (n, k), parameters broadcasting with it."""
        c = self.compiled
        args = self._arguments(params)

        def f(t: float, x: Array, moment: float | Array = 0.0) -> Array:
            with np.errstate(all="ignore"):
                out = c.rhs(*x, *args, moment)
            return np.stack(np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in out]))

        return f

    def scalar_rhs(self, params: GearParameters) -> Rhs:
        """f(t, x, M) for one operating point and one state x of shape (n,), on floats."""
        c = self.compiled
        args = [float(v) for v in self._arguments(params)]
        fn = c.rhs_scalar

        def f(t: float, x: Array, moment: float | Array = 0.0) -> Array:
            # Python floats: math's functions take them about twice as fast as numpy scalars.
            return np.array(fn(*np.asarray(x, dtype=float).tolist(), *args, float(moment)))

        return f


def _stack(entries: Iterable[Any], lead: tuple[int, ...], tail: tuple[int, ...]) -> Array:
    """Generated entries (arrays or Python numbers), each of shape ``lead``, as one array
    of shape ``lead + tail``."""
    flat = [np.broadcast_to(np.asarray(v, dtype=float), lead) for v in entries]
    return np.stack(flat, axis=-1).reshape(lead + tail)


def _newton(c: CompiledModel, values: list[Array], guess: Array,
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
            J = _stack(c.jacobian(*xa.T, *vals, 0.0), (active.size,), (n, n))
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
        J = _stack(c.jacobian(*x.T, *values, 0.0), (x.shape[0],), (n, n))
        scale = np.einsum("kij,kj->ki", np.abs(J), 1 + np.abs(x))
    return np.all(np.isfinite(F) & (np.abs(F) <= NEWTON_FTOL * np.maximum(scale, 1e-300)),
                  axis=1)

