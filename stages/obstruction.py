"""Obstructions of the carriage: a stiff one-sided wall, an added load, a friction change.

None of them needs a code change: they are inputs and parameters of the compiled stage.

* :class:`Wall`: a one-sided contact, a spring and a damper in parallel that act only while
  the carriage penetrates the wall. With the penetration ``d`` and ``s = clip(d / delta, 0, 1)``
  over the smoothing length ``delta``::

      F = k * ramp(d) + c * sigma(d) * v,   ramp(d) = delta * s**2 / 2 + max(d - delta, 0),
                                            sigma(d) = s**2 * (3 - 2 s)

  ``ramp`` is C1 (it is ``d - delta/2`` once in contact), ``sigma`` is a C1 smooth step from 0
  to 1, so the force is exactly zero off the wall, continuous at first touch (no impulsive
  damper force) and its Jacobian bounded, which fixed-step RK4 and the stiff solvers both need;
  the damper only dissipates (``F_d v = c sigma v**2 >= 0``). It is a Kelvin-Voigt contact:
  while the carriage leaves the wall the damper may pull briefly (a negative contact force). The wall is gated by the input
  ``"wall.active"`` (0: absent, 1: present), which :func:`stages.sim.run_closed_loop` drives
  from ``t_on`` / ``t_off``; position, stiffness, damping and smoothing length are parameters of
  the compiled model, and the output ``"wall.force"`` is the contact force [N].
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

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

import sympy

from bondgraph import ODESystem
from bondgraph.components.base import BuildContext, Component, Domain
from bondgraph.elements import C, R
from bondgraph.symbols import Input, Parameter

from .errors import StageParameterError

__all__ = ["Wall", "FrictionChange", "Obstruction", "WallContact", "WALL_INPUT", "close_contact"]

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

    Give either ``position`` (a wall fixed in space) or ``gap`` (a wall that appears at
    ``t_on`` at the carriage's position at that instant plus ``side * gap``: the runner places it
    with :meth:`placed`). Until it is placed, a gap wall sits 1 km away on its side (its gate is
    off anyway before ``t_on``).

    Parameters
    ----------
    position : float, optional
        Carriage position at which contact begins [m].
    side : int
        +1: the wall blocks motion beyond ``position`` in the positive direction; -1: negative.
    stiffness : float
        Contact stiffness [N/m] (default 1e8: a rigid wall for this stage, whose stall force at
        24 V is several kN).
    smoothing : float
        Length over which the contact force ramps in [m] (default 1e-6).
    damping : float
        Contact damping [N*s/m] (>= 0), acting only while penetrating (default 2e5: about 0.07
        of critical for the calibrated stage, whose reflected mass is about 2e4 kg, on 1e8 N/m).
    t_on, t_off : float
        Times at which the wall appears and disappears [s].
    gap : float, optional
        Instead of ``position``: distance ahead of the carriage at ``t_on`` [m] (>= 0).

    Examples
    --------
    >>> w = Wall(gap=50e-6, side=-1, t_on=1.0)
    >>> round(w.placed(2e-3).position * 1e3, 6)      # [mm]
    1.95
    """

    position: float | None = None
    side: int = 1
    stiffness: float = 1e8
    smoothing: float = 1e-6
    damping: float = 2e5
    t_on: float = 0.0
    t_off: float = math.inf
    gap: float | None = None

    def __post_init__(self) -> None:
        if (self.position is None) == (self.gap is None):
            raise StageParameterError("Wall: give exactly one of position (a wall fixed in space "
                                      "[m]) or gap (placed ahead of the carriage at t_on [m])")
        if self.gap is not None:
            _pos("Wall", "gap", self.gap, "m", allow_zero=True)
        else:
            try:
                pos = float(self.position)  # type: ignore[arg-type]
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
        _pos("Wall", "damping", self.damping, "N*s/m", allow_zero=True)
        if not float(self.t_off) > float(self.t_on):
            raise StageParameterError(f"Wall: t_off = {self.t_off} s must be after t_on = "
                                      f"{self.t_on} s")

    def active(self, t: float) -> float:
        """Gate value at time ``t`` [s]: 1.0 while the wall is present, else 0.0."""
        return 1.0 if self.t_on <= t < self.t_off else 0.0

    def placed(self, carriage: float) -> "Wall":
        """This wall with a fixed position: for a gap wall, ``carriage + side * gap`` [m] (the
        carriage's position at ``t_on``); a fixed wall is returned as it is."""
        if self.gap is None:
            return self
        return dataclasses.replace(self, position=float(carriage) + self.side * float(self.gap),
                                   gap=None)

    def parameter_values(self) -> dict[str, float]:
        """Values of the wall's parameters in the compiled stage (an unplaced gap wall: 1 km
        away on its side)."""
        pos = self.side * 1e3 if self.position is None else float(self.position)
        return {"wall.position": pos, "wall.stiffness": float(self.stiffness),
                "wall.smoothing": float(self.smoothing), "wall.damping": float(self.damping)}


@dataclass(frozen=True)
class FrictionChange:
    """A change of the carriage friction at time ``t``.

    Parameters
    ----------
    t : float
        Time of the change [s].
    scale : float
        Factor on every friction level and viscous coefficient (1: unchanged) [-].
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


def _ramp(d: Any, delta: Any) -> Any:
    """C1 ramp of the penetration ``d``: 0 off the wall, ``d**2/(2 delta)`` while ramping in,
    ``d - delta/2`` beyond ``delta`` [m]."""
    r = sympy.Min(sympy.Max(d, 0), delta)
    return r ** 2 / (2 * delta) + sympy.Max(d - delta, 0)


def _contact(d: Any, delta: Any) -> Any:
    """C1 smooth step from 0 (off the wall) to 1 (penetration ``>= delta``) [-]."""
    s = sympy.Min(sympy.Max(d, 0), delta) / delta
    return s ** 2 * (3 - 2 * s)


@dataclass(frozen=True, eq=False, repr=False)
class WallContact(Component):
    """One-sided contact between ``flange_b`` (the carriage) and ``flange_a`` (the frame): a
    spring and a damper in parallel, acting only while the carriage penetrates the wall.

    States: ``q`` [m], the carriage position (start ``start``). Inputs: ``"<name>.active"``
    (the gate) and ``"<name>.contact"``, the damper's modulating signal: :func:`close_contact`
    replaces it by the smooth contact indicator of the state ``q`` once the stage is compiled
    (bond-graph laws see only their own port, parameters and inputs; a state-modulated
    resistor is a resistor modulated by a signal computed from that state). Parameters:
    ``position`` [m], ``stiffness`` [N/m], ``smoothing`` [m], ``damping`` [N*s/m]; ``side``
    (+1/-1) is structural.
    """

    name: str
    side: int = 1
    position: float = 0.0
    stiffness: float = 1e8
    smoothing: float = 1e-6
    damping: float = 2e5
    start: float = 0.0
    PORTS: ClassVar = (("flange_a", Domain.TRANSLATIONAL), ("flange_b", Domain.TRANSLATIONAL))

    def check(self) -> None:
        Wall(self.position, self.side, self.stiffness, self.smoothing, self.damping)

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        gate = Input(f"{q}.active", "1", "wall present (1) or absent (0)")
        contact = Input(f"{q}.contact", "1", "contact indicator of the damper (closed by "
                        "close_contact)")
        pars = {"position": Parameter(f"{q}.position", float(self.position), "m",
                                      "carriage position where contact begins"),
                "stiffness": Parameter(f"{q}.stiffness", float(self.stiffness), "N/m",
                                       "contact stiffness"),
                "smoothing": Parameter(f"{q}.smoothing", float(self.smoothing), "m",
                                       "length over which the contact force ramps in")}
        damping = Parameter(f"{q}.damping", float(self.damping), "N*s/m",
                            "contact damping while penetrating")
        side = sympy.Integer(self.side)

        def law(x: Any, position: Any, stiffness: Any, smoothing: Any) -> Any:
            d = side * (x - position)  # penetration
            return gate.symbol * side * stiffness * _ramp(d, smoothing)
        ctx.bg.connect(ctx.branch(self, self.flange_b, self.flange_a),
                       C(q, law=law, params=pars, uses=(gate,), state_name=f"{q}.q",
                         start=float(self.start), state_unit="m"))
        # in parallel (its own branch): same relative velocity, forces add
        ctx.bg.connect(ctx.branch(self, self.flange_b, self.flange_a),
                       R(f"{q}.damper", effort_law=lambda v, c: gate.symbol * contact.symbol
                         * c * v, params={"c": damping}, uses=(gate, contact), unit="N"))


def close_contact(system: ODESystem, name: str = "wall", side: int = 1) -> ODESystem:
    """Feed the wall's contact indicator into its damper: the input ``"<name>.contact"`` becomes
    ``sigma(side * (q - position))`` of the wall state ``q``, and the output ``"<name>.force"``
    (the contact force on the carriage [N], positive pushing it back from a ``side = +1`` wall)
    is added.

    Parameters
    ----------
    system : ODESystem
        A compiled model with a :class:`WallContact` called ``name``.
    name : str
        The contact's name.
    side : int
        Its side (+1 / -1).
    """
    x = system.state_symbols[system.state_index(f"{name}.q")]
    par = {n: system.parameter(f"{name}.{n}").symbol
           for n in ("position", "stiffness", "smoothing", "damping")}
    gate = system.input_symbols[system.input_index(f"{name}.active")]
    sig = system.input_symbols[system.input_index(f"{name}.contact")]
    d = side * (x - par["position"])
    sub = {sig: _contact(d, par["smoothing"])}
    # unevaluated: re-evaluating every Min/Max above the substituted indicator (the lead
    # screw's efficiency switches) costs 10-20 s of sympy and changes no value
    with sympy.evaluate(False):
        closed = dataclasses.replace(
            system, inputs=tuple(u for u in system.inputs if u.symbol != sig),
            rhs=tuple(e.xreplace(sub) for e in system.rhs),
            outputs=tuple(dataclasses.replace(o, expr=o.expr.xreplace(sub))
                          for o in system.outputs),
            bond_values=tuple((e.xreplace(sub), f.xreplace(sub)) for e, f in system.bond_values))
    v = sympy.Symbol("v")
    rate = dict(zip(system.state_symbols, system.rhs))[x]     # dq/dt: the carriage velocity
    force = gate * side * (par["stiffness"] * _ramp(d, par["smoothing"])
                           + par["damping"] * _contact(d, par["smoothing"]) * v * side)
    return closed.with_outputs({f"{name}.force": force.xreplace({v: rate.xreplace(sub)})})
