"""Dimensional check of a compiled system: every equation must add like to like.

Run on the equations of an :class:`~bondgraph.odesystem.ODESystem` (``BondGraph.compile`` and
``Model.compile`` call it), independently of how they were derived:

* every sum adds terms of one dimension, every argument of ``exp``, ``tanh``, ``sin``, ... is
  dimensionless, both sides of a comparison (a ``Piecewise`` condition) agree;
* ``d/dt x`` has the unit of the state ``x`` per second;
* each output has its declared unit.

Each symbol's dimension comes from its declared unit (:mod:`bondgraph.units`); a symbol whose
unit is undeclared (``""``) is *unknown* and the terms it touches are not checked, so bond graphs
written without units compile as before. An exact number (``2``, ``1/2``, ``pi``) is
dimensionless in a product; a float (``1e-3``, a table's coefficient) is a measured constant that
carries whatever unit its place needs, as numeric literals do in Modelica's unit checking, so
``tanh(v / 1e-3)`` passes while ``tanh(v)`` with ``v`` in [m/s] does not. Numbers take the
dimension of the other terms in a sum. An input with no unit of its own takes the unit of the
source element it drives.

The cost is one memoised walk over the expression graph: see ``benchmarks/bench_units.py``.

Examples
--------
>>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
>>> from bondgraph import Input
>>> m = Model("rc")
>>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
>>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
>>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
>>> system = m.compile()                  # checked here: d/dt C.v is in V/s
>>> from bondgraph.dimensions import equation_dimensions
>>> equation_dimensions(system)["C.v"]
'kg*m^2*s^-4*A^-1'
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

import sympy

from .errors import DimensionError, UnitError
from .units import dimensionality, format_dimension

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["check_dimensions", "equation_dimensions", "symbol_dimensions"]

Dim = tuple[float, ...]
_ZERO: Dim = (0.0,) * 7
_PER_SECOND: Dim = (0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0)


class _Marker:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return self.name


#: an exact number (2, 1/2, pi): dimensionless in a product, whatever a sum needs
_NUM = _Marker("NUM")
#: a measured constant (a float such as 1e-3 or a table's coefficient) and anything it scales:
#: it carries whatever unit its place needs, as numeric literals do in Modelica's unit checking
_WILD = _Marker("WILD")
_MAX_TERM = 160
_DIMENSIONLESS_ARGS = (sympy.exp, sympy.log, sympy.sin, sympy.cos, sympy.tan, sympy.tanh,
                       sympy.sinh, sympy.cosh, sympy.asin, sympy.acos, sympy.atan, sympy.asinh,
                       sympy.acosh, sympy.atanh, sympy.erf, sympy.cot, sympy.sec, sympy.csc)
_SAME_AS_ARG = (sympy.Abs, sympy.re, sympy.im, sympy.floor, sympy.ceiling)
_ALWAYS_DIMENSIONLESS = (sympy.sign, sympy.Heaviside)


class _Mismatch(Exception):
    def __init__(self, message: str, expr: sympy.Basic) -> None:
        super().__init__(message)
        self.message = message
        self.expr = expr
        self.context: sympy.Basic | None = None  # the smallest enclosing term with parameters


def _add(a: Dim, b: Dim) -> Dim:
    return tuple(x + y for x, y in zip(a, b))


def _scale(a: Dim, k: float) -> Dim:
    return tuple(x * k for x in a)


def _close(a: Dim, b: Dim) -> bool:
    return all(abs(x - y) < 1e-9 for x, y in zip(a, b))


def _fmt(d: Any) -> str:
    return "a plain number" if d is _WILD or d is _NUM else f"[{format_dimension(d)}]"


def _short(e: Any) -> str:
    text = str(e)
    return text if len(text) <= _MAX_TERM else text[:_MAX_TERM - 5] + " ..."


def _free(d: Any) -> bool:
    """A dimension that adapts to its neighbours in a sum (or is unknown)."""
    return d is None or d is _WILD or d is _NUM


class _Walker:
    """Dimension of each sub-expression, memoised (expressions are DAGs with shared parts)."""

    def __init__(self, dims: Mapping[sympy.Symbol, Dim | None],
                 parameters: frozenset[sympy.Symbol] = frozenset()) -> None:
        self.dims = dims
        self.parameters = parameters
        self.memo: dict[sympy.Basic, Any] = {}

    def __call__(self, e: sympy.Basic) -> Any:
        try:
            return self.memo[e]
        except KeyError:
            pass
        try:
            d = self._dim(e)
        except _Mismatch as exc:
            if exc.context is None and not e.free_symbols.isdisjoint(self.parameters):
                exc.context = e
            raise
        self.memo[e] = d
        return d

    def _same(self, e: sympy.Basic, args: tuple[sympy.Basic, ...], what: str) -> Any:
        """All of ``args`` have one dimension (numbers adapt; unknown terms are skipped)."""
        known: tuple[sympy.Basic, Dim] | None = None
        unknown = wild = False
        for t in args:
            d = self(t)
            if d is None:
                unknown = True
            elif d is _WILD:
                wild = True
            elif d is not _NUM:
                if known is None:
                    known = (t, d)
                elif not _close(known[1], d):
                    raise _Mismatch(f"{what} `{_short(known[0])}` {_fmt(known[1])} and "
                                    f"`{_short(t)}` {_fmt(d)}", e)
        if known is not None:
            return known[1]
        return None if unknown else (_WILD if wild else _NUM)

    def _dimensionless_args(self, e: sympy.Basic) -> Any:
        for a in e.args:
            d = self(a)
            if not _free(d) and not _close(d, _ZERO):
                raise _Mismatch(f"the argument of {type(e).__name__} must be dimensionless, "
                                f"but `{_short(a)}` is {_fmt(d)}", e)
        return _ZERO

    def _dim(self, e: sympy.Basic) -> Any:
        if e.is_Symbol:
            return self.dims.get(e)  # type: ignore[call-overload]
        if isinstance(e, sympy.Float):
            return _WILD
        if e.is_Number or e.is_NumberSymbol or isinstance(e, sympy.logic.boolalg.BooleanAtom):
            return _NUM
        if e.is_Add:
            return self._same(e, e.args, "the sum adds")
        if e.is_Mul:
            out: Dim | None = None
            unknown = wild = False
            for a in e.args:  # every factor is walked: each must be consistent inside
                d = self(a)
                if d is None:
                    unknown = True
                elif d is _WILD:
                    wild = True
                elif d is not _NUM:
                    out = d if out is None else _add(out, d)
            if unknown:
                return None
            if wild:
                return _WILD
            return _NUM if out is None else out
        if e.is_Pow:
            base, ex = e.args
            db = self(base)
            if ex.is_Number:
                if _free(db):
                    return db
                return _scale(db, float(ex))
            self._dimensionless_args(sympy.exp(ex, evaluate=False))
            if not _free(db) and not _close(db, _ZERO):
                raise _Mismatch(f"`{_short(base)}` {_fmt(db)} is raised to the non-constant "
                                f"power `{_short(ex)}`; only a dimensionless base can be", e)
            return _ZERO
        if isinstance(e, _DIMENSIONLESS_ARGS):
            return self._dimensionless_args(e)
        if isinstance(e, _SAME_AS_ARG):
            return self(e.args[0])
        if isinstance(e, _ALWAYS_DIMENSIONLESS):
            for a in e.args:
                self(a)
            return _ZERO
        if isinstance(e, (sympy.Min, sympy.Max)):
            return self._same(e, e.args, f"{type(e).__name__} compares")
        if isinstance(e, sympy.atan2):
            self._same(e, e.args, "atan2 compares")
            return _ZERO
        if isinstance(e, sympy.Piecewise):
            for _, cond in e.args:
                self(cond)
            return self._same(e, tuple(x for x, _ in e.args), "the branches of Piecewise are")
        if isinstance(e, sympy.core.relational.Relational):
            self._same(e, e.args, "the comparison sets")
            return _ZERO
        if isinstance(e, sympy.logic.boolalg.Boolean):
            for a in e.args:
                self(a)
            return _ZERO
        # an unknown function: consistent inside, but its own dimension is not known
        for a in e.args:
            self(a)
        return None


def symbol_dimensions(system: "ODESystem") -> dict[sympy.Symbol, Dim | None]:
    """Dimension of every state, input and parameter symbol (``None``: unit undeclared).

    An input without a unit of its own takes the unit of the source element whose value it is.
    """
    dims: dict[sympy.Symbol, Dim | None] = {}
    source_units = _source_units(system)
    named = [("state", s.name, s.symbol, s.unit) for s in system.states]
    named += [("parameter", p.name, p.symbol, p.unit) for p in system.parameters]
    named += [("input", u.name, u.symbol, u.unit or source_units.get(u.symbol, ""))
              for u in system.inputs]
    for kind, name, symbol, unit in named:
        try:
            dims[symbol] = dimensionality(unit)
        except UnitError as exc:
            raise UnitError(f"system {system.name!r}: the {kind} {name!r} has the unit "
                            f"{unit!r}, which is not a unit ({exc}); fix its declaration") from None
    return dims


def _source_units(system: "ODESystem") -> dict[sympy.Symbol, str]:
    from .elements import Se, Sf
    out: dict[sympy.Symbol, str] = {}
    causal = system.causality
    if causal is None:
        return out
    for el in causal.topology.elements:
        if isinstance(el, (Se, Sf)) and el.unit and isinstance(el.expr, sympy.Symbol):
            out[el.expr] = el.unit
    return out


def _owners(system: "ODESystem", expr: sympy.Basic) -> list[str]:
    """Elements whose parameters appear in ``expr`` (else those whose states do)."""
    free = expr.free_symbols
    by_param = {p.name.rsplit(".", 1)[0] for p in system.parameters
                if "." in p.name and p.symbol in free}
    if by_param:
        return sorted(by_param)
    return sorted({s.element or s.name for s in system.states if s.symbol in free})


def _fail(system: "ODESystem", where: str, owner: str, exc: _Mismatch) -> DimensionError:
    term = exc.context if exc.context is not None else exc.expr
    elements = _owners(system, term)
    involved = (f"; in the term `{_short(term)}` of element(s) {', '.join(elements)}"
                if elements else "")
    return DimensionError(
        f"system {system.name!r}: {where} ({owner}) is dimensionally inconsistent: "
        f"{exc.message}{involved}. Check the units of the parameters and the law of that "
        "element (a number that carries a unit, such as a regularisation width, belongs in a "
        "Parameter with that unit)")


def check_dimensions(system: "ODESystem") -> None:
    """Raise :class:`~bondgraph.errors.DimensionError` unless every equation is consistent.

    Parameters
    ----------
    system : ODESystem
        The compiled system.

    Raises
    ------
    DimensionError
        Naming the state or output, the element, and the offending term with both dimensions.
    """
    walk = _Walker(symbol_dimensions(system), frozenset(system.parameter_symbols))
    for s, f in zip(system.states, system.rhs):
        where = f"the equation of d/dt {s.name}"
        owner = f"the state of element {s.element or s.name!r}"
        try:
            d = walk(f)
        except _Mismatch as exc:
            raise _fail(system, where, owner, exc) from None
        want = walk.dims.get(s.symbol)
        if want is not None and not _free(d):
            want = _add(want, _PER_SECOND)
            if not _close(d, want):
                raise _fail(system, where, owner, _Mismatch(
                    f"its right-hand side `{_short(f)}` is {_fmt(d)} but d/dt of a state in "
                    f"[{s.unit}] must be [{format_dimension(want)}]", f))
    for o in system.outputs:
        where = f"the output {o.name}"
        try:
            d = walk(o.expr)
        except _Mismatch as exc:
            raise _fail(system, where, "an output", exc) from None
        want = dimensionality(o.unit)
        if want is not None and not _free(d) and not _close(d, want):
            raise _fail(system, where, "an output", _Mismatch(
                f"it is `{_short(o.expr)}` {_fmt(d)} but declared in [{o.unit}]", o.expr))


def equation_dimensions(system: "ODESystem") -> dict[str, str]:
    """The SI dimension of each state's right-hand side and each output (for teaching).

    ``"undeclared"`` where the units of the symbols involved are not declared.
    """
    walk = _Walker(symbol_dimensions(system))
    out: dict[str, str] = {}
    for s, f in zip(system.states, system.rhs):
        d = walk(f)
        out[s.name] = "any (a plain number)" if d is _WILD or d is _NUM else format_dimension(d)
    for o in system.outputs:
        d = walk(o.expr)
        out[o.name] = "any (a plain number)" if d is _WILD or d is _NUM else format_dimension(d)
    return out
