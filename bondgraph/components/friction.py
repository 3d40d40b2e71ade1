"""Friction components (rotational and translational) with asymmetric Stribeck laws.

A friction component sits between two flanges like a damper: its law relates the force (torque)
``f`` transmitted from ``flange_b`` to ``flange_a`` to the relative velocity ``v_rel = v_b - v_a``;
``f * v_rel >= 0`` (it only dissipates). To rub against the housing, connect ``flange_a`` to a
:class:`~bondgraph.components.translational.Fixed` (``v_rel`` is then the flange's velocity).

Two realisations (:class:`FrictionRealisation`) of one :class:`~bondgraph.friction.FrictionLaw`:

``SMOOTH``
    an R element with the tanh-regularised effort law; every number of the law is a Parameter
    named ``"<component>.<role>"`` (``Fc_pos``, ``Fs_pos``, ``vs_pos``, ``b_pos``, the same with
    ``_neg``, and ``v_reg``), so it can be changed at simulate time without recompiling.
``INPUT``
    an effort source whose value is the Input ``"<component>.f"`` [N or N*m]: the compiled model
    leaves the friction force open, and :class:`bondgraph.stickslip.StickSlipStepper` sets it at
    every step by Karnopp's rule (stiction without creep).

Examples
--------
>>> from bondgraph.friction import FrictionLaw
>>> fr = TranslationalFriction("bearing", law=FrictionLaw.symmetric(2.0, viscous=10.0))
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, ClassVar

from ..elements import R, Se
from ..errors import ParameterError
from ..friction import FRICTION_ROLES, FrictionLaw
from ..symbols import Input, Parameter
from .base import BuildContext, Component, Domain

__all__ = ["FrictionRealisation", "TranslationalFriction", "RotationalFriction",
           "friction_parameter_names"]

_DESCR = {"Fc": "Coulomb friction level", "Fs": "breakaway (static) friction level",
          "vs": "Stribeck velocity", "b": "viscous friction coefficient"}


class FrictionRealisation(Enum):
    """How a friction component appears in the compiled model."""

    SMOOTH = "smooth"   # tanh-regularised law inside the ODE
    INPUT = "input"     # the force is an Input, set by a stick-slip stepper


class _Friction(Component):
    DOMAIN: ClassVar[Domain]
    FORCE_UNIT: ClassVar[str]
    VEL_UNIT: ClassVar[str]
    DAMP_UNIT: ClassVar[str]
    name: str
    law: FrictionLaw
    v_reg: float
    realisation: FrictionRealisation

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def check(self) -> None:
        if not isinstance(self.law, FrictionLaw):
            raise ParameterError(f"{type(self).__name__} {self.name!r}: law must be a "
                                 f"bondgraph.friction.FrictionLaw, got {self.law!r}")
        if not isinstance(self.realisation, FrictionRealisation):
            raise ParameterError(f"{type(self).__name__} {self.name!r}: realisation must be a "
                                 f"FrictionRealisation, got {self.realisation!r}")
        try:
            ok = float(self.v_reg) > 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ParameterError(f"{type(self).__name__} {self.name!r}: v_reg must be a "
                                 f"positive regularisation velocity [{self.VEL_UNIT}], got "
                                 f"{self.v_reg!r}")

    def _unit(self, role: str) -> str:
        return {"Fc": self.FORCE_UNIT, "Fs": self.FORCE_UNIT, "vs": self.VEL_UNIT,
                "b": self.DAMP_UNIT}[role]

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        branch = ctx.branch(self, self.flange_b, self.flange_a)  # type: ignore[attr-defined]
        if self.realisation is FrictionRealisation.INPUT:
            force = Input(f"{q}.f", self.FORCE_UNIT, "friction force opposing v_b - v_a")
            ctx.bg.connect(branch, Se(q, force, unit=self.FORCE_UNIT))
            return
        params: dict[str, Parameter] = {}
        for key, val in self.law.values().items():
            role, tag = key.split("_")
            params[key] = Parameter(f"{q}.{key}", val, self._unit(role),
                                    f"{_DESCR[role]}, {'positive' if tag == 'pos' else 'negative'}"
                                    " direction")
        params["v_reg"] = Parameter(f"{q}.v_reg", float(self.v_reg), self.VEL_UNIT,
                                    "regularisation velocity of the smooth friction law")
        law = self.law

        def effort(v: Any, **p: Any) -> Any:
            return law.smooth_expr(v, p, p["v_reg"])
        ctx.bg.connect(branch, R(q, effort_law=effort, params=params, unit=self.FORCE_UNIT))


def friction_parameter_names(component_name: str) -> dict[str, str]:
    """ODE parameter name of each role of a SMOOTH friction component called ``component_name``."""
    out = {f"{r}_{t}": f"{component_name}.{r}_{t}" for t in ("pos", "neg") for r in FRICTION_ROLES}
    out["v_reg"] = f"{component_name}.v_reg"
    return out


@dataclass(frozen=True, eq=False, repr=False)
class TranslationalFriction(_Friction):
    """Asymmetric Coulomb + viscous + Stribeck friction between two translational flanges.

    Connectors: ``flange_a``, ``flange_b``; ``v_rel = v_b - v_a`` [m/s].
    Parameters: ``law`` (levels [N], velocities [m/s], viscous [N*s/m]), ``v_reg`` [m/s]
    (regularisation velocity of the SMOOTH realisation), ``realisation``.
    Inputs (INPUT realisation): ``"<name>.f"`` [N].
    """

    name: str
    law: FrictionLaw = None  # type: ignore[assignment]
    v_reg: float = 1e-6
    realisation: FrictionRealisation = FrictionRealisation.SMOOTH
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    FORCE_UNIT: ClassVar = "N"
    VEL_UNIT: ClassVar = "m/s"
    DAMP_UNIT: ClassVar = "N*s/m"


@dataclass(frozen=True, eq=False, repr=False)
class RotationalFriction(_Friction):
    """Asymmetric Coulomb + viscous + Stribeck friction between two rotational flanges.

    Connectors: ``flange_a``, ``flange_b``; ``w_rel = w_b - w_a`` [rad/s].
    Parameters: ``law`` (levels [N*m], velocities [rad/s], viscous [N*m*s/rad]), ``v_reg``
    [rad/s], ``realisation``. Inputs (INPUT realisation): ``"<name>.f"`` [N*m].
    """

    name: str
    law: FrictionLaw = None  # type: ignore[assignment]
    v_reg: float = 1e-6
    realisation: FrictionRealisation = FrictionRealisation.SMOOTH
    DOMAIN: ClassVar = Domain.ROTATIONAL
    FORCE_UNIT: ClassVar = "N*m"
    VEL_UNIT: ClassVar = "rad/s"
    DAMP_UNIT: ClassVar = "N*m*s/rad"
