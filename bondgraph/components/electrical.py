"""Electrical components (across: voltage [V], through: current [A]); pins ``p`` and ``n``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy

from ..elements import C, I, R, Se, Sf, StorageState
from .base import NONNEGATIVE, POSITIVE, BuildContext, Component, Domain, check_value

__all__ = ["Resistor", "Capacitor", "Inductor", "VoltageSource", "CurrentSource", "Ground"]

_PINS = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL))


@dataclass(frozen=True, eq=False, repr=False)
class Resistor(Component):
    """Ideal resistor ``v = R * i``.

    Connectors: ``p``, ``n``. Parameters: ``R`` [Ohm] (>= 0).
    """

    name: str
    R: Any = 1.0
    PORTS: ClassVar = _PINS

    def check(self) -> None:
        check_value(self, "R", self.R, "Ohm", nonnegative=True)

    def build(self, ctx: BuildContext) -> None:
        r = ctx.param(self, "R", self.R, "Ohm", "resistance", **NONNEGATIVE)
        ctx.bg.connect(ctx.branch(self, self.p, self.n), R(ctx.qual(self), r=r, unit="Ohm"))


@dataclass(frozen=True, eq=False, repr=False)
class Capacitor(Component):
    """Ideal capacitor ``i = C dv/dt``.

    States: ``v`` [V] (start ``v0``). Connectors: ``p``, ``n``. Parameters: ``C`` [F] (> 0).
    """

    name: str
    C: Any = 1.0
    v0: float = 0.0
    PORTS: ClassVar = _PINS

    def check(self) -> None:
        check_value(self, "C", self.C, "F", positive=True)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        c = ctx.param(self, "C", self.C, "F", "capacitance", **POSITIVE)
        ctx.bg.connect(ctx.branch(self, self.p, self.n),
                       C(q, c=c, state=StorageState.COENERGY, state_name=f"{q}.v",
                         start=self.v0, state_unit="V"))


@dataclass(frozen=True, eq=False, repr=False)
class Inductor(Component):
    """Ideal inductor ``v = L di/dt``.

    States: ``i`` [A] (start ``i0``). Connectors: ``p``, ``n``. Parameters: ``L`` [H] (> 0).
    """

    name: str
    L: Any = 1.0
    i0: float = 0.0
    PORTS: ClassVar = _PINS

    def check(self) -> None:
        check_value(self, "L", self.L, "H", positive=True)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        ind = ctx.param(self, "L", self.L, "H", "inductance", **POSITIVE)
        ctx.bg.connect(ctx.branch(self, self.p, self.n),
                       I(q, i=ind, state=StorageState.COENERGY, state_name=f"{q}.i",
                         start=self.i0, state_unit="A"))


@dataclass(frozen=True, eq=False, repr=False)
class VoltageSource(Component):
    """Ideal voltage source ``v(p) - v(n) = v``; ``v`` is a number or an :class:`Input` [V]."""

    name: str
    v: Any = 0.0
    PORTS: ClassVar = _PINS

    def check(self) -> None:
        check_value(self, "v", self.v, "V", allow_input=True)

    def build(self, ctx: BuildContext) -> None:
        v = ctx.param(self, "V", self.v, "V", "source voltage")
        # branch n -> p with the source bonded *into* it: its effort is v(p) - v(n) and its
        # flow the current it delivers out of p, so the power arrow points out of the source
        ctx.bg.connect(Se(ctx.qual(self), v, unit="V"), ctx.branch(self, self.n, self.p))


@dataclass(frozen=True, eq=False, repr=False)
class CurrentSource(Component):
    """Ideal current source: current ``i`` flows into ``p``, through the source, out of ``n``."""

    name: str
    i: Any = 0.0
    PORTS: ClassVar = _PINS

    def check(self) -> None:
        check_value(self, "i", self.i, "A", allow_input=True)

    def build(self, ctx: BuildContext) -> None:
        i = ctx.param(self, "I", self.i, "A", "source current")
        ctx.bg.connect(ctx.branch(self, self.p, self.n), Sf(ctx.qual(self), i, unit="A"))


@dataclass(frozen=True, eq=False, repr=False)
class Ground(Component):
    """Electrical reference: the potential of pin ``p`` is zero."""

    name: str
    PORTS: ClassVar = (("p", Domain.ELECTRICAL),)

    def build(self, ctx: BuildContext) -> None:
        ctx.bg.connect(Se(ctx.qual(self), sympy.Integer(0), unit="V"), ctx.node(self.p))
