"""Simscape/Modelica-like components with across/through ports, mapped onto bond graphs.

Sign convention: through variables are positive *into* a component at a port.
"""

from . import electrical, rotational, translational
from .base import BuildContext, Component, Domain, Model, Port, Subsystem
from .electrical import Capacitor, CurrentSource, Ground, Inductor, Resistor, VoltageSource
from .electromechanical import EMF, DCMotor, IdealGear, LeadScrew
from .friction_tables import (RotationalBrake, RotationalTabulatedFriction, TabulatedFrictionLaw,
                              TranslationalBrake, TranslationalTabulatedFriction)
from .gears import LossyGear
from .sensors import (AngleSensor, CurrentSensor, ForceSensor, PositionSensor, PotentialSensor,
                      RelativeAngleSensor, RelativePositionSensor, RelativeSpeedSensor,
                      RelativeVelocitySensor, SpeedSensor, TorqueSensor, VelocitySensor,
                      VoltageSensor)
from .springdamper import RotationalSpringDamper, TranslationalSpringDamper
from .stops import (RotationalElastoGap, RotationalHardStop, TranslationalElastoGap,
                    TranslationalHardStop)

__all__ = [
    "BuildContext", "Component", "Domain", "Model", "Port", "Subsystem",
    "electrical", "rotational", "translational",
    "Capacitor", "CurrentSource", "Ground", "Inductor", "Resistor", "VoltageSource",
    "EMF", "DCMotor", "IdealGear", "LeadScrew", "LossyGear",
    "RotationalSpringDamper", "TranslationalSpringDamper",
    "TranslationalElastoGap", "RotationalElastoGap", "TranslationalHardStop", "RotationalHardStop",
    "TabulatedFrictionLaw", "RotationalTabulatedFriction", "TranslationalTabulatedFriction",
    "RotationalBrake", "TranslationalBrake",
    "AngleSensor", "CurrentSensor", "ForceSensor", "PositionSensor", "PotentialSensor",
    "RelativeAngleSensor", "RelativePositionSensor", "RelativeSpeedSensor",
    "RelativeVelocitySensor", "SpeedSensor", "TorqueSensor", "VelocitySensor", "VoltageSensor",
]
