"""Fixed-step integration for real-time use: ``x_next = stepper.step(x, u)``.

The step function is built once from lambdified code; a call allocates no sympy objects and,
for RK4, works on plain Python lists, which is the fastest pure-Python path for small models
(a few microseconds per RK4 stage for the linear stage). Compiled steppers are in
:mod:`bondgraph.codegen`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from operator import mul
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from .errors import SimulationError
from .exprk import exp_rk4_weights, linear_part
from .numeric import BoundModel

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["Method", "Stepper"]


class Method(Enum):
    """Fixed-step integration formula."""

    EULER = "euler"
    RK4 = "rk4"
    IMPLICIT_EULER = "implicit_euler"   # L-stable, first order: stiff models
    TRAPEZOIDAL = "trapezoidal"         # A-stable, second order, energy-preserving for linear LC
    #: exponential RK4 (ETDRK4) about a constant linear part ``A``: the linear part exact
    #: (stiff linear poles such as a motor's ``L/R`` do not limit the step), four rhs
    #: evaluations per step; see :mod:`bondgraph.exprk`
    EXP_RK4 = "exp_rk4"


@dataclass(frozen=True)
class Stepper:
    """Advance a system by ``dt`` with ``substeps`` fixed steps of a chosen formula.

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    dt : float
        Step of one :meth:`step` call [s] (e.g. 1e-3 for a 1 kHz twin).
    method : Method
        Integration formula; implicit ones use Newton iterations with the analytic Jacobian.
    substeps : int
        Internal steps per call; the input is held constant over the call.
    params : mapping, optional
        Parameter overrides.
    linear : array_like, shape (n, n), optional
        ``Method.EXP_RK4`` only: the constant linear part ``A`` of ``f = A x + N`` [1/s]
        (default: the Jacobian at the initial state ``system.x0`` with zero inputs).

    Examples
    --------
    One millisecond of the RC circuit (R C = 1 ms) charging from 0 V: ``1 - exp(-1) = 0.632``:

    >>> from bondgraph.library import rc_circuit
    >>> rc = rc_circuit(R=1e3, C=1e-6).compile()
    >>> st = Stepper(rc, 1e-3, Method.RK4, substeps=20)
    >>> x = st.step([0.0], [1.0])
    >>> rc.state_names
    ('C.v',)
    >>> round(float(x[0]), 4)
    0.6321
    """

    system: "ODESystem"
    dt: float
    method: Method = Method.RK4
    substeps: int = 1
    params: Mapping[Any, float] | None = None
    newton_tol: float = 1e-10
    newton_maxiter: int = 20
    linear: Any = field(default=None, repr=False, compare=False)
    model: BoundModel = field(init=False, repr=False)
    _step: Callable[[list[float], list[float]], list[float]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise SimulationError(f"Stepper: dt must be a positive number of seconds, got {self.dt}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise SimulationError(f"Stepper: substeps must be a positive integer, got {self.substeps}")
        if not isinstance(self.method, Method):
            raise SimulationError(f"Stepper: method must be a Method, got {self.method!r}")
        object.__setattr__(self, "model", BoundModel(self.system, self.params))
        if self.linear is not None and self.method is not Method.EXP_RK4:
            raise SimulationError(f"Stepper: linear= is the linear part of Method.EXP_RK4; "
                                  f"{self.method} does not use it")
        builder = {Method.EULER: self._euler, Method.RK4: self._rk4,
                   Method.IMPLICIT_EULER: self._implicit, Method.TRAPEZOIDAL: self._implicit,
                   Method.EXP_RK4: self._exp_rk4}
        object.__setattr__(self, "_step", builder[self.method]())

    def step(self, x: Any, u: Any) -> np.ndarray:
        """Advance the state ``x`` by ``dt`` under the constant input ``u``."""
        return np.asarray(self._step(list(np.asarray(x, float).tolist()),
                                     list(np.asarray(u, float).reshape(-1).tolist())))

    def step_list(self, x: list[float], u: list[float]) -> list[float]:
        """As :meth:`step`, on plain lists (no numpy) for the lowest overhead."""
        return self._step(x, u)

    # ------------------------------------------------------------------ formulas
    def _euler(self) -> Callable[[list[float], list[float]], list[float]]:
        f = self.model.rhs_list
        h = self.dt / self.substeps
        n = range(self.substeps)

        def step(x: list[float], u: list[float]) -> list[float]:
            for _ in n:
                k = f(x, u)
                x = [a + h * b for a, b in zip(x, k)]
            return x
        return step

    def _rk4(self) -> Callable[[list[float], list[float]], list[float]]:
        f = self.model.rhs_list
        h = self.dt / self.substeps
        h2, h6 = h / 2.0, h / 6.0
        n = range(self.substeps)

        def step(x: list[float], u: list[float]) -> list[float]:
            for _ in n:
                k1 = f(x, u)
                k2 = f([a + h2 * b for a, b in zip(x, k1)], u)
                k3 = f([a + h2 * b for a, b in zip(x, k2)], u)
                k4 = f([a + h * b for a, b in zip(x, k3)], u)
                x = [a + h6 * (b + 2.0 * c + 2.0 * d + e)
                     for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
            return x
        return step

    def _exp_rk4(self) -> Callable[[list[float], list[float]], list[float]]:
        f = self.model.rhs_list
        A = linear_part(self.system, self.linear, self.model.jacobian)
        w = exp_rk4_weights(A, self.dt / self.substeps)
        # each stage's rows side by side: x_i + sum(row_i * (k1 + k2 + ...)) in one dot product
        W21, W31, W32, W41, W42, W43 = (m.tolist() for m in w.w)
        B1, B2, B3, B4 = (m.tolist() for m in w.b)
        r2 = W21
        r3 = [a + b for a, b in zip(W31, W32)]
        r4 = [a + b + c for a, b, c in zip(W41, W42, W43)]
        r5 = [a + b + c + d for a, b, c, d in zip(B1, B2, B3, B4)]
        n = range(self.substeps)

        def step(x: list[float], u: list[float]) -> list[float]:
            for _ in n:
                k1 = f(x, u)
                k2 = f([xi + sum(map(mul, r, k1)) for xi, r in zip(x, r2)], u)
                k12 = k1 + k2
                k3 = f([xi + sum(map(mul, r, k12)) for xi, r in zip(x, r3)], u)
                k123 = k12 + k3
                k4 = f([xi + sum(map(mul, r, k123)) for xi, r in zip(x, r4)], u)
                kk = k123 + k4
                x = [xi + sum(map(mul, r, kk)) for xi, r in zip(x, r5)]
            return x
        return step

    def _implicit(self) -> Callable[[list[float], list[float]], list[float]]:
        m = self.model
        h = self.dt / self.substeps
        theta = 1.0 if self.method is Method.IMPLICIT_EULER else 0.5
        n_states = self.system.n_states
        eye = np.eye(n_states)
        tol, maxit = self.newton_tol, self.newton_maxiter
        name = self.system.name

        def step(x: list[float], u: list[float]) -> list[float]:
            xa = np.array(x, dtype=float)
            ua = np.array(u, dtype=float)
            for _ in range(self.substeps):
                f0 = m.rhs(xa, ua)
                xn = xa + h * f0  # explicit predictor
                for _it in range(maxit):
                    g = xn - xa - h * (theta * m.rhs(xn, ua) + (1 - theta) * f0)
                    J = eye - h * theta * m.jacobian(xn, ua)
                    dx = np.linalg.solve(J, g)
                    xn = xn - dx
                    if np.max(np.abs(dx)) <= tol * (1.0 + np.max(np.abs(xn))):
                        break
                else:
                    raise SimulationError(f"system {name!r}: Newton iteration of the implicit "
                                          f"step did not converge in {maxit} iterations; reduce "
                                          "dt or raise substeps")
                xa = xn
            return xa.tolist()
        return step

