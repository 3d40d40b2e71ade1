"""Bond-graph primitives: sources, storage, dissipation, two-ports and detectors.

Every element is an immutable value (a frozen dataclass compared by identity). Numbers given to an
element become :class:`~bondgraph.symbols.Parameter` objects named ``"<element>.<role>"``, so the
derived equations stay symbolic and exact; nonlinear constitutive laws are Python callables that
receive sympy symbols and return sympy expressions.

Sign convention: a one-port element's law relates the effort ``e`` and the flow ``f`` *into* the
element (the power ``e*f`` it absorbs). Sources set their bond's variable to their value whatever the
bond's orientation. Two-ports take power in at port 1 and give it out at port 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Mapping, Sequence

import sympy

from .element_base import Element, ElementPort, Law, Value, _collect, _law_expr, _law_params
from .errors import ModelError, ParameterError
from .symbols import Input, Parameter
from .units import to_unit
from .twoports import GY, MGY, MTF, TF

__all__ = [
    "Element", "ElementPort", "Se", "Sf", "R", "C", "I", "TF", "GY", "MTF", "MGY",
    "De", "Df", "ZeroJunction", "OneJunction", "Junction", "StorageState",
]


class StorageState(Enum):
    """Which variable a storage element uses as its state.

    ``ENERGY``: the textbook energy variable (displacement ``q`` for C, momentum ``p`` for I).
    ``COENERGY``: the co-energy variable (effort for C, flow for I); linear elements only.
    """

    ENERGY = "energy"
    COENERGY = "coenergy"


# --------------------------------------------------------------------------------------- sources
@dataclass(frozen=True, eq=False, repr=False)
class Se(Element):
    """Effort source: sets the effort of its bond to ``effort`` (a number, parameter or input).

    Examples
    --------
    >>> V = Input("V", "V")
    >>> src = Se("battery", V)
    """

    name: str
    effort: Value = 0.0
    unit: str = ""
    uses: Sequence[Parameter | Input] = ()
    expr: sympy.Expr = field(init=False, repr=False)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        ps: list[Any] = list(self.uses)
        us: list[Input] = []
        object.__setattr__(self, "expr", _collect(self.effort, f"{self.name}.e", self.unit,
                                                  True, ps, us, self.name))
        self._finish(ps, us)

    def expressions(self) -> tuple[sympy.Expr, ...]:
        return (self.expr,)


@dataclass(frozen=True, eq=False, repr=False)
class Sf(Element):
    """Flow source: sets the flow of its bond to ``flow`` (a number, parameter or input)."""

    name: str
    flow: Value = 0.0
    unit: str = ""
    uses: Sequence[Parameter | Input] = ()
    expr: sympy.Expr = field(init=False, repr=False)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        ps: list[Any] = list(self.uses)
        us: list[Input] = []
        object.__setattr__(self, "expr", _collect(self.flow, f"{self.name}.f", self.unit,
                                                  True, ps, us, self.name))
        self._finish(ps, us)

    def expressions(self) -> tuple[sympy.Expr, ...]:
        return (self.expr,)


# --------------------------------------------------------------------------------------- R
@dataclass(frozen=True, eq=False, repr=False)
class R(Element):
    """Resistive element: ``e = r * f`` or a nonlinear law.

    Parameters
    ----------
    name : str
        Element name.
    r : float or Parameter, optional
        Linear resistance [effort/flow], e.g. [Ohm] or [N*s/m].
    effort_law : callable, optional
        ``effort_law(f, **params) -> e`` (resistance form), e.g. a friction force of velocity.
    flow_law : callable, optional
        ``flow_law(e, **params) -> f`` (conductance form). Give both forms of a nonlinear law
        when the element may be forced into either causality and the law has no closed inverse.
    params : mapping of str to float or Parameter
        Parameters of the laws, passed to them by keyword as sympy symbols [each in SI base units].

    Examples
    --------
    >>> import sympy
    >>> fr = R("friction", effort_law=lambda v, Fc, b: Fc * sympy.tanh(v / 1e-3) + b * v,
    ...        params={"Fc": 2.0, "b": 30.0})
    """

    name: str
    r: Value | None = None
    effort_law: Law | None = None
    flow_law: Law | None = None
    params: Mapping[str, Value] | None = None
    unit: str = ""
    uses: Sequence[Parameter | Input] = ()
    arg: sympy.Symbol = field(init=False, repr=False)
    e_of_f: sympy.Expr | None = field(init=False, repr=False)
    f_of_e: sympy.Expr | None = field(init=False, repr=False)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        ps: list[Any] = list(self.uses)
        us: list[Input] = []
        arg = sympy.Dummy("x", real=True)
        object.__setattr__(self, "arg", arg)
        if (self.r is None) == (self.effort_law is None and self.flow_law is None):
            raise ModelError(
                f"R {self.name!r}: give either a linear r or a nonlinear effort_law/flow_law"
            )
        e_of_f: sympy.Expr | None = None
        f_of_e: sympy.Expr | None = None
        if self.r is not None:
            r = _collect(self.r, f"{self.name}.r", self.unit, True, ps, us, self.name)
            e_of_f, f_of_e = r * arg, arg / r
        else:
            pmap = _law_params(self.name, self.params, ps, us)
            if self.effort_law is not None:
                e_of_f = _law_expr(self.name, self.effort_law, arg, pmap, "effort")
            if self.flow_law is not None:
                f_of_e = _law_expr(self.name, self.flow_law, arg, pmap, "flow")
        object.__setattr__(self, "e_of_f", e_of_f)
        object.__setattr__(self, "f_of_e", f_of_e)
        self._finish(ps, us)

    def expressions(self) -> tuple[sympy.Expr, ...]:
        return tuple(x for x in (self.e_of_f, self.f_of_e) if x is not None)


# --------------------------------------------------------------------------------------- storage
@dataclass(frozen=True, eq=False, repr=False)
class C(Element):
    """Capacitive (compliance) storage: ``e = q / c`` or ``e = law(q)``, ``dq/dt = f``.

    Parameters
    ----------
    name : str
        Element name.
    c : float or Parameter, optional
        Linear capacitance / compliance [flow*time/effort], e.g. [F] or [m/N] (1/stiffness).
    law : callable, optional
        ``law(q, **params) -> e`` for a nonlinear element.
    params : mapping, optional
        Parameters of ``law``.
    state : StorageState
        ``ENERGY`` (state is ``q``, the default) or ``COENERGY`` (state is the effort; linear only).
    state_name : str, optional
        Name of the state; default ``"<name>.q"`` or ``"<name>.e"``.
    start : float
        Initial value of the state [its unit].
    state_unit : str
        Unit of the state.
    """

    name: str
    c: Value | None = None
    law: Law | None = None
    params: Mapping[str, Value] | None = None
    state: StorageState = StorageState.ENERGY
    state_name: str | None = None
    start: float = 0.0
    state_unit: str = ""
    uses: Sequence[Parameter | Input] = ()
    arg: sympy.Symbol = field(init=False, repr=False)
    linear_c: sympy.Expr | None = field(init=False, repr=False)
    e_of_q: sympy.Expr = field(init=False, repr=False)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _storage_init(self, "c", self.c, "q", "e")


@dataclass(frozen=True, eq=False, repr=False)
class I(Element):
    """Inertial storage: ``f = p / i`` or ``f = law(p)``, ``dp/dt = e``.

    Parameters
    ----------
    name : str
        Element name.
    i : float or Parameter, optional
        Linear inertance, e.g. inductance [H], mass [kg] or inertia [kg*m^2].
    law : callable, optional
        ``law(p, **params) -> f`` for a nonlinear element.
    params : mapping, optional
        Parameters of ``law``.
    state : StorageState
        ``ENERGY`` (state is the momentum ``p``, the default) or ``COENERGY`` (state is the flow:
        current, velocity, angular velocity; linear only).
    state_name : str, optional
        Name of the state; default ``"<name>.p"`` or ``"<name>.f"``.
    start : float
        Initial value of the state [the generalised momentum's SI unit: V s, N s or N m s].
    state_unit : str
        Unit of the state.
    """

    name: str
    i: Value | None = None
    law: Law | None = None
    params: Mapping[str, Value] | None = None
    state: StorageState = StorageState.ENERGY
    state_name: str | None = None
    start: float = 0.0
    state_unit: str = ""
    uses: Sequence[Parameter | Input] = ()
    arg: sympy.Symbol = field(init=False, repr=False)
    linear_c: sympy.Expr | None = field(init=False, repr=False)
    e_of_q: sympy.Expr = field(init=False, repr=False)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _storage_init(self, "i", self.i, "p", "f")


def _storage_init(el: Any, role: str, value: Any, energy: str, coenergy: str) -> None:
    """Shared set-up of C and I: ``e_of_q`` is the co-energy variable as a law of the state."""
    ps: list[Any] = list(el.uses)
    us: list[Input] = []
    arg = sympy.Dummy(energy, real=True)
    object.__setattr__(el, "arg", arg)
    if (value is None) == (el.law is None):
        raise ModelError(f"{type(el).__name__} {el.name!r}: give either a linear {role} or a law")
    if not isinstance(el.state, StorageState):
        raise ModelError(f"{type(el).__name__} {el.name!r}: state must be a StorageState")
    if value is not None:
        v = value.value if isinstance(value, Parameter) else value
        if isinstance(v, (int, float)) and not isinstance(v, bool) and not v > 0:
            raise ParameterError(
                f"{type(el).__name__} {el.name!r}: {role} must be > 0 (a passive storage "
                f"element), got {v}")
        k = _collect(value, f"{el.name}.{role}", "", False, ps, us, el.name, minimum=0.0,
                     exclusive_minimum=True)
        object.__setattr__(el, "linear_c", k)
        object.__setattr__(el, "e_of_q", arg / k)
    else:
        if el.state is StorageState.COENERGY:
            raise ModelError(
                f"{type(el).__name__} {el.name!r}: a nonlinear law needs the energy state "
                f"({energy}); use state=StorageState.ENERGY"
            )
        pmap = _law_params(el.name, el.params, ps, us)
        object.__setattr__(el, "linear_c", None)
        object.__setattr__(el, "e_of_q", _law_expr(el.name, el.law, arg, pmap, "constitutive"))
    if el.state_name is None:
        suffix = energy if el.state is StorageState.ENERGY else coenergy
        object.__setattr__(el, "state_name", f"{el.name}.{suffix}")
    object.__setattr__(el, "start", to_unit(el.start, el.state_unit,
                                            what=f"{type(el).__name__} {el.name!r}: start"))
    el._finish(ps, us)


# --------------------------------------------------------------------------------------- detectors
@dataclass(frozen=True, eq=False, repr=False)
class De(Element):
    """Effort detector: draws no flow and outputs the effort (optionally its time integral)."""

    name: str
    output: str | None = None
    integrate: bool = False
    start: float = 0.0
    unit: str = ""
    gain: float = 1.0
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.output is None:
            object.__setattr__(self, "output", self.name)
        self._finish((), ())


@dataclass(frozen=True, eq=False, repr=False)
class Df(Element):
    """Flow detector: imposes no effort and outputs the flow (optionally its time integral)."""

    name: str
    output: str | None = None
    integrate: bool = False
    start: float = 0.0
    unit: str = ""
    gain: float = 1.0
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.output is None:
            object.__setattr__(self, "output", self.name)
        self._finish((), ())


# --------------------------------------------------------------------------------------- junctions
@dataclass(frozen=True, eq=False, repr=False)
class Junction(Element):
    """Base of the 0- and 1-junctions (any number of bonds)."""

    name: str
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)
    n_ports = -1

    def __post_init__(self) -> None:
        self._finish((), ())


@dataclass(frozen=True, eq=False, repr=False)
class ZeroJunction(Junction):
    """0-junction: common effort, flows sum to zero (a node of a circuit)."""


@dataclass(frozen=True, eq=False, repr=False)
class OneJunction(Junction):
    """1-junction: common flow, efforts sum to zero (a loop of a circuit, a rigid body)."""

