"""Named quantities that appear in equations: parameters, inputs and states.

Each is an immutable value with a ``symbol`` (a real sympy ``Symbol`` named after it) and supports
ordinary arithmetic, so ``2 * lead / pi`` builds a sympy expression without ever parsing a string.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import sympy

from .errors import ModelError, ParameterError
from .units import is_quantity, to_unit

__all__ = ["Parameter", "Input", "StateVar", "Output", "as_expr", "real_symbol"]


def real_symbol(name: str) -> sympy.Symbol:
    """Return the real sympy symbol used for the quantity called ``name``."""
    return sympy.Symbol(name, real=True)


class _Arithmetic:
    """Arithmetic delegating to ``self.symbol`` so quantities compose into sympy expressions."""

    symbol: sympy.Symbol

    def _sympy_(self) -> sympy.Symbol:
        return self.symbol

    def __add__(self, o: Any) -> sympy.Expr: return self.symbol + as_expr(o)
    def __radd__(self, o: Any) -> sympy.Expr: return as_expr(o) + self.symbol
    def __sub__(self, o: Any) -> sympy.Expr: return self.symbol - as_expr(o)
    def __rsub__(self, o: Any) -> sympy.Expr: return as_expr(o) - self.symbol
    def __mul__(self, o: Any) -> sympy.Expr: return self.symbol * as_expr(o)
    def __rmul__(self, o: Any) -> sympy.Expr: return as_expr(o) * self.symbol
    def __truediv__(self, o: Any) -> sympy.Expr: return self.symbol / as_expr(o)
    def __rtruediv__(self, o: Any) -> sympy.Expr: return as_expr(o) / self.symbol
    def __pow__(self, o: Any) -> sympy.Expr: return self.symbol ** as_expr(o)
    def __rpow__(self, o: Any) -> sympy.Expr: return as_expr(o) ** self.symbol
    def __neg__(self) -> sympy.Expr: return -self.symbol
    def __pos__(self) -> sympy.Expr: return self.symbol


@dataclass(frozen=True, eq=False)
class Parameter(_Arithmetic):
    """A named model constant with a default numeric value.

    Parameters
    ----------
    name : str
        Qualified name, e.g. ``"motor.R"``; unique within a model.
    value : float or pint.Quantity
        Default value [unit], overridable at simulate time without recompiling. A quantity
        with a unit (:func:`bondgraph.units.Q`) is converted to ``unit``.
    unit : str
        Unit of the value, e.g. ``"Ohm"``; ``"1"`` for dimensionless, ``""`` for undeclared
        (then the dimensional check skips the terms it appears in).
    description : str
        One line saying what the parameter is.
    minimum, maximum : float, optional
        Admissible range [unit], checked for the default and for every override.
    exclusive_minimum : bool
        Whether ``minimum`` itself is excluded (``> 0`` rather than ``>= 0``).

    Examples
    --------
    >>> lead = Parameter("screw.lead", 0.002, "m", minimum=0.0, exclusive_minimum=True)
    >>> (lead / 2).free_symbols == {lead.symbol}
    True
    >>> from bondgraph.units import Q
    >>> Parameter("screw.lead", Q(2, "mm"), "m").value
    0.002
    """

    name: str
    value: float
    unit: str = ""
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    symbol: sympy.Symbol = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"parameter name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "value", self.check(self.value))
        object.__setattr__(self, "symbol", real_symbol(self.name))

    def check(self, value: Any) -> float:
        """``value`` as a float if it is a finite number in the admissible range, else
        :class:`ParameterError` naming this parameter."""
        if is_quantity(value):
            value = to_unit(value, self.unit, what=f"parameter {self.name!r}")
        if isinstance(value, (str, bytes)):
            raise ParameterError(f"parameter {self.name!r}: value {value!r} is a string, not "
                                 "a number; give a float (text never becomes a value)")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(
                f"parameter {self.name!r}: value {value!r} is not a number; "
                "give a float (use an Input for signals that vary in time)"
            ) from None
        if not math.isfinite(v):
            raise ParameterError(f"parameter {self.name!r}: value {v} is not finite")
        lo, hi = self.minimum, self.maximum
        if lo is not None and (v < lo or (self.exclusive_minimum and v == lo)):
            raise ParameterError(f"parameter {self.name!r}: value {v} [{self.unit}] must be "
                                 f"{'>' if self.exclusive_minimum else '>='} {lo}")
        if hi is not None and v > hi:
            raise ParameterError(f"parameter {self.name!r}: value {v} [{self.unit}] must be "
                                 f"<= {hi}")
        return v

    def with_value(self, value: float) -> "Parameter":
        """Return a copy with another default value (same unit, description and range)."""
        return Parameter(self.name, value, self.unit, self.description, self.minimum,
                         self.maximum, self.exclusive_minimum)


@dataclass(frozen=True, eq=False)
class Input(_Arithmetic):
    """A named external signal (a voltage command, a load force, a modulating ratio).

    Parameters
    ----------
    name : str
        Name of the signal, e.g. ``"V"``; unique within a model.
    unit : str
        Unit of the signal.
    description : str
        One line saying what the signal is.
    """

    name: str
    unit: str = ""
    description: str = ""
    symbol: sympy.Symbol = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"input name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "symbol", real_symbol(self.name))


@dataclass(frozen=True)
class StateVar:
    """A state of a compiled system.

    Attributes
    ----------
    name : str
        Qualified name, e.g. ``"motor.i"`` or ``"inertia.w"``.
    symbol : sympy.Symbol
        The symbol used in the equations.
    start : float
        Default initial value [unit].
    unit : str
        Unit of the state.
    element : str
        Name of the bond-graph element (or component) that owns the state.
    """

    name: str
    symbol: sympy.Symbol
    start: float = 0.0
    unit: str = ""
    element: str = ""


@dataclass(frozen=True)
class Output:
    """A named output ``y = g(x, u, p)`` of a compiled system."""

    name: str
    expr: sympy.Expr
    unit: str = ""


def as_expr(value: Any) -> sympy.Expr:
    """Convert numbers, parameters, inputs and sympy expressions to a sympy expression.

    Strings are refused: no text ever becomes math.
    """
    if isinstance(value, _Arithmetic):
        return value.symbol
    if isinstance(value, str):
        raise ModelError(
            f"got the string {value!r} where a number or expression was expected; "
            "build expressions from Parameter/Input objects and sympy functions, never from text"
        )
    if isinstance(value, bool):
        raise ModelError(f"got the boolean {value!r} where a number or expression was expected")
    try:
        return sympy.sympify(value, strict=True)
    except sympy.SympifyError:
        raise ModelError(
            f"cannot use {value!r} (type {type(value).__name__}) as a number or expression"
        ) from None
