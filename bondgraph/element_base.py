"""Foundations shared by all bond-graph elements: the element base class, ports, and the turning
of numbers and laws into parameters and sympy expressions (:mod:`bondgraph.elements` has the
elements themselves)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence, TypeAlias

import sympy

from .errors import ModelError
from .symbols import Input, Parameter, as_expr
from .units import is_quantity, to_unit

__all__ = ["Element", "ElementPort", "Value", "Law"]

Value: TypeAlias = "float | int | Parameter | Input | sympy.Expr"
Law: TypeAlias = Callable[..., Any]


@dataclass(frozen=True)
class ElementPort:
    """Port ``index`` (0 or 1) of a two-port element, or the single port of any other element."""

    element: "Element"
    index: int = 0

    def __repr__(self) -> str:
        return f"{self.element.name}[{self.index}]"


def _collect(value: Any, qualified: str, unit: str, allow_input: bool,
             params: list[Parameter], inputs: list[Input], owner: str,
             **range_: Any) -> sympy.Expr:
    """Turn an element argument into an expression, registering the parameters it makes."""
    if is_quantity(value):  # converted to the element's unit (SI base when undeclared)
        value = to_unit(value, unit, what=f"element {owner!r}: {qualified.split('.')[-1]}")
    if isinstance(value, Parameter):
        params.append(value)
        return value.symbol
    if isinstance(value, Input):
        if not allow_input:
            raise ModelError(
                f"element {owner!r}: {qualified.split('.')[-1]!r} cannot be an Input; use a "
                "modulated element (MTF, MGY) or a modulated source for signals"
            )
        inputs.append(value)
        return value.symbol
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        p = Parameter(qualified, float(value), unit, **range_)
        params.append(p)
        return p.symbol
    # sympy numbers are literal constants (e.g. sympy.Integer(0) for a reference), never
    # parameters; expressions must use parameters declared with ``uses=``.
    try:
        return as_expr(value)
    except ModelError as exc:
        raise ModelError(f"element {owner!r}, {qualified.split('.')[-1]}: {exc}") from None


class Element:
    """Base of all bond-graph elements. Subclasses are frozen dataclasses compared by identity."""

    name: str
    n_ports: int = 1  # 1, 2, or -1 for junctions (any number)
    parameters: tuple[Parameter, ...]
    inputs: tuple[Input, ...]

    def port(self, index: int = 0) -> ElementPort:
        """Return port ``index`` of this element (0 for one-ports)."""
        if self.n_ports != -1 and not 0 <= index < self.n_ports:
            raise ModelError(f"element {self.name!r} has no port {index}")
        return ElementPort(self, index)

    def _finish(self, params: Sequence[Parameter], inputs: Sequence[Input]) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"{type(self).__name__}: name must be a non-empty string")
        for q in params:
            if not isinstance(q, (Parameter, Input)):
                raise ModelError(f"element {self.name!r}: uses= takes Parameter and Input "
                                 f"objects, got {q!r}")
        ins = [q for q in params if isinstance(q, Input)] + list(inputs)
        object.__setattr__(self, "parameters",
                           tuple(dict.fromkeys(q for q in params if isinstance(q, Parameter))))
        object.__setattr__(self, "inputs", tuple(dict.fromkeys(ins)))

    def expressions(self) -> tuple[sympy.Expr, ...]:
        """All expressions of this element (to check their free symbols)."""
        return ()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _law_expr(owner: str, law: Law, arg: sympy.Symbol, pmap: Mapping[str, Parameter],
              what: str) -> sympy.Expr:
    try:
        out = law(arg, **{k: p.symbol for k, p in pmap.items()})
    except Exception as exc:  # the user's callable failed on a symbolic argument
        raise ModelError(
            f"element {owner!r}: the {what} law raised {type(exc).__name__}: {exc}. Laws receive "
            "sympy symbols and must use sympy functions (sympy.tanh, not math.tanh)"
        ) from None
    return as_expr(out)


def _law_params(owner: str, params: Mapping[str, Value] | None, plist: list[Parameter],
                inputs: list[Input]) -> dict[str, Parameter]:
    pmap: dict[str, Parameter] = {}
    for key, val in (params or {}).items():
        if not isinstance(key, str) or not key.isidentifier():
            raise ModelError(f"element {owner!r}: law parameter name {key!r} is not an identifier")
        if isinstance(val, Input):  # a law modulated by a signal (a brake's normal force)
            inputs.append(val)
            pmap[key] = val  # type: ignore[assignment]
            continue
        if isinstance(val, Parameter):
            pmap[key] = val
        elif is_quantity(val):  # an undeclared unit: kept in SI base units
            pmap[key] = Parameter(f"{owner}.{key}", to_unit(val, "", what=f"element {owner!r}: "
                                                           f"law parameter {key}"))
        else:
            pmap[key] = Parameter(f"{owner}.{key}", float(as_expr(val)))
        plist.append(pmap[key])
    return pmap
