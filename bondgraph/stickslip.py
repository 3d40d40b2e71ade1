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

Several friction elements (give sequences of inputs, velocities and laws) stick and slide each
on its own: the candidates ``|v_i| < stick_velocity`` are held *jointly* (the forces ``F_S``
with ``a_i(F) = -v_i / h`` for all ``i`` in ``S``, the sliding ones at their sliding force;
Newton on the finite-difference matrix ``d a_S / d F_S``, exact in one iteration for the affine
case); while some held force exceeds its breakaway force, the one exceeding it most (relative to
its breakaway force) breaks away in the direction of its held force and the rest are held again
(an active-set rule). :func:`bondgraph.stickslip_c.compiled_stick_slip` runs the same rule in C.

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
    """Fixed-step RK4 with Karnopp stick-slip friction on one or several friction inputs.

    Parameters
    ----------
    system : ODESystem
        Compiled model whose friction forces are inputs (``friction_input``).
    friction_input : str or sequence of str
        Name(s) of the friction-force input(s) [N or N*m]; positive values oppose positive
        ``velocity``.
    velocity : str, sympy expression, or a sequence of them (one per friction input)
        The sliding velocity at each friction site [m/s or rad/s]: the name of an output, a
        state or a component variable of ``system``, or an expression of its states, inputs and
        parameters.
    law : FrictionLaw or sequence of FrictionLaw
        The friction law of each site (breakaway and sliding forces).
    dt : float
        Step of one :meth:`step` call [s].
    substeps : int
        RK4 steps per call; the stick/slip decision is taken at every one.
    params : mapping, optional
        Parameter overrides of ``system``.
    stick_velocity : float
        Velocity band ``|v| < stick_velocity`` in which the body may stick [m/s or rad/s].

    Notes
    -----
    :meth:`step_info` reports ``(stuck, force)`` of the last substep: a bool and a float for
    one friction input, tuples (one entry per input) for several.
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
    _sites: tuple[Any, ...] = field(init=False, repr=False)

    @property
    def _law0(self) -> FrictionLaw:
        return self._sites[0][3]  # type: ignore[no-any-return]

    @property
    def n_frictions(self) -> int:
        """Number of friction inputs."""
        return len(self._sites)

    @property
    def friction_inputs(self) -> tuple[str, ...]:
        """The friction inputs, in the order of :meth:`step_info`'s tuples."""
        return tuple(self.system.input_names[k] for k, _, _, _ in self._sites)

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and self.dt > 0 and math.isfinite(self.dt)):
            raise SimulationError(f"StickSlipStepper: dt must be a positive number of seconds, "
                                  f"got {self.dt!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise SimulationError(f"StickSlipStepper: substeps must be a positive integer, got "
                                  f"{self.substeps!r}")
        if not self.stick_velocity > 0:
            raise ModelError(f"StickSlipStepper: stick_velocity must be > 0, got "
                             f"{self.stick_velocity!r}")
        s = self.system
        many = not isinstance(self.friction_input, str)
        names = list(self.friction_input) if many else [self.friction_input]
        vels = list(self.velocity) if many and isinstance(self.velocity, (list, tuple)) else (
            [self.velocity])
        laws = list(self.law) if isinstance(self.law, (list, tuple)) else [self.law]
        if not names or len(vels) != len(names) or len(laws) != len(names):
            raise ModelError(f"StickSlipStepper: give one velocity and one law per friction "
                             f"input; got {len(names)} input(s), {len(vels)} velocity(ies) and "
                             f"{len(laws)} law(s)")
        if len(set(names)) != len(names):
            raise ModelError(f"StickSlipStepper: a friction input is listed twice in {names}")
        args = (list(s.state_symbols), list(s.input_symbols), list(s.parameter_symbols))
        sites = []
        for name, vel, law in zip(names, vels, laws):
            if not isinstance(law, FrictionLaw):
                raise ModelError(f"StickSlipStepper: the law of {name!r} must be a FrictionLaw, "
                                 f"got {law!r}")
            if name not in s.input_names:
                raise InputError(f"StickSlipStepper: {name!r} is not an input of {s.name!r} "
                                 f"(inputs: {', '.join(s.input_names)}); compile the friction "
                                 "with realisation=FrictionRealisation.INPUT")
            expr = self._velocity_expr(vel)
            grad = [sympy.diff(expr, x) for x in s.state_symbols]
            if any(sympy.diff(g, x) != 0 for g in grad for x in s.state_symbols):
                raise ModelError(f"StickSlipStepper: the velocity of {name!r} must be linear in "
                                 "the states (a velocity state or a sum of them)")
            sites.append((s.input_names.index(name),
                          sympy.lambdify(args, expr, modules=["math"]),
                          sympy.lambdify(args, grad, modules=["math"]), law))
        object.__setattr__(self, "_sites", tuple(sites))
        object.__setattr__(self, "_k", sites[0][0])
        object.__setattr__(self, "_vel", sites[0][1])
        object.__setattr__(self, "_grad", sites[0][2])
        object.__setattr__(self, "model", BoundModel(s, self.params))

    def _velocity_expr(self, v: Any) -> sympy.Expr:
        s = self.system
        if isinstance(v, str):
            if v in s.output_names:
                return s.outputs[s.output_names.index(v)].expr
            if v in s.state_names:
                return s.state_symbols[s.state_names.index(v)]
            try:
                return s.variable(v)
            except ModelError:
                raise ModelError(f"StickSlipStepper: velocity {v!r} is neither an output, a "
                                 f"state nor a variable of {s.name!r} (outputs: "
                                 f"{', '.join(s.output_names)})") from None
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

    def step_info(self, x: list[float], u: list[float]) -> tuple[list[float], tuple[Any, Any]]:
        """Advance by ``dt``; also return ``(stuck, friction force)`` of the last substep
        (tuples of them, one per friction input, for several inputs)."""
        h = self.dt / self.substeps
        info: tuple[Any, Any] = (False, 0.0)
        sub = self._substep if len(self._sites) == 1 else self._substep_multi
        for _ in range(self.substeps):
            x, info = sub(x, list(u), h)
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
            if hold is not None and hold * direction <= self._law0.breakaway(direction):
                u[self._k] = hold
                return self._rk4(x, u, h, lambda xs: hold), (True, hold)
        else:
            direction = 1 if v > 0 else -1
        law = self._law0
        gradf = grad

        def sliding(xs: list[float]) -> float:
            vs = sum(g * a for g, a in zip(gradf, xs))
            return float(law.sliding(vs, direction=direction))
        xn = self._rk4(x, u, h, sliding)
        return xn, (False, sliding(x))

    # ------------------------------------------------------- several friction inputs
    def _rates(self, x: list[float], u: list[float], grads: list[list[float]]) -> list[float]:
        dx = self.model.rhs_list(x, u)
        return [sum(g * d for g, d in zip(gr, dx)) for gr in grads]

    def _hold_many(self, x: list[float], u: list[float], held: list[int],
                   grads: list[list[float]], targets: list[float]) -> list[float] | None:
        """Forces of the sites ``held`` giving their velocity rates ``targets`` (Newton on a
        finite-difference matrix; the other sites' forces are already in ``u``)."""
        sites = self._sites
        ks = [sites[i][0] for i in held]
        gs = [grads[i] for i in held]
        F = [0.0] * len(held)
        for j, k in enumerate(ks):
            u[k] = 0.0
        r = [a - t for a, t in zip(self._rates(x, u, gs), targets)]
        tol = 1e-9 * (max(abs(a) for a in r) + max(abs(t) for t in targets) + 1e-12)
        for _ in range(6):
            cols = []
            for j, (i, k) in enumerate(zip(held, ks)):
                law = sites[i][3]
                d = max(law.breakaway(1), law.breakaway(-1), 1e-12) * 1e-3
                u[k] = F[j] + d
                rj = self._rates(x, u, gs)
                u[k] = F[j]
                cols.append([(a - t - b) / d for a, t, b in zip(rj, targets, r)])
            A = np.array(cols).T
            try:
                step = np.linalg.solve(A, np.array(r))
            except np.linalg.LinAlgError:
                return None  # a friction that does not act on its velocity, or two on one
            F = [f - float(dlt) for f, dlt in zip(F, step)]
            for j, k in enumerate(ks):
                u[k] = F[j]
            r = [a - t for a, t in zip(self._rates(x, u, gs), targets)]
            if max(abs(a) for a in r) <= tol:
                break
        return F

    def _substep_multi(self, x: list[float], u: list[float], h: float
                       ) -> tuple[list[float], tuple[Any, Any]]:
        p = self.model._plist
        sites = self._sites
        n = len(sites)
        vs = [site[1](x, u, p) for site in sites]
        grads = [list(site[2](x, u, p)) for site in sites]
        dirs = [1 if v > 0 else -1 for v in vs]
        held = [i for i in range(n) if abs(vs[i]) < self.stick_velocity]
        hold: dict[int, float] = {}
        while held:
            for i in range(n):
                if i not in held:  # sliding sites at their force of the step's start
                    u[sites[i][0]] = float(sites[i][3].sliding(vs[i], direction=dirs[i]))
            F = self._hold_many(x, u, held, grads, [-vs[i] / h for i in held])
            if F is None:
                held = []
                break
            worst, excess = -1, 0.0
            for j, i in enumerate(held):
                d = 1 if F[j] >= 0 else -1
                brk = sites[i][3].breakaway(d)
                over = (abs(F[j]) - brk) / max(brk, 1e-300)
                if over > excess:
                    worst, excess = j, over
            if worst < 0:
                hold = dict(zip(held, F))
                break
            dirs[held[worst]] = 1 if F[worst] >= 0 else -1
            held = held[:worst] + held[worst + 1:]

        def forces(xs: list[float]) -> list[float]:
            out = []
            for i, (_, _, _, law) in enumerate(sites):
                if i in hold:
                    out.append(hold[i])
                else:
                    v = sum(g * a for g, a in zip(grads[i], xs))
                    out.append(float(law.sliding(v, direction=dirs[i])))
            return out
        xn = self._rk4_many(x, u, h, forces)
        return xn, (tuple(i in hold for i in range(n)), tuple(forces(x)))

    def _rk4_many(self, x: list[float], u: list[float], h: float,
                  forces: Callable[[list[float]], list[float]]) -> list[float]:
        f = self.model.rhs_list
        ks = [site[0] for site in self._sites]
        h2, h6 = h / 2.0, h / 6.0

        def rhs(xs: list[float]) -> list[float]:
            for k, fk in zip(ks, forces(xs)):
                u[k] = fk
            return f(xs, u)
        k1 = rhs(x)
        k2 = rhs([a + h2 * b for a, b in zip(x, k1)])
        k3 = rhs([a + h2 * b for a, b in zip(x, k2)])
        k4 = rhs([a + h * b for a, b in zip(x, k3)])
        return [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]

    def _hold_force(self, x: list[float], u: list[float], grad: list[float], a0: float,
                    target: float) -> float | None:
        """Friction input that makes the velocity rate equal ``target`` (secant iterations)."""
        f0, r0 = 0.0, a0 - target
        scale = max(self._law0.breakaway(1), self._law0.breakaway(-1), 1e-12)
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
