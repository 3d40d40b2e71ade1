"""A lead screw whose efficiency depends on the direction of the power through it.

Driven from the shaft (power flows shaft -> nut) the screw needs ``tau = p * F / eta_drive``;
back-driven from the nut (power flows nut -> shaft) it delivers ``tau = p * F * eta_back``, with
``p = lead / (2 pi)`` and ``F`` the nut force. With ``eta_back <= 0`` the screw is self-locking: a
nut force alone cannot turn it (the reflected torque is clamped to zero).

The direction is the sign of the power ``P`` leaving the nut (:func:`directional_efficiency`):
for ``P >= 0``, at rest included, the screw is driven from the shaft and the torque factor is
exactly ``kappa = 1 / eta_drive``; for ``P < 0`` it moves smoothly to ``max(eta_back, 0)``,
``kappa(P) = (1 - w) / eta_drive + w * max(eta_back, 0)`` with ``w = tanh(-P / power_reg)^2``
(C1 at ``P = 0``). It is realised as a transformer whose efficiency is a law of the power through
it (:class:`bondgraph.elements.TF` with ``efficiency_law``). When the carriage mass is rigidly
coupled (dependent storage) the direction is judged from the non-inertial nut forces.

At rest (no power) the motor side is the active one: a torque ``tau`` pushes the nut with
``eta_drive * tau / p``, so a carriage held by friction breaks away when
``eta_drive * tau / p`` exceeds its breakaway force, whatever ``eta_back`` is: self-locking
(``eta_back <= 0``) only stops the nut from driving the shaft, it never makes the shaft's
breakaway easier. (An average of the two efficiencies at zero power, the earlier law, gave a
self-locking screw an efficiency of ``2 eta_drive`` at rest.)

Efficiencies may be given directly or computed from the thread (:func:`thread_efficiencies`).

Examples
--------
>>> d, b = thread_efficiencies(lead_angle=0.0794, mu=0.02)
>>> round(d, 3), round(b, 3)
(0.792, 0.739)
>>> screw = LossyLeadScrew("screw", lead=0.002, eta_drive=d, eta_back=b)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import sympy

from ..elements import TF
from ..errors import ParameterError
from ..symbols import Parameter
from .base import POSITIVE, BuildContext, Component, Domain, check_value

__all__ = ["LossyLeadScrew", "thread_efficiencies", "directional_efficiency"]


def directional_efficiency(power: Any, eta_drive: Any, eta_back: Any, power_reg: Any) -> Any:
    """Efficiency of a machine driven one way or back-driven, as a law of the power [W] out.

    ``P >= 0`` (driven from the input, or at rest): exactly ``eta_drive``. ``P < 0``
    (back-driven): ``1 / kappa`` with ``kappa = (1 - w) / eta_drive + w * max(eta_back, 0)``,
    ``w = tanh(-P / power_reg)^2``; so ``eta_back <= 0`` (self-locking) transmits no torque
    back once the power has turned. Usable as ``TF(efficiency_law=...)`` with sympy arguments.

    Examples
    --------
    >>> import sympy
    >>> P = sympy.Symbol("P")
    >>> e = directional_efficiency(P, 0.8, 0.5, 0.01)
    >>> float(e.subs(P, 0)), float(e.subs(P, 5)), round(float(e.subs(P, -5)), 6)
    (0.8, 0.8, 2.0)
    """
    w = sympy.tanh(sympy.Max(-power, 0) / power_reg) ** 2
    return 1 / ((1 - w) / eta_drive + w * sympy.Max(eta_back, 0))


def thread_efficiencies(lead_angle: float, mu: float,
                        thread_half_angle: float = math.radians(15.0)) -> tuple[float, float]:
    """Driving and back-driven efficiency of a sliding screw thread [-].

    ``rho = atan(mu / cos(alpha))`` is the friction angle of a thread with half-angle ``alpha``
    (15 deg: 30 deg trapezoidal; 0: square thread); ``eta_drive = tan(lam) / tan(lam + rho)``,
    ``eta_back = tan(lam - rho) / tan(lam)`` (<= 0: self-locking, ``lam <= rho``).

    Parameters
    ----------
    lead_angle : float
        Lead (helix) angle ``lam`` [rad], in (0, pi/2).
    mu : float
        Thread friction coefficient [-], >= 0.
    thread_half_angle : float
        Thread flank half-angle ``alpha`` [rad], in [0, pi/2).
    """
    if not (isinstance(lead_angle, (int, float)) and 0 < lead_angle < math.pi / 2):
        raise ParameterError(f"thread_efficiencies: lead_angle must be in (0, pi/2) [rad], got "
                             f"{lead_angle!r}")
    if not (isinstance(mu, (int, float)) and mu >= 0 and math.isfinite(mu)):
        raise ParameterError(f"thread_efficiencies: mu must be >= 0 [-], got {mu!r}")
    if not (isinstance(thread_half_angle, (int, float)) and 0 <= thread_half_angle < math.pi / 2):
        raise ParameterError(f"thread_efficiencies: thread_half_angle must be in [0, pi/2) "
                             f"[rad], got {thread_half_angle!r}")
    rho = math.atan(mu / math.cos(thread_half_angle))
    return (math.tan(lead_angle) / math.tan(lead_angle + rho),
            math.tan(lead_angle - rho) / math.tan(lead_angle))


def _value(x: Any) -> float | None:
    if isinstance(x, Parameter):
        return x.value
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return float(x)
    return None


@dataclass(frozen=True, eq=False, repr=False)
class LossyLeadScrew(Component):
    """Lead screw with direction-dependent efficiency (shaft -> nut driving, nut -> shaft back).

    Kinematics: ``v_nut = p * w_shaft`` with ``p = lead / (2 pi)``; give either ``lead`` or the
    pair ``r_s`` and ``lead_angle`` (then ``p = r_s * tan(lead_angle)``, the paper's Eq. (3)).

    Connectors: ``shaft`` (rotational), ``nut`` (translational).
    Parameters: ``lead`` [m/rev] or ``r_s`` [m] and ``lead_angle`` [rad]; ``eta_drive`` [-] in
    (0, 1]; ``eta_back`` [-] <= 1 (<= 0: self-locking); ``power_reg`` [W] (> 0, width of the
    regularised direction switch; default 1e-6 W, as :class:`~bondgraph.components.LossyGear`).

    The error of the regularised switch is first order in ``power_reg``: about
    ``0.5 * power_reg / P`` of the range for a motion whose transmitted power is of order ``P``
    [W] (1e-2 W gave 5e-3 of range on a 10 mW screw, 1e-6 W gives 5e-7; see
    ``docs/regularisation.md`` and ``benchmarks/regularisation.py``). The solver cost hardly
    changes with it under LSODA/BDF. The Karnopp stepper's hold-force iteration (stick-slip
    realisation of a friction behind the screw) converges less well on a very sharp switch:
    such models may keep a coarser value (the stage keeps 1e-2 W).
    """

    name: str
    lead: Any = None
    r_s: Any = None
    lead_angle: Any = None
    eta_drive: Any = 1.0
    eta_back: Any = 1.0
    power_reg: Any = 1e-6
    PORTS: ClassVar = (("shaft", Domain.ROTATIONAL), ("nut", Domain.TRANSLATIONAL))

    def check(self) -> None:
        geo = (self.r_s is not None, self.lead_angle is not None)
        if not ((self.lead is not None and geo == (False, False)) or
                (self.lead is None and geo == (True, True))):
            raise ParameterError(f"LossyLeadScrew {self.name!r}: give either lead [m] or both "
                                 "r_s [m] and lead_angle [rad]")
        if self.lead is not None:
            check_value(self, "lead", self.lead, "m", positive=True)
        else:
            check_value(self, "r_s", self.r_s, "m", positive=True)
            check_value(self, "lead_angle", self.lead_angle, "rad", positive=True)
        check_value(self, "eta_drive", self.eta_drive, "1", positive=True)
        check_value(self, "eta_back", self.eta_back, "1")
        check_value(self, "power_reg", self.power_reg, "W", positive=True)
        d, b = _value(self.eta_drive), _value(self.eta_back)
        if d is not None and d > 1:
            raise ParameterError(f"LossyLeadScrew {self.name!r}: eta_drive must be in (0, 1], "
                                 f"got {d}")
        if b is not None and b > 1:
            raise ParameterError(f"LossyLeadScrew {self.name!r}: eta_back must be <= 1 (<= 0 "
                                 f"means self-locking), got {b}")

    @property
    def self_locking(self) -> bool:
        """True when the back-driven efficiency is <= 0 (the nut cannot drive the shaft)."""
        b = _value(self.eta_back)
        return b is not None and b <= 0

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        if self.lead is not None:
            lead = ctx.param(self, "lead", self.lead, "m", "advance per screw revolution")
            ratio = lead.symbol / (2 * sympy.pi)
            uses: tuple[Parameter, ...] = (lead,)
        else:
            rs = ctx.param(self, "r_s", self.r_s, "m", "screw radius")
            lam = ctx.param(self, "lead_angle", self.lead_angle, "rad", "lead angle")
            ratio = rs.symbol * sympy.tan(lam.symbol)
            uses = (rs, lam)
        params = {
            # (0, 1] and <= 1 also for overrides at simulate time: above 1 it creates energy
            "eta_drive": ctx.param(self, "eta_drive", self.eta_drive, "1",
                                   "efficiency driven from the shaft", maximum=1.0, **POSITIVE),
            "eta_back": ctx.param(self, "eta_back", self.eta_back, "1",
                                  "efficiency back-driven from the nut (<= 0: self-locking)",
                                  maximum=1.0),
            "power_reg": ctx.param(self, "power_reg", self.power_reg, "W",
                                   "width of the regularised power-direction switch"),
        }

        tf = TF(q, ratio=ratio, uses=uses, efficiency_law=directional_efficiency, params=params)
        ctx.bg.connect(ctx.node(self.shaft), tf.port(0))  # type: ignore[attr-defined]
        ctx.bg.connect(tf.port(1), ctx.node(self.nut))  # type: ignore[attr-defined]
