"""Facts about a model's sympy expressions, computed once per node of their DAG.

A definition used k times in a model file is one node of the expressions'
DAG, k times a subtree of their trees: :class:`ExpressionDag` counts tree
sizes, the states an expression contains, whether it holds an infinite,
undefined or complex number, and derivatives by the states — each once per
node, so that nested definitions cost time in proportion to the DAG.
:mod:`lagesh.models.symbolic` uses it to bound and check a compile
(:data:`MAX_TREE`) and to derive the Jacobian.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import reduce
from typing import Protocol

import sympy as sp
from sympy.core.function import ArgumentIndexError

from lagesh.models.modelfile import ModelFileError, ModelSource

#: Largest tree (nodes, with the definitions substituted) of one definition or equation.
MAX_TREE = 100_000


class Budget(Protocol):
    """A compile's time budget: :meth:`check` raises once it is spent."""

    def check(self, what: str) -> None: ...


class ExpressionDag:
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

    def gradient(self, f: sp.Expr, clock: Budget | None = None, what: str = "") -> list[sp.Expr]:
        """∂f/∂x_j for every state (see :meth:`derivative`)."""
        return [self.derivative(f, j, clock, what) for j in range(len(self.states))]

    def derivative(self, f: sp.Expr, j: int, clock: Budget | None = None,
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
