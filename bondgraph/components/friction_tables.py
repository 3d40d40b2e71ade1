"""Friction with a tabulated characteristic, and friction scaled by a normal force (a brake).

Tabulated law (:class:`TabulatedFrictionLaw`): per direction, the friction magnitude ``g(|v|)``
at tabulated speeds ``0 = v_0 < v_1 < ... < v_n`` [m/s or rad/s], interpolated by monotone
piecewise-cubic Hermite interpolation (PCHIP, Fritsch-Carlson: no overshoot between samples, so
a monotone table gives a monotone law) and continued linearly with the end slope beyond ``v_n``.
``g(0)`` is the breakaway level. The compiled law is the same tanh blend as
:meth:`bondgraph.friction.FrictionLaw.smooth_expr`::

    F(v) = s (w+ g+(|v|) + w- g-(|v|)),   s = tanh(v / v_reg),  w+- = (1 +- s) / 2

so ``F v >= 0`` whenever the tables are >= 0 (the component only dissipates).

Normal-force friction (:class:`RotationalBrake`, :class:`TranslationalBrake`): the friction of
a :class:`~bondgraph.friction.FrictionLaw` whose levels are *coefficients* (per newton of normal
force) times the normal force ``f_n >= 0`` [N], a number, Parameter or Input (a clutch's or a
brake's actuation)::

    F(v, t) = f_n(t) * mu_smooth(v)

Examples
--------
>>> law = TabulatedFrictionLaw([0.0, 0.1, 1.0], [3.0, 2.0, 2.5])
>>> law.breakaway(+1), round(law.magnitude(0.1), 12)
(3.0, 2.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import sympy

from ..elements import R
from ..errors import ParameterError
from ..friction import FrictionLaw
from ..symbols import Input, Parameter
from .base import BuildContext, Component, Domain, check_value

__all__ = ["TabulatedFrictionLaw", "RotationalTabulatedFriction",
           "TranslationalTabulatedFriction", "RotationalBrake", "TranslationalBrake"]


def _table(owner: str, speeds: Any, forces: Any) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(speeds, dtype=float).reshape(-1)
    f = np.asarray(forces, dtype=float).reshape(-1)
    if v.shape != f.shape or v.size < 2:
        raise ParameterError(f"{owner}: give at least two (speed, force) pairs of equal length, "
                             f"got {v.size} speeds and {f.size} forces")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(f))):
        raise ParameterError(f"{owner}: the table must be finite")
    if v[0] != 0.0:
        raise ParameterError(f"{owner}: the first speed must be 0 (its force is the breakaway "
                             f"level), got {v[0]}")
    if np.any(np.diff(v) <= 0):
        k = int(np.flatnonzero(np.diff(v) <= 0)[0]) + 1
        raise ParameterError(f"{owner}: speeds must increase strictly; speed {k} = {v[k]} is "
                             f"not above {v[k - 1]}")
    if np.any(f < 0):
        raise ParameterError(f"{owner}: forces are magnitudes and must be >= 0 (the sign comes "
                             f"from the direction), got {f.min()}")
    return v, f


@dataclass(frozen=True)
class _Pchip:
    v: np.ndarray
    f: np.ndarray
    coeffs: np.ndarray = field(init=False, repr=False)  # (4, n-1) in powers of (s - v_k)
    end_slope: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import PchipInterpolator
        p = PchipInterpolator(self.v, self.f)
        object.__setattr__(self, "coeffs", np.array(p.c))
        object.__setattr__(self, "end_slope", float(p.derivative()(self.v[-1])))

    def __call__(self, speed: Any) -> Any:
        s = np.abs(np.asarray(speed, dtype=float))
        k = np.clip(np.searchsorted(self.v, s, side="right") - 1, 0, self.v.size - 2)
        d = s - self.v[k]
        c = self.coeffs
        inside = ((c[0, k] * d + c[1, k]) * d + c[2, k]) * d + c[3, k]
        out = np.where(s > self.v[-1], self.f[-1] + self.end_slope * (s - self.v[-1]), inside)
        return float(out) if np.ndim(out) == 0 else out

    def expr(self, s: sympy.Expr) -> sympy.Expr:
        pieces = []
        c = self.coeffs
        for k in range(self.v.size - 1):
            d = s - sympy.Float(self.v[k])
            poly = ((sympy.Float(c[0, k]) * d + sympy.Float(c[1, k])) * d
                    + sympy.Float(c[2, k])) * d + sympy.Float(c[3, k])
            pieces.append((poly, s < sympy.Float(self.v[k + 1])))
        pieces.append((sympy.Float(self.f[-1]) + sympy.Float(self.end_slope) * (
            s - sympy.Float(self.v[-1])), True))
        return sympy.Piecewise(*pieces)


@dataclass(frozen=True)
class TabulatedFrictionLaw:
    """A friction characteristic from tables, one per direction (magnitudes, see the module).

    Parameters
    ----------
    speeds, forces : array_like
        Positive direction: speeds ``0 = v_0 < ... < v_n`` [m/s or rad/s] and the friction
        magnitude at each [N or N*m], >= 0.
    speeds_neg, forces_neg : array_like, optional
        The same for negative motion (magnitudes at ``|v|``); default the positive table [m/s and
        N, or rad/s and N m, as the positive side].
    """

    speeds: Any
    forces: Any
    speeds_neg: Any = None
    forces_neg: Any = None
    positive: _Pchip = field(init=False, repr=False)
    negative: _Pchip = field(init=False, repr=False)

    def __post_init__(self) -> None:
        vp, fp = _table("TabulatedFrictionLaw (positive)", self.speeds, self.forces)
        if (self.speeds_neg is None) != (self.forces_neg is None):
            raise ParameterError("TabulatedFrictionLaw: give both speeds_neg and forces_neg, or "
                                 "neither")
        vn, fn = (vp, fp) if self.speeds_neg is None else _table(
            "TabulatedFrictionLaw (negative)", self.speeds_neg, self.forces_neg)
        object.__setattr__(self, "positive", _Pchip(vp, fp))
        object.__setattr__(self, "negative", _Pchip(vn, fn))

    def magnitude(self, speed: Any, direction: int = 1) -> Any:
        """Interpolated friction magnitude at ``|speed|`` for ``direction`` +1/-1 [N]."""
        return (self.positive if direction >= 0 else self.negative)(speed)

    def breakaway(self, direction: int) -> float:
        """The tabulated level at zero speed towards ``direction`` [N or N*m]."""
        return float((self.positive if direction >= 0 else self.negative).f[0])

    def sliding(self, v: Any) -> Any:
        """The non-regularised law ``sign(v) g(|v|)`` (0 at rest) [N or N*m]."""
        va = np.asarray(v, dtype=float)
        out = np.where(va > 0, self.positive(va), np.where(va < 0, -self.negative(va), 0.0))
        return float(out) if np.ndim(out) == 0 else out

    def smooth(self, v: Any, v_reg: float) -> Any:
        """The tanh-regularised law, numeric (the formula of :meth:`smooth_expr`)."""
        va = np.asarray(v, dtype=float)
        s = np.tanh(va / v_reg)
        out = s * ((1 + s) / 2 * self.positive(va) + (1 - s) / 2 * self.negative(va))
        return float(out) if np.ndim(out) == 0 else out

    def smooth_expr(self, v: sympy.Expr, v_reg: sympy.Expr) -> sympy.Expr:
        """The tanh-regularised law as a sympy expression (piecewise cubic in ``|v|``)."""
        s = sympy.tanh(v / v_reg)
        a = sympy.Abs(v)
        return s * ((1 + s) / 2 * self.positive.expr(a) + (1 - s) / 2 * self.negative.expr(a))


class _TwoFlange(Component):
    DOMAIN: ClassVar[Domain]
    FORCE_UNIT: ClassVar[str]
    VEL_UNIT: ClassVar[str]
    name: str
    v_reg: float

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return (("flange_a", self.DOMAIN), ("flange_b", self.DOMAIN))

    def _vreg(self, ctx: BuildContext) -> Parameter:
        check_value(self, "v_reg", self.v_reg, self.VEL_UNIT, positive=True)
        return Parameter(f"{ctx.qual(self)}.v_reg", float(self.v_reg), self.VEL_UNIT,
                         "regularisation velocity of the smooth friction law", 0.0, None, True)


class _Tabulated(_TwoFlange):
    law: TabulatedFrictionLaw

    def check(self) -> None:
        if not isinstance(self.law, TabulatedFrictionLaw):
            raise ParameterError(f"{type(self).__name__} {self.name!r}: law must be a "
                                 f"TabulatedFrictionLaw, got {self.law!r}")
        check_value(self, "v_reg", self.v_reg, self.VEL_UNIT, positive=True)

    def build(self, ctx: BuildContext) -> None:
        law = self.law

        def effort(v: Any, v_reg: Any) -> Any:
            return law.smooth_expr(v, v_reg)
        ctx.bg.connect(ctx.branch(self, self.flange_b, self.flange_a),  # type: ignore[attr-defined]
                       R(ctx.qual(self), effort_law=effort, params={"v_reg": self._vreg(ctx)},
                         unit=self.FORCE_UNIT))


@dataclass(frozen=True, eq=False, repr=False)
class TranslationalTabulatedFriction(_Tabulated):
    """Friction with a tabulated characteristic between two translational flanges.

    ``f = F(v_rel)`` on ``flange_b`` (module docstring), ``v_rel = v_b - v_a`` [m/s].
    Parameters: ``law`` (:class:`TabulatedFrictionLaw`, [N] at [m/s]), ``v_reg`` [m/s].
    """

    name: str
    law: TabulatedFrictionLaw = None  # type: ignore[assignment]
    v_reg: float = 1e-6
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    FORCE_UNIT: ClassVar = "N"
    VEL_UNIT: ClassVar = "m/s"


@dataclass(frozen=True, eq=False, repr=False)
class RotationalTabulatedFriction(_Tabulated):
    """Friction with a tabulated characteristic between two rotational flanges.

    ``tau = F(w_rel)`` on ``flange_b``, ``w_rel = w_b - w_a`` [rad/s].
    Parameters: ``law`` (:class:`TabulatedFrictionLaw`, [N*m] at [rad/s]), ``v_reg`` [rad/s].
    """

    name: str
    law: TabulatedFrictionLaw = None  # type: ignore[assignment]
    v_reg: float = 1e-6
    DOMAIN: ClassVar = Domain.ROTATIONAL
    FORCE_UNIT: ClassVar = "N*m"
    VEL_UNIT: ClassVar = "rad/s"


class _Brake(_TwoFlange):
    law: FrictionLaw
    normal_force: Any

    def check(self) -> None:
        if not isinstance(self.law, FrictionLaw):
            raise ParameterError(f"{type(self).__name__} {self.name!r}: law must be a "
                                 f"bondgraph.friction.FrictionLaw of friction coefficients, got "
                                 f"{self.law!r}")
        check_value(self, "normal_force", self.normal_force, "N", nonnegative=True,
                    allow_input=True)
        check_value(self, "v_reg", self.v_reg, self.VEL_UNIT, positive=True)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        params: dict[str, Any] = {
            k: Parameter(f"{q}.{k}", v, "", "friction coefficient law (per newton normal force)")
            for k, v in self.law.values().items()}
        params["v_reg"] = self._vreg(ctx)
        fn = self.normal_force
        params["f_n"] = fn if isinstance(fn, (Input, Parameter)) else Parameter(
            f"{q}.f_n", float(fn), "N", "normal force", 0.0)
        law = self.law

        def effort(v: Any, **p: Any) -> Any:
            return p["f_n"] * law.smooth_expr(v, p, p["v_reg"])
        ctx.bg.connect(ctx.branch(self, self.flange_b, self.flange_a),  # type: ignore[attr-defined]
                       R(q, effort_law=effort, params=params, unit=self.FORCE_UNIT))


@dataclass(frozen=True, eq=False, repr=False)
class TranslationalBrake(_Brake):
    """Friction between two translational flanges whose level is a normal force times a
    coefficient law: ``f = f_n * mu(v_rel)``.

    Parameters: ``law`` (:class:`~bondgraph.friction.FrictionLaw` of coefficients [-] and
    [s/m]), ``normal_force`` [N] (number, Parameter or Input, >= 0), ``v_reg`` [m/s].
    """

    name: str
    law: FrictionLaw = None  # type: ignore[assignment]
    normal_force: Any = 0.0
    v_reg: float = 1e-6
    DOMAIN: ClassVar = Domain.TRANSLATIONAL
    FORCE_UNIT: ClassVar = "N"
    VEL_UNIT: ClassVar = "m/s"


@dataclass(frozen=True, eq=False, repr=False)
class RotationalBrake(_Brake):
    """A brake or clutch: ``tau = f_n * mu(w_rel)`` between two rotational flanges.

    ``mu`` is a :class:`~bondgraph.friction.FrictionLaw` of torque per newton [N*m/N] (the
    friction coefficient times the effective radius and the number of surfaces, as Modelica's
    ``cgeo * mu``); ``normal_force`` [N] is a number, Parameter or Input (>= 0); ``v_reg``
    [rad/s].
    """

    name: str
    law: FrictionLaw = None  # type: ignore[assignment]
    normal_force: Any = 0.0
    v_reg: float = 1e-6
    DOMAIN: ClassVar = Domain.ROTATIONAL
    FORCE_UNIT: ClassVar = "N*m"
    VEL_UNIT: ClassVar = "rad/s"
