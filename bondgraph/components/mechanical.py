"""Shared one-dimensional mechanics, used by the rotational and translational domains.

Each class here is domain-generic; :mod:`.rotational` and :mod:`.translational` give them their
names, ports and units. Two-flange elements follow Modelica: relative motion is
``flange_b - flange_a`` and the force/torque is the one acting *on* ``flange_b``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy

from ..elements import C, Df, I, R, Se, Sf, StorageState
from .base import NONNEGATIVE, POSITIVE, BuildContext, Component, Domain, check_value

__all__ = ["MechInertial", "MechSpring", "MechDamper", "MechSource", "MechSpeedSource", "MechFixed"]


class _Units:
    DOMAIN: ClassVar[Domain]
    POS: ClassVar[str]      # "phi" / "s"
    VEL: ClassVar[str]      # "w" / "v"
    POS_UNIT: ClassVar[str]
    STIFF_UNIT: ClassVar[str]
    DAMP_UNIT: ClassVar[str]
    MASS_UNIT: ClassVar[str]


class MechInertial(_Units):
    """A body moving against the inertial frame; state: its velocity.

    Concrete classes name the inertia field ``ROLE`` and the start-velocity field ``START``.
    """

    ROLE: ClassVar[str] = "J"
    START: ClassVar[str] = "w0"
    POS_START: ClassVar[str] = "phi0"  # field of the optional start angle/position

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange", self.DOMAIN),)

    def check(self) -> None:
        check_value(self, self.ROLE, getattr(self, self.ROLE), self.MASS_UNIT,  # type: ignore[arg-type]
                    positive=True)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)  # type: ignore[arg-type]
        k = ctx.param(self, self.ROLE, getattr(self, self.ROLE), self.MASS_UNIT,  # type: ignore[arg-type]
                      "inertia", **POSITIVE)
        ctx.bg.connect(ctx.node(self.flange),  # type: ignore[attr-defined]
                       I(q, i=k, state=StorageState.COENERGY, state_name=f"{q}.{self.VEL}",
                         start=float(getattr(self, self.START)),
                         state_unit=self.DOMAIN.across_unit))
        pos0 = getattr(self, self.POS_START, None)
        if pos0 is not None:  # the angle/position as a state: the integral of the velocity
            ctx.bg.connect(ctx.node(self.flange),  # type: ignore[attr-defined]
                           Df(f"{q}#{self.POS}", output=f"{q}.{self.POS}", integrate=True,
                              start=float(pos0), unit=self.POS_UNIT))


@dataclass(frozen=True, eq=False, repr=False)
class MechSpring(Component, _Units):
    """Linear spring ``f = c * (rel - rel0)``; state: the deflection ``rel - rel0``."""

    name: str
    c: Any = 1.0
    deflection0: float = 0.0

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def check(self) -> None:
        check_value(self, "c", self.c, self.STIFF_UNIT, positive=True)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        c = ctx.param(self, "c", self.c, self.STIFF_UNIT, "stiffness", **POSITIVE)
        j = ctx.branch(self, self.flange_b, self.flange_a)
        ctx.bg.connect(j, C(q, c=1 / c.symbol if hasattr(c, "symbol") else 1 / c,
                            uses=(c,) if hasattr(c, "symbol") else (),
                            state_name=f"{q}.deflection", start=self.deflection0,
                            state_unit=self.POS_UNIT))


@dataclass(frozen=True, eq=False, repr=False)
class MechDamper(Component, _Units):
    """Linear damper ``f = d * (v_b - v_a)``."""

    name: str
    d: Any = 1.0

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def check(self) -> None:
        check_value(self, "d", self.d, self.DAMP_UNIT, nonnegative=True)

    def build(self, ctx: BuildContext) -> None:
        d = ctx.param(self, "d", self.d, self.DAMP_UNIT, "damping", **NONNEGATIVE)
        ctx.bg.connect(ctx.branch(self, self.flange_b, self.flange_a), R(ctx.qual(self), r=d))


class MechSource(_Units):
    """Ideal torque/force source acting on ``flange`` against the frame (number or Input).

    Concrete classes name the value field ``ROLE``.
    """

    ROLE: ClassVar[str] = "tau"

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange", self.DOMAIN),)

    def check(self) -> None:
        check_value(self, self.ROLE, getattr(self, self.ROLE),  # type: ignore[arg-type]
                    self.DOMAIN.through_unit, allow_input=True)

    def build(self, ctx: BuildContext) -> None:
        v = ctx.param(self, self.ROLE, getattr(self, self.ROLE),  # type: ignore[arg-type]
                      self.DOMAIN.through_unit)
        ctx.bg.connect(Se(ctx.qual(self), v, unit=self.DOMAIN.through_unit),  # type: ignore[arg-type]
                       ctx.node(self.flange))  # type: ignore[attr-defined]


class MechSpeedSource(_Units):
    """Ideal velocity source imposing the velocity of ``flange`` (number or Input)."""

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange", self.DOMAIN),)

    def check(self) -> None:
        check_value(self, self.VEL, getattr(self, self.VEL),  # type: ignore[arg-type]
                    self.DOMAIN.across_unit, allow_input=True)

    def build(self, ctx: BuildContext) -> None:
        v = ctx.param(self, self.VEL, getattr(self, self.VEL),  # type: ignore[arg-type]
                      self.DOMAIN.across_unit)
        ctx.bg.connect(Sf(ctx.qual(self), v, unit=self.DOMAIN.across_unit),  # type: ignore[arg-type]
                       ctx.node(self.flange))  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False, repr=False)
class MechFixed(Component, _Units):
    """The housing / inertial frame: ``flange`` does not move."""

    name: str

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange", self.DOMAIN),)

    def build(self, ctx: BuildContext) -> None:
        ctx.bg.connect(Sf(ctx.qual(self), sympy.Integer(0)), ctx.node(self.flange))
