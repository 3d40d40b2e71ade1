"""Linear spring and damper in parallel between two flanges (Modelica's ``SpringDamper``).

``f = c * (rel - rel0) + d * v_rel`` with ``rel = flange_b - flange_a`` and ``v_rel`` its rate;
``f`` acts on ``flange_b`` (``-f`` on ``flange_a``). The spring stores ``c (rel - rel0)^2 / 2``,
the damper dissipates ``d v_rel^2 >= 0``.

Bond graph: the branch's common-force 0-junction carries ``f`` and ``v_rel``; the parallel
spring and damper share ``v_rel`` on a 1-junction and their forces add.

Examples
--------
>>> from bondgraph.components import Model, translational as tr
>>> m = Model("osc")
>>> mass = m.add(tr.Mass("mass", m=1.0, v0=1.0))
>>> sd = m.add(TranslationalSpringDamper("sd", c=100.0, d=2.0))
>>> fixed = m.add(tr.Fixed("fixed"))
>>> m.connect(mass.flange, sd.flange_b); m.connect(sd.flange_a, fixed.flange)
>>> m.compile().state_names
('mass.v', 'sd.deflection')
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from ..elements import C, R
from ..elements import OneJunction
from ..symbols import Parameter
from .base import NONNEGATIVE, POSITIVE, BuildContext, Component, Domain, check_value

__all__ = ["RotationalSpringDamper", "TranslationalSpringDamper"]


class _SpringDamper(Component):
    DOMAIN: ClassVar[Domain]
    FORCE: ClassVar[str]
    VEL: ClassVar[str]
    POS_UNIT: ClassVar[str]
    STIFF_UNIT: ClassVar[str]
    DAMP_UNIT: ClassVar[str]
    name: str
    c: Any
    d: Any
    deflection0: float

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def check(self) -> None:
        check_value(self, "c", self.c, self.STIFF_UNIT, positive=True)
        check_value(self, "d", self.d, self.DAMP_UNIT, nonnegative=True)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        c = ctx.param(self, "c", self.c, self.STIFF_UNIT, "stiffness", **POSITIVE)
        d = ctx.param(self, "d", self.d, self.DAMP_UNIT, "damping", **NONNEGATIVE)
        branch = ctx.branch(self, self.flange_b, self.flange_a)  # type: ignore[attr-defined]
        par = OneJunction(f"{q}#par")
        ctx.bg.connect(branch, par)
        csym = c.symbol if isinstance(c, Parameter) else c
        ctx.bg.connect(par, C(f"{q}#spring", c=1 / csym,
                              uses=(c,) if isinstance(c, Parameter) else (),
                              state_name=f"{q}.deflection", start=float(self.deflection0),
                              state_unit=self.POS_UNIT))
        ctx.bg.connect(par, R(q, r=d))

    def result_variables(self, system: Any, q: str, e: Any, f: Any, into: bool
                         ) -> dict[str, Any]:
        c = system.parameter_symbols[system.parameter_names.index(f"{q}.c")]
        x = system.state_symbols[system.state_names.index(f"{q}.deflection")] if (
            f"{q}.deflection" in system.state_names) else None
        spring = c * x if x is not None else None
        out: dict[str, Any] = {f"{self.VEL}_rel": f, "f_d": e, "lossPower": e * f}
        if spring is not None:
            out.update({self.FORCE: spring + e, "f_c": spring})
            if self.FORCE != "f":
                out["f"] = spring + e
        return out


@dataclass(frozen=True, eq=False, repr=False)
class TranslationalSpringDamper(_SpringDamper):
    """Spring ``c`` [N/m] parallel to damper ``d`` [N*s/m]: ``f = c (s_rel - s_rel0) + d v_rel``.

    States: ``deflection`` = ``s_rel - s_rel0`` [m] (start ``deflection0``). Connectors:
    ``flange_a``, ``flange_b``. Variables: ``f``, ``f_c`` (spring), ``f_d`` (damper), ``v_rel``,
    ``lossPower`` [W].
    """

    name: str
    c: Any = 1.0
    d: Any = 0.0
    deflection0: float = 0.0
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    FORCE: ClassVar = "f"
    VEL: ClassVar = "v"
    POS_UNIT: ClassVar = "m"
    STIFF_UNIT: ClassVar = "N/m"
    DAMP_UNIT: ClassVar = "N*s/m"


@dataclass(frozen=True, eq=False, repr=False)
class RotationalSpringDamper(_SpringDamper):
    """Torsion spring ``c`` [N*m/rad] parallel to damper ``d`` [N*m*s/rad]:
    ``tau = c (phi_rel - phi_rel0) + d w_rel``.

    States: ``deflection`` = ``phi_rel - phi_rel0`` [rad] (start ``deflection0``). Connectors:
    ``flange_a``, ``flange_b``. Variables: ``tau`` (alias ``f``), ``f_c``, ``f_d``, ``w_rel``,
    ``lossPower`` [W].
    """

    name: str
    c: Any = 1.0
    d: Any = 0.0
    deflection0: float = 0.0
    DOMAIN: ClassVar = Domain.ROTATIONAL
    FORCE: ClassVar = "tau"
    VEL: ClassVar = "w"
    POS_UNIT: ClassVar = "rad"
    STIFF_UNIT: ClassVar = "N*m/rad"
    DAMP_UNIT: ClassVar = "N*m*s/rad"
