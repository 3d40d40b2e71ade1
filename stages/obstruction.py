"""Obstructions of the carriage: a stiff one-sided wall, an added load, a friction change.

None of them needs a code change: they are inputs and parameters of the compiled stage.

* :class:`Wall`: a contact spring that pushes back only while the carriage penetrates the wall
  (a smooth ramp ``k * (d + sqrt(d^2 + delta^2)) / 2`` of the penetration ``d``, so the ODE stays
  smooth for any solver). It is gated by the input ``"wall.active"`` (0: absent, 1: present), which
  :func:`stages.sim.run_closed_loop` drives from ``t_on`` / ``t_off``; its position, stiffness
  and smoothing length are parameters of the compiled model. The wall is spring-only: the stage's
  own damping (back-EMF and viscous friction, about 5e5 N*s/m reflected to the carriage against a
  reflected inertia of about 16 t) damps the contact.
* an added load: a time function ``load(t)`` [N] on the load input ``P`` (opposing positive
  motion, as in the paper's Eq. (4)).
* :class:`FrictionChange`: at time ``t`` the friction parameters are replaced (e.g. scaled by
  ``scale``): the runner swaps the parameter vector without recompiling.

Examples
--------
>>> obs = Obstruction(wall=Wall(position=0.5e-3, t_on=3.3, t_off=4.3))
>>> obs.wall.active(3.0), obs.wall.active(3.5)
(0.0, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

import sympy

from bondgraph.components.base import BuildContext, Component, Domain
from bondgraph.elements import C
from bondgraph.symbols import Input, Parameter

from .errors import StageParameterError

__all__ = ["Wall", "FrictionChange", "Obstruction", "WallContact", "WALL_INPUT"]

#: Name of the gate input of the wall (0: absent, 1: present).
WALL_INPUT = "wall.active"


def _pos(owner: str, role: str, v: Any, unit: str, *, allow_zero: bool = False) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise StageParameterError(f"{owner}: {role} must be a number [{unit}], got {v!r}") from None
    if math.isnan(x) or (x < 0 if allow_zero else x <= 0):
        raise StageParameterError(f"{owner}: {role} must be {'>=' if allow_zero else '>'} 0 "
                                  f"[{unit}], got {v!r}")
    return x


@dataclass(frozen=True)
class Wall:
    """A stiff one-sided wall in the carriage's way.

    Parameters
    ----------
    position : float
        Carriage position at which contact begins [m].
    side : int
        +1: the wall blocks motion beyond ``position`` in the positive direction; -1: negative.
    stiffness : float
        Contact stiffness [N/m] (default 1e8: a rigid wall for this stage, whose stall force at
        24 V is several kN).
    smoothing : float
        Length over which the contact force ramps in [m] (default 1e-6).
    t_on, t_off : float
        Times at which the wall appears and disappears [s].
    """

    position: float
    side: int = 1
    stiffness: float = 1e8
    smoothing: float = 1e-6
    t_on: float = 0.0
    t_off: float = math.inf

    def __post_init__(self) -> None:
        try:
            pos = float(self.position)
        except (TypeError, ValueError):
            pos = math.nan
        if not math.isfinite(pos):
            raise StageParameterError(f"Wall: position must be a finite number [m], got "
                                      f"{self.position!r}")
        if self.side not in (1, -1):
            raise StageParameterError(f"Wall: side must be +1 (blocks positive motion) or -1, "
                                      f"got {self.side!r}")
        _pos("Wall", "stiffness", self.stiffness, "N/m")
        _pos("Wall", "smoothing", self.smoothing, "m")
        if not float(self.t_off) > float(self.t_on):
            raise StageParameterError(f"Wall: t_off = {self.t_off} s must be after t_on = "
                                      f"{self.t_on} s")

    def active(self, t: float) -> float:
        """Gate value at time ``t`` [s]: 1.0 while the wall is present, else 0.0."""
        return 1.0 if self.t_on <= t < self.t_off else 0.0

    def parameter_values(self) -> dict[str, float]:
        """Values of the wall's parameters in the compiled stage."""
        return {"wall.position": float(self.position), "wall.stiffness": float(self.stiffness),
                "wall.smoothing": float(self.smoothing)}


@dataclass(frozen=True)
class FrictionChange:
    """A change of the carriage friction at time ``t``.

    Parameters
    ----------
    t : float
        Time of the change [s].
    scale : float
        Factor on every friction level and viscous coefficient (1: unchanged).
    values : mapping, optional
        Explicit new values by stage-parameter name (``{"b_pos": 4e4}``), applied after ``scale``.
    """

    t: float
    scale: float = 1.0
    values: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        _pos("FrictionChange", "scale", self.scale, "1", allow_zero=True)

    def apply(self, params: Any) -> Any:
        """The stage parameters after the change."""
        keys = ("Fc_pos", "Fs_pos", "b_pos", "Fc_neg", "Fs_neg", "b_neg")
        new = params.with_values({k: getattr(params, k) * self.scale for k in keys})
        return new.with_values(dict(self.values)) if self.values else new


@dataclass(frozen=True)
class Obstruction:
    """What gets in the carriage's way during a run.

    Parameters
    ----------
    wall : Wall, optional
        A one-sided wall (adds the contact element and the input ``"wall.active"``).
    load : float or callable, optional
        Added load force ``P(t)`` [N] opposing positive motion.
    friction_change : FrictionChange, optional
        A friction change during the run.
    """

    wall: Wall | None = None
    load: float | Callable[[float], float] | None = None
    friction_change: FrictionChange | None = None

    def load_at(self, t: float) -> float:
        """The added load at time ``t`` [N]."""
        if self.load is None:
            return 0.0
        return float(self.load(t)) if callable(self.load) else float(self.load)


@dataclass(frozen=True, eq=False, repr=False)
class WallContact(Component):
    """One-sided contact spring between ``flange_b`` (the carriage) and ``flange_a`` (the frame).

    States: ``q`` [m], the carriage position (start ``start``). Inputs: ``"<name>.active"``.
    Parameters: ``position`` [m], ``stiffness`` [N/m], ``smoothing`` [m]; ``side`` (+1/-1) is
    structural.
    """

    name: str
    side: int = 1
    position: float = 0.0
    stiffness: float = 1e8
    smoothing: float = 1e-6
    start: float = 0.0
    PORTS: ClassVar = (("flange_a", Domain.TRANSLATIONAL), ("flange_b", Domain.TRANSLATIONAL))

    def check(self) -> None:
        Wall(self.position, self.side, self.stiffness, self.smoothing)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        gate = Input(f"{q}.active", "1", "wall present (1) or absent (0)")
        pars = {"position": Parameter(f"{q}.position", float(self.position), "m",
                                      "carriage position where contact begins"),
                "stiffness": Parameter(f"{q}.stiffness", float(self.stiffness), "N/m",
                                       "contact stiffness"),
                "smoothing": Parameter(f"{q}.smoothing", float(self.smoothing), "m",
                                       "length over which the contact force ramps in")}
        side = sympy.Integer(self.side)

        def law(x: Any, position: Any, stiffness: Any, smoothing: Any) -> Any:
            d = side * (x - position)  # penetration
            return gate.symbol * side * stiffness * (d + sympy.sqrt(d ** 2 + smoothing ** 2)) / 2
        ctx.bg.connect(ctx.branch(self, self.flange_b, self.flange_a),
                       C(q, law=law, params=pars, uses=(gate,), state_name=f"{q}.q",
                         start=float(self.start), state_unit="m"))
