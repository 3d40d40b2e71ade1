"""A gear with mesh losses in both power directions and optional bearing friction.

Kinematics (Modelica's ``LossyGear``): ``w_a = ratio * w_b``. With ``tau_a`` the torque on
``flange_a`` and ``tau_b`` the one delivered at ``flange_b``, the mesh obeys

* driven from ``a`` (power flows a -> b): ``tau_b = ratio * eta_ab * tau_a``;
* back-driven from ``b`` (power flows b -> a): ``tau_a = eta_ba * tau_b / ratio``;
  with ``eta_ba <= 0`` the gear is self-locking: a torque at ``b`` alone cannot turn it.

In the compiled ODE the direction switch is smooth and *passive for every power* ``P`` leaving
``flange_b``: the torque factor is ``kappa(P) = 1 + tanh(P / power_reg) * ((1/eta_ab - 1) w +
(1 - max(eta_ba, 0)) (1 - w))`` with ``w = (1 + tanh(P / power_reg)) / 2``, so the mesh loss
``(kappa - 1) P >= 0``, ``kappa -> 1/eta_ab`` for ``P >> power_reg`` and ``kappa -> eta_ba``
for ``P << -power_reg``. The transformer realises it as an efficiency ``1 / kappa``.

Bearing friction (``bearing``, a :class:`~bondgraph.friction.FrictionLaw` on the speed of
``flange_a`` against the housing) either is the tanh-regularised law (``SMOOTH``; under a torque
below its breakaway level the gear creeps at about ``v_reg * tau / tau_bf``) or is left as the
input ``"<gear>.bearing.f"`` (``INPUT``) for :class:`~bondgraph.stickslip.StickSlipStepper`,
which holds the gear exactly stuck while the torque stays below the breakaway torque.

Examples
--------
>>> from bondgraph.friction import FrictionLaw
>>> gear = LossyGear("gear", ratio=21.0, eta_ab=0.8, eta_ba=0.6,
...                  bearing=FrictionLaw.symmetric(0.02))
>>> gear.self_locking
False
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy

from ..elements import TF, R, Se
from ..errors import ParameterError
from ..friction import FrictionLaw
from ..symbols import Input, Parameter
from .base import POSITIVE, BuildContext, Component, Domain, check_value
from .friction import FrictionRealisation

__all__ = ["LossyGear", "mesh_torque_factor"]


def mesh_torque_factor(power: Any, eta_ab: Any, eta_ba: Any, power_reg: Any) -> Any:
    """``kappa(P)``: the input torque per reflected output torque, as a sympy expression.

    ``tau_a = kappa * tau_b / ratio``; passive for every power ``P`` [W] leaving flange_b.
    """
    t = sympy.tanh(power / power_reg)
    w = (1 + t) / 2
    return 1 + t * ((1 / eta_ab - 1) * w + (1 - sympy.Max(eta_ba, 0)) * (1 - w))


def _value(x: Any) -> float | None:
    if isinstance(x, Parameter):
        return x.value
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return float(x)
    return None


@dataclass(frozen=True, eq=False, repr=False)
class LossyGear(Component):
    """Gear ``w_a = ratio * w_b`` with mesh efficiencies per power direction and bearing friction.

    Connectors: ``flange_a`` (input, fast side for ratio > 1), ``flange_b`` (output); the
    housing is the inertial frame.

    Parameters
    ----------
    name : str
        Component name.
    ratio : float or Parameter
        ``w_a / w_b`` [-], > 0.
    eta_ab : float or Parameter
        Mesh efficiency driven from ``flange_a`` [-], in (0, 1].
    eta_ba : float or Parameter
        Mesh efficiency back-driven from ``flange_b`` [-], <= 1 (<= 0: self-locking).
    power_reg : float or Parameter
        Width of the smooth power-direction switch [W], > 0.
    bearing : FrictionLaw, optional
        Bearing friction on ``flange_a`` against the housing [N*m, rad/s].
    v_reg : float
        Regularisation speed of the smooth bearing friction [rad/s], > 0.
    realisation : FrictionRealisation
        ``SMOOTH`` (default) or ``INPUT`` (the bearing torque is the input
        ``"<name>.bearing.f"``, set by a stick-slip stepper).

    Variables: ``tau_a``, ``tau_b`` (torque into each flange [N*m]), ``w_a``, ``w_b`` [rad/s],
    ``lossPower`` [W] (mesh loss).
    """

    name: str
    ratio: Any = 1.0
    eta_ab: Any = 1.0
    eta_ba: Any = 1.0
    power_reg: Any = 1e-6
    bearing: FrictionLaw | None = None
    v_reg: float = 1e-6
    realisation: FrictionRealisation = FrictionRealisation.SMOOTH
    PORTS: ClassVar = (("flange_a", Domain.ROTATIONAL), ("flange_b", Domain.ROTATIONAL))

    def check(self) -> None:
        check_value(self, "ratio", self.ratio, "1", positive=True)
        check_value(self, "eta_ab", self.eta_ab, "1", positive=True)
        check_value(self, "eta_ba", self.eta_ba, "1")
        check_value(self, "power_reg", self.power_reg, "W", positive=True)
        a, b = _value(self.eta_ab), _value(self.eta_ba)
        if a is not None and a > 1:
            raise ParameterError(f"LossyGear {self.name!r}: eta_ab must be in (0, 1], got {a}")
        if b is not None and b > 1:
            raise ParameterError(f"LossyGear {self.name!r}: eta_ba must be <= 1 (<= 0 means "
                                 f"self-locking), got {b}")
        if self.bearing is not None and not isinstance(self.bearing, FrictionLaw):
            raise ParameterError(f"LossyGear {self.name!r}: bearing must be a "
                                 f"bondgraph.friction.FrictionLaw, got {self.bearing!r}")
        if not isinstance(self.realisation, FrictionRealisation):
            raise ParameterError(f"LossyGear {self.name!r}: realisation must be a "
                                 f"FrictionRealisation, got {self.realisation!r}")
        check_value(self, "v_reg", self.v_reg, "rad/s", positive=True)

    @property
    def self_locking(self) -> bool:
        """True when ``eta_ba <= 0``: a torque at ``flange_b`` cannot drive ``flange_a``."""
        b = _value(self.eta_ba)
        return b is not None and b <= 0

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        ratio = ctx.param(self, "ratio", self.ratio, "1", "gear ratio w_a/w_b", **POSITIVE)
        params = {
            # (0, 1] and <= 1 also for overrides at simulate time: above 1 it creates energy
            "eta_ab": ctx.param(self, "eta_ab", self.eta_ab, "1",
                                "mesh efficiency driven from flange_a", maximum=1.0, **POSITIVE),
            "eta_ba": ctx.param(self, "eta_ba", self.eta_ba, "1",
                                "mesh efficiency back-driven from flange_b (<= 0: locking)",
                                maximum=1.0),
            "power_reg": ctx.param(self, "power_reg", self.power_reg, "W",
                                   "width of the smooth power-direction switch", **POSITIVE),
        }

        def efficiency(power: Any, eta_ab: Any, eta_ba: Any, power_reg: Any) -> Any:
            return 1 / mesh_torque_factor(power, eta_ab, eta_ba, power_reg)
        r = ratio.symbol if isinstance(ratio, Parameter) else ratio
        tf = TF(q, ratio=1 / r, uses=(ratio,) if isinstance(ratio, Parameter) else (),
                efficiency_law=efficiency, params=params)
        ctx.bg.connect(ctx.node(self.flange_a), tf.port(0))  # type: ignore[attr-defined]
        ctx.bg.connect(tf.port(1), ctx.node(self.flange_b))  # type: ignore[attr-defined]
        if self.bearing is None:
            return
        node = ctx.node(self.flange_a)  # type: ignore[attr-defined]
        if self.realisation is FrictionRealisation.INPUT:
            force = Input(f"{q}.bearing.f", "N*m", "bearing friction torque opposing w_a")
            ctx.bg.connect(node, Se(f"{q}.bearing", force, unit="N*m"))
            return
        law = self.bearing
        bp: dict[str, Parameter] = {
            k: Parameter(f"{q}.bearing.{k}", v, "") for k, v in law.values().items()}
        bp["v_reg"] = Parameter(f"{q}.bearing.v_reg", float(self.v_reg), "rad/s",
                                "regularisation speed of the bearing friction")

        def effort(v: Any, **p: Any) -> Any:
            return law.smooth_expr(v, p, p["v_reg"])
        ctx.bg.connect(node, R(f"{q}.bearing", effort_law=effort, params=bp, unit="N*m"))
