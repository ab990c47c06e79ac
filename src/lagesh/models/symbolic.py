"""A model file's equations as sympy, and the vectorised numerics generated from them.

:func:`compile_model` parses every expression of a :class:`ModelSource`
(through :mod:`lagesh.models.expressions`: parsed, never executed),
substitutes the definitions, checks that every parameter, definition and
the input is used, and derives the exact Jacobian ∂f/∂x and input column
∂f/∂M symbolically. :func:`sympy.lambdify` turns them into numpy functions
that broadcast over whole grids (``cse=True``: shared subexpressions once),
plus a ``math`` version of f for one state at a time (what an ODE solver
calls; several times cheaper than numpy on scalars).

The generated code is LaGeSh's own: sympy prints it from expression trees
that only the whitelist could build, so no text of the file reaches it.

The characteristic polynomial det(sI − J) is also derived symbolically, in
terms of J's entries that are not constant (Berkowitz's division-free
algorithm on the structurally sparse matrix), so that a whole map's
coefficients are a few hundred array operations rather than a batch of
matrix products — when it stays small; otherwise (large dense models) the
numeric path computes it from the evaluated J.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from lagesh.models.expressions import ExpressionError, parse_expression
from lagesh.models.modelfile import ModelFileError, ModelSource

Array = NDArray[np.float64]
#: Largest symbolic characteristic polynomial kept (operations after CSE); beyond it the
#: coefficients are computed numerically from the Jacobian.
MAX_CHARPOLY_OPS = 20_000


@dataclass
class CompiledModel:
    """Vectorised numerics of one model (see the module doc). Arguments are always
    (states…, parameters…, input) in the model's order, as arrays that broadcast."""

    states: tuple[str, ...]
    parameters: tuple[str, ...]
    input: str | None
    rhs: Callable[..., list[Any]]  #: f(x…, p…, u) → n entries
    jacobian: Callable[..., list[Any]]  #: ∂f/∂x (x…, p…, u) → n·n entries, row by row
    input_column: Callable[..., list[Any]]  #: ∂f/∂u (x…, p…, u) → n entries
    rhs_scalar: Callable[..., tuple[float, ...]]  #: f on floats (math), for ODE solvers
    jacobian_sparsity: NDArray[np.bool_]  #: (n, n) entries that are not identically 0
    coordinates: dict[str, str]  #: coordinate → its rate (from equations q' = dq)
    charpoly: Callable[..., list[Any]] | None = None  #: coefficients c_1…c_n from J's entries
    charpoly_entries: tuple[tuple[int, int], ...] = ()  #: the J entries charpoly takes
    expressions: dict[str, sp.Expr] = field(default_factory=dict, repr=False)
    _scalar_jacobian: Callable[..., tuple[float, ...]] | None = field(default=None, repr=False)
    _parameter_columns: dict[Any, Callable[..., tuple[float, ...]]] = field(
        default_factory=dict, repr=False)

    def _args(self) -> list[sp.Symbol]:
        syms = [sp.Symbol(s, real=True) for s in (*self.states, *self.parameters)]
        return syms + [sp.Symbol(self.input or "_no_input", real=True)]

    @property
    def jacobian_scalar(self) -> Callable[..., tuple[float, ...]]:
        """∂f/∂x on floats (math), n·n entries row by row — for variational equations."""
        if self._scalar_jacobian is None:
            F = sp.Matrix([self.expressions[s] for s in self.states])
            J = F.jacobian([sp.Symbol(s, real=True) for s in self.states])
            self._scalar_jacobian = sp.lambdify(self._args(), tuple(J), modules="math", cse=True)
        return self._scalar_jacobian

    def flow_parts(self, names: tuple[str, ...]) -> Callable[..., tuple[float, ...]]:
        """f, ∂f/∂x (row by row) and ∂f/∂p for each parameter of ``names``, in one call on
        floats (math, shared subexpressions computed once) — the variational equations'
        right-hand side costs one call a step."""
        key = ("flow",) + tuple(names)
        if key not in self._parameter_columns:
            F = sp.Matrix([self.expressions[s] for s in self.states])
            J = F.jacobian([sp.Symbol(s, real=True) for s in self.states])
            cols = [F.diff(sp.Symbol(nm, real=True)) for nm in names]
            exprs = (*F, *J, *(e for c in cols for e in c))
            self._parameter_columns[key] = sp.lambdify(self._args(), exprs, modules="math",
                                                       cse=True)
        return self._parameter_columns[key]

    def parameter_column(self, name: str) -> Callable[..., tuple[float, ...]]:
        """∂f/∂(parameter ``name``) on floats (math), n entries — for sensitivities."""
        if name not in self._parameter_columns:
            F = sp.Matrix([self.expressions[s] for s in self.states])
            col = F.diff(sp.Symbol(name, real=True))
            self._parameter_columns[name] = sp.lambdify(self._args(), tuple(col),
                                                        modules="math", cse=True)
        return self._parameter_columns[name]


def _symbol(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def compile_model(source: ModelSource) -> CompiledModel:
    """Parse, check and compile a model (see the module doc)."""
    x = [_symbol(s) for s in source.states]
    p = [_symbol(q.name) for q in source.parameters]
    u = _symbol(source.input) if source.input else sp.Symbol("_no_input", real=True)
    names: dict[str, sp.Expr] = {s.name: s for s in (*x, *p)}
    if source.input:
        names[source.input] = u
    used_definitions: dict[str, sp.Expr] = {}
    for name, text in source.definitions:
        used_definitions[name] = _parse(source, f"[definitions] {name}", text, names)
        names[name] = used_definitions[name]
    f = [_parse(source, f"[equations] {s}", text, names) for s, text in source.equations]
    _check_used(source, f, x, p, u, used_definitions)
    F = sp.Matrix(f)
    J = F.jacobian(x)
    b = F.diff(u)
    args = [*x, *p, u]
    rhs = _lambdify(args, list(F))
    jac = _lambdify(args, list(J))
    col = _lambdify(args, list(b))
    rhs_scalar = sp.lambdify(args, tuple(F), modules="math", cse=True)
    sparsity = np.array([[J[i, j] != 0 for j in range(len(x))] for i in range(len(x))])
    coordinates = {}
    for s, expr in zip(source.states, f):
        if expr.is_Symbol and str(expr) in source.states and str(expr) != s:
            coordinates[s] = str(expr)
    compiled = CompiledModel(source.states, tuple(q.name for q in source.parameters),
                             source.input, rhs, jac, col, rhs_scalar, sparsity, coordinates,
                             expressions={s: e for s, e in zip(source.states, f)})
    _attach_charpoly(compiled, J, x)
    return compiled


def _parse(source: ModelSource, key: str, text: str, names: dict[str, sp.Expr]) -> sp.Expr:
    try:
        return parse_expression(text, names)
    except ExpressionError as exc:
        raise ModelFileError(f"{source.where(key)}: {exc}") from None


def _check_used(source: ModelSource, f: Sequence[sp.Expr], x: Sequence[sp.Symbol],
                p: Sequence[sp.Symbol], u: sp.Symbol, definitions: dict[str, sp.Expr]) -> None:
    free: set[sp.Basic] = set().union(*(e.free_symbols for e in f))
    unused = [s.name for s in p if s not in free]
    if unused:
        raise ModelFileError(f"{source.where(f'[parameters] {unused[0]}')}: not used by any "
                             "equation; remove it (or use it), so that no input does nothing")
    if source.input and u not in free:
        raise ModelFileError(f"{source.where('[model] input')}: {source.input} is not used by "
                             "any equation")
    texts = [t for _, t in source.equations] + [t for _, t in source.definitions]
    for name in definitions:
        # A definition is used when a later definition or an equation names it.
        later = [t for n, t in source.definitions[list(definitions).index(name) + 1:]]
        if not any(_names_in(t) & {name} for t in later + [t for _, t in source.equations]):
            raise ModelFileError(f"{source.where(f'[definitions] {name}')}: not used by any "
                                 "equation or later definition")
    del texts


def _names_in(text: str) -> set[str]:
    import ast

    return {n.id for n in ast.walk(ast.parse(text.strip(), mode="eval")) if isinstance(n, ast.Name)}


def _lambdify(args: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Callable[..., list[Any]]:
    fn = sp.lambdify(args, list(exprs), modules="numpy", cse=True)
    return fn  # type: ignore[no-any-return]


def _attach_charpoly(compiled: CompiledModel, J: sp.Matrix, x: Sequence[sp.Symbol]) -> None:
    """det(sI − J) in terms of J's non-constant entries, if that stays small."""
    n = len(x)
    entries = [(i, j) for i in range(n) for j in range(n) if not J[i, j].is_number]
    symbols = {ij: sp.Symbol(f"_j{ij[0]}_{ij[1]}", real=True) for ij in entries}
    M = sp.Matrix(n, n, lambda i, j: symbols.get((i, j), J[i, j]))
    coeffs = M.charpoly().all_coeffs()[1:]  # Berkowitz; leading 1 dropped
    coeffs = [sp.expand(c) for c in coeffs]
    ops = sum(sp.count_ops(c) for c in coeffs)
    if ops > MAX_CHARPOLY_OPS:
        return
    compiled.charpoly = sp.lambdify([symbols[ij] for ij in entries], coeffs, modules="numpy",
                                    cse=True)
    compiled.charpoly_entries = tuple(entries)
