"""End stops between two flanges: an elastic gap (smooth) and a hard stop with restitution.

Both act on the relative motion ``s_rel = s_b - s_a`` (``phi_rel`` for rotation) and, like
every two-flange element, report the force ``f`` acting on ``flange_b`` (negative when it
pushes ``flange_b`` away from ``flange_a``, Modelica's sign).

*Elastic gap* (Modelica's ``ElastoGap``): contact while ``s_rel < s_rel0`` (the flanges
overlap by ``delta = s_rel0 - s_rel > 0``)::

    f_c = -c * delta**n                      (spring, only in contact)
    f_d = clip(d * v_rel, f_c, -f_c)         (damper, bounded by the spring force)
    f   = f_c + f_d                          (0 out of contact)

so ``2 f_c <= f <= 0``: the gap never pulls, and the damper cannot make the force jump at the
first touch (``f = 0`` at ``delta = 0`` whatever the speed). The spring stores
``c delta**(n+1) / (n+1)``, the damper dissipates ``f_d v_rel >= 0``. Bond graph: a common-force
branch on a 1-junction (common ``v_rel``) carrying a nonlinear C (state ``s_rel``, law ``f_c``)
and an R (law ``f_d``, its bound ``-f_c`` written in the C's state after derivation).

An undamped linear gap (``n = 1``, ``d = 0``) holds a mass ``m`` that hits it for
``pi * sqrt(m / c)`` and returns it at the speed it arrived with.

*Hard stop* (event realisation): ``s_min <= s_rel <= s_max`` is kept exactly: the contact
force is the input ``"<stop>.f"``, supplied by :func:`bondgraph.simulate.simulate` itself (the user never gives it). Between
impacts it is 0; an impact (the guard ``s_rel - s_max`` or ``s_rel - s_min`` crosses zero,
located by the solver's event finder) applies the impulse that sets ``v_rel -> -e * v_rel``
(Newton's restitution law, ``e`` in [0, 1]); a rebound slower than ``v_rest`` (or ``e = 0``)
leaves the body resting on the stop, where the force holding it (``v_rel`` kept at 0) is applied
until it would have to pull, when the body lifts off. The state is ``s_rel`` (start
``s_rel_start``). An impact dissipates ``(1 - e**2)`` of the kinetic energy of the relative
motion.

Examples
--------
>>> from bondgraph.components import Model, translational as tr
>>> m = Model("bounce")
>>> mass = m.add(tr.Mass("mass", m=1.0, v0=-1.0))
>>> gap = m.add(TranslationalElastoGap("gap", c=1e4, s_rel0=0.0, s_rel_start=0.01))
>>> m.connect(mass.flange, gap.flange_b); m.connect(gap.flange_a, m.add(tr.Fixed("wall")).flange)
>>> m.compile().state_names
('mass.v', 'gap.s_rel')
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import sympy

from ..elements import C, Df, OneJunction, R, Se
from ..errors import ParameterError
from ..symbols import Input, Parameter, real_symbol
from .base import NONNEGATIVE, POSITIVE, BuildContext, Component, Domain, check_value

__all__ = ["TranslationalElastoGap", "RotationalElastoGap", "TranslationalHardStop",
           "RotationalHardStop", "HardStopSpec"]


def _sym(p: Any) -> Any:
    return p.symbol if isinstance(p, Parameter) else p


class _ElastoGap(Component):
    DOMAIN: ClassVar[Domain]
    POS: ClassVar[str]
    VEL: ClassVar[str]
    FORCE: ClassVar[str]
    POS_UNIT: ClassVar[str]
    DAMP_UNIT: ClassVar[str]
    name: str
    c: Any
    d: Any
    s_rel0: Any
    n: float
    s_rel_start: float

    @property
    def stiffness_unit(self) -> str:
        f = self.DOMAIN.through_unit
        return f"{f}/{self.POS_UNIT}" if self.n == 1 else f"{f}/{self.POS_UNIT}**{self.n:g}"

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def check(self) -> None:
        # the exponent first: the stiffness unit of the messages below is formatted with it
        if not (isinstance(self.n, (int, float)) and not isinstance(self.n, bool)
                and math.isfinite(self.n) and self.n >= 1):
            raise ParameterError(f"{type(self).__name__} {self.name!r}: the exponent n must be "
                                 f"a number >= 1 (1: linear contact, 1.5: Hertz), got {self.n!r}")
        check_value(self, "c", self.c, self.stiffness_unit, positive=True)
        check_value(self, "d", self.d, self.DAMP_UNIT, nonnegative=True)
        check_value(self, f"{self.POS}_rel0", self.s_rel0, self.POS_UNIT)
        if not (isinstance(self.s_rel_start, (int, float)) and math.isfinite(self.s_rel_start)):
            raise ParameterError(f"{type(self).__name__} {self.name!r}: {self.POS}_rel_start "
                                 f"must be a finite number [{self.POS_UNIT}], got "
                                 f"{self.s_rel_start!r}")

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        c = ctx.param(self, "c", self.c, self.stiffness_unit, "contact stiffness", **POSITIVE)
        d = ctx.param(self, "d", self.d, self.DAMP_UNIT, "contact damping", **NONNEGATIVE)
        s0 = ctx.param(self, f"{self.POS}_rel0", self.s_rel0, self.POS_UNIT,
                       "relative position at first contact")
        n = sympy.Integer(1) if self.n == 1 else sympy.Float(self.n)
        uses = tuple(p for p in (c, s0) if isinstance(p, Parameter))

        def spring(x: Any) -> Any:  # f_c(s_rel) <= 0, zero out of contact
            return -_sym(c) * sympy.Max(_sym(s0) - x, 0) ** n
        bound = Input(f"{q}.contact_bound", self.DOMAIN.through_unit,
                      "|f_c|: bound of the damper force (replaced by the C's law)")

        def damper(v: Any, d: Any, bound: Any) -> Any:
            dv = d * v
            return sympy.Piecewise((bound, dv > bound), (-bound, dv < -bound), (dv, True))
        branch = ctx.branch(self, self.flange_b, self.flange_a)  # type: ignore[attr-defined]
        par = OneJunction(f"{q}#par")
        ctx.bg.connect(branch, par)
        ctx.bg.connect(par, C(f"{q}#spring", law=spring, uses=uses,
                              state_name=f"{q}.{self.POS}_rel", start=float(self.s_rel_start),
                              state_unit=self.POS_UNIT))
        ctx.bg.connect(par, R(q, effort_law=damper, params={"d": d, "bound": bound},
                              unit=self.DOMAIN.through_unit))
        x = real_symbol(f"{q}.{self.POS}_rel")
        ctx.bind(bound, -spring(x))

    def result_variables(self, system: Any, q: str, e: Any, f: Any, into: bool
                         ) -> dict[str, Any]:
        c = system.parameter_symbols[system.parameter_names.index(f"{q}.c")]
        s0 = system.parameter_symbols[system.parameter_names.index(f"{q}.{self.POS}_rel0")]
        x = real_symbol(f"{q}.{self.POS}_rel")
        n = sympy.Integer(1) if self.n == 1 else sympy.Float(self.n)
        fc = -c * sympy.Max(s0 - x, 0) ** n
        out: dict[str, Any] = {f"{self.VEL}_rel": f, "f_c": fc, "f_d": e, self.FORCE: fc + e,
                               "contact": sympy.Piecewise((1, x < s0), (0, True)),
                               "lossPower": e * f}
        out.setdefault("f", fc + e)
        return out


@dataclass(frozen=True, eq=False, repr=False)
class TranslationalElastoGap(_ElastoGap):
    """One-sided contact spring ``c`` [N/m**n] and damper ``d`` [N*s/m] (never pulls).

    Parameters
    ----------
    name : str
        Component name.
    c : float or Parameter
        Contact stiffness [N/m for n = 1, N/m**n otherwise], > 0.
    d : float or Parameter
        Contact damping [N*s/m], >= 0.
    s_rel0 : float or Parameter
        Relative position ``s_b - s_a`` at first contact [m]; contact while ``s_rel < s_rel0``.
    n : float
        Exponent of the contact law [-], >= 1 (1: linear, 1.5: Hertz contact).
    s_rel_start : float
        Start value of the state ``s_rel`` [m].

    Variables: ``s_rel`` (state), ``v_rel`` [m/s], ``f`` (on flange_b), ``f_c``, ``f_d`` [N],
    ``contact`` (1 in contact, else 0), ``lossPower`` [W].

    Examples
    --------
    >>> TranslationalElastoGap("stop", c=1e6, d=50.0, s_rel0=1e-3).stiffness_unit
    'N/m'
    """

    name: str
    c: Any = 1e6
    d: Any = 0.0
    s_rel0: Any = 0.0
    n: float = 1.0
    s_rel_start: float = 0.0
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    POS: ClassVar = "s"
    VEL: ClassVar = "v"
    FORCE: ClassVar = "f"
    POS_UNIT: ClassVar = "m"
    DAMP_UNIT: ClassVar = "N*s/m"


@dataclass(frozen=True, eq=False, repr=False)
class RotationalElastoGap(_ElastoGap):
    """One-sided torsional contact spring ``c`` [N*m/rad**n] and damper ``d`` [N*m*s/rad].

    As :class:`TranslationalElastoGap` with angles: ``phi_rel0`` [rad] (the field is called
    ``s_rel0``, its parameter ``"<name>.phi_rel0"``), state ``phi_rel`` [rad], variables
    ``w_rel`` [rad/s], ``tau`` (alias ``f``), ``f_c``, ``f_d`` [N*m], ``contact``,
    ``lossPower`` [W].

    Examples
    --------
    >>> RotationalElastoGap("backlash", c=1e3, s_rel0=0.01, n=1.5).stiffness_unit
    'N*m/rad**1.5'
    """

    name: str
    c: Any = 1e5
    d: Any = 0.0
    s_rel0: Any = 0.0
    n: float = 1.0
    s_rel_start: float = 0.0
    DOMAIN: ClassVar = Domain.ROTATIONAL
    POS: ClassVar = "phi"
    VEL: ClassVar = "w"
    FORCE: ClassVar = "tau"
    POS_UNIT: ClassVar = "rad"
    DAMP_UNIT: ClassVar = "N*m*s/rad"


# --------------------------------------------------------------------------------- hard stop
@dataclass(frozen=True)
class HardStopSpec:
    """What :func:`~bondgraph.simulate.simulate` needs to enforce a hard stop.

    Attributes
    ----------
    name : str
        Qualified component name.
    force_input : str
        The contact-force input (``"<name>.f"``), on ``flange_b`` [N or N*m].
    position : str
        The state ``s_rel`` / ``phi_rel`` [m or rad].
    lower, upper : float
        Limits of the relative position [m or rad] (``-inf`` / ``inf``: none).
    restitution : float
        Newton's coefficient of restitution ``e`` [-] in [0, 1].
    v_rest : float
        Rebound speed below which the body comes to rest on the stop [m/s or rad/s].
    """

    name: str
    force_input: str
    position: str
    lower: float
    upper: float
    restitution: float
    v_rest: float


class _HardStop(Component):
    DOMAIN: ClassVar[Domain]
    POS: ClassVar[str]
    VEL: ClassVar[str]
    FORCE: ClassVar[str]
    POS_UNIT: ClassVar[str]
    name: str
    s_min: float
    s_max: float
    e: float
    s_rel_start: float
    v_rest: float

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def check(self) -> None:
        who = f"{type(self).__name__} {self.name!r}"
        for role in ("s_min", "s_max", "e", "s_rel_start", "v_rest"):
            v = getattr(self, role)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or math.isnan(v):
                raise ParameterError(f"{who}: {role} must be a number, got {v!r}")
        if not self.s_min < self.s_max:
            raise ParameterError(f"{who}: s_min = {self.s_min} must be below s_max = "
                                 f"{self.s_max} [{self.POS_UNIT}]")
        if not 0.0 <= self.e <= 1.0:
            raise ParameterError(f"{who}: the coefficient of restitution e must be in [0, 1], "
                                 f"got {self.e}")
        if not self.s_min <= self.s_rel_start <= self.s_max or not math.isfinite(
                self.s_rel_start):
            raise ParameterError(f"{who}: s_rel_start = {self.s_rel_start} [{self.POS_UNIT}] "
                                 f"lies outside the stops [{self.s_min}, {self.s_max}]")
        if not (self.v_rest > 0 and math.isfinite(self.v_rest)):
            raise ParameterError(f"{who}: v_rest must be > 0 [{self.DOMAIN.across_unit}], got "
                                 f"{self.v_rest}")

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        force = Input(f"{q}.f", self.DOMAIN.through_unit,
                      "contact force of the hard stop on flange_b (set by simulate)")
        branch = ctx.branch(self, self.flange_b, self.flange_a)  # type: ignore[attr-defined]
        par = OneJunction(f"{q}#par")
        ctx.bg.connect(branch, par)
        ctx.bg.connect(par, Se(q, force, unit=self.DOMAIN.through_unit))
        ctx.bg.connect(par, Df(f"{q}#pos", output=f"{q}.{self.POS}_rel", integrate=True,
                               start=float(self.s_rel_start), unit=self.POS_UNIT))
        ctx.hard_stop(HardStopSpec(q, force.name, f"{q}.{self.POS}_rel", float(self.s_min),
                                   float(self.s_max), float(self.e), float(self.v_rest)))

    def result_variables(self, system: Any, q: str, e: Any, f: Any, into: bool
                         ) -> dict[str, Any]:
        force = e if into else -e
        return {f"{self.VEL}_rel": f, self.FORCE: force, "f": force}


@dataclass(frozen=True, eq=False, repr=False)
class TranslationalHardStop(_HardStop):
    """Rigid limits ``s_min <= s_rel <= s_max`` [m] with restitution ``e`` [-] (events).

    Parameters
    ----------
    name : str
        Component name.
    s_min, s_max : float
        Limits of ``s_rel = s_b - s_a`` [m]; ``-inf`` / ``inf`` for a one-sided stop.
    e : float
        Coefficient of restitution [-] in [0, 1]: the rebound speed is ``e`` times the impact
        speed (1: elastic, 0: the body stays on the stop).
    s_rel_start : float
        Start value of the state ``s_rel`` [m], within the limits.
    v_rest : float
        Rebound speed below which the body rests on the stop [m/s] (ends the infinitely many,
        ever shorter bounces of ``e < 1`` under a steady load).

    Variables: ``s_rel`` (state), ``v_rel`` [m/s], ``f`` (contact force on flange_b) [N].
    Simulate with :func:`bondgraph.simulate.simulate` (it supplies ``"<name>.f"`` and reports
    the impacts in ``result.events``).

    Examples
    --------
    >>> TranslationalHardStop("end", s_min=0.0, s_max=0.2, e=0.5).e
    0.5
    """

    name: str
    s_min: float = -math.inf
    s_max: float = math.inf
    e: float = 0.0
    s_rel_start: float = 0.0
    v_rest: float = 1e-6
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    POS: ClassVar = "s"
    VEL: ClassVar = "v"
    FORCE: ClassVar = "f"
    POS_UNIT: ClassVar = "m"


@dataclass(frozen=True, eq=False, repr=False)
class RotationalHardStop(_HardStop):
    """Rigid limits ``s_min <= phi_rel <= s_max`` [rad] with restitution ``e`` [-] (events).

    As :class:`TranslationalHardStop` with angles: state ``phi_rel`` [rad], variables
    ``w_rel`` [rad/s], ``tau`` (alias ``f``) [N*m], ``v_rest`` [rad/s].

    Examples
    --------
    >>> RotationalHardStop("limit", s_min=-3.0, s_max=3.0, e=0.2).s_max
    3.0
    """

    name: str
    s_min: float = -math.inf
    s_max: float = math.inf
    e: float = 0.0
    s_rel_start: float = 0.0
    v_rest: float = 1e-6
    DOMAIN: ClassVar = Domain.ROTATIONAL
    POS: ClassVar = "phi"
    VEL: ClassVar = "w"
    FORCE: ClassVar = "tau"
    POS_UNIT: ClassVar = "rad"
