"""Components that join domains: EMF / DC motor (electrical <-> rotational), ideal gear
(rotational <-> rotational) and lead screw (rotational <-> translational)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import sympy

from ..elements import GY, TF
from ..symbols import Parameter
from .base import (EFFICIENCY, POSITIVE, BuildContext, Component, Domain, Model, Port,
                   Subsystem, check_value)
from .electrical import Inductor, Resistor
from .rotational import Inertia

__all__ = ["EMF", "DCMotor", "IdealGear", "LeadScrew"]


def _sym(x: Any) -> Any:
    return x.symbol if isinstance(x, Parameter) else x


def _uses(*xs: Any) -> tuple[Parameter, ...]:
    return tuple(x for x in xs if isinstance(x, Parameter))


@dataclass(frozen=True, eq=False, repr=False)
class EMF(Component):
    """Electromotive force of a DC machine: ``v = k * w``, ``tau = k * i`` (a gyrator).

    Connectors: ``p``, ``n`` (armature pins), ``flange`` (rotor; the housing is fixed).
    Parameters: ``k`` [V*s/rad] = [N*m/A] (> 0).
    """

    name: str
    k: Any = 1.0
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL),
                       ("flange", Domain.ROTATIONAL))

    def check(self) -> None:
        check_value(self, "k", self.k, "V*s/rad", positive=True)

    def build(self, ctx: BuildContext) -> None:
        k = ctx.param(self, "k", self.k, "V*s/rad", "EMF constant", **POSITIVE)
        gy = GY(ctx.qual(self), ratio=k)
        ctx.bg.connect(ctx.branch(self, self.p, self.n), gy.port(0))
        ctx.bg.connect(gy.port(1), ctx.node(self.flange))


@dataclass(frozen=True, eq=False, repr=False)
class DCMotor(Subsystem):
    """Permanent-magnet DC motor: armature resistance and inductance, EMF, rotor inertia.

    States: ``L.i`` armature current [A], ``rotor.w`` rotor speed [rad/s] (when ``J > 0``).
    Connectors: ``p``, ``n`` (armature), ``shaft`` (rotor flange).
    Parameters: ``R`` [Ohm], ``L`` [H], ``k`` [V*s/rad], ``J`` [kg*m^2] (0: no rotor inertia).
    """

    name: str
    R: Any = 1.0
    L: Any = 1e-3
    k: Any = 0.01
    J: Any = 0.0
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL),
                       ("shaft", Domain.ROTATIONAL))

    def check(self) -> None:
        check_value(self, "R", self.R, "Ohm", nonnegative=True)
        check_value(self, "L", self.L, "H", positive=True)
        check_value(self, "k", self.k, "V*s/rad", positive=True)
        check_value(self, "J", self.J, "kg*m^2", nonnegative=True)

    def contents(self) -> tuple[Model, Mapping[str, Port]]:
        m = Model(self.name)
        r = m.add(Resistor("R", R=self.R))
        ind = m.add(Inductor("L", L=self.L))
        emf = m.add(EMF("emf", k=self.k))
        m.connect(r.n, ind.p)
        m.connect(ind.n, emf.p)
        shaft = emf.flange
        if not (isinstance(self.J, (int, float)) and self.J == 0):
            rotor = m.add(Inertia("rotor", J=self.J))
            m.connect(emf.flange, rotor.flange)
            shaft = rotor.flange
        return m, {"p": r.p, "n": emf.n, "shaft": shaft}


@dataclass(frozen=True, eq=False, repr=False)
class IdealGear(Component):
    """Ideal gear: ``phi_a = ratio * phi_b``, so ``tau_b = ratio * efficiency * tau_a``.

    Connectors: ``flange_a`` (input, fast side), ``flange_b`` (output, slow side for ratio > 1).
    Parameters: ``ratio`` [-], ``efficiency`` [-] in (0, 1] (losses while driven from ``a``
    only; deprecated below 1: use :class:`~bondgraph.components.gears.LossyGear`).
    """

    name: str
    ratio: Any = 1.0
    efficiency: Any = 1.0
    PORTS: ClassVar = (("flange_a", Domain.ROTATIONAL), ("flange_b", Domain.ROTATIONAL))

    def check(self) -> None:
        check_value(self, "ratio", self.ratio, "1", positive=True)
        _check_eff(self, self.efficiency)
        if not (isinstance(self.efficiency, (int, float)) and self.efficiency == 1):
            import warnings
            # stacklevel 4: check <- Component.__post_init__ <- __init__ <- the caller's line
            warnings.warn(f"IdealGear {self.name!r}: efficiency < 1 is applied only while the "
                          "gear is driven from flange_a (back-driven it would create energy); "
                          "use LossyGear(ratio, eta_ab=..., eta_ba=...) for losses in both "
                          "directions", DeprecationWarning, stacklevel=4)

    def build(self, ctx: BuildContext) -> None:
        ratio = ctx.param(self, "ratio", self.ratio, "1", "gear ratio w_a/w_b", **POSITIVE)
        eta = _eff_param(ctx, self, self.efficiency)
        tf = TF(ctx.qual(self), ratio=1 / _sym(ratio), efficiency=_sym(eta) if eta != 1 else 1.0,
                uses=_uses(ratio, eta))
        ctx.bg.connect(ctx.node(self.flange_a), tf.port(0))
        ctx.bg.connect(tf.port(1), ctx.node(self.flange_b))


@dataclass(frozen=True, eq=False, repr=False)
class LeadScrew(Component):
    """Lead screw: the nut advances ``lead`` per turn: ``v = lead / (2 pi) * w``.

    Driven from the screw, the torque needed for a nut force ``F`` is
    ``tau = lead / (2 pi) * F / efficiency`` (energy consistent: the screw loses
    ``(1 - efficiency)`` of the input power).

    Connectors: ``shaft`` (rotational), ``nut`` (translational).
    Parameters: ``lead`` [m/rev] (> 0), ``efficiency`` [-] in (0, 1].
    """

    name: str
    lead: Any = 0.002
    efficiency: Any = 1.0
    PORTS: ClassVar = (("shaft", Domain.ROTATIONAL), ("nut", Domain.TRANSLATIONAL))

    def check(self) -> None:
        check_value(self, "lead", self.lead, "m", positive=True)
        _check_eff(self, self.efficiency)

    def build(self, ctx: BuildContext) -> None:
        lead = ctx.param(self, "lead", self.lead, "m", "advance per revolution", **POSITIVE)
        eta = _eff_param(ctx, self, self.efficiency)
        tf = TF(ctx.qual(self), ratio=_sym(lead) / (2 * sympy.pi),
                efficiency=_sym(eta) if eta != 1 else 1.0, uses=_uses(lead, eta))
        ctx.bg.connect(ctx.node(self.shaft), tf.port(0))
        ctx.bg.connect(tf.port(1), ctx.node(self.nut))


def _check_eff(comp: Component, eta: Any) -> None:
    check_value(comp, "efficiency", eta, "1", positive=True)
    v = eta.value if isinstance(eta, Parameter) else eta
    if isinstance(v, (int, float)) and v > 1:
        from ..errors import ParameterError
        raise ParameterError(f"{type(comp).__name__} {comp.name!r}: efficiency must be in (0, 1], "
                             f"got {v}")


def _eff_param(ctx: BuildContext, comp: Component, eta: Any) -> Any:
    if isinstance(eta, (int, float)) and eta == 1:
        return 1
    return ctx.param(comp, "efficiency", eta, "1", "efficiency while driven from the input",
                     **EFFICIENCY)
