"""Expressions of a model file: parsed into sympy, never executed.

A model file's expressions are Python-like text (``"(-k_psi*psi + M)/Iz"``).
They are parsed with :func:`ast.parse` and the syntax tree is walked against
a whitelist — numbers, names, ``+ - * / **``, comparisons, and calls of the
functions in :data:`FUNCTIONS` by name with positional arguments — building
sympy objects node by node. Nothing else is accepted: no attribute access
(``().__class__``), no subscripts, no keywords, no other calls
(``__import__('os')``), and the text never reaches ``eval``, ``exec`` or
sympy's own ``sympify``/``parse_expr`` (which evaluate it).

The piecewise functions are written as :class:`sympy.Piecewise` with the
derivative each needs at its kinks: ``clip(x, lo, hi)`` has slope 1 only
strictly inside (lo, hi), so a dead band of zero width (freeplay 0) leaves a
spring its full stiffness, and a band of positive width none at its centre.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping

import sympy as sp

from lagesh.errors import LageshInputError


class ExpressionError(LageshInputError):
    """An expression that is not allowed (the message says what is)."""


def _clip(x: sp.Expr, lo: sp.Expr, hi: sp.Expr) -> sp.Expr:
    return sp.Piecewise((lo, x <= lo), (hi, x >= hi), (x, True))


def _where(cond: sp.Basic, a: sp.Expr, b: sp.Expr) -> sp.Expr:
    if not isinstance(cond, (sp.core.relational.Relational, sp.logic.boolalg.Boolean)):
        raise ExpressionError("where(condition, a, b) needs a comparison as its condition, "
                              "e.g. where(abs(alpha) <= rad(10), a, b)")
    return sp.Piecewise((a, cond), (b, True))


def _sign(x: sp.Expr) -> sp.Expr:
    return sp.Piecewise((1, x > 0), (-1, x < 0), (0, True))


def _min(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    return sp.Piecewise((a, a <= b), (b, True))


def _max(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    return sp.Piecewise((a, a >= b), (b, True))


#: The functions a model file may call: name → (number of arguments, builder).
FUNCTIONS: dict[str, tuple[int, Callable[..., sp.Basic]]] = {
    "sin": (1, sp.sin), "cos": (1, sp.cos), "tan": (1, sp.tan),
    "asin": (1, sp.asin), "acos": (1, sp.acos), "atan": (1, sp.atan), "atan2": (2, sp.atan2),
    "sinh": (1, sp.sinh), "cosh": (1, sp.cosh), "tanh": (1, sp.tanh),
    "exp": (1, sp.exp), "log": (1, sp.log), "sqrt": (1, sp.sqrt),
    "abs": (1, sp.Abs), "sign": (1, _sign), "min": (2, _min), "max": (2, _max),
    "clip": (3, _clip), "where": (3, _where),
    "rad": (1, lambda x: x * sp.pi / 180), "deg": (1, lambda x: x * 180 / sp.pi),
}
#: Names every expression may use besides the model's own symbols.
CONSTANTS: dict[str, sp.Expr] = {"pi": sp.pi}
ALLOWED = ("numbers, the model's names, + - * / **, comparisons < <= > >= == !=, "
           f"the functions {' '.join(FUNCTIONS)}, and pi")

_BINARY = {ast.Add: sp.Add, ast.Sub: lambda a, b: a - b, ast.Mult: sp.Mul,
           ast.Div: lambda a, b: a / b, ast.Pow: sp.Pow}
_COMPARE = {ast.Lt: sp.Lt, ast.LtE: sp.Le, ast.Gt: sp.Gt, ast.GtE: sp.Ge,
            ast.Eq: sp.Eq, ast.NotEq: sp.Ne}
#: Longest expression text accepted (characters) and deepest nesting of its tree.
MAX_LENGTH = 20_000
MAX_DEPTH = 100


def parse_expression(text: object, symbols: Mapping[str, sp.Expr]) -> sp.Expr:
    """The sympy expression of ``text``, built from its syntax tree (see the module doc).

    ``symbols`` maps every name the expression may use to its sympy object.
    Raises :class:`ExpressionError` saying what is wrong and what is allowed.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be a string of text, got {text!r}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression of {len(text):,} characters; allowed: at most "
                              f"{MAX_LENGTH:,}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"syntax error in {text!r} at column {exc.offset}: {exc.msg}") from None
    except RecursionError:
        raise ExpressionError(f"{text!r} is nested too deeply") from None
    return _Builder(symbols).build(tree.body, 0)


class _Builder:
    def __init__(self, symbols: Mapping[str, sp.Expr]) -> None:
        self.symbols = symbols

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise ExpressionError(f"expression nested deeper than {MAX_DEPTH} levels")
        d = depth + 1
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ExpressionError(f"constant {v!r} is not a number; allowed: {ALLOWED}")
            if not math.isfinite(v):
                raise ExpressionError(f"constant {v!r} is not finite")
            return sp.Integer(v) if isinstance(v, int) else sp.Float(v, 17)
        if isinstance(node, ast.Name):
            if node.id in self.symbols:
                return self.symbols[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            known = ", ".join(sorted(self.symbols)) or "none"
            hint = " (a function must be called)" if node.id in FUNCTIONS else ""
            raise ExpressionError(f"unknown name {node.id!r}{hint}; allowed names: {known}, pi")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](self.build(node.left, d), self.build(node.right, d))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            operand = self.build(node.operand, d)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _COMPARE:
            return _COMPARE[type(node.ops[0])](self.build(node.left, d),
                                               self.build(node.comparators[0], d))
        if isinstance(node, ast.Call):
            return self._call(node, d)
        raise ExpressionError(f"{_describe(node)} is not allowed in a model expression; "
                              f"allowed: {ALLOWED}")

    def _call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise ExpressionError(f"{_describe(node.func)} is not allowed in a model expression; "
                                  f"allowed: {ALLOWED}")
        if node.func.id not in FUNCTIONS:
            raise ExpressionError(f"calling {node.func.id!r} is not allowed; allowed functions: "
                                  f"{' '.join(FUNCTIONS)}")
        name = node.func.id
        count, builder = FUNCTIONS[name]
        usage = f"{name}({', '.join(chr(ord('a') + k) for k in range(count))})"
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError(f"{name}() takes positional arguments only; allowed: {usage}")
        if len(node.args) != count:
            raise ExpressionError(f"{name}() takes {count} argument{'s' if count > 1 else ''}, "
                                  f"got {len(node.args)}; allowed: {usage}")
        return builder(*(self.build(a, depth) for a in node.args))


def _describe(node: ast.AST) -> str:
    kinds = {ast.Attribute: "attribute access (a.b)", ast.Subscript: "indexing (a[b])",
             ast.Lambda: "a lambda", ast.BoolOp: "and/or", ast.IfExp: "if-else",
             ast.List: "a list", ast.Tuple: "a tuple", ast.Dict: "a dict",
             ast.Compare: "a chained comparison", ast.JoinedStr: "an f-string",
             ast.Starred: "unpacking (*a)", ast.NamedExpr: "assignment (:=)"}
    for kind, text in kinds.items():
        if isinstance(node, kind):
            return text
    return type(node).__name__
