"""Printing sympy expressions as C99: statement bodies with or without CSE.

Two printers share one contract (symbols become the array elements given in ``names``, no model
name ever reaches the code, unknown symbols and functions without a C99 equivalent are errors):

* :class:`CPrinter`, sympy's own C99 printer with literal constants and cheap integer powers;
  used for every body that goes through common-subexpression elimination;
* :func:`fast_print`, a direct printer for the rational expressions (sums, products, integer
  powers of symbols and numbers) that make up the bulk of a large linear model. sympy's printer
  asks the assumptions system about every factor and costs about 0.5 ms per small expression;
  this one costs a few microseconds and hands any other node (functions, ``Piecewise``, floats)
  back to :class:`CPrinter`. It parenthesises every sum and product, so precedence never depends
  on the shape of the tree.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import sympy
from sympy.printing.c import C99CodePrinter

from ..errors import BondGraphError

__all__ = ["CodegenError", "CPrinter", "body", "check", "fast_print"]


class CodegenError(BondGraphError, RuntimeError):
    """Code generation or compilation failed; the message says which expression or step."""


class CPrinter(C99CodePrinter):
    """sympy's C99 printer with array-element symbols, literal constants and cheap powers."""

    def __init__(self, names: Mapping[sympy.Symbol, str]) -> None:
        super().__init__({"strict": False})
        self._names = dict(names)
        self.unknown: set[str] = set()
        self.unsupported: set[str] = set()

    def _print_not_supported(self, expr: Any) -> str:
        self.unsupported.add(str(getattr(expr, "func", type(expr))))
        return "__unsupported__"

    def _print_Symbol(self, expr: sympy.Symbol) -> str:  # noqa: N802 (sympy naming)
        got = self._names.get(expr)
        if got is None:
            self.unknown.add(expr.name)
            return "__unknown__"
        return got

    _print_Dummy = _print_Symbol  # the unknowns of implicit blocks are dummies

    def _print_AppliedUndef(self, expr: Any) -> str:  # noqa: N802
        return self._print_not_supported(expr)  # never print a user-named function as code

    def _print_Pi(self, expr: Any) -> str:  # noqa: N802
        return "3.141592653589793238462643383279502884"  # M_PI is not in strict C99

    def _print_Exp1(self, expr: Any) -> str:  # noqa: N802
        return "2.718281828459045235360287471352662498"

    def _print_Pow(self, expr: sympy.Pow) -> str:  # noqa: N802
        b, e = expr.base, expr.exp
        if e.is_Integer and 2 <= abs(int(e)) <= 4:
            base = self.parenthesize(b, 1000)  # atom-level: always safe inside a product
            prod = "(" + "*".join([base] * abs(int(e))) + ")"
            return prod if e > 0 else f"(1.0/{prod})"
        return super()._print_Pow(expr)

    def _print_Heaviside(self, expr: Any) -> str:  # noqa: N802
        a = self._print(expr.args[0])
        h0 = self._print(sympy.Float(expr.args[1] if len(expr.args) > 1 else 0.5))
        return f"(({a}) > 0 ? 1.0 : (({a}) < 0 ? 0.0 : {h0}))"


_MAX_EXACT_INT = 2 ** 53


def fast_print(e: sympy.Expr, pr: CPrinter) -> str:
    """``e`` as a C99 expression; sums, products, powers and rationals printed directly, any
    other node by ``pr`` (whose ``unknown``/``unsupported`` sets collect the errors)."""
    if e.is_Symbol:
        return pr._print_Symbol(e)
    if e.is_Integer:
        v = int(e)
        return repr(float(v)) if abs(v) < _MAX_EXACT_INT else pr.doprint(e)
    if e.is_Rational:
        p, q = int(e.p), int(e.q)
        if abs(p) < _MAX_EXACT_INT and q < _MAX_EXACT_INT:
            return f"({float(p)!r}/{float(q)!r})"
        return pr.doprint(e)
    if e.is_Add:
        return "(" + " + ".join(fast_print(a, pr) for a in e.args) + ")"
    if e.is_Mul:
        num: list[str] = []
        den: list[str] = []
        sign = ""
        for f in e.args:
            if f.is_Number and f == -1:
                sign = "-"
            elif f.is_Pow and f.exp.is_Integer and f.exp < 0:
                den.append(_power(f.base, -int(f.exp), pr))
            else:
                num.append(fast_print(f, pr))
        s = "*".join(num) or "1.0"
        if den:
            s = f"{s}/({'*'.join(den)})"
        return f"({sign}{s})"
    if e.is_Pow and e.exp.is_Integer:
        k = int(e.exp)
        return _power(e.base, k, pr) if k > 0 else f"(1.0/{_power(e.base, -k, pr)})"
    if e.is_Pow and e.exp == sympy.S.Half:
        return f"sqrt({fast_print(e.base, pr)})"
    return pr.doprint(e)


def _power(b: sympy.Expr, k: int, pr: CPrinter) -> str:
    base = fast_print(b, pr)
    if k == 1:
        return base
    if k <= 4:
        return "(" + "*".join([base] * k) + ")"
    return f"pow({base}, {float(k)!r})"


def check(pr: CPrinter, what: str, system_name: str) -> None:
    """Raise :class:`CodegenError` for the unknown symbols or unsupported functions ``pr`` met."""
    if pr.unknown:
        raise CodegenError(f"system {system_name!r}: the {what} uses {sorted(pr.unknown)}, "
                           "which are not states, inputs or parameters; declare them as "
                           "Parameters or Inputs of the model")
    if pr.unsupported:
        bad = sorted(pr.unsupported)
        raise CodegenError(f"system {system_name!r}: the {what} uses {bad}, which have no C99 "
                           "equivalent in the printer; rewrite them with elementary functions")


def body(exprs: Sequence[sympy.Expr], target: str, names: Mapping[sympy.Symbol, str],
         what: str, system_name: str, cse: bool, *, rows: Sequence[int | str] | None = None,
         op: str = "=") -> str:
    """Statements ``{target}[row] {op} expr;`` (``rows`` default 0, 1, ...), with CSE temporaries
    ``cse_k`` declared first when ``cse``."""
    if not exprs:
        return ""
    tmp = sympy.numbered_symbols("cse_", real=True)
    if cse:
        repl, reduced = sympy.cse(list(exprs), symbols=tmp, optimizations=None)
    else:
        repl, reduced = [], list(exprs)
    allnames = dict(names)
    for s, _ in repl:
        allnames[s] = s.name
    pr = CPrinter(allnames)
    idx: Sequence[int | str] = range(len(reduced)) if rows is None else rows
    lines: list[str] = []
    try:
        for s, e in repl:
            lines.append(f"const double {s.name} = {pr.doprint(e)};")
        for i, e in zip(idx, reduced):
            lines.append(f"{target}[{i}] {op} {pr.doprint(e)};")
    except Exception as exc:  # sympy raises many types for unprintable expressions
        raise CodegenError(f"system {system_name!r}: cannot print the {what} as C "
                           f"({type(exc).__name__}: {exc}); use functions with a C99 "
                           "equivalent (exp, sin, tanh, Abs, sign, Heaviside, Piecewise, ...)"
                           ) from None
    check(pr, what, system_name)
    return "\n".join(lines)
