"""Physical plausibility of a calibrated set: what the paper's 15 W motor can draw at 24 V.

The paper's scalar results (Fig. 2b, Sec. 4.1, Fig. 3) see only a few combinations of the
parameters (thrust per volt, back-EMF per velocity, friction), so a fit can meet them with a set
no real stage has: a previous fit met every number with ``R = 0.72 Ohm`` and ``Kb = 3.1e-3
V s/rad`` and drew 30 A (712 W) from the 24 V supply at full speed. :class:`PhysicalBound`
states what this stage's hardware allows; :func:`stages.calibrate.calibrate` adds it to the
fit as band targets (:meth:`PhysicalBound.targets`), so a set outside it is reported as a miss.

The bound and its sources:

* **Electrical input power at the +-24 V terminal velocity <= 2 x 15 W = 30 W**, i.e. a steady
  current of at most 1.25 A. The paper (Sec. 2) names a 15 W PMDC motor (MAXON 236662: a maxon
  A-max 32 with graphite brushes, 15 W assigned power rating, i.e. its maximum *continuous*
  output). A stage run at full speed lasts well under a second over the stroke, and maxon's
  catalogue allows short-time operation above the continuous rating while the winding
  temperature stays in range, so a factor of 2 on the rating is allowed (the rated point's
  input is about 15 W / 0.8 = 19 W); nothing like the 712 W of the rejected fit.
  The steady current follows from Eq. (1) with ``di/dt = 0``: ``i = (V - Kb Kg v / p) / R`` at
  the terminal velocity ``v`` (``p = r_s tan(lam)``).
* **Stall current ``V / R`` <= 12 A**, the continuous output current of the paper's VNH5019
  H-bridge (ST datasheet: 12 A continuous, 30 A current limit); ``R >= 2 Ohm`` at 24 V.
* **Ka = Kb** (in SI units the torque constant [N m/A] and the back-EMF constant [V s/rad] of
  a DC motor are the same number by energy conservation; the paper's Table 2 gives them equal).
  The data would have to show otherwise (a measured torque per amp) to fit them apart.

Examples
--------
>>> from stages import CALIBRATED
>>> b = PhysicalBound()
>>> round(b.max_current, 3), round(b.supply / b.stall_current, 1)   # [A], smallest R [Ohm]
(1.25, 2.0)
>>> round(b.steady_current(CALIBRATED, 24.0, 0.0), 3)   # at rest: V / R [A]
4.007
>>> b.violations(CALIBRATED, {24.0: 0.0122, -24.0: -0.0103})
()
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["PhysicalBound", "PHYSICAL_BOUND"]


@dataclass(frozen=True)
class PhysicalBound:
    """What a ~15 W PMDC motor with this gear can draw from the 24 V bridge (see the module).

    Parameters
    ----------
    rated_power : float
        Assigned (continuous) power rating of the motor [W] (paper, Sec. 2: 15 W).
    overload : float
        Allowed ratio of the steady electrical input at full speed to ``rated_power`` [-].
    stall_current : float
        Largest stall current ``V_supply / R`` [A] (VNH5019: 12 A continuous).
    supply : float
        Supply voltage [V] (24 V).
    ka_equals_kb : bool
        Require ``Ka = Kb`` (relative tolerance 1e-9).
    """

    rated_power: float = 15.0
    overload: float = 2.0
    stall_current: float = 12.0
    supply: float = 24.0
    ka_equals_kb: bool = True

    @property
    def max_power(self) -> float:
        """Largest steady electrical input at full speed [W]."""
        return self.overload * self.rated_power

    @property
    def max_current(self) -> float:
        """Largest steady current at full speed [A] (``max_power / supply``)."""
        return self.max_power / self.supply

    @staticmethod
    def steady_current(p: Any, voltage: float, velocity: float) -> float:
        """Eq. (1) at steady state: ``(V - Kb Kg v / p) / R`` [A] at carriage velocity [m/s]."""
        return (voltage - p.Kb * p.Kg * velocity / p.screw_ratio) / p.R

    def features(self, p: Any, terminal: Mapping[float, float]) -> dict[str, float]:
        """``p_el_max`` [W] (largest ``|V i|`` over the runs ``{voltage: terminal velocity}``),
        ``i_stall`` [A] and ``ka_kb_mismatch`` [-] (``|Ka / Kb - 1|``)."""
        powers = [abs(V * self.steady_current(p, V, v)) for V, v in terminal.items()]
        return {"p_el_max": max(powers) if powers else math.nan,
                "i_stall": self.supply / p.R,
                "ka_kb_mismatch": abs(p.Ka / p.Kb - 1.0)}

    def violations(self, p: Any, terminal: Mapping[float, float]) -> tuple[str, ...]:
        """Plain-language reasons why ``p`` is implausible (empty when it is plausible)."""
        f = self.features(p, terminal)
        out = []
        if not f["p_el_max"] <= self.max_power:
            out.append(f"draws {f['p_el_max']:.3g} W at full speed (bound {self.max_power:g} W "
                       f"= {self.overload:g} x the {self.rated_power:g} W rating)")
        if not f["i_stall"] <= self.stall_current:
            out.append(f"stall current {f['i_stall']:.3g} A = {self.supply:g} V / R (bound "
                       f"{self.stall_current:g} A, the bridge's continuous rating)")
        if self.ka_equals_kb and f["ka_kb_mismatch"] > 1e-9:
            out.append(f"Ka = {p.Ka:.4g} N*m/A differs from Kb = {p.Kb:.4g} V*s/rad (equal in "
                       "SI for a DC motor)")
        return tuple(out)

    def targets(self) -> tuple[Any, ...]:
        """The bound as :class:`stages.calibrate.Target` bands (zero residual inside)."""
        from .calibrate import Target
        src = "physical bound (stages.plausible)"
        tg = [Target("p_el_max", self.max_power / 2, "W", 0.05 * self.max_power,
                     f"{src}: <= {self.overload:g} x {self.rated_power:g} W at +-24 V",
                     band=(0.0, self.max_power)),
              Target("i_stall", self.stall_current / 2, "A", 0.05 * self.stall_current,
                     f"{src}: V/R <= {self.stall_current:g} A (VNH5019)",
                     band=(0.0, self.stall_current))]
        if self.ka_equals_kb:
            tg.append(Target("ka_kb_mismatch", 0.0, "1", 1e-6, f"{src}: Ka = Kb (SI)",
                             band=(0.0, 1e-9)))
        return tuple(tg)


#: The bound :func:`stages.calibrate.calibrate` applies by default.
PHYSICAL_BOUND = PhysicalBound()
