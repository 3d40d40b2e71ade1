"""Event location for :func:`bondgraph.simulate.simulate`: zero crossings of guards, and the
impacts and resting contacts of hard stops.

An :class:`Event` is a guard ``g(t, x, u)`` whose zero crossings the solver locates to machine
precision (scipy's ``solve_ivp`` event finder: a root of the dense output between two steps).
``simulate(..., events=[...])`` records every crossing in ``result.events``; a ``terminal``
event ends the run at the crossing.

Hard stops (:mod:`bondgraph.components.stops`) are enforced with the same machinery: while a
stop is free its guards ``s_rel - s_max`` (rising) and ``s_rel - s_min`` (falling) are terminal
events; at an impact the state jumps by the impulse ``P`` of the contact force ``F`` that gives
``v_rel+ = -e v_rel-``. Since ``dx/dt`` is affine in ``F`` (``dx/dt = f0 + B F``), an impulse
moves the state by ``B P`` and ``P = -(1 + e) v_rel- / (g . B)`` with ``g = d v_rel / dx``.
A body resting on a stop is held by the force that keeps ``d v_rel / dt = 0`` (``a0 + g . B F
= 0``, solved jointly for all resting stops); it lifts off when that force would have to pull
(a terminal event on the force's sign).

Examples
--------
>>> from bondgraph.components import Model, translational as tr
>>> from bondgraph.simulate import simulate
>>> m = Model("fall")
>>> body = m.add(tr.Mass("body", m=1.0, s0=1.0))
>>> g = m.add(tr.ForceSource("g", f=-9.81))
>>> m.connect(body.flange, g.flange)
>>> res = simulate(m.compile(), (0.0, 1.0), events=[Event("ground", "body.s", direction=-1)])
>>> round(res.events[0].t, 9)   # sqrt(2 h / g)
0.451523641
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
import sympy

from .errors import ModelError, SimulationError
from .symbols import as_expr

if TYPE_CHECKING:  # pragma: no cover
    from .numeric import BoundModel
    from .odesystem import ODESystem

__all__ = ["Event", "EventRecord", "StickSlip"]


@dataclass(frozen=True)
class Event:
    """A guard whose zero crossings ``simulate`` locates.

    Parameters
    ----------
    name : str
        Name reported in :class:`EventRecord`.
    guard : str, sympy expression or callable
        The name of a state, output, input or component variable (``"mass.s"``), an expression
        of states, inputs and parameters (``system.variable("gap.s_rel") - 0.01``), or a
        function ``guard(t, x) -> float`` of time [s] and the state vector.
    direction : int
        ``+1``: only rising crossings (negative to positive), ``-1``: only falling ones,
        ``0`` (default): both.
    terminal : bool
        End the simulation at the first crossing (the result ends there; status success).

    Examples
    --------
    >>> Event("half", "C.v", direction=1).direction
    1
    """

    name: str
    guard: Any
    direction: int = 0
    terminal: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"Event: name must be a non-empty string, got {self.name!r}")
        if self.direction not in (-1, 0, 1):
            raise ModelError(f"Event {self.name!r}: direction must be -1, 0 or +1, got "
                             f"{self.direction!r}")
        if isinstance(self.guard, bytes):
            raise ModelError(f"Event {self.name!r}: guard must be a name, an expression or a "
                             "function of (t, x)")


@dataclass(frozen=True)
class EventRecord:
    """One located event.

    Attributes
    ----------
    name : str
        The event's name; a hard stop reports ``"<stop>.impact"`` (at ``s_max`` or ``s_min``),
        ``"<stop>.rest"`` (the body stays on the stop) and ``"<stop>.release"`` (it lifts off).
    t : float
        Time [s].
    x : ndarray
        State just before the event [each state in its own unit].
    x_after : ndarray
        State just after it (differs from ``x`` at an impact) [each state in its own unit].
    """

    name: str
    t: float
    x: np.ndarray = field(repr=False)
    x_after: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class StickSlip:
    """A friction force that ``simulate`` switches exactly between sticking and sliding.

    The model is compiled with the friction as an input (a friction component with
    ``realisation=FrictionRealisation.INPUT``); ``simulate(..., frictions=[StickSlip(...)])``
    then sets that input itself. Sliding, the force is :meth:`FrictionLaw.sliding` in the
    direction of motion; when the velocity crosses zero (a located event) the site sticks if
    the force holding it (``dv/dt = 0``, solved jointly with every other held site and resting
    hard stop) stays within the breakaway force of its direction, otherwise it slides on the
    other way; a stuck site breaks away when the holding force reaches the breakaway force
    (another event). No regularisation, no creep.

    Parameters
    ----------
    input : str
        The friction-force input (``"fr.f"``) [N or N*m]; positive opposes positive velocity.
    velocity : str or sympy expression
        The sliding velocity [m/s or rad/s]: a state, output or variable name, or an
        expression linear in the states.
    law : FrictionLaw
        Breakaway and sliding forces.

    Examples
    --------
    >>> from bondgraph.friction import FrictionLaw
    >>> StickSlip("fr.f", "mass.v", FrictionLaw.symmetric(2.0, 3.0)).name
    'fr'
    """

    input: str
    velocity: Any
    law: Any

    def __post_init__(self) -> None:
        from .friction import FrictionLaw
        if not isinstance(self.input, str) or not self.input:
            raise ModelError(f"StickSlip: input must be the name of the friction input, got "
                             f"{self.input!r}")
        if not isinstance(self.law, FrictionLaw):
            raise ModelError(f"StickSlip {self.input!r}: law must be a FrictionLaw, got "
                             f"{self.law!r}")

    @property
    def name(self) -> str:
        """The friction's name in event labels (the input without a trailing ``.f``)."""
        return self.input[:-2] if self.input.endswith(".f") else self.input


def _lambdify(system: "ODESystem", expr: Any) -> Callable[..., float]:
    args = (list(system.state_symbols), list(system.input_symbols),
            list(system.parameter_symbols))
    from .numeric import _MATH
    return sympy.lambdify(args, expr, modules=_MATH)  # type: ignore[no-any-return]


def guard_function(system: "ODESystem", event: Event, p: list[float]
                   ) -> Callable[[float, np.ndarray, np.ndarray], float]:
    """``g(t, x, u)`` of ``event`` for ``system`` with parameter values ``p``."""
    g = event.guard
    if callable(g) and not isinstance(g, sympy.Basic):
        def user(t: float, x: np.ndarray, u: np.ndarray) -> float:
            return float(g(t, x))
        return user
    expr = system.variable(g) if isinstance(g, str) else as_expr(g)
    allowed = set(system.state_symbols) | set(system.input_symbols) | set(
        system.parameter_symbols)
    extra = expr.free_symbols - allowed
    if extra:
        raise ModelError(f"Event {event.name!r}: the guard uses "
                         f"{', '.join(sorted(map(str, extra)))}, which are not states, inputs "
                         f"or parameters of {system.name!r}")
    fn = _lambdify(system, expr)

    def compiled(t: float, x: np.ndarray, u: np.ndarray) -> float:
        return float(fn(list(x), list(u), p))
    return compiled


FREE, AT_UPPER, AT_LOWER = 0, 1, -1
STUCK = 2  # a friction site's mode; a sliding one's is its direction +1 / -1


class StopEngine:
    """The hard stops of one simulation run: their modes and contact forces.

    Internal to :func:`~bondgraph.simulate.simulate`; its ``modes`` is the explicit state of the
    hybrid system (one per stop), updated only at located events.
    """

    def __init__(self, system: "ODESystem", model: "BoundModel",
                 frictions: Sequence[StickSlip] = ()) -> None:
        self.system, self.model = system, model
        self.specs = tuple(system.hard_stops)
        self.k = [system.input_names.index(s.force_input) for s in self.specs]
        self.ix = [system.state_names.index(s.position) for s in self.specs]
        p = model._plist
        self.p = p
        self.vel: list[Callable[..., float]] = []
        self.grad: list[Callable[..., Any]] = []
        for s, i in zip(self.specs, self.ix):
            v = system.rhs[i]  # d s_rel / dt = v_rel
            grad = [sympy.diff(v, x) for x in system.state_symbols]
            self.vel.append(_lambdify(system, v))
            self.grad.append(_lambdify(system, grad))
        self.ns = len(self.specs)
        self.frictions = tuple(frictions)
        for fr in self.frictions:
            if fr.input not in system.input_names:
                from .errors import InputError
                raise InputError(f"StickSlip: {fr.input!r} is not an input of {system.name!r} "
                                 f"(inputs: {', '.join(system.input_names)}); compile the "
                                 "friction with realisation=FrictionRealisation.INPUT")
            v = system.variable(fr.velocity) if isinstance(fr.velocity, str) else as_expr(
                fr.velocity)
            grad = [sympy.diff(v, x) for x in system.state_symbols]
            if any(sympy.diff(g, x) != 0 for g in grad for x in system.state_symbols):
                raise ModelError(f"StickSlip {fr.input!r}: the velocity must be linear in the "
                                 "states (a velocity state or a sum of them)")
            self.k.append(system.input_names.index(fr.input))
            self.vel.append(_lambdify(system, v))
            self.grad.append(_lambdify(system, grad))
        if len(set(self.k)) != len(self.k):
            raise ModelError("a friction input is listed twice in frictions=")
        self.modes = [FREE] * self.ns + [STUCK] * len(self.frictions)
        self.count = 0

    @property
    def resting(self) -> list[int]:
        """Held sites: resting stops and sticking frictions."""
        return [i for i, m in enumerate(self.modes)
                if (m != FREE if i < self.ns else m == STUCK)]

    @property
    def own_inputs(self) -> list[str]:
        """The inputs this engine sets (contact and friction forces)."""
        return [self.system.input_names[k] for k in self.k]

    def _g(self, i: int, x: list[float], u: list[float]) -> np.ndarray:
        return np.asarray(self.grad[i](x, u, self.p), dtype=float)

    def velocity(self, i: int, x: Any, u: Any) -> float:
        return float(self.vel[i](list(x), list(u), self.p))

    def hold(self, x: Any, u: np.ndarray, rest: Sequence[int]) -> np.ndarray:
        """Contact forces of the stops ``rest`` that keep their ``v_rel`` constant."""
        u = np.array(u, dtype=float)
        for i in rest:
            u[self.k[i]] = 0.0
        if not rest:
            return u
        xl = list(map(float, x))
        f0 = np.asarray(self.model.rhs_list(xl, u.tolist()), dtype=float)
        G = np.array([self._g(i, xl, u.tolist()) for i in rest])
        a0 = G @ f0
        A = np.empty((len(rest), len(rest)))
        for j, sj in enumerate(rest):
            uj = u.copy()
            uj[self.k[sj]] = 1.0
            A[:, j] = G @ (np.asarray(self.model.rhs_list(xl, uj.tolist()), dtype=float) - f0)
        try:
            F = np.linalg.solve(A, -a0)
        except np.linalg.LinAlgError:
            names = ", ".join(self._name(i) for i in rest)
            raise SimulationError(f"system {self.system.name!r}: the holding forces of "
                                  f"{names} are not determined (a stop or friction acting on no "
                                  "inertia, or two holding the same body)") from None
        for j, sj in enumerate(rest):
            u[self.k[sj]] = F[j]
        return u

    def _name(self, i: int) -> str:
        return self.specs[i].name if i < self.ns else self.frictions[i - self.ns].name

    def inputs(self, x: Any, u: np.ndarray) -> np.ndarray:
        """``u`` with every contact and friction force filled in for the current modes."""
        u = np.array(u, dtype=float)
        for k in self.k:
            u[k] = 0.0
        for j, fr in enumerate(self.frictions):
            i = self.ns + j
            if self.modes[i] != STUCK:
                u[self.k[i]] = float(fr.law.sliding(self.velocity(i, x, u),
                                                    direction=self.modes[i]))
        return self.hold(x, u, self.resting)

    def normal(self, i: int, x: Any, u: np.ndarray) -> float:
        """The pushing part of resting stop ``i``'s force, as the deceleration it gives (>= 0
        while the stop pushes); ``u`` already holds the contact forces."""
        xl = list(map(float, x))
        ul = np.array(u, dtype=float)
        f1 = np.asarray(self.model.rhs_list(xl, ul.tolist()), dtype=float)
        ul[self.k[i]] = 0.0
        f0 = np.asarray(self.model.rhs_list(xl, ul.tolist()), dtype=float)
        g = self._g(i, xl, ul.tolist())
        push = float(g @ (f1 - f0))  # the acceleration the contact force gives to v_rel
        return -push if self.modes[i] == AT_UPPER else push

    def events(self, u_at: Callable[[float], np.ndarray]) -> list[Any]:
        """The terminal guards of the current modes (``(fn, stop, kind)``)."""
        out: list[Any] = []
        for j, fr in enumerate(self.frictions):
            i = self.ns + j
            if self.modes[i] == STUCK:
                def grip(t: float, x: np.ndarray, i: int = i, law: Any = fr.law) -> float:
                    F = float(self.inputs(x, u_at(t))[self.k[i]])
                    return law.breakaway(1 if F >= 0 else -1) - abs(F)  # type: ignore[no-any-return]
                out.append((_guard(grip, -1), i, "break"))
            else:
                def speed(t: float, x: np.ndarray, i: int = i) -> float:
                    return self.velocity(i, x, u_at(t))
                out.append((_guard(speed, -self.modes[i]), i, "zero"))
        for i, (s, ix, mode) in enumerate(zip(self.specs, self.ix, self.modes)):
            if mode == FREE:
                for lim, sense, kind in ((s.upper, 1, AT_UPPER), (s.lower, -1, AT_LOWER)):
                    if math.isfinite(lim):
                        out.append((_guard(_limit(ix, lim), sense), i, kind))
            else:
                def lift(t: float, x: np.ndarray, i: int = i) -> float:
                    return self.normal(i, x, self.inputs(x, u_at(t)))
                out.append((_guard(lift, -1), i, FREE))
        return out

    def _stick_or_slip(self, i: int, x: np.ndarray, u: np.ndarray) -> str:
        fr = self.frictions[i - self.ns]
        before = self.modes[i]
        self.modes[i] = STUCK
        F = float(self.inputs(x, u)[self.k[i]])
        d = 1 if F >= 0 else -1
        if abs(F) <= fr.law.breakaway(d):
            return f"{fr.name}.stick"
        self.modes[i] = d
        return f"{fr.name}.{'reverse' if before in (1, -1) and before != d else 'slip'}"

    def start(self, x: np.ndarray, u: np.ndarray) -> None:
        """Rest a body that starts on a stop, at rest, pushed into it; a friction site at rest
        sticks or breaks away, a moving one slides."""
        for j in range(len(self.frictions)):
            i = self.ns + j
            v = self.velocity(i, x, u)
            if v == 0.0:
                self._stick_or_slip(i, x, u)
            else:
                self.modes[i] = 1 if v > 0 else -1
        for i, (s, ix) in enumerate(zip(self.specs, self.ix)):
            for lim, mode in ((s.upper, AT_UPPER), (s.lower, AT_LOWER)):
                if x[ix] == lim and abs(self.velocity(i, x, u)) < s.v_rest:
                    self._try_rest(i, mode, x, u)

    def _try_rest(self, i: int, mode: int, x: np.ndarray, u: np.ndarray) -> bool:
        self.modes[i] = mode
        ok = self.normal(i, x, self.inputs(x, u)) >= 0
        if not ok:
            self.modes[i] = FREE
        return ok

    def act(self, i: int, kind: Any, t: float, x: np.ndarray, u: np.ndarray
            ) -> tuple[np.ndarray, str]:
        """Apply the located event (``kind``: the mode it leads to) to state ``x``."""
        self.count += 1
        x = np.array(x, dtype=float)
        if i >= self.ns:  # a friction site
            if kind == "zero":
                return x, self._stick_or_slip(i, x, u)
            F = float(self.inputs(x, u)[self.k[i]])
            self.modes[i] = 1 if F >= 0 else -1
            return x, f"{self.frictions[i - self.ns].name}.slip"
        s = self.specs[i]
        if kind == FREE:  # lift-off: the force would pull
            self.modes[i] = FREE
            return x, f"{s.name}.release"
        x[self.ix[i]] = s.upper if kind == AT_UPPER else s.lower
        v = self.velocity(i, x, u)
        ul = self.inputs(x, u)
        xl = x.tolist()
        f0 = np.asarray(self.model.rhs_list(xl, ul.tolist()), dtype=float)
        ul[self.k[i]] += 1.0
        B = np.asarray(self.model.rhs_list(xl, ul.tolist()), dtype=float) - f0
        gb = float(self._g(i, xl, ul.tolist()) @ B)
        if gb == 0.0:
            raise SimulationError(f"system {self.system.name!r}: hard stop {s.name!r} acts on "
                                  "no inertia (its force does not change v_rel); put a mass or "
                                  "an inertia on one of its flanges")
        rebound = s.restitution * abs(v)
        if rebound >= s.v_rest:
            return x + B * (-(1.0 + s.restitution) * v / gb), f"{s.name}.impact"
        x = x + B * (-v / gb)
        if self._try_rest(i, kind, x, u):
            return x, f"{s.name}.rest"
        return x, f"{s.name}.impact"


def _limit(ix: int, lim: float) -> Callable[[float, np.ndarray], float]:
    def g(t: float, x: np.ndarray) -> float:
        return float(x[ix] - lim)
    return g


def _guard(fn: Callable[[float, np.ndarray], float], direction: int
           ) -> Callable[[float, np.ndarray], float]:
    def g(t: float, x: np.ndarray) -> float:
        return float(fn(t, x))
    g.terminal = True  # type: ignore[attr-defined]
    g.direction = direction  # type: ignore[attr-defined]
    return g
