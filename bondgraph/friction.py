"""Friction laws: Coulomb + viscous + static band / Stribeck, with separate parameters per direction.

The law, for a relative velocity ``v`` [m/s or rad/s] of the two rubbing surfaces, is::

    F(v) = sign(v) * (Fc + (Fs - Fc) * g(|v| / vs)) + b * v

with ``(Fc, Fs, vs, b)`` taken from :attr:`FrictionLaw.positive` for ``v > 0`` and from
:attr:`FrictionLaw.negative` for ``v < 0``, and the decay ``g`` chosen by the branch's
:class:`FrictionShape`:

* ``STRIBECK``: ``g(s) = exp(-s**d)`` (exponent ``d``), the classic Stribeck dip;
* ``BAND``: ``g(s) = max(1 - s, 0)``, a linear decay that ends at ``|v| = vs``. With
  ``Fs = Fc + b * vs`` (:meth:`FrictionBranch.flat_band`) the force is exactly flat, ``Fs``, for
  ``|v| < vs`` and ``Fc + b |v|`` (linear, viscous) beyond: ``F = sign(v) max(Fs, Fc + b |v|)``,
  the shape of a friction curve with a static band (the stage paper's Fig. 2a).

``F`` is the force (torque) the friction *absorbs*, i.e. it opposes the motion: ``F * v >= 0``. At rest the friction can hold any force up to the breakaway
force ``Fs`` of the direction the applied force pushes to.

Two realisations of the same law are built on it:

* smooth (:meth:`FrictionLaw.smooth_expr`): ``sign`` is replaced by ``tanh(v / v_reg)`` and the
  direction switch by the same ``tanh``; a plain function of ``v``, usable in any ODE solver and in
  generated code. It creeps under a sub-breakaway load (its slope at rest is finite).
* stick-slip (Karnopp, :mod:`bondgraph.stickslip`): the friction force is an input of the compiled
  model, set at each fixed step to the force that keeps the body at rest while that force is
  below the breakaway force, and to :meth:`FrictionLaw.sliding` otherwise.

Examples
--------
>>> law = FrictionLaw(positive=FrictionBranch(coulomb=2.0, static=3.0, stribeck_velocity=0.01,
...                                           viscous=10.0),
...                   negative=FrictionBranch(coulomb=2.5, viscous=12.0))
>>> round(law.sliding(0.1), 6)
3.0
>>> law.breakaway(-1)
2.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Mapping

import numpy as np
import sympy

from .errors import ParameterError

__all__ = ["FrictionBranch", "FrictionLaw", "FrictionShape", "FRICTION_ROLES"]

#: Parameter roles of one direction and their meaning, in the order of :meth:`FrictionLaw.values`.
FRICTION_ROLES = ("Fc", "Fs", "vs", "b")


class FrictionShape(Enum):
    """How the friction decays from the breakaway level ``Fs`` to the Coulomb line ``Fc + b v``."""

    STRIBECK = "stribeck"   # g(s) = exp(-s**d): smooth Stribeck dip
    BAND = "band"           # g(s) = max(1 - s, 0): linear decay over |v| < vs (flat if Fs = Fc + b vs)


#: Width of the smooth corner of the BAND shape's ``max(1 - s, 0)`` in the SMOOTH realisation,
#: as a fraction of the band ``vs`` [-] (``max`` becomes ``(a + sqrt(a^2 + eps^2)) / 2``).
BAND_CORNER = 0.02


def _num(owner: str, role: str, value: Any, *, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{owner}: {role} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{owner}: {role} = {v} is not finite")
    if positive and not v > 0:
        raise ParameterError(f"{owner}: {role} must be > 0, got {v}")
    if not positive and v < 0:
        raise ParameterError(f"{owner}: {role} must be >= 0, got {v}")
    return v


@dataclass(frozen=True)
class FrictionBranch:
    """Friction parameters of one direction of motion.

    Parameters
    ----------
    coulomb : float
        Coulomb (kinetic) level ``Fc`` [N or N*m], >= 0.
    static : float, optional
        Breakaway (static) level ``Fs`` [N or N*m], >= ``coulomb``; default ``coulomb`` (no
        Stribeck dip, a flat static band).
    stribeck_velocity : float
        Velocity scale ``vs`` of the decay from ``Fs`` to ``Fc`` [m/s or rad/s], > 0.
    viscous : float
        Viscous coefficient ``b`` [N*s/m or N*m*s/rad], >= 0.
    exponent : float
        Stribeck shape exponent ``d`` [-], > 0 (2: Gaussian). A structural constant of the model
        (not a tunable parameter), so the compiled law stays smooth at rest. Unused by ``BAND``.
    shape : FrictionShape
        ``STRIBECK`` (default) or ``BAND`` (linear decay ending at ``stribeck_velocity``, the
        band edge; see :meth:`flat_band`). Structural, like ``exponent``.

    Examples
    --------
    >>> br = FrictionBranch.flat_band(level=500.0, band=2.5e-3, viscous=4e4)
    >>> br.coulomb, br.band_level(), round(float(br.force(1e-3)), 6), round(float(br.force(5e-3)), 6)
    (400.0, 500.0, 500.0, 600.0)
    """

    coulomb: float
    static: float | None = None
    stribeck_velocity: float = 1e-3
    viscous: float = 0.0
    exponent: float = 2.0
    shape: FrictionShape = FrictionShape.STRIBECK

    @classmethod
    def flat_band(cls, level: float, band: float, viscous: float) -> "FrictionBranch":
        """Flat at ``level`` for speeds below ``band``, ``level + viscous (|v| - band)`` beyond.

        Parameters
        ----------
        level : float
            Force in the static band, also the breakaway force [N or N*m], >= ``viscous * band``.
        band : float
            Edge of the static band [m/s or rad/s], > 0.
        viscous : float
            Slope beyond the band [N*s/m or N*m*s/rad], >= 0.
        """
        lv = _num("FrictionBranch.flat_band", "level", level)
        bd = _num("FrictionBranch.flat_band", "band", band, positive=True)
        b = _num("FrictionBranch.flat_band", "viscous", viscous)
        if b * bd > lv:
            raise ParameterError(f"FrictionBranch.flat_band: level = {lv} is below viscous * band "
                                 f"= {b * bd}; the Coulomb intercept level - viscous * band would "
                                 "be negative (raise the level or lower the slope)")
        return cls(lv - b * bd, lv, bd, b, shape=FrictionShape.BAND)

    def __post_init__(self) -> None:
        c = _num("FrictionBranch", "coulomb", self.coulomb)
        s = c if self.static is None else _num("FrictionBranch", "static", self.static)
        if s < c:
            raise ParameterError(f"FrictionBranch: static = {s} is below coulomb = {c}; the "
                                 "breakaway force must be >= the Coulomb force (swap them?)")
        object.__setattr__(self, "coulomb", c)
        object.__setattr__(self, "static", s)
        object.__setattr__(self, "stribeck_velocity",
                           _num("FrictionBranch", "stribeck_velocity", self.stribeck_velocity,
                                positive=True))
        object.__setattr__(self, "viscous", _num("FrictionBranch", "viscous", self.viscous))
        object.__setattr__(self, "exponent",
                           _num("FrictionBranch", "exponent", self.exponent, positive=True))
        if not isinstance(self.shape, FrictionShape):
            raise ParameterError(f"FrictionBranch: shape must be a FrictionShape (STRIBECK or "
                                 f"BAND), got {self.shape!r}")

    def magnitude(self, speed: Any) -> Any:
        """``Fc + (Fs - Fc) g(speed/vs)`` for ``speed >= 0`` (float or array) [N]; ``g`` of the
        shape (``exp(-s^d)`` or ``max(1 - s, 0)``)."""
        s = np.abs(speed) / self.stribeck_velocity
        g = (np.maximum(1.0 - s, 0.0) if self.shape is FrictionShape.BAND
             else np.exp(-s ** self.exponent))
        return self.coulomb + (self.static - self.coulomb) * g  # type: ignore[operator]

    def force(self, speed: Any) -> Any:
        """Sliding friction magnitude ``Fc + (Fs - Fc) g + b speed`` at ``speed >= 0`` [N]."""
        return self.magnitude(speed) + self.viscous * np.abs(speed)

    def smooth_magnitude(self, speed: Any) -> Any:
        """:meth:`magnitude` as the SMOOTH realisation computes it (``BAND``: rounded corner)."""
        if self.shape is not FrictionShape.BAND:
            return self.magnitude(speed)
        a = 1.0 - np.abs(speed) / self.stribeck_velocity
        g = (a + np.sqrt(a * a + BAND_CORNER ** 2)) / 2
        return self.coulomb + (self.static - self.coulomb) * g  # type: ignore[operator]

    def band_level(self) -> float:
        """The breakaway level ``Fs`` [N or N*m] (for a flat band: the force across the band)."""
        return float(self.static)  # type: ignore[arg-type]

    def is_flat(self, rel_tol: float = 1e-9) -> bool:
        """True for a ``BAND`` branch with ``Fs = Fc + b vs`` (flat across the static band)."""
        fs = float(self.static)  # type: ignore[arg-type]
        return (self.shape is FrictionShape.BAND and
                math.isclose(fs, self.coulomb + self.viscous * self.stribeck_velocity,
                             rel_tol=rel_tol, abs_tol=1e-12 * max(fs, 1.0)))

    def values(self) -> tuple[float, float, float, float]:
        """``(Fc, Fs, vs, b)``, in the order of :data:`FRICTION_ROLES`."""
        return (self.coulomb, float(self.static), self.stribeck_velocity,  # type: ignore[arg-type]
                self.viscous)


@dataclass(frozen=True)
class FrictionLaw:
    """Asymmetric Coulomb + viscous + Stribeck friction: one :class:`FrictionBranch` per direction.

    Parameters
    ----------
    positive : FrictionBranch
        Parameters for motion with ``v > 0`` (and breakaway towards ``+``).
    negative : FrictionBranch
        Parameters for motion with ``v < 0``; default the same as ``positive``. All its levels
        are magnitudes (positive numbers).
    """

    positive: FrictionBranch
    negative: FrictionBranch = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if not isinstance(self.positive, FrictionBranch):
            raise ParameterError(f"FrictionLaw: positive must be a FrictionBranch, got "
                                 f"{self.positive!r}")
        if self.negative is None:
            object.__setattr__(self, "negative", self.positive)
        elif not isinstance(self.negative, FrictionBranch):
            raise ParameterError(f"FrictionLaw: negative must be a FrictionBranch, got "
                                 f"{self.negative!r}")

    @classmethod
    def symmetric(cls, coulomb: float, static: float | None = None,
                  stribeck_velocity: float = 1e-3, viscous: float = 0.0,
                  exponent: float = 2.0) -> "FrictionLaw":
        """The same branch for both directions."""
        b = FrictionBranch(coulomb, static, stribeck_velocity, viscous, exponent)
        return cls(b, b)

    @classmethod
    def flat_band(cls, level_pos: float, viscous_pos: float, level_neg: float,
                  viscous_neg: float, band: float) -> "FrictionLaw":
        """Flat across ``|v| < band``, linear beyond, with a level and a slope per direction.

        Parameters
        ----------
        level_pos, level_neg : float
            Force across the band (= breakaway force) towards + / - [N or N*m], magnitudes.
        viscous_pos, viscous_neg : float
            Slopes beyond the band [N*s/m or N*m*s/rad].
        band : float
            Band edge [m/s or rad/s] (the same both ways).

        Examples
        --------
        >>> law = FrictionLaw.flat_band(500.0, 4e4, 700.0, 1e5, 2.5e-3)
        >>> law.sliding(-1e-3), round(law.sliding(-5e-3), 6)
        (-700.0, -950.0)
        """
        return cls(FrictionBranch.flat_band(level_pos, band, viscous_pos),
                   FrictionBranch.flat_band(level_neg, band, viscous_neg))

    def branch(self, direction: int) -> FrictionBranch:
        """The branch for ``direction`` +1 or -1."""
        return self.positive if direction >= 0 else self.negative

    def breakaway(self, direction: int) -> float:
        """Breakaway force ``Fs`` towards ``direction`` (+1 / -1) [N or N*m], a magnitude."""
        return float(self.branch(direction).static)  # type: ignore[arg-type]

    def sliding(self, v: Any, direction: int | None = None) -> Any:
        """Sliding friction ``F(v)`` (opposes ``v``), numeric (float or array).

        ``direction`` (+1/-1) fixes the branch and the sign when ``v`` is 0 (breaking away);
        otherwise the sign of ``v`` decides and ``F(0) = 0``.
        """
        v_arr = np.asarray(v, dtype=float)
        if direction is not None:
            br = self.branch(direction)
            d = 1.0 if direction >= 0 else -1.0
            out = d * br.magnitude(v_arr) + br.viscous * v_arr
        else:
            p, n = self.positive, self.negative
            out = np.where(v_arr > 0, p.magnitude(v_arr) + p.viscous * v_arr,
                           np.where(v_arr < 0, -n.magnitude(v_arr) + n.viscous * v_arr, 0.0))
        return float(out) if np.ndim(out) == 0 else out

    def smooth(self, v: Any, v_reg: float) -> Any:
        """The tanh-regularised law, numeric: the same formula as :meth:`smooth_expr`."""
        v_arr = np.asarray(v, dtype=float)
        s = np.tanh(v_arr / v_reg)
        wp, wn = (1 + s) / 2, (1 - s) / 2
        p, n = self.positive, self.negative
        out = s * (wp * p.smooth_magnitude(v_arr) + wn * n.smooth_magnitude(v_arr)) + v_arr * (
            wp * p.viscous + wn * n.viscous)
        return float(out) if np.ndim(out) == 0 else out

    def values(self) -> dict[str, float]:
        """Numbers by role: ``{"Fc_pos": ..., "Fs_pos": ..., ..., "b_neg": ...}``."""
        out: dict[str, float] = {}
        for tag, br in (("pos", self.positive), ("neg", self.negative)):
            for role, val in zip(FRICTION_ROLES, br.values()):
                out[f"{role}_{tag}"] = val
        return out

    def with_values(self, values: Mapping[str, float]) -> "FrictionLaw":
        """A copy with numbers replaced by role (``"Fc_pos"``, ``"b_neg"`` ...)."""
        cur = self.values()
        bad = set(values) - set(cur)
        if bad:
            raise ParameterError(f"FrictionLaw.with_values: unknown role(s) {sorted(bad)}; "
                                 f"known: {', '.join(cur)}")
        cur.update({k: float(v) for k, v in values.items()})

        def br(tag: str, old: FrictionBranch) -> FrictionBranch:
            return FrictionBranch(cur[f"Fc_{tag}"], cur[f"Fs_{tag}"], cur[f"vs_{tag}"],
                                  cur[f"b_{tag}"], old.exponent, old.shape)
        return FrictionLaw(br("pos", self.positive), br("neg", self.negative))

    def smooth_expr(self, v: sympy.Expr, symbols: Mapping[str, sympy.Expr],
                    v_reg: sympy.Expr) -> sympy.Expr:
        """The tanh-regularised law as a sympy expression of ``v``.

        ``F = s (w+ g+(v) + w- g-(v)) + v (w+ b+ + w- b-)`` with ``s = tanh(v / v_reg)``,
        ``w+- = (1 +- s) / 2`` and ``g(v) = Fc + (Fs - Fc) exp(-(v^2 / vs^2)^(d/2))``: for
        ``|v| >> v_reg`` it is exactly :meth:`sliding`; it is smooth (analytic for ``d = 2``).
        For a ``BAND`` branch the decay is ``max(1 - |v|/vs, 0)`` with the corner rounded
        (``max(a, 0) ~ (a + sqrt(a^2 + eps^2)) / 2``, ``eps`` = :data:`BAND_CORNER`) and
        ``|v| = sqrt(v^2)``, so the law stays smooth away from ``v = 0``.

        Parameters
        ----------
        v : sympy.Expr
            Relative velocity [m/s or rad/s].
        symbols : mapping
            Symbol (or expression) of each role of :meth:`values` (``"Fc_pos"`` ...).
        v_reg : sympy.Expr
            Regularisation velocity [m/s or rad/s], > 0.
        """
        s = sympy.tanh(v / v_reg)
        wp, wn = (1 + s) / 2, (1 - s) / 2

        def g(tag: str, br: FrictionBranch) -> sympy.Expr:
            fc, fs, vs = symbols[f"Fc_{tag}"], symbols[f"Fs_{tag}"], symbols[f"vs_{tag}"]
            if br.shape is FrictionShape.BAND:
                a = 1 - sympy.sqrt(v ** 2) / vs
                eps = sympy.Float(BAND_CORNER)
                return fc + (fs - fc) * (a + sympy.sqrt(a ** 2 + eps ** 2)) / 2
            half = sympy.nsimplify(br.exponent) / 2
            return fc + (fs - fc) * sympy.exp(-(v ** 2 / vs ** 2) ** half)
        return (s * (wp * g("pos", self.positive) + wn * g("neg", self.negative))
                + v * (wp * symbols["b_pos"] + wn * symbols["b_neg"]))
