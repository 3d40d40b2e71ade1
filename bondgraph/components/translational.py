"""Translational mechanics (across: velocity [m/s], through: force [N])."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .base import Component, Domain
from .mechanical import (MechDamper, MechFixed, MechInertial, MechSource, MechSpeedSource,
                         MechSpring)

__all__ = ["Mass", "Spring", "Damper", "ForceSource", "VelocitySource", "Fixed"]


class _Trans:
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    POS: ClassVar = "s"
    VEL: ClassVar = "v"
    POS_UNIT: ClassVar = "m"
    STIFF_UNIT: ClassVar = "N/m"
    DAMP_UNIT: ClassVar = "N*s/m"
    MASS_UNIT: ClassVar = "kg"


@dataclass(frozen=True, eq=False, repr=False)
class Mass(_Trans, MechInertial, Component):
    """Sliding mass ``m * dv/dt = f`` (the sum of the forces on ``flange``).

    States: ``v`` [m/s] (start ``v0``); with ``s0`` given also ``s`` [m] (start ``s0``,
    ``ds/dt = v``). Connectors: ``flange``. Parameters: ``m`` [kg].
    Variables: ``v``, ``a`` = dv/dt [m/s^2], ``s`` (with ``s0``).
    """

    name: str
    m: float = 1.0
    v0: float = 0.0
    s0: float | None = None
    ROLE: ClassVar = "m"
    START: ClassVar = "v0"
    POS_START: ClassVar = "s0"



@dataclass(frozen=True, eq=False, repr=False)
class Spring(_Trans, MechSpring):
    """Linear spring ``f = c * (s_rel - s_rel0)``, ``s_rel = s_b - s_a``.

    States: ``deflection`` [m] (start ``deflection0``). Connectors: ``flange_a``, ``flange_b``.
    Parameters: ``c`` [N/m].
    """


@dataclass(frozen=True, eq=False, repr=False)
class Damper(_Trans, MechDamper):
    """Linear damper ``f = d * (v_b - v_a)``. Parameters: ``d`` [N*s/m]."""


@dataclass(frozen=True, eq=False, repr=False)
class ForceSource(_Trans, MechSource, Component):
    """Force ``f`` [N] (number or Input) pushing ``flange`` in the positive direction."""

    name: str
    f: object = 0.0
    ROLE: ClassVar = "f"



@dataclass(frozen=True, eq=False, repr=False)
class VelocitySource(_Trans, MechSpeedSource, Component):
    """Imposed velocity ``v`` [m/s] (number or Input) of ``flange``."""

    name: str
    v: object = 0.0



@dataclass(frozen=True, eq=False, repr=False)
class Fixed(_Trans, MechFixed):
    """Frame: ``flange`` does not move."""
