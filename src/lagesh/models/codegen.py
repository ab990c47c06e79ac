"""Python code generated from a model's sympy expressions, and the check of what is compiled.

:func:`generate` turns a list of expressions into one function of the
arguments ``_a0, _a1, …`` that returns them all, on numpy arrays
(broadcasting) or on floats (``math``). Small expression sets go through
:func:`sympy.lambdify` with CSE; large ones (more than
:data:`LAMBDIFY_MAX_TREE` nodes) through LaGeSh's own printer of the
expression DAG (a shared node is computed once; time in proportion to the
DAG, not to the tree sympy's printer walks). :func:`check_generated`
whitelists the syntax tree of what either printer wrote (the DAG printer's
before it is compiled — the checked tree is what is compiled —, sympy's
before the function it defined is first called); :func:`postorder` is the DAG walk it (and the batched
integrator's hoisting) uses.
"""

from __future__ import annotations

import ast
import inspect
import math
import re
from collections.abc import Callable, Iterable, Sequence
from typing import Any, ClassVar

import numpy as np
import sympy as sp
from sympy.functions.elementary.piecewise import ExprCondPair
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from lagesh.models.expression_dag import ExpressionDag
from lagesh.models.modelfile import ModelFileError

#: Expression sets up to this many nodes (as trees) are printed by sympy.lambdify (with
#: CSE); larger ones by the DAG printer of this module.
LAMBDIFY_MAX_TREE = 20_000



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
        dag = ExpressionDag([])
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
    # sympy compiled the text it printed into this function; its body has not run yet: it
    # is checked before anyone calls it.
    check_generated(inspect.getsource(fn))
    return fn  # type: ignore[no-any-return]


class _NamedSymbols:
    """A printer mixin: every argument symbol printed under its generated name (``_a<k>``)."""

    arg_names: ClassVar[dict[sp.Basic, str]] = {}  # set on each instance

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        name = self.arg_names.get(expr)
        return name if name is not None else super()._print_Symbol(expr)  # type: ignore[misc]


class _NamedNumPyPrinter(_NamedSymbols, NumPyPrinter):
    pass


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


class _NamedPythonPrinter(_NamedSymbols, PythonCodePrinter):
    pass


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


#: Names generated code may hold: the arguments (``_a<k>``), shared subexpressions
#: (``_t<k>``, sympy's CSE ``x<k>``) and the DAG printer's functions (``_f_<name>``) ...
_GENERATED_NAME = re.compile(r"_a\d+|_t\d+|x\d+|_f_[A-Za-z0-9]+")
#: ... and the names sympy's printers write for the whitelisted functions and constants.
_PRINTED_NAMES = frozenset({
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "arcsin", "arccos", "arctan",
    "arctan2", "sinh", "cosh", "tanh", "exp", "log", "abs", "sign", "copysign", "sqrt",
    "select", "where", "less", "less_equal", "greater", "greater_equal", "equal",
    "not_equal", "logical_and", "logical_or", "logical_not", "pi", "e", "nan", "inf"})
_FUNCTION_NAMES = ("_generated", "_lambdifygenerated")
#: The syntax generated code may use: one function of plain arguments, assignments to
#: names, a returned list or tuple of arithmetic, comparisons, boolean logic, conditional
#: expressions and calls of named functions (``default=`` the only keyword: ``select``).
_ALLOWED_NODES = (
    ast.Module, ast.FunctionDef, ast.arguments, ast.arg, ast.Assign, ast.Return, ast.List,
    ast.Tuple, ast.Name, ast.Load, ast.Store, ast.Constant, ast.BinOp, ast.UnaryOp,
    ast.BoolOp, ast.Compare, ast.Call, ast.keyword, ast.IfExp, ast.Add, ast.Sub, ast.Mult,
    ast.Div, ast.Pow, ast.USub, ast.UAdd, ast.Not, ast.And, ast.Or, ast.Lt, ast.LtE, ast.Gt,
    ast.GtE, ast.Eq, ast.NotEq, ast.Attribute)
#: The one attribute printed: numpy's printer writes ``logical_or.reduce((…))``.
_PRINTED_ATTRIBUTES = {("logical_or", "reduce"), ("logical_and", "reduce")}


def check_generated(source: str) -> ast.Module:
    """Refuse generated source unless its syntax tree is made only of what the printers
    write (a whitelist of node types and names, not of text).

    The printers build their code from sympy trees that only the expression whitelist
    could build, naming every argument ``_a<k>``: no text of a model file can reach it.
    This check makes that a property of what is compiled, not of the printers'
    correctness: one function (``_generated`` or ``_lambdifygenerated``) of ``_a<k>``
    arguments; statements only assignments to generated names and one ``return``; no
    attribute (but numpy's ``logical_or.reduce``), subscript, string, lambda, import or
    any other node; every name a
    generated one or a printed function or constant; calls only of such names, with
    ``default`` the only keyword. Returns the checked tree (what is compiled); raises
    :class:`ModelFileError` otherwise."""
    def refuse(what: str) -> ModelFileError:
        return ModelFileError(f"generated code holds {what[:40]}, which LaGeSh's printer never "
                              "writes; refused (a LaGeSh bug, please report it)")

    try:
        tree = ast.parse(source, mode="exec")
    except SyntaxError as exc:  # pragma: no cover — a printer bug
        raise ModelFileError(f"generated code does not parse ({exc.msg})") from None
    if len(tree.body) != 1 or not isinstance(tree.body[0], ast.FunctionDef) \
            or tree.body[0].name not in _FUNCTION_NAMES or tree.body[0].decorator_list \
            or tree.body[0].returns is not None:
        raise refuse("something besides one generated function")
    fn = tree.body[0]
    args = fn.args
    if args.posonlyargs or args.vararg or args.kwonlyargs or args.kwarg or args.defaults \
            or any(not re.fullmatch(r"_a\d+", a.arg) or a.annotation for a in args.args):
        raise refuse("arguments other than _a<k>")
    if not fn.body or not isinstance(fn.body[-1], ast.Return) \
            or not all(isinstance(st, ast.Assign) for st in fn.body[:-1]):
        raise refuse("statements other than assignments and one return")
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            raise refuse(f"a {type(node).__name__} node")
        if isinstance(node, ast.Name) and not (_GENERATED_NAME.fullmatch(node.id)
                                               or node.id in _PRINTED_NAMES):
            raise refuse(f"the name {node.id!r}")
        if isinstance(node, ast.Constant) and type(node.value) not in (int, float, bool):
            raise refuse(f"the constant {node.value!r}")
        if isinstance(node, ast.Attribute) and not (
                isinstance(node.value, ast.Name) and isinstance(node.ctx, ast.Load)
                and (node.value.id, node.attr) in _PRINTED_ATTRIBUTES):
            raise refuse(f"the attribute {node.attr!r}")
        if isinstance(node, ast.Call) and not isinstance(node.func, (ast.Name, ast.Attribute)):
            raise refuse("a call of something other than a name")
        if isinstance(node, ast.keyword) and node.arg != "default":
            raise refuse(f"the keyword {node.arg!r}")
        if isinstance(node, ast.Assign) and not all(
                isinstance(t, ast.Name) and _GENERATED_NAME.fullmatch(t.id)
                and not t.id.startswith("_f_") for t in node.targets):
            raise refuse("an assignment to something other than a generated name")
    return tree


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
        source = self.source(exprs)
        tree = check_generated(source)
        namespace = dict(self.namespace)
        # The checked tree itself is compiled (not the text again): only whitelisted syntax.
        exec(compile(tree, "<lagesh generated>", "exec"), namespace)  # noqa: S102 — checked
        fn = namespace["_generated"]
        fn.source = source
        return fn  # type: ignore[no-any-return]

    def source(self, exprs: Sequence[sp.Expr]) -> str:
        """The text of ``_generated(_a0, …)`` returning ``exprs`` (not yet checked)."""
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
        return (f"def _generated({', '.join(self.names.values())}):\n" + "\n".join(lines)
                + ("\n" if lines else "") + f"    return [{body}]\n")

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
