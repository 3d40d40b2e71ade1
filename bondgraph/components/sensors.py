"""Ideal sensors: they exchange no power and produce named outputs ``"<sensor>.<quantity>"``.

Across sensors (velocity, angle, voltage) draw no through variable; through sensors (current,
torque, force) impose no across drop. Position sensors integrate velocity into a state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..elements import De, Df
from .base import BuildContext, Component, Domain

__all__ = [
    "AngleSensor", "SpeedSensor", "RelativeAngleSensor", "RelativeSpeedSensor", "TorqueSensor",
    "PositionSensor", "VelocitySensor", "RelativePositionSensor", "RelativeVelocitySensor",
    "ForceSensor", "CurrentSensor", "VoltageSensor", "PotentialSensor",
]


def _across_detector(domain: Domain):  # type: ignore[no-untyped-def]
    """Detector that measures the across variable: draws no through."""
    return De if domain.across_is_effort else Df


def _through_detector(domain: Domain):  # type: ignore[no-untyped-def]
    """Detector that measures the through variable: no across drop."""
    return Df if domain.across_is_effort else De


class _Absolute(Component):
    DOMAIN: ClassVar[Domain]
    QUANTITY: ClassVar[str]
    UNIT: ClassVar[str]
    INTEGRATE: ClassVar[bool] = False
    start: float = 0.0

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange" if self.DOMAIN is not Domain.ELECTRICAL else "p", self.DOMAIN),)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        port = next(iter(self.ports.values()))
        det = _across_detector(self.DOMAIN)(q, output=f"{q}.{self.QUANTITY}",
                                             integrate=self.INTEGRATE, start=self.start,
                                             unit=self.UNIT)
        ctx.bg.connect(ctx.node(port), det)


class _Relative(Component):
    DOMAIN: ClassVar[Domain]
    QUANTITY: ClassVar[str]
    UNIT: ClassVar[str]
    INTEGRATE: ClassVar[bool] = False
    THROUGH: ClassVar[bool] = False
    start: float = 0.0

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        if self.DOMAIN is Domain.ELECTRICAL:
            return (("p", self.DOMAIN), ("n", self.DOMAIN))
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        a, b = self.ports.values()
        if self.DOMAIN is not Domain.ELECTRICAL and not self.THROUGH:
            a, b = b, a  # mechanics: relative motion is b - a (Modelica)
        kind = _through_detector(self.DOMAIN) if self.THROUGH else _across_detector(self.DOMAIN)
        det = kind(q, output=f"{q}.{self.QUANTITY}", integrate=self.INTEGRATE, start=self.start,
                   unit=self.UNIT)
        ctx.bg.connect(ctx.branch(self, a, b), det)


def _make(base: type, name: str, domain: Domain, quantity: str, unit: str, integrate: bool,
          doc: str, through: bool = False) -> type:
    ns = {"DOMAIN": domain, "QUANTITY": quantity, "UNIT": unit, "INTEGRATE": integrate,
          "THROUGH": through, "__doc__": doc, "__annotations__": {"name": str, "start": float},
          "start": 0.0, "__module__": __name__, "__qualname__": name}
    cls = type(name, (base,), ns)
    return dataclass(frozen=True, eq=False, repr=False)(cls)


_R, _T, _E = Domain.ROTATIONAL, Domain.TRANSLATIONAL, Domain.ELECTRICAL
AngleSensor = _make(_Absolute, "AngleSensor", _R, "phi", "rad", True,
                    "Absolute angle ``phi`` [rad] of ``flange`` (integrated speed; start ``start``).")
SpeedSensor = _make(_Absolute, "SpeedSensor", _R, "w", "rad/s", False,
                    "Absolute angular velocity ``w`` [rad/s] of ``flange``.")
RelativeAngleSensor = _make(_Relative, "RelativeAngleSensor", _R, "phi_rel", "rad", True,
                            "Relative angle ``phi_rel = phi_b - phi_a`` [rad] (start ``start``).")
RelativeSpeedSensor = _make(_Relative, "RelativeSpeedSensor", _R, "w_rel", "rad/s", False,
                            "Relative angular velocity ``w_b - w_a`` [rad/s].")
TorqueSensor = _make(_Relative, "TorqueSensor", _R, "tau", "N*m", False,
                     "Torque ``tau`` [N*m] transmitted from ``flange_a`` to ``flange_b``.", True)
PositionSensor = _make(_Absolute, "PositionSensor", _T, "s", "m", True,
                       "Absolute position ``s`` [m] of ``flange`` (integrated velocity; start "
                       "``start``).")
VelocitySensor = _make(_Absolute, "VelocitySensor", _T, "v", "m/s", False,
                       "Absolute velocity ``v`` [m/s] of ``flange``.")
RelativePositionSensor = _make(_Relative, "RelativePositionSensor", _T, "s_rel", "m", True,
                               "Relative position ``s_rel = s_b - s_a`` [m] (start ``start``).")
RelativeVelocitySensor = _make(_Relative, "RelativeVelocitySensor", _T, "v_rel", "m/s", False,
                               "Relative velocity ``v_b - v_a`` [m/s].")
ForceSensor = _make(_Relative, "ForceSensor", _T, "f", "N", False,
                    "Force ``f`` [N] transmitted from ``flange_a`` to ``flange_b``.", True)
CurrentSensor = _make(_Relative, "CurrentSensor", _E, "i", "A", False,
                      "Current ``i`` [A] flowing from ``p`` through the sensor to ``n``.", True)
VoltageSensor = _make(_Relative, "VoltageSensor", _E, "v", "V", False,
                      "Voltage ``v = v(p) - v(n)`` [V].")
PotentialSensor = _make(_Absolute, "PotentialSensor", _E, "v", "V", False,
                        "Potential ``v`` [V] of pin ``p`` against ground.")
