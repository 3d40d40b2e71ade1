"""Rotational mechanics (across: angular velocity [rad/s], through: torque [N*m])."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .base import Component, Domain
from .mechanical import (MechDamper, MechFixed, MechInertial, MechSource, MechSpeedSource,
                         MechSpring)

__all__ = ["Inertia", "Spring", "Damper", "TorqueSource", "SpeedSource", "Fixed"]


class _Rot:
    DOMAIN: ClassVar = Domain.ROTATIONAL
    POS: ClassVar = "phi"
    VEL: ClassVar = "w"
    POS_UNIT: ClassVar = "rad"
    STIFF_UNIT: ClassVar = "N*m/rad"
    DAMP_UNIT: ClassVar = "N*m*s/rad"
    MASS_UNIT: ClassVar = "kg*m^2"


@dataclass(frozen=True, eq=False, repr=False)
class Inertia(_Rot, MechInertial, Component):
    """Rotating body ``J * dw/dt = tau`` (the sum of the torques on ``flange``).

    States: ``w`` [rad/s] (start ``w0``); with ``phi0`` given also ``phi`` [rad] (start
    ``phi0``, ``dphi/dt = w``). Connectors: ``flange``. Parameters: ``J`` [kg*m^2].
    Variables: ``w``, ``a`` = dw/dt [rad/s^2], ``phi`` (with ``phi0``).
    """

    name: str
    J: float = 1.0
    w0: float = 0.0
    phi0: float | None = None
    ROLE: ClassVar = "J"
    START: ClassVar = "w0"
    POS_START: ClassVar = "phi0"



@dataclass(frozen=True, eq=False, repr=False)
class Spring(_Rot, MechSpring):
    """Torsion spring ``tau = c * (phi_rel - phi_rel0)``, ``phi_rel = phi_b - phi_a``.

    States: ``deflection`` [rad] (``phi_rel - phi_rel0``, start ``deflection0``).
    Connectors: ``flange_a``, ``flange_b``. Parameters: ``c`` [N*m/rad].
    """


@dataclass(frozen=True, eq=False, repr=False)
class Damper(_Rot, MechDamper):
    """Linear rotational damper ``tau = d * (w_b - w_a)``. Parameters: ``d`` [N*m*s/rad]."""


@dataclass(frozen=True, eq=False, repr=False)
class TorqueSource(_Rot, MechSource, Component):
    """Torque ``tau`` [N*m] (number or Input) accelerating ``flange``, reacting on the housing."""

    name: str
    tau: object = 0.0
    ROLE: ClassVar = "tau"



@dataclass(frozen=True, eq=False, repr=False)
class SpeedSource(_Rot, MechSpeedSource, Component):
    """Imposed angular velocity ``w`` [rad/s] (number or Input) of ``flange``."""

    name: str
    w: object = 0.0



@dataclass(frozen=True, eq=False, repr=False)
class Fixed(_Rot, MechFixed):
    """Housing: ``flange`` does not rotate."""
