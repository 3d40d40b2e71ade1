"""Hoist parameter-only subexpressions out of equations (loop-invariant code motion, symbolic).

``dx/dt = f(x, u, p)`` usually contains subexpressions of ``p`` alone (reflected inertias,
``1 / L``, ``lead / (2 pi n)``): evaluated once per parameter set instead of once per
right-hand-side call, they turn divisions into multiplications by constants. :func:`hoist`
returns the derived parameters ``q = h(p)`` and the equations rewritten over ``x, u, p, q``.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import sympy
from sympy.core.function import Application
from sympy.logic.boolalg import BooleanFunction

__all__ = ["hoist"]

#: Node types whose free symbols are the union of their arguments' (no bound variables).
_UNION_NODES = (sympy.Add, sympy.Mul, sympy.Pow, Application, sympy.Piecewise,
                sympy.functions.elementary.piecewise.ExprCondPair, sympy.core.relational.Relational,
                BooleanFunction)


def hoist(exprs: Sequence[sympy.Expr], params: Iterable[sympy.Symbol], *, prefix: str = "q_"
          ) -> tuple[list[tuple[sympy.Symbol, sympy.Expr]], list[sympy.Expr]]:
    """Replace maximal parameter-only subexpressions of ``exprs`` by new symbols.

    Parameters
    ----------
    exprs : sequence of sympy.Expr
        Equations over states, inputs and parameters.
    params : iterable of sympy.Symbol
        The parameter symbols.
    prefix : str
        Name prefix of the derived symbols (``q_0``, ``q_1``, ...).

    Returns
    -------
    derived : list of (Symbol, Expr)
        ``q_k = h_k(p)`` in order.
    rewritten : list of Expr
        ``exprs`` over ``x, u, p`` and the ``q_k``; equal to ``exprs`` after substitution.
    """
    pset = frozenset(params)
    table: dict[sympy.Expr, sympy.Symbol] = {}

    def name(e: sympy.Expr) -> sympy.Expr:
        if e.is_Atom:
            return e
        got = table.get(e)
        if got is None:
            got = sympy.Symbol(f"{prefix}{len(table)}", real=True)
            table[e] = got
        return got

    # free symbols once per distinct node (sympy recomputes them over the whole subtree at
    # every call, which made hoisting quadratic in the expression size)
    seen: dict[sympy.Basic, frozenset[sympy.Basic]] = {}

    def free(e: sympy.Basic) -> frozenset[sympy.Basic]:
        got = seen.get(e)
        if got is None:
            if isinstance(e, _UNION_NODES):
                got = frozenset().union(*(free(a) for a in e.args))
            else:
                got = frozenset(e.free_symbols)
            seen[e] = got
        return got

    def const(e: sympy.Expr) -> bool:
        return free(e) <= pset

    def rec(e: sympy.Expr) -> sympy.Expr:
        if e.is_Atom:
            return e
        if isinstance(e, sympy.Piecewise):  # keep its (expr, cond) pairs: name only the parts
            return sympy.Piecewise(*[(rec(c.expr), c.cond if const(c.cond) else rec(c.cond))
                                     for c in e.args])
        if const(e):
            return name(e) if free(e) else e
        if isinstance(e, (sympy.Add, sympy.Mul)):
            fixed = [a for a in e.args if const(a)]
            rest = [rec(a) for a in e.args if not const(a)]
            if fixed and any(free(a) for a in fixed):
                return e.func(name(e.func(*fixed)), *rest, evaluate=False)
            return e.func(*fixed, *rest, evaluate=False)
        if isinstance(e, sympy.Pow) and const(e.exp) and free(e.exp):
            return sympy.Pow(rec(e.base), name(e.exp), evaluate=False)
        if isinstance(e, (sympy.Min, sympy.Max)):  # rebuilt unevaluated: re-evaluating them
            return e.func(*[rec(a) for a in e.args], evaluate=False)  # compares every pair
        return e.func(*[rec(a) for a in e.args])

    rewritten = [rec(sympy.sympify(e, strict=True)) for e in exprs]
    return [(s, e) for e, s in table.items()], rewritten
