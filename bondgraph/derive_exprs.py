"""Expression helpers of :mod:`bondgraph.derive`: a resistor law inverted for the causality it
is given, one cancelled fraction, and substitution that keeps ``Min``/``Max`` unevaluated."""

from __future__ import annotations

import sympy

from .algebraic import xreplace_rebuilding
from .elements import R
from .errors import AlgebraicLoopError, ModelError

__all__ = ["invert_law", "subs_keep_minmax", "tidy_fraction", "CANCEL_MAX_NODES",
           "CANCEL_MAX_SYMBOLS"]

#: Above this many tree nodes (after ``together``), or this many symbols, ``tidy_fraction``
#: does not ``cancel``: sympy's multivariate gcd (heuristic, then dense) has no useful bound on
#: its cost and a random graph held it for minutes. The stage's largest reduced equation has
#: 759 nodes (471 operations) and 28 symbols, so its equations and C code are unchanged.
CANCEL_MAX_NODES = 3000
CANCEL_MAX_SYMBOLS = 40


def subs_keep_minmax(ex: sympy.Expr, mapping: dict[sympy.Symbol, sympy.Expr]) -> sympy.Expr:
    """``ex.xreplace(mapping)`` with ``Min``/``Max`` rebuilt unevaluated.

    Evaluating ``Max(-P, 0)`` with the power ``P`` of a drive train substituted makes sympy try
    to order the arguments by proving inequalities between large expressions: a fifth of the
    stage's first compile, for nothing (the power's sign is not known before run time). Numeric
    arguments are still folded.
    """
    return xreplace_rebuilding(ex, mapping, lambda e, args: isinstance(e, (sympy.Min, sympy.Max))
                               and not all(a.is_number for a in args))


def _small(ex: sympy.Expr) -> bool:
    """Whether ``ex`` is within the bounds under which ``cancel`` is affordable (the walk
    stops at the bound, so a huge expression costs no more than a small one)."""
    if len(ex.free_symbols) > CANCEL_MAX_SYMBOLS:
        return False
    for n, _ in enumerate(sympy.preorder_traversal(ex)):
        if n >= CANCEL_MAX_NODES:
            return False
    return True


def tidy_fraction(expr: sympy.Expr) -> sympy.Expr:
    """Combine into one cancelled fraction (cheap for the small blocks handled here).

    Function applications (``exp``, ``tanh``, ``Min`` ...) are cancelled as opaque symbols:
    ``cancel`` would otherwise rewrite ``exp(-a)`` as ``1/exp(a)`` and multiply every term by it
    (a Stribeck friction law tripled the size of the reduced equations and took most of the
    stage's build time in ``cancel``, the Jacobian and ``lambdify``). Above
    :data:`CANCEL_MAX_NODES` nodes or :data:`CANCEL_MAX_SYMBOLS` symbols the fraction of
    ``together`` is returned uncancelled (the same value; common factors may remain).

    Examples
    --------
    >>> import sympy
    >>> a, b = sympy.symbols("a b", positive=True)
    >>> tidy_fraction(a / (a + b) + b / (a + b))
    1
    """
    t = sympy.together(expr)
    opaque = {f: sympy.Dummy("f") for f in t.atoms(sympy.Function)}
    if opaque:
        t = t.xreplace(opaque)
    num, den = sympy.fraction(sympy.cancel(t) if _small(t) else t)
    if opaque:
        back = {d: f for f, d in opaque.items()}
        num, den = num.xreplace(back), den.xreplace(back)
    return num / den


def invert_law(el: R, law: sympy.Expr | None, want: str) -> sympy.Expr:
    """The law of ``el`` solved for ``want`` ("effort" or "flow") from its other law, or an
    :class:`AlgebraicLoopError` naming the resistor when no unique closed form exists."""
    if law is None:  # pragma: no cover - R validates that one law exists
        raise ModelError(f"R {el.name!r} has no law")
    y = sympy.Dummy("y", real=True)
    try:
        sols = sympy.solve(sympy.Eq(law, y), el.arg)
    except (NotImplementedError, ValueError, TypeError):
        sols = []
    if len(sols) != 1:
        given = "effort_law" if want == "flow" else "flow_law"
        raise AlgebraicLoopError(
            f"R {el.name!r} is forced into {'conductance' if want == 'flow' else 'resistance'} "
            f"causality (its {'effort' if want == 'flow' else 'flow'} is imposed), but only its "
            f"{'effort' if want == 'flow' else 'flow'} law was given and it has no unique "
            f"closed-form inverse; give {given.replace('effort', 'flow') if want == 'flow' else 'effort_law'}"
            f"=... as well"
        )
    return sols[0].xreplace({y: el.arg})
