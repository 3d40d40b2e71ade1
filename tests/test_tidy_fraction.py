"""``tidy_fraction`` (the one-fraction form of reduced equations) stays bounded in cost.

sympy's ``cancel`` runs a multivariate gcd with no useful bound on its cost: on a sum of 28
rational terms in 29 symbols (below) it runs for minutes. Above the size bound the fraction of
``together`` is kept uncancelled; its value must be the untidied expression's.
"""

from __future__ import annotations

import numpy as np
import sympy

from bondgraph.derive_exprs import CANCEL_MAX_NODES, CANCEL_MAX_SYMBOLS, tidy_fraction


def _values(ex: sympy.Expr, syms: list[sympy.Symbol], pts: np.ndarray) -> np.ndarray:
    return np.array([float(ex.xreplace(dict(zip(syms, map(sympy.Float, p))))) for p in pts])


def test_a_large_expression_is_tidied_without_cancel_and_keeps_its_value() -> None:
    n = 14
    a = sympy.symbols(f"a0:{n}", real=True)
    b = sympy.symbols(f"b0:{n}", real=True)
    z = sympy.Symbol("z", real=True)
    ex = (sum((a[i] + z) / (b[i] + a[(i + 1) % n] * z + 1) for i in range(n))
          + sum(1 / (a[i] * b[(i + 3) % n] + z) for i in range(n)))
    assert len(ex.free_symbols) <= CANCEL_MAX_SYMBOLS   # only the size bound applies
    got = tidy_fraction(ex)                             # cancel() would run for minutes
    num, den = sympy.fraction(got)
    assert den != 1 and sum(1 for _ in sympy.preorder_traversal(got)) > CANCEL_MAX_NODES
    syms = [*a, *b, z]
    pts = np.random.default_rng(3).uniform(0.5, 2.0, size=(5, len(syms)))
    want = _values(ex, syms, pts)
    assert np.allclose(_values(got, syms, pts), want, rtol=1e-12, atol=0)


def test_many_symbols_skip_cancel_too() -> None:
    s = sympy.symbols(f"s0:{CANCEL_MAX_SYMBOLS + 2}", positive=True)
    ex = sum(1 / (s[i] + s[i + 1]) for i in range(len(s) - 1)) + s[0] / (s[0] * s[1])
    got = tidy_fraction(ex)
    pts = np.random.default_rng(4).uniform(0.5, 2.0, size=(3, len(s)))
    assert np.allclose(_values(got, list(s), pts), _values(ex, list(s), pts), rtol=1e-12, atol=0)


def test_small_expressions_are_still_cancelled() -> None:
    x, y = sympy.symbols("x y", positive=True)
    # (x^2 - y^2) / (x - y) = x + y: cancel removes the common factor
    assert tidy_fraction((x**2 - y**2) / (x - y) + sympy.tanh(x) / 2) == x + y + sympy.tanh(x) / 2
