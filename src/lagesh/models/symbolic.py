"""A model file's equations as sympy, and the vectorised numerics generated from them.

:func:`compile_model` parses every expression of a :class:`ModelSource`
(through :mod:`lagesh.models.expressions`: parsed, never executed),
substitutes the definitions, checks that every parameter, definition and
the input is used, and derives the exact Jacobian ∂f/∂x and input column
∂f/∂M symbolically. Numpy functions that broadcast over whole grids are
generated from them, plus a ``math`` version of f for one state at a time
(what an ODE solver calls; several times cheaper than numpy on scalars).
Small models go through :func:`sympy.lambdify` (``cse=True``: shared
subexpressions once); large ones (more than :data:`LAMBDIFY_MAX_STATES`
states or :data:`LAMBDIFY_MAX_TREE` nodes) through LaGeSh's own printer of
the expression DAG (a shared node is computed once), which costs time in
proportion to the DAG, not to the tree sympy's printer walks.

The generated code is LaGeSh's own: it is printed from expression trees
that only the whitelist could build, so no text of the file reaches it, and
every symbol is printed under a name of its own (``_a0``, ``_a1``, …), so no
name of the file can shadow a function of the generated code.

Compiling is bounded before each expensive step: every
definition and equation at most :data:`MAX_TREE` nodes as a tree (with the
definitions substituted; counted on the DAG, so counting is cheap), all of
them and the Jacobian at most :data:`MAX_TOTAL_TREE`, and a time budget
(:data:`COMPILE_SECONDS`) checked between steps. An expression that is
infinite, undefined or complex wherever sympy can tell (``1/0``,
``log(0)``, ``sqrt(-1)``), or whose f or Jacobian is not finite and real at
the defaults (the states at the file's ``[equilibrium]`` guess, else 0), is
refused. Every failure is one :class:`ModelFileError` naming the file and
the key. :func:`iter_compile_model` is the same compile as a generator that
yields the fraction done between steps (closing it cancels).

The characteristic polynomial det(sI − J) is also derived symbolically, in
terms of J's entries that are not constant (Berkowitz's division-free
algorithm on the structurally sparse matrix), so that a whole map's
coefficients are a few hundred array operations rather than a batch of
matrix products — only for small models (at most :data:`CHARPOLY_MAX_STATES`
states, and at most :data:`CHARPOLY_MAX_TERMS` terms in the expansion of the
determinant of J's structure, decided before it is computed); otherwise the
numeric path computes it from the evaluated J.
"""

from __future__ import annotations

import io
import math
import re
import threading
import time
import tokenize
from collections.abc import Callable, Generator, Iterable, Sequence
from dataclasses import dataclass, field
from functools import reduce
from typing import Any, ClassVar

import numpy as np
import sympy as sp
from numpy.typing import NDArray
from sympy.core.function import ArgumentIndexError
from sympy.functions.elementary.piecewise import ExprCondPair
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from lagesh.models.expressions import ExpressionError, parse_expression
from lagesh.models.modelfile import ModelFileError, ModelSource

Array = NDArray[np.float64]
#: Largest symbolic characteristic polynomial kept (operations after CSE); beyond it the
#: coefficients are computed numerically from the Jacobian.
MAX_CHARPOLY_OPS = 20_000
#: The symbolic characteristic polynomial is attempted only up to this many states ...
CHARPOLY_MAX_STATES = 7
#: ... and this many terms of det(sI − J) expanded over J's structure (the permanent of
#: its non-zero pattern with the diagonal; dst7 has 50): decided before Berkowitz runs.
CHARPOLY_MAX_TERMS = 120
#: Largest tree (nodes, with the definitions substituted) of one definition or equation.
MAX_TREE = 100_000
#: Largest tree of all the equations and the Jacobian's entries together.
MAX_TOTAL_TREE = 400_000
#: Time budget of one compile (seconds of CPU time of the compiling thread), checked
#: between its steps.
COMPILE_SECONDS = 8.0
#: Models up to this size are printed by sympy.lambdify (with CSE); larger ones by the
#: DAG printer of this module.
LAMBDIFY_MAX_STATES = 8
LAMBDIFY_MAX_TREE = 20_000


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
    jacobian_expressions: tuple[sp.Expr, ...] = field(default=(), repr=False)  #: row by row
    small: bool = True  #: generated by sympy.lambdify (else by the DAG printer)
    _scalar_jacobian: Callable[..., tuple[float, ...]] | None = field(default=None, repr=False)
    _parameter_columns: dict[Any, Callable[..., tuple[float, ...]]] = field(
        default_factory=dict, repr=False)

    def _args(self) -> list[sp.Symbol]:
        syms = [sp.Symbol(s, real=True) for s in (*self.states, *self.parameters)]
        return syms + [sp.Symbol(self.input or "_no_input", real=True)]

    def _jacobian_entries(self) -> list[sp.Expr]:
        if self.jacobian_expressions:
            return list(self.jacobian_expressions)
        F = sp.Matrix([self.expressions[s] for s in self.states])
        return list(F.jacobian([sp.Symbol(s, real=True) for s in self.states]))

    def _columns(self, names: Sequence[str]) -> list[list[sp.Expr]]:
        """∂f/∂(each parameter of ``names``), once per node of the DAG (see :class:`_Dag`)."""
        dag = _Dag([sp.Symbol(nm, real=True) for nm in names])
        return [[dag.derivative(self.expressions[s], k) for s in self.states]
                for k in range(len(names))]

    @property
    def jacobian_scalar(self) -> Callable[..., tuple[float, ...]]:
        """∂f/∂x on floats (math), n·n entries row by row — for variational equations."""
        if self._scalar_jacobian is None:
            self._scalar_jacobian = generate(self._args(), self._jacobian_entries(), "math",
                                            small=self.small)
        return self._scalar_jacobian

    def flow_parts(self, names: tuple[str, ...]) -> Callable[..., tuple[float, ...]]:
        """f, ∂f/∂x (row by row) and ∂f/∂p for each parameter of ``names``, in one call on
        floats (math, shared subexpressions computed once) — the variational equations'
        right-hand side costs one call a step."""
        key = ("flow",) + tuple(names)
        if key not in self._parameter_columns:
            F = [self.expressions[s] for s in self.states]
            cols = self._columns(names)
            exprs = (*F, *self._jacobian_entries(), *(e for c in cols for e in c))
            self._parameter_columns[key] = generate(self._args(), exprs, "math", small=self.small)
        return self._parameter_columns[key]

    def parameter_column(self, name: str) -> Callable[..., tuple[float, ...]]:
        """∂f/∂(parameter ``name``) on floats (math), n entries — for sensitivities."""
        if name not in self._parameter_columns:
            col = self._columns((name,))[0]
            self._parameter_columns[name] = generate(self._args(), tuple(col), "math",
                                                      small=self.small)
        return self._parameter_columns[name]


def _symbol(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


class _Clock:
    """The time budget of one compile: :meth:`check` between steps. It counts the CPU time
    of the thread(s) running the compile, so that a machine busy with other work does not
    refuse a model that fits."""

    def __init__(self, source: ModelSource, budget: float | None) -> None:
        self.source = source
        self.budget = COMPILE_SECONDS if budget is None else float(budget)
        self.used = 0.0
        self.thread = threading.get_ident()
        self.last = time.thread_time()

    def check(self, what: str) -> None:
        now, thread = time.thread_time(), threading.get_ident()
        if thread == self.thread:
            self.used += now - self.last
        self.thread, self.last = thread, now
        if self.used > self.budget or self.budget <= 0:
            raise ModelFileError(f"{self.source.where(what)}: compiling took longer than "
                                 f"{self.budget:g} s; the model is too large or its "
                                 "expressions too complex")


def compile_model(source: ModelSource, budget: float | None = None) -> CompiledModel:
    """Parse, check and compile a model (see the module doc); :func:`iter_compile_model`
    run to its end. ``budget``: seconds (default :data:`COMPILE_SECONDS`)."""
    steps = iter_compile_model(source, budget)
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value  # type: ignore[no-any-return]


def iter_compile_model(source: ModelSource,
                       budget: float | None = None) -> Generator[float, None, CompiledModel]:
    """:func:`compile_model` step by step: yields the fraction done (0…1) between steps and
    returns the :class:`CompiledModel`. Closing the generator cancels the compile."""
    where = ["[equations]"]  # the key being worked on, for an error from deep inside
    try:
        return (yield from _compile_steps(source, _Clock(source, budget), where))
    except (ModelFileError, GeneratorExit):
        raise
    except ExpressionError as exc:
        raise ModelFileError(f"{source.where(where[0])}: {exc}") from None
    except RecursionError:
        raise ModelFileError(f"{source.where(where[0])}: nested too deeply to be "
                             "compiled") from None
    except MemoryError:
        raise ModelFileError(f"{source.where(where[0])}: too large to be compiled") from None
    except Exception as exc:  # noqa: BLE001 — whatever sympy, the printer or the code raised
        raise ModelFileError(f"{source.where(where[0])}: cannot be compiled "
                             f"({type(exc).__name__}: {exc})") from None


def _compile_steps(source: ModelSource, clock: _Clock,
                   where: list[str]) -> Generator[float, None, CompiledModel]:
    x = [_symbol(s) for s in source.states]
    p = [_symbol(q.name) for q in source.parameters]
    u = _symbol(source.input) if source.input else sp.Symbol("_no_input", real=True)
    n = len(x)
    names: dict[str, sp.Expr] = {s.name: s for s in (*x, *p)}
    if source.input:
        names[source.input] = u
    dag = _Dag(x)
    keys = len(source.definitions) + len(source.equations)
    done = 0
    used_definitions: dict[str, sp.Expr] = {}
    for name, text in source.definitions:
        where[0] = f"[definitions] {name}"
        clock.check(where[0])
        expr = _parse(source, where[0], text, names, condition=True)
        dag.check(source, where[0], expr)
        used_definitions[name] = names[name] = expr
        done += 1
        yield 0.3 * done / keys
    f = []
    for s, text in source.equations:
        where[0] = f"[equations] {s}"
        clock.check(where[0])
        expr = _parse(source, where[0], text, names)
        dag.check(source, where[0], expr)
        f.append(expr)
        done += 1
        yield 0.3 * done / keys
    where[0] = "[equations]"
    total = sum(dag.size(e) for e in f)
    if total > MAX_TOTAL_TREE:
        raise ModelFileError(f"{source.where('[equations]')}: {total:,} nodes in all (with the "
                             f"definitions substituted); allowed: at most {MAX_TOTAL_TREE:,}")
    _check_used(source, f, x, p, u, used_definitions)
    J: list[sp.Expr] = []
    for i, (s, fi) in enumerate(zip(source.states, f)):
        where[0] = f"[equations] {s}"
        clock.check(f"{where[0]} (its derivatives)")
        row = dag.gradient(fi, clock, f"{where[0]} (its derivatives)")
        for j, entry in enumerate(row):
            dag.check(source, f"{where[0]} (its derivative by {source.states[j]})", entry)
        total += sum(dag.size(e) for e in row)
        if total > MAX_TOTAL_TREE:
            raise ModelFileError(f"{source.where(where[0])}: the Jacobian has more than "
                                 f"{MAX_TOTAL_TREE:,} nodes; allowed: at most {MAX_TOTAL_TREE:,}")
        J.extend(row)
        yield 0.3 + 0.3 * (i + 1) / n
    where[0] = "[model] input"
    by_input = _Dag([u])
    b = [by_input.gradient(fi)[0] for fi in f] if source.input else [sp.S.Zero] * n
    args = [*x, *p, u]
    small = n <= LAMBDIFY_MAX_STATES and total <= LAMBDIFY_MAX_TREE
    parts: list[Callable[..., Any]] = []
    for what, exprs, modules in (("f", f, "numpy"), ("the Jacobian", J, "numpy"),
                                 ("the input column", b, "numpy"), ("f", f, "math")):
        where[0] = f"[equations] ({what}, generated code)"
        clock.check(where[0])
        parts.append(generate(args, exprs, modules, small=small))
        yield 0.6 + 0.075 * len(parts)
    rhs, jac, col, rhs_scalar = parts
    where[0] = "[equations]"
    _check_at_defaults(source, rhs, jac, col, rhs_scalar)
    yield 0.92
    sparsity = np.array([[J[i * n + j] != 0 for j in range(n)] for i in range(n)])
    coordinates = {}
    for s, expr in zip(source.states, f):
        if expr.is_Symbol and str(expr) in source.states and str(expr) != s:
            coordinates[s] = str(expr)
    compiled = CompiledModel(source.states, tuple(q.name for q in source.parameters),
                             source.input, rhs, jac, col, rhs_scalar, sparsity, coordinates,
                             expressions={s: e for s, e in zip(source.states, f)},
                             jacobian_expressions=tuple(J), small=small)
    where[0] = "[equations] (characteristic polynomial)"
    clock.check(where[0])
    _attach_charpoly(compiled, sp.Matrix(n, n, J), x)
    yield 1.0
    return compiled


def _parse(source: ModelSource, key: str, text: str, names: dict[str, sp.Expr],
           condition: bool = False) -> sp.Expr:
    try:
        return parse_expression(text, names, condition=condition)
    except ExpressionError as exc:
        raise ModelFileError(f"{source.where(key)}: {exc}") from None


class _Dag:
    """Facts about sympy expressions, computed once per node of their DAG (a definition
    used k times is visited once): the size of the tree, the states it contains, and
    whether it holds an infinite, undefined or complex number."""

    def __init__(self, states: Sequence[sp.Symbol]) -> None:
        self.index = {s: k for k, s in enumerate(states)}
        self.states = list(states)
        self._size: dict[int, int] = {}
        self._states: dict[int, frozenset[int]] = {}
        self._bad: dict[int, str] = {}
        self._derivatives: dict[tuple[int, int], sp.Expr] = {}
        self._keep: list[sp.Basic] = []  # keeps every visited node alive: ids stay unique

    def _visit(self, root: sp.Basic) -> None:
        size, states, bad = self._size, self._states, self._bad
        stack: list[tuple[sp.Basic, bool]] = [(root, False)]
        while stack:
            node, expanded = stack.pop()
            key = id(node)
            if key in size:
                continue
            args = node.args
            if not expanded and args:
                stack.append((node, True))
                stack.extend((a, False) for a in args if id(a) not in size)
                continue
            self._keep.append(node)
            size[key] = 1 + sum(size[id(a)] for a in args)
            own = self.index.get(node) if node.is_Symbol else None
            st = frozenset((own,)) if own is not None else frozenset()
            for a in args:
                st |= states[id(a)]
            states[key] = st
            why = _bad_atom(node)
            if why is None:
                why = next((bad[id(a)] for a in args if id(a) in bad), None)
            if why is not None:
                bad[key] = why

    def size(self, expr: sp.Basic) -> int:
        self._visit(expr)
        return self._size[id(expr)]

    def states_of(self, expr: sp.Basic) -> frozenset[int]:
        self._visit(expr)
        return self._states[id(expr)]

    def check(self, source: ModelSource, key: str, expr: sp.Basic) -> None:
        """Refuses ``expr`` (of ``key``) if its tree is too large or it is not finite/real."""
        size = self.size(expr)
        if size > MAX_TREE:
            shown = f"{size:,}" if size < 10**15 else f"about 1e{int(math.log10(size))}"
            raise ModelFileError(f"{source.where(key)}: {shown} nodes with the definitions "
                                 f"substituted; allowed: at most {MAX_TREE:,} (definitions "
                                 "nested too deeply, or too large)")
        why = self._bad.get(id(expr))
        if why is not None:
            raise ModelFileError(f"{source.where(key)}: {why}; allowed: finite, real values only")

    def gradient(self, f: sp.Expr, clock: _Clock | None = None, what: str = "") -> list[sp.Expr]:
        """∂f/∂x_j for every state (see :meth:`derivative`)."""
        return [self.derivative(f, j, clock, what) for j in range(len(self.states))]

    def derivative(self, f: sp.Expr, j: int, clock: _Clock | None = None,
                   what: str = "") -> sp.Expr:
        """∂f/∂x_j by sympy's rules for each kind of node, but computed once per node of
        the DAG (sympy's ``diff`` walks the tree: exponential in nested definitions): a
        term that does not contain x_j is skipped unseen, so a 40-state linear model's
        1600 entries are cheap. Gives the same expressions as sympy's ``diff``."""
        memo = self._derivatives
        xj = self.states[j]
        stack = [f]
        count = 0
        while stack:
            node = stack[-1]
            key = (id(node), j)
            if key in memo:
                stack.pop()
                continue
            if j not in self.states_of(node):
                memo[key] = sp.S.Zero
                stack.pop()
                continue
            if node == xj:
                memo[key] = sp.S.One
                stack.pop()
                continue
            kids = self._differentiated_args(node)
            missing = [a for a in kids if (id(a), j) not in memo]
            if missing:
                stack.extend(missing)
                continue
            stack.pop()
            memo[key] = self._rule(node, j, xj)
            self._keep.append(node)
            count += 1
            if clock is not None and count % 500 == 0:
                clock.check(what)
        return memo[(id(f), j)]

    @staticmethod
    def _differentiated_args(node: sp.Basic) -> tuple[sp.Basic, ...]:
        if node.is_Piecewise:
            return tuple(e for e, _ in node.args)
        if node.is_Add or node.is_Mul or node.is_Pow or isinstance(node, sp.Abs) or (
                isinstance(node, sp.Function) and not isinstance(node, sp.sign)):
            return node.args
        return ()

    def _rule(self, node: sp.Basic, j: int, xj: sp.Symbol) -> sp.Expr:
        d = {id(a): self._derivatives[(id(a), j)] for a in self._differentiated_args(node)}
        if node.is_Add:
            return node.func(*[d[id(a)] for a in node.args])
        if node.is_Mul:
            args = list(node.args)
            terms = []
            for i, a in enumerate(args):
                da = d[id(a)]
                if da:
                    terms.append(reduce(lambda x, y: x * y, args[:i] + [da] + args[i + 1:],
                                        sp.S.One))
            return sp.Add.fromiter(terms)
        if node.is_Pow:
            base, exponent = node.args
            return node * (d[id(exponent)] * sp.log(base) + d[id(base)] * exponent / base)
        if node.is_Piecewise:
            return node.func(*[(d[id(e)], c) for e, c in node.args])
        if isinstance(node, sp.Abs):
            arg = node.args[0]
            if arg.is_extended_real:
                return d[id(arg)] * sp.sign(sp.conjugate(arg))
            return node.diff(xj)
        if isinstance(node, sp.Function) and not isinstance(node, sp.sign):
            terms = []
            for i, a in enumerate(node.args, start=1):
                da = d[id(a)]
                if da.is_zero:
                    continue
                try:
                    df = node.fdiff(i)
                except ArgumentIndexError:
                    df = sp.Function.fdiff(node, i)
                terms.append(df * da)
            return sp.Add(*terms)
        return node.diff(xj)  # anything else: sympy's own rule


def _bad_atom(node: sp.Basic) -> str | None:
    if node is sp.zoo or node is sp.oo or node is sp.S.NegativeInfinity:
        return "infinite (a division by zero, log(0) or the like)"
    if node is sp.nan:
        return "not a number (e.g. 0*log(0), 0/0)"
    if node is sp.I:
        return "complex (e.g. sqrt(-1), log(-1))"
    if node.is_Pow and node.args[0].is_Number and node.args[0] < 0 and node.args[1].is_Number \
            and not node.args[1].is_Integer:
        return "complex (a negative number to a fractional power)"
    return None


def _check_used(source: ModelSource, f: Sequence[sp.Expr], x: Sequence[sp.Symbol],
                p: Sequence[sp.Symbol], u: sp.Symbol, definitions: dict[str, sp.Expr]) -> None:
    # The free symbols of each node once (a definition used many times is seen once).
    free: set[sp.Basic] = set()
    seen: set[int] = set()
    stack: list[sp.Basic] = list(f)
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if node.is_Symbol:
            free.add(node)
        stack.extend(a for a in node.args if id(a) not in seen)
    unused = [s.name for s in p if s not in free]
    if unused:
        raise ModelFileError(f"{source.where(f'[parameters] {unused[0]}')}: not used by any "
                             "equation; remove it (or use it), so that no input does nothing")
    if source.input and u not in free:
        raise ModelFileError(f"{source.where('[model] input')}: {source.input} is not used by "
                             "any equation")
    for name in definitions:
        # A definition is used when a later definition or an equation names it.
        later = [t for n, t in source.definitions[list(definitions).index(name) + 1:]]
        if not any(_names_in(t) & {name} for t in later + [t for _, t in source.equations]):
            raise ModelFileError(f"{source.where(f'[definitions] {name}')}: not used by any "
                                 "equation or later definition")


def _names_in(text: str) -> set[str]:
    import ast

    return {n.id for n in ast.walk(ast.parse(text.strip(), mode="eval")) if isinstance(n, ast.Name)}


def _check_at_defaults(source: ModelSource, rhs: Callable[..., Any], jac: Callable[..., Any],
                       col: Callable[..., Any], rhs_scalar: Callable[..., Any]) -> None:
    """f, its Jacobian and input column must be finite and real at the defaults, with the
    states at the file's [equilibrium] guess (else 0) and the input 0."""
    states = list(source.states)
    guess = dict(source.equilibrium)
    args = [guess.get(s, 0.0) for s in states] + [q.default for q in source.parameters] + [0.0]
    arrays = [np.asarray(a, dtype=float) for a in args]
    at = "at the defaults" + (" and the [equilibrium] guess" if guess else "")
    n = len(states)
    with np.errstate(all="ignore"):
        for values, name in ((rhs(*arrays), lambda k: f"[equations] {states[k]}"),
                             (jac(*arrays), lambda k: f"[equations] {states[k // n]} (its "
                                                    f"derivative by {states[k % n]})"),
                             (col(*arrays), lambda k: f"[equations] {states[k]} (its "
                                                    f"derivative by {source.input})")):
            for k, v in enumerate(values):
                a = np.asarray(v)
                if np.iscomplexobj(a) and np.any(a.imag != 0):
                    raise ModelFileError(f"{source.where(name(k))}: complex {at}; allowed: "
                                         "real values only")
                if not np.all(np.isfinite(a.real.astype(float))):
                    raise ModelFileError(f"{source.where(name(k))}: not finite {at} "
                                         f"({complex(a.ravel()[0]).real!r}); allowed: finite "
                                         "values")
    try:
        scalar = rhs_scalar(*[float(a) for a in args])
    except (ValueError, ArithmeticError) as exc:
        raise ModelFileError(f"{source.where('[equations]')}: cannot be evaluated {at} "
                             f"({exc}); allowed: finite, real values") from None
    for k, v in enumerate(scalar):
        if isinstance(v, complex) or not math.isfinite(v):
            raise ModelFileError(f"{source.where(f'[equations] {states[k]}')}: not finite and "
                                 f"real {at}; allowed: finite, real values")


# --- generated code ---------------------------------------------------------------------


def generate(args: Sequence[sp.Symbol], exprs: Iterable[sp.Expr], modules: str = "numpy",
             small: bool | None = None, *, where: bool = False) -> Callable[..., Any]:
    """A function of ``args`` returning the list of ``exprs``, on numpy arrays (broadcasting)
    or floats (``modules="math"``). Every argument is printed as ``_a<k>``. Small
    expression sets go through :func:`sympy.lambdify` with CSE; large ones (``small``
    False, or by their size) through :class:`_DagPrinter`. ``where`` (numpy only): every
    Piecewise printed as nested ``numpy.where`` instead of ``select`` — the same values,
    several times cheaper on short arrays (the DAG printer always prints ``where``)."""
    exprs = list(exprs)
    names = {a: f"_a{k}" for k, a in enumerate(args)}
    if small is None:
        dag = _Dag([])
        small = sum(dag.size(e) for e in exprs) <= LAMBDIFY_MAX_TREE
    if not small:
        try:
            return _DagPrinter(names, modules).function(exprs)
        except _Unsupported:
            pass
    printer = ((_NamedWherePrinter if where else _NamedNumPyPrinter) if modules == "numpy"
               else _NamedPythonPrinter)(
        {"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True,
         "user_functions": {}})
    printer.arg_names = names
    fn = sp.lambdify([sp.Symbol(nm) for nm in names.values()],
                     exprs if modules == "numpy" else tuple(exprs), modules=modules,
                     printer=printer, cse=small)
    return fn  # type: ignore[no-any-return]


class _NamedNumPyPrinter(NumPyPrinter):
    arg_names: ClassVar[dict[sp.Basic, str]] = {}  # set on each instance

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        name = self.arg_names.get(expr)
        return name if name is not None else super()._print_Symbol(expr)


class _NamedWherePrinter(_NamedNumPyPrinter):
    """:class:`_NamedNumPyPrinter` with every Piecewise as nested ``where`` (a condition
    that is true everywhere ends the chain; without one, nan where no condition holds)."""

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        pieces = list(expr.args)
        out = (self._print(pieces.pop().expr) if pieces[-1].cond == sp.true
               else self._module_format("numpy.nan"))
        fn = self._module_format("numpy.where")
        for piece in reversed(pieces):
            out = f"{fn}({self._print(piece.cond)}, {self._print(piece.expr)}, {out})"
        return out


class _NamedPythonPrinter(PythonCodePrinter):
    arg_names: ClassVar[dict[sp.Basic, str]] = {}  # set on each instance

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        name = self.arg_names.get(expr)
        return name if name is not None else super()._print_Symbol(expr)


class _Unsupported(Exception):
    """A node the DAG printer does not print (sympy's printer is used instead)."""


def _sign_float(x: float) -> float:
    return math.copysign(1.0, x) if x else 0.0 * x


_NUMPY_FUNCTIONS = {
    sp.sin: np.sin, sp.cos: np.cos, sp.tan: np.tan, sp.asin: np.arcsin, sp.acos: np.arccos,
    sp.atan: np.arctan, sp.atan2: np.arctan2, sp.sinh: np.sinh, sp.cosh: np.cosh,
    sp.tanh: np.tanh, sp.exp: np.exp, sp.log: np.log, sp.Abs: np.abs, sp.sign: np.sign,
}
_MATH_FUNCTIONS = {
    sp.sin: math.sin, sp.cos: math.cos, sp.tan: math.tan, sp.asin: math.asin,
    sp.acos: math.acos, sp.atan: math.atan, sp.atan2: math.atan2, sp.sinh: math.sinh,
    sp.cosh: math.cosh, sp.tanh: math.tanh, sp.exp: math.exp, sp.log: math.log, sp.Abs: abs,
    sp.sign: _sign_float,
}
_RELATIONS = {sp.Lt: "<", sp.Le: "<=", sp.Gt: ">", sp.Ge: ">=", sp.Eq: "==", sp.Ne: "!="}
#: Deepest nesting of one printed line: deeper subexpressions get a name of their own
#: (Python's compiler refuses very deep nesting).
_MAX_INLINE_DEPTH = 40


def postorder(roots: Iterable[Any], leaf: Callable[[Any], bool] = lambda node: False
              ) -> list[Any]:
    """Every node of the expressions ``roots`` once (a DAG: a shared node is one node),
    its arguments before it; the arguments of a ``leaf`` node are not visited."""
    order: list[Any] = []
    seen: set[int] = set()
    for root in roots:
        stack: list[tuple[Any, bool]] = [(root, False)]
        while stack:
            node, expanded = stack.pop()
            if expanded:
                order.append(node)
                continue
            if id(node) in seen:
                continue
            seen.add(id(node))
            stack.append((node, True))
            if not leaf(node):
                stack.extend((a, False) for a in node.args if id(a) not in seen)
    return order


#: The names generated code may contain: its own keywords, the arguments (``_a<k>``), the
#: shared subexpressions (``_t<k>``) and the functions of its namespace (``_f_<name>``).
_GENERATED_KEYWORDS = {"def", "return", "_generated", "True", "False", "and", "or", "not",
                       "if", "else"}
_GENERATED_NAME = re.compile(r"_a\d+|_t\d+|_f_[A-Za-z0-9]+")


def check_generated(source: str) -> None:
    """Refuse generated source that holds anything but the printer's own vocabulary.

    The printer builds its code from sympy trees that only the expression whitelist
    could build, printing numbers as ``repr`` of int or float and names as ``_a<k>``:
    no text of a model file can reach it. This check makes that a property of what is
    compiled, not of the printer's correctness: every name token must be one of the
    generated names or keywords, and no string, attribute access (``.`` outside a
    number) or other token may appear. Raises :class:`ModelFileError` otherwise."""
    allowed_ops = set("()[],:=+-*/<>!") | {"**", "<=", ">=", "==", "!="}
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    except (tokenize.TokenError, SyntaxError) as exc:  # pragma: no cover — printer bug
        raise ModelFileError(f"generated code does not tokenize ({exc})") from None
    for tok in tokens:
        kind, text = tok.type, tok.string
        if kind in (tokenize.NEWLINE, tokenize.NL, tokenize.INDENT, tokenize.DEDENT,
                    tokenize.ENDMARKER, tokenize.NUMBER):
            continue
        if kind == tokenize.NAME and (text in _GENERATED_KEYWORDS
                                      or _GENERATED_NAME.fullmatch(text)):
            continue
        if kind == tokenize.OP and text in allowed_ops:
            continue
        raise ModelFileError(f"generated code holds {text[:20]!r}, which the printer never "
                             "writes; refused (a LaGeSh bug, please report it)")


class _DagPrinter:
    """Python source for a list of expressions, printed from their DAG: every node that is
    used more than once (or nested deeply) is computed once, into a variable ``_t<k>``.
    Time and code grow with the DAG, not the tree."""

    def __init__(self, names: dict[sp.Basic, str], modules: str) -> None:
        self.names = names
        self.numpy = modules == "numpy"
        table = _NUMPY_FUNCTIONS if self.numpy else _MATH_FUNCTIONS
        self.functions = {f: f"_f_{f.__name__}" for f in table}
        self.namespace: dict[str, Any] = {f"_f_{f.__name__}": fn for f, fn in table.items()}
        self.namespace.update(_f_where=np.where, _f_and=np.logical_and, _f_or=np.logical_or,
                              _f_not=np.logical_not, _f_sqrt=np.sqrt if self.numpy else math.sqrt,
                              _f_nan=math.nan)

    def function(self, exprs: Sequence[sp.Expr]) -> Callable[..., Any]:
        order = postorder(exprs, self._leaf)
        refs: dict[int, int] = {}
        for node in (*exprs, *(a for n in order if not self._leaf(n) for a in n.args)):
            refs[id(node)] = refs.get(id(node), 0) + 1
        text: dict[int, tuple[str, int]] = {}  # node → (its code, its nesting depth)
        lines: list[str] = []
        for node in order:
            code, depth = self._code(node, text)
            if not self._leaf(node) and not isinstance(node, ExprCondPair) and (refs.get(id(node), 0) > 1 or depth > _MAX_INLINE_DEPTH):
                name = f"_t{len(lines)}"
                lines.append(f"    {name} = {code}")
                code, depth = name, 0
            text[id(node)] = (code, depth)
        body = ", ".join(text[id(e)][0] for e in exprs)
        source = (f"def _generated({', '.join(self.names.values())}):\n" + "\n".join(lines)
                  + ("\n" if lines else "") + f"    return [{body}]\n")
        check_generated(source)
        namespace = dict(self.namespace)
        exec(compile(source, "<lagesh generated>", "exec"), namespace)  # noqa: S102 — checked
        fn = namespace["_generated"]
        fn.source = source
        return fn  # type: ignore[no-any-return]

    def _leaf(self, node: sp.Basic) -> bool:
        return node.is_Atom or node in self.names

    def _code(self, node: sp.Basic, text: dict[int, tuple[str, int]]) -> tuple[str, int]:
        if node in self.names:
            return self.names[node], 0
        if node.is_Atom:
            return self._atom(node), 0
        if isinstance(node, ExprCondPair):  # printed by its Piecewise
            return "", 1 + max(text[id(a)][1] for a in node.args)
        args = [text[id(a)] for a in node.args] if not node.is_Piecewise else []
        depth = 1 + max((d for _, d in args), default=0)
        code = [c for c, _ in args]
        if node.is_Add:
            return "(" + " + ".join(code) + ")", depth
        if node.is_Mul:
            return "(" + "*".join(code) + ")", depth
        if node.is_Pow:
            exponent = node.args[1]
            if exponent == sp.S.Half:
                return f"_f_sqrt({code[0]})", depth
            if exponent == -sp.S.Half:
                return f"(1/_f_sqrt({code[0]}))", depth
            if exponent == -1:
                return f"(1/{code[0]})", depth
            if exponent.is_Integer:
                return f"({code[0]}**{int(exponent)})", depth
            return f"({code[0]}**{code[1]})", depth
        if node.func in self.functions:
            return f"{self.functions[node.func]}({', '.join(code)})", depth
        if node.is_Relational and node.func in _RELATIONS:
            return f"({code[0]} {_RELATIONS[node.func]} {code[1]})", depth
        if isinstance(node, (sp.And, sp.Or)):
            if self.numpy:
                fn = "_f_and" if isinstance(node, sp.And) else "_f_or"
                out = code[0]
                for c in code[1:]:
                    out = f"{fn}({out}, {c})"
                return out, depth + len(code)
            joiner = " and " if isinstance(node, sp.And) else " or "
            return "(" + joiner.join(code) + ")", depth
        if isinstance(node, sp.Not):
            return (f"_f_not({code[0]})" if self.numpy else f"(not {code[0]})"), depth
        if node.is_Piecewise:
            pieces = [(text[id(e)], text[id(c)]) for e, c in node.args]
            depth = 1 + max(max(d1, d2) for (_, d1), (_, d2) in pieces) + len(pieces)
            out = "_f_nan"
            for (e, _), (c, _) in reversed(pieces):
                if c == "True":
                    out = e
                elif self.numpy:
                    out = f"_f_where({c}, {e}, {out})"
                else:
                    out = f"({e} if {c} else {out})"
            return out, depth
        raise _Unsupported(type(node).__name__)

    def _atom(self, node: sp.Basic) -> str:
        if node is sp.true:
            return "True"
        if node is sp.false:
            return "False"
        if node.is_Integer and abs(int(node)) < 2**53:
            return repr(int(node))
        if node.is_number and node.is_real:
            return repr(float(node))
        raise _Unsupported(type(node).__name__)


def _permanent(pattern: NDArray[np.bool_]) -> int:
    """The permanent of a 0/1 matrix (Ryser's formula): how many terms det expands to."""
    n = pattern.shape[0]
    rows = [[j for j in range(n) if pattern[i, j]] for i in range(n)]
    total = 0
    for subset in range(1, 1 << n):
        product = 1
        for row in rows:
            product *= sum(1 for j in row if subset >> j & 1)
            if not product:
                break
        total += (-1) ** (n - subset.bit_count()) * product
    return total


def _attach_charpoly(compiled: CompiledModel, J: sp.Matrix, x: Sequence[sp.Symbol]) -> None:
    """det(sI − J) in terms of J's non-constant entries, if that stays small (decided
    before it is computed: see :data:`CHARPOLY_MAX_STATES`, :data:`CHARPOLY_MAX_TERMS`)."""
    n = len(x)
    if n > CHARPOLY_MAX_STATES:
        return
    if _permanent(compiled.jacobian_sparsity | np.eye(n, dtype=bool)) > CHARPOLY_MAX_TERMS:
        return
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
