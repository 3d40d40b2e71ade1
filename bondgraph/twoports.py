"""Two-port elements: transformers and gyrators, fixed or modulated by inputs.

Power enters at port 1 and leaves at port 2 (bond the first connection to port 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import sympy

from .element_base import Element, Law, Value, _collect, _law_expr, _law_params
from .symbols import Input, Parameter

__all__ = ["TF", "GY", "MTF", "MGY"]


@dataclass(frozen=True, eq=False, repr=False)
class TF(Element):
    """Transformer: ``f2 = n * f1`` and ``e1 = n * e2 / efficiency``.

    Power enters at port 1 and leaves at port 2. With ``efficiency`` below 1 the element
    dissipates ``(1/efficiency - 1) * e2 * f2`` while driven from port 1 (a lead screw, a gear
    with losses). A constant efficiency below 1 is only energy consistent while power flows from
    port 1 to port 2: back-driven, it would create energy. For a machine that can be back-driven,
    give ``efficiency_law`` (the efficiency as a function of the power direction) instead.

    Parameters
    ----------
    name : str
        Element name.
    ratio : float, Parameter or expression
        Modulus ``n`` [flow2/flow1].
    efficiency : float, Parameter or expression
        Efficiency [-], default 1 (ideal, power conserving).
    uses : sequence of Parameter
        Parameters appearing in expression arguments (e.g. ``lead / (2*pi)``).
    efficiency_law : callable, optional
        ``efficiency_law(power, **params) -> eta``: the efficiency as a function of the power
        [W] leaving port 2 (positive: driven from port 1; negative: back-driven), e.g. a
        regularised switch between a driving and a back-driving efficiency; replaces
        ``efficiency``. When port 2 also carries the force of dependent storage (a mass rigidly
        coupled through the transformer), the direction is judged without that inertial force
        (quasi-static), which keeps the reduction exact and explicit.
    params : mapping, optional
        Parameters of ``efficiency_law``, passed by keyword as sympy symbols.
    """

    name: str
    ratio: Value = 1.0
    efficiency: Value = 1.0
    uses: Sequence[Parameter | Input] = ()
    efficiency_law: Law | None = None
    params: Mapping[str, Value] | None = None
    n: sympy.Expr = field(init=False, repr=False)
    eta: sympy.Expr = field(init=False, repr=False)
    arg: sympy.Symbol | None = field(init=False, repr=False, default=None)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)
    n_ports = 2
    modulated = False

    def __post_init__(self) -> None:
        ps: list[Any] = list(self.uses)
        us: list[Input] = []
        n = _collect(self.ratio, f"{self.name}.n", "", self.modulated, ps, us, self.name)
        if self.efficiency_law is not None:
            arg = sympy.Dummy("power", real=True)
            object.__setattr__(self, "arg", arg)
            pmap = _law_params(self.name, self.params, ps, us)
            eta: sympy.Expr = _law_expr(self.name, self.efficiency_law, arg, pmap, "efficiency")
        elif isinstance(self.efficiency, (int, float)) and self.efficiency == 1:
            eta = sympy.Integer(1)
        else:
            eta = _collect(self.efficiency, f"{self.name}.eta", "", True, ps, us, self.name)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "eta", eta)
        self._finish(ps, us)

    def expressions(self) -> tuple[sympy.Expr, ...]:
        return (self.n, self.eta)


@dataclass(frozen=True, eq=False, repr=False)
class GY(Element):
    """Gyrator: ``e1 = r * f2`` and ``e2 = r * f1`` (a DC motor's EMF, a hydraulic piston)."""

    name: str
    ratio: Value = 1.0
    uses: Sequence[Parameter | Input] = ()
    r: sympy.Expr = field(init=False, repr=False)
    parameters: tuple[Parameter, ...] = field(init=False, repr=False)
    inputs: tuple[Input, ...] = field(init=False, repr=False)
    n_ports = 2
    modulated = False

    def __post_init__(self) -> None:
        ps: list[Any] = list(self.uses)
        us: list[Input] = []
        r = _collect(self.ratio, f"{self.name}.r", "", self.modulated, ps, us, self.name)
        object.__setattr__(self, "r", r)
        self._finish(ps, us)

    def expressions(self) -> tuple[sympy.Expr, ...]:
        return (self.r,)


@dataclass(frozen=True, eq=False, repr=False)
class MTF(TF):
    """Modulated transformer: the ratio may depend on inputs (``ratio=2 * theta_cmd``)."""

    modulated = True


@dataclass(frozen=True, eq=False, repr=False)
class MGY(GY):
    """Modulated gyrator: the ratio may depend on inputs (a field-controlled motor)."""

    modulated = True
