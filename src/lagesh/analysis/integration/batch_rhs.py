"""The right-hand side of a model on arrays of operating points, for the batched integrator.

:func:`batch_rhs` is the model's own equations as
:mod:`lagesh.models.symbolic` generates them, every argument under a name of
its own and with ``where`` in place of ``select`` (several times cheaper on
the short arrays of a shrinking batch). For a large model,
:func:`batch_parts` also takes out the parts free of the states, computed
once a window instead of at every stage.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Sequence
from typing import Any

from lagesh.models import GearModel

_RHS_CACHE: weakref.WeakKeyDictionary[GearModel, Callable[..., list[Any]]] = \
    weakref.WeakKeyDictionary()


def batch_rhs(model: GearModel) -> Callable[..., list[Any]]:
    """f(states…, parameters…, M) of ``model`` on numpy arrays, with Piecewise as ``where``.

    The same expressions as :attr:`CompiledModel.rhs
    <lagesh.models.symbolic.CompiledModel.rhs>`, and the same generated code
    for a large model (its DAG printer prints ``where`` already: nothing is
    generated here). A small model's ``rhs`` prints Piecewise with ``select``
    (≈ 15 µs a call whatever the length of the arrays), so f is printed again
    by :func:`~lagesh.models.symbolic.generate` with ``where=True``: sympy's
    printer with CSE, every argument under a name of its own (``_a<k>``), so
    that no name of the model (a parameter called ``numpy``, ``select`` or
    ``x0``) can shadow the generated code.
    """
    fn = _RHS_CACHE.get(model)
    if fn is None:
        c = model.compiled
        if c.small:
            import sympy as sp

            from lagesh.models.symbolic import generate

            symbols = [sp.Symbol(s, real=True) for s in (*c.states, *c.parameters)]
            symbols.append(sp.Symbol(c.input or "_no_input", real=True))
            fn = generate(symbols, [c.expressions[s] for s in c.states], "numpy", small=True,
                          where=True)
        else:
            fn = c.rhs
        _RHS_CACHE[model] = fn
    return fn


_PARTS_CACHE: weakref.WeakKeyDictionary[
    GearModel, tuple[Callable[..., list[Any]] | None, Callable[..., list[Any]]]] = \
    weakref.WeakKeyDictionary()


def _state_free_parts(exprs: Sequence[Any], states: set[Any]) -> list[Any]:
    """The largest subexpressions of ``exprs`` free of ``states`` that are not atoms: each
    is computed once a window instead of at every stage (walked as a DAG: once a node)."""
    from sympy.functions.elementary.piecewise import ExprCondPair

    from lagesh.models.symbolic import postorder

    order = postorder(exprs)  # every node once, its arguments before it
    depends: dict[int, bool] = {}
    for node in order:
        # A condition–value pair is printed by its Piecewise: never taken out whole.
        if isinstance(node, ExprCondPair) or node in states:
            depends[id(node)] = True
        else:
            depends[id(node)] = any(depends[id(a)] for a in node.args)
    parts: dict[Any, None] = {}
    for node in order:
        if depends[id(node)]:
            for a in node.args:
                if a.args and not depends[id(a)]:
                    parts.setdefault(a)
    for root in exprs:
        if root.args and not depends[id(root)]:
            parts.setdefault(root)
    return list(parts)


def batch_parts(model: GearModel) -> tuple[Callable[..., list[Any]] | None,
                                            Callable[..., list[Any]]]:
    """(``hoist``, ``f``) for the integrator: ``hoist(parameters…, M)`` the subexpressions
    of f free of the states (:func:`_state_free_parts`), ``f(states…, parameters…, M,
    hoisted…)``. Only for a large model whose f the DAG printer printed (its code grows
    with the model; a 40-state linear file: 1600 coefficients a0 + a1·V + a2·e once a
    window, not at each of DOP853's 13 stages); otherwise ``hoist`` is None and ``f`` is
    :func:`batch_rhs`, unchanged."""
    parts = _PARTS_CACHE.get(model)
    if parts is None:
        c = model.compiled
        parts = (None, batch_rhs(model))
        if not c.small and hasattr(c.rhs, "source"):  # printed by the DAG printer
            import sympy as sp

            from lagesh.models.symbolic import generate

            x = [sp.Symbol(s, real=True) for s in c.states]
            rest = [sp.Symbol(s, real=True) for s in c.parameters]
            rest.append(sp.Symbol(c.input or "_no_input", real=True))
            f = [c.expressions[s] for s in c.states]
            hoisted = _state_free_parts(f, set(x))
            if hoisted:
                hoist = generate(rest, hoisted, "numpy", small=False)
                fn = generate([*x, *rest, *hoisted], f, "numpy", small=False)
                if hasattr(hoist, "source") and hasattr(fn, "source"):
                    parts = (hoist, fn)
        _PARTS_CACHE[model] = parts
    return parts
