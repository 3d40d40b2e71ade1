"""Bind-time check of parameter values: no parameter-only denominator may vanish.

A resistor of 0 Ohm in series with an inductor, or ``R = C = 1e-300``, puts ``1/R`` or
``1/(R*C)`` into the right-hand side: evaluated, it is a bare ``ZeroDivisionError`` (or ``inf``)
from generated code. Before any number is computed, :func:`check_denominators` evaluates every
denominator of the right-hand side and outputs that depends on parameters only, and raises a
:class:`~bondgraph.errors.ParameterError` naming the parameters (and their values) when one is
zero, denormal (below the smallest normal float, so its reciprocal overflows) or not finite.

Examples
--------
>>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
>>> m = Model("rc")
>>> src, r = m.add(VoltageSource("src", v=1.0)), m.add(Resistor("R", R=1.0))
>>> c, gnd = m.add(Capacitor("C", C=1.0)), m.add(Ground("gnd"))
>>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
>>> sys = m.compile()
>>> check_denominators(sys, [1.0, 2.0, 1.0])
>>> try:
...     check_denominators(sys, [1.0, 0.0, 1.0])
... except ParameterError as exc:
...     print(str(exc)[:57])
system 'rc': the denominator C.C*R.R is 0.0 for R.R = 0.0
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, Callable, Sequence

import sympy

from .errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["check_denominators", "parameter_denominators"]

_TINY = sys.float_info.min  # smallest normal float: below it 1/x overflows


def parameter_denominators(system: "ODESystem") -> tuple[sympy.Expr, ...]:
    """Every denominator (base of a negative power) of the rhs and outputs that depends on
    parameters only, in a stable order."""
    cache = system.__dict__.get("_param_denominators")
    if cache is not None:
        return cache[0]  # type: ignore[no-any-return]
    pset = set(system.parameter_symbols)
    found: dict[sympy.Expr, None] = {}
    for e in (*system.rhs, *(o.expr for o in system.outputs)):
        for node in sympy.preorder_traversal(e):
            if _negative_power(node, pset):
                found.setdefault(node.base, None)
            elif node.is_Mul:
                # the product of a term's parameter-only denominators: 1/(R*C) underflows in
                # floating point even when R and C alone do not
                negs = [f for f in node.args if _negative_power(f, pset)]
                if len(negs) > 1:
                    found.setdefault(sympy.Mul(*[f.base ** -f.exp for f in negs]), None)
    bases = tuple(found)
    fn: Callable[..., Any] = sympy.lambdify([list(system.parameter_symbols)], list(bases),
                                            modules="math")
    object.__setattr__(system, "_param_denominators", (bases, fn))  # a cache, not state
    return bases


def _negative_power(node: sympy.Basic, pset: set[sympy.Symbol]) -> bool:
    return bool(node.is_Pow and node.exp.is_number and bool(node.exp < 0)
                and node.base.free_symbols and node.base.free_symbols <= pset)


def check_denominators(system: "ODESystem", p: "Sequence[float] | Any") -> None:
    """Raise :class:`ParameterError` if a parameter-only denominator is 0, denormal or not
    finite for the parameter values ``p`` (in the order of ``system.parameters``)."""
    bases = parameter_denominators(system)
    if not bases:
        return
    fn = system.__dict__["_param_denominators"][1]
    plist = [float(v) for v in p]
    try:
        vals = fn(plist)
    except (ZeroDivisionError, OverflowError, ValueError):
        vals = [_one(b, system, plist) for b in bases]
    for b, v in zip(bases, vals):
        if v is None or not (abs(v) >= _TINY and abs(v) < float("inf")):
            _reject(system, b, v, plist)


def _one(base: sympy.Expr, system: "ODESystem", plist: list[float]) -> float | None:
    try:
        return float(base.xreplace(dict(zip(system.parameter_symbols, map(sympy.Float, plist)))))
    except (ZeroDivisionError, OverflowError, TypeError, ValueError):
        return None


def _reject(system: "ODESystem", base: sympy.Expr, value: float | None,
            plist: list[float]) -> None:
    index = {s: i for i, s in enumerate(system.parameter_symbols)}
    used = sorted(base.free_symbols, key=lambda s: index[s])
    names = [system.parameters[index[s]].name for s in used]
    values = ", ".join(f"{n} = {plist[index[s]]!r}" for n, s in zip(names, used))
    zero = [n for n, s in zip(names, used) if plist[index[s]] == 0]
    shown = "not finite" if value is None or value != value else repr(value)
    if zero:
        fix = (f"give {' and '.join(zero)} a non-zero value (a 0-Ohm resistor or a 0-stiffness "
               "spring in series with a storage element: remove it or connect its ports "
               "directly)")
    else:
        fix = (f"give {' and '.join(names)} values of ordinary magnitude: their product "
               "leaves the floating-point range (rescale the units)")
    raise ParameterError(f"system {system.name!r}: the denominator {base} is {shown} for "
                         f"{values}, so the equations divide by zero or overflow; {fix}")
