"""Stick-slip friction for fixed-step simulation (Karnopp's model) as a stepper wrapper.

The model is compiled with the friction force as an *input* (a friction component with
``realisation=FrictionRealisation.INPUT``). At every fixed step of length ``h`` the wrapper

1. evaluates the rate of the sliding velocity ``a(F)`` for the friction input ``F`` (the
   right-hand side is affine in ``F`` for ordinary models; a few secant iterations make the rule
   exact also when it is not, e.g. with a power-direction lead screw);
2. if ``|v| < stick_velocity`` it computes the force that holds the body: ``a(F_hold) = -v / h``
   (zero acceleration, plus the small correction that brings the velocity back to zero, so the
   body does not creep). If ``|F_hold|`` does not exceed the breakaway force of the direction the
   applied force pushes to, the body sticks and ``F_hold`` is applied;
3. otherwise it slides: ``F`` follows :meth:`FrictionLaw.sliding` of the velocity at each RK4
   stage, in the direction of motion (or of breakaway).

Examples
--------
A 1 kg block on a fixed frame, pushed by ``F``, Coulomb 2 N and breakaway 3 N:

>>> from bondgraph import Input
>>> from bondgraph.components import Model, translational as tr
>>> from bondgraph.components.friction import FrictionRealisation, TranslationalFriction
>>> law = FrictionLaw.symmetric(2.0, static=3.0)
>>> m = Model("blk")
>>> mass, frame = m.add(tr.Mass("mass", m=1.0)), m.add(tr.Fixed("frame"))
>>> push = m.add(tr.ForceSource("push", f=Input("F")))
>>> fr = m.add(TranslationalFriction("fr", law=law, realisation=FrictionRealisation.INPUT))
>>> m.connect(mass.flange, push.flange, fr.flange_b); m.connect(fr.flange_a, frame.flange)
>>> system = m.compile()
>>> st = StickSlipStepper(system, "fr.f", velocity="mass.v", law=law, dt=1e-3)
>>> system.input_names
('F', 'fr.f')
>>> x = [0.0]
>>> for _ in range(1000):        # 1 s at F = 2.5 N < 3 N: the block stays stuck, no creep
...     x = st.step_list(x, [2.5, 0.0])
>>> abs(x[0]) < 1e-12
True
>>> for _ in range(1000):        # 1 s at 5 N: v = (5 - 2) N / 1 kg * 1 s, less the Stribeck hump
...     x = st.step_list(x, [5.0, 0.0])
>>> round(x[0], 3)
3.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np
import sympy

from .errors import InputError, ModelError, SimulationError
from .friction import FrictionLaw
from .numeric import BoundModel
from .symbols import as_expr

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["StickSlipStepper"]


@dataclass(frozen=True)
class StickSlipStepper:
    """Fixed-step RK4 with Karnopp stick-slip friction on one friction input.

    Parameters
    ----------
    system : ODESystem
        Compiled model whose friction force is the input ``friction_input``.
    friction_input : str
        Name of the friction-force input [N or N*m]; positive values oppose positive ``velocity``.
    velocity : str or sympy expression
        The sliding velocity at the friction site [m/s or rad/s]: the name of an output or a state
        of ``system``, or an expression of its states, inputs and parameters.
    law : FrictionLaw
        The friction law (breakaway and sliding forces).
    dt : float
        Step of one :meth:`step` call [s].
    substeps : int
        RK4 steps per call; the stick/slip decision is taken at every one.
    params : mapping, optional
        Parameter overrides of ``system``.
    stick_velocity : float
        Velocity band ``|v| < stick_velocity`` in which the body may stick [m/s or rad/s].
    """

    system: "ODESystem"
    friction_input: str
    velocity: Any
    law: FrictionLaw
    dt: float
    substeps: int = 1
    params: Mapping[Any, float] | None = None
    stick_velocity: float = 1e-5
    model: BoundModel = field(init=False, repr=False)
    _k: int = field(init=False, repr=False)
    _vel: Callable[..., float] = field(init=False, repr=False)
    _grad: Callable[..., list[float]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and self.dt > 0 and math.isfinite(self.dt)):
            raise SimulationError(f"StickSlipStepper: dt must be a positive number of seconds, "
                                  f"got {self.dt!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise SimulationError(f"StickSlipStepper: substeps must be a positive integer, got "
                                  f"{self.substeps!r}")
        if not isinstance(self.law, FrictionLaw):
            raise ModelError(f"StickSlipStepper: law must be a FrictionLaw, got {self.law!r}")
        if not self.stick_velocity > 0:
            raise ModelError(f"StickSlipStepper: stick_velocity must be > 0, got "
                             f"{self.stick_velocity!r}")
        s = self.system
        if self.friction_input not in s.input_names:
            raise InputError(f"StickSlipStepper: {self.friction_input!r} is not an input of "
                             f"{s.name!r} (inputs: {', '.join(s.input_names)}); compile the "
                             "friction with realisation=FrictionRealisation.INPUT")
        object.__setattr__(self, "_k", s.input_names.index(self.friction_input))
        expr = self._velocity_expr()
        args = (list(s.state_symbols), list(s.input_symbols), list(s.parameter_symbols))
        grad = [sympy.diff(expr, x) for x in s.state_symbols]
        if any(sympy.diff(g, x) != 0 for g in grad for x in s.state_symbols):
            raise ModelError("StickSlipStepper: the velocity must be linear in the states "
                             "(a velocity state or a sum of them)")
        mods = ["math"]
        object.__setattr__(self, "_vel", sympy.lambdify(args, expr, modules=mods))
        object.__setattr__(self, "_grad", sympy.lambdify(args, grad, modules=mods))
        object.__setattr__(self, "model", BoundModel(s, self.params))

    def _velocity_expr(self) -> sympy.Expr:
        s, v = self.system, self.velocity
        if isinstance(v, str):
            if v in s.output_names:
                return s.outputs[s.output_names.index(v)].expr
            if v in s.state_names:
                return s.state_symbols[s.state_names.index(v)]
            raise ModelError(f"StickSlipStepper: velocity {v!r} is neither an output nor a state "
                             f"of {s.name!r} (outputs: {', '.join(s.output_names)})")
        return as_expr(v)

    # ------------------------------------------------------------------ stepping
    def step(self, x: Any, u: Any) -> np.ndarray:
        """Advance ``x`` by ``dt`` under the input ``u`` (its friction entry is ignored)."""
        xs, _ = self.step_info(list(np.asarray(x, float).tolist()),
                               list(np.asarray(u, float).reshape(-1).tolist()))
        return np.asarray(xs)

    def step_list(self, x: list[float], u: list[float]) -> list[float]:
        """As :meth:`step`, on plain lists."""
        return self.step_info(x, u)[0]

    def step_info(self, x: list[float], u: list[float]) -> tuple[list[float], tuple[bool, float]]:
        """Advance by ``dt``; also return ``(stuck, friction force)`` of the last substep."""
        h = self.dt / self.substeps
        info = (False, 0.0)
        for _ in range(self.substeps):
            x, info = self._substep(x, list(u), h)
        return x, info

    def _accel(self, x: list[float], u: list[float], f: float, grad: list[float]) -> float:
        u[self._k] = f
        dx = self.model.rhs_list(x, u)
        return sum(g * d for g, d in zip(grad, dx))

    def _substep(self, x: list[float], u: list[float], h: float
                 ) -> tuple[list[float], tuple[bool, float]]:
        p = self.model._plist
        v = self._vel(x, u, p)
        grad = self._grad(x, u, p)
        if abs(v) < self.stick_velocity:
            a0 = self._accel(x, u, 0.0, grad)
            target = -v / h
            direction = 1 if a0 > 0 else -1
            hold = self._hold_force(x, u, grad, a0, target)
            if hold is not None and hold * direction <= self.law.breakaway(direction):
                u[self._k] = hold
                return self._rk4(x, u, h, lambda xs: hold), (True, hold)
        else:
            direction = 1 if v > 0 else -1
        law = self.law
        gradf = grad

        def sliding(xs: list[float]) -> float:
            vs = sum(g * a for g, a in zip(gradf, xs))
            return float(law.sliding(vs, direction=direction))
        xn = self._rk4(x, u, h, sliding)
        return xn, (False, sliding(x))

    def _hold_force(self, x: list[float], u: list[float], grad: list[float], a0: float,
                    target: float) -> float | None:
        """Friction input that makes the velocity rate equal ``target`` (secant iterations)."""
        f0, r0 = 0.0, a0 - target
        scale = max(self.law.breakaway(1), self.law.breakaway(-1), 1e-12)
        f1 = scale * 1e-3
        r1 = self._accel(x, u, f1, grad) - target
        for _ in range(6):
            if r1 == r0:
                return None  # friction does not act on this velocity
            f2 = f1 - r1 * (f1 - f0) / (r1 - r0)
            f0, r0 = f1, r1
            f1 = f2
            r1 = self._accel(x, u, f1, grad) - target
            if abs(r1) <= 1e-9 * (abs(a0) + abs(target) + 1e-12):
                break
        return f1

    def _rk4(self, x: list[float], u: list[float], h: float,
             force: Callable[[list[float]], float]) -> list[float]:
        f = self.model.rhs_list
        k = self._k
        h2, h6 = h / 2.0, h / 6.0

        def rhs(xs: list[float]) -> list[float]:
            u[k] = force(xs)
            return f(xs, u)
        k1 = rhs(x)
        k2 = rhs([a + h2 * b for a, b in zip(x, k1)])
        k3 = rhs([a + h2 * b for a, b in zip(x, k2)])
        k4 = rhs([a + h * b for a, b in zip(x, k3)])
        return [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
