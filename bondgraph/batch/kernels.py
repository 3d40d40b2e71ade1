"""How the cases of one chunk are integrated: all at once on numpy arrays, or one by one.

This module is what runs inside a worker. A chunk is described by a picklable :class:`Plan`
(resolved names, integrator, time grid) and the varied values of its cases; the system travels as
pickled bytes (without its lambdify cache and causal graph), is unpickled once per process and
lambdified once per process (:func:`system_from_bytes`).
"""

from __future__ import annotations

import functools
import math
import pickle
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ..errors import SimulationError
from ..numeric import numeric_functions
from ..signals import Constant, Signal
from ..simulate import Status, simulate
from ..stepper import Method, Stepper

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["FixedStep", "Adaptive", "Plan", "ChunkResult", "run_chunk", "run_chunk_bytes",
           "system_from_bytes", "VECTORISABLE"]

VECTORISABLE = (Method.RK4, Method.EULER)
Progress = Callable[[float], None]


@dataclass(frozen=True)
class FixedStep:
    """Fixed-step integration, as :class:`~bondgraph.stepper.Stepper` does it.

    Parameters
    ----------
    dt : float
        Step [s]; inputs are sampled at the start of each step and held over it, and results
        are recorded on the grid ``t0 + k * dt``.
    method : Method
        Formula; ``RK4`` and ``EULER`` can also run vectorised over all cases at once.
    substeps : int
        Internal steps per ``dt``.
    """

    dt: float
    method: Method = Method.RK4
    substeps: int = 1

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise SimulationError(f"FixedStep: dt must be a positive number of seconds, "
                                  f"got {self.dt!r}")
        if not isinstance(self.method, Method):
            raise SimulationError(f"FixedStep: method must be a Method, got {self.method!r}")
        if isinstance(self.substeps, bool) or int(self.substeps) != self.substeps \
                or self.substeps < 1:
            raise SimulationError(f"FixedStep: substeps must be a positive integer, "
                                  f"got {self.substeps!r}")


@dataclass(frozen=True)
class Adaptive:
    """Adaptive integration of each case with :func:`bondgraph.simulate.simulate`.

    Parameters
    ----------
    method : str
        A ``scipy.integrate.solve_ivp`` method name (``"LSODA"``, ``"RK45"``, ``"Radau"`` ...).
    rtol, atol : float
        Tolerances [-] relative; absolute in each state's unit.
    max_step : float
        Largest step [s].
    """

    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float = math.inf


@dataclass(frozen=True)
class Plan:
    """Everything a worker needs besides the system and the varied values (all picklable).

    ``varied`` lists ``(name, kind, index)`` with kind ``"p"``, ``"x"`` or ``"u"``; ``signals``
    lists ``(kind, index)`` of the recorded rows with kind ``"x"``, ``"y"`` or ``"u"``.
    """

    t0: float
    t1: float
    integrator: FixedStep | Adaptive
    vectorise: bool
    t_eval: np.ndarray
    record_steps: np.ndarray | None   # step indices of t_eval (fixed step only)
    n_steps: int                      # fixed step only
    signals: tuple[tuple[str, int], ...]
    inputs: tuple[Signal, ...]
    params: np.ndarray
    x0: np.ndarray
    varied: tuple[tuple[str, str, int], ...]


@dataclass(frozen=True)
class ChunkResult:
    """Results of the cases ``start .. start + n - 1``: ``data`` is ``(n, signal, time)``."""

    start: int
    data: np.ndarray
    ok: np.ndarray
    messages: tuple[tuple[int, str], ...]


@functools.lru_cache(maxsize=4)
def system_from_bytes(blob: bytes) -> "ODESystem":
    """Unpickle a system once per process, so it is lambdified once per process too."""
    return pickle.loads(blob)


def run_chunk_bytes(blob: bytes, plan: Plan, values: Mapping[str, np.ndarray],
                    start: int) -> ChunkResult:
    """Worker entry point: :func:`run_chunk` on a system sent as bytes."""
    return run_chunk(system_from_bytes(blob), plan, values, start)


def run_chunk(system: "ODESystem", plan: Plan, values: Mapping[str, np.ndarray], start: int,
              progress: Progress | None = None) -> ChunkResult:
    """Integrate the cases of one chunk; ``progress(n_cases_done)`` may be fractional."""
    n = len(next(iter(values.values()))) if values else 1
    if plan.vectorise:
        data = _vectorised(system, plan, values, n, progress)
        ok = np.all(np.isfinite(data), axis=(1, 2))
        msgs = tuple((start + int(i), "the solution became non-finite (diverged); reduce dt or "
                      "raise substeps") for i in np.flatnonzero(~ok))
        return ChunkResult(start, data, ok, msgs)
    data = np.full((n, len(plan.signals), plan.t_eval.size), np.nan)
    ok = np.zeros(n, dtype=bool)
    messages: list[tuple[int, str]] = []
    one = _fixed_case if isinstance(plan.integrator, FixedStep) else _adaptive_case
    for i in range(n):
        p, x0, sigs = _case(plan, values, i)
        msg = one(system, plan, p, x0, sigs, data[i])
        if msg is None and not np.all(np.isfinite(data[i])):
            msg = "the solution became non-finite (diverged); tighten the integrator"
        if msg is None:
            ok[i] = True
        else:
            messages.append((start + i, msg))
        if progress is not None:
            progress(1.0)
    return ChunkResult(start, data, ok, tuple(messages))


def _case(plan: Plan, values: Mapping[str, np.ndarray], i: int
          ) -> tuple[np.ndarray, np.ndarray, list[Signal]]:
    p = plan.params.copy()
    x0 = plan.x0.copy()
    sigs = list(plan.inputs)
    for name, kind, j in plan.varied:
        v = float(values[name][i])
        if kind == "p":
            p[j] = v
        elif kind == "x":
            x0[j] = v
        else:
            sigs[j] = Constant(v)
    return p, x0, sigs


def _param_map(system: "ODESystem", p: np.ndarray) -> dict[str, float]:
    return dict(zip(system.parameter_names, p.tolist()))


def _adaptive_case(system: "ODESystem", plan: Plan, p: np.ndarray, x0: np.ndarray,
                   sigs: list[Signal], out: np.ndarray) -> str | None:
    ig = plan.integrator
    assert isinstance(ig, Adaptive)
    try:
        res = simulate(system, (plan.t0, plan.t1), inputs=dict(zip(system.input_names, sigs)),
                       x0=x0, params=_param_map(system, p), t_eval=plan.t_eval,
                       method=ig.method, rtol=ig.rtol, atol=ig.atol, max_step=ig.max_step)
    except SimulationError as exc:
        return str(exc)
    rows = {"x": res.x, "y": res.y, "u": res.u}
    nt = res.t.size
    for r, (kind, j) in enumerate(plan.signals):
        out[r, :nt] = rows[kind][j]
    return None if res.status is Status.SUCCESS else res.message


def _fixed_case(system: "ODESystem", plan: Plan, p: np.ndarray, x0: np.ndarray,
                sigs: list[Signal], out: np.ndarray) -> str | None:
    ig = plan.integrator
    assert isinstance(ig, FixedStep) and plan.record_steps is not None
    try:
        st = Stepper(system, ig.dt, ig.method, ig.substeps, params=_param_map(system, p))
    except SimulationError as exc:
        return str(exc)
    model = st.model
    step = st.step_list
    const = all(isinstance(s, Constant) for s in sigs)
    u = [s(plan.t0) for s in sigs]
    x = x0.tolist()
    rec = plan.record_steps
    r = 0
    try:
        for k in range(plan.n_steps + 1):
            if not const:
                u = [s(plan.t0 + k * ig.dt) for s in sigs]
            if r < rec.size and rec[r] == k:
                _record(plan, model, x, u, out[:, r])
                r += 1
            if k < plan.n_steps:
                x = step(x, u)
    except (SimulationError, ArithmeticError) as exc:
        return f"at t={plan.t0 + k * ig.dt}: {type(exc).__name__}: {exc}"
    return None


def _record(plan: Plan, model: Any, x: list[float], u: list[float], col: np.ndarray) -> None:
    y = model.outputs(np.asarray(x), np.asarray(u)) if any(
        kind == "y" for kind, _ in plan.signals) else None
    for r, (kind, j) in enumerate(plan.signals):
        col[r] = x[j] if kind == "x" else (u[j] if kind == "u" else y[j])  # type: ignore[index]


def _vectorised(system: "ODESystem", plan: Plan, values: Mapping[str, np.ndarray], n: int,
                progress: Progress | None) -> np.ndarray:
    """Fixed-step RK4/Euler of all ``n`` cases at once: state arrays are ``(n_states, n)``.

    The arithmetic is that of :class:`~bondgraph.stepper.Stepper`, term by term, so both agree
    to rounding. Parameters that do not vary stay Python floats (cheaper than arrays).
    """
    ig = plan.integrator
    assert isinstance(ig, FixedStep) and plan.record_steps is not None
    fns = numeric_functions(system)
    ns = system.n_states
    X = np.repeat(plan.x0[:, None], n, axis=1)
    P: list[Any] = plan.params.tolist()
    U: list[Any] = [s.value if isinstance(s, Constant) else 0.0 for s in plan.inputs]
    timed = [j for j, s in enumerate(plan.inputs) if not isinstance(s, Constant)]
    for name, kind, j in plan.varied:
        v = np.asarray(values[name], dtype=float)
        if kind == "p":
            P[j] = v
        elif kind == "x":
            X[j] = v
        else:
            U[j] = v
            timed = [t for t in timed if t != j]
    rhs = fns.rhs_vector
    buf = [np.empty((ns, n)) for _ in range(4)]

    def f(Xa: np.ndarray, k: int) -> np.ndarray:
        out = buf[k]
        for i, v in enumerate(rhs(Xa, U, P)):
            out[i] = v
        return out

    h = ig.dt / ig.substeps
    h2, h6 = h / 2.0, h / 6.0
    rk4 = ig.method is Method.RK4
    if ig.method not in VECTORISABLE:  # pragma: no cover - checked by the caller
        raise SimulationError(f"{ig.method} cannot run vectorised")
    rec = plan.record_steps
    data = np.empty((plan.t_eval.size, len(plan.signals), n))
    tick = max(1, plan.n_steps // 50)
    r = 0
    with np.errstate(all="ignore"):
        for k in range(plan.n_steps + 1):
            for j in timed:
                U[j] = plan.inputs[j](plan.t0 + k * ig.dt)
            if r < rec.size and rec[r] == k:
                _record_vec(fns, plan, X, U, P, data[r])
                r += 1
            if k == plan.n_steps or ns == 0:
                continue
            for _ in range(ig.substeps):
                if rk4:
                    k1 = f(X, 0)
                    k2 = f(X + h2 * k1, 1)
                    k3 = f(X + h2 * k2, 2)
                    k4 = f(X + h * k3, 3)
                    X = X + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                else:
                    X = X + h * f(X, 0)
            if progress is not None and (k + 1) % tick == 0:
                progress(n * tick / plan.n_steps)
    if progress is not None:
        progress(n * (plan.n_steps % tick) / max(plan.n_steps, 1))
    return np.ascontiguousarray(data.transpose(2, 1, 0))


def _record_vec(fns: Any, plan: Plan, X: np.ndarray, U: list[Any], P: list[Any],
                out: np.ndarray) -> None:
    y = fns.outputs_vector(X, U, P) if any(kind == "y" for kind, _ in plan.signals) else None
    for r, (kind, j) in enumerate(plan.signals):
        out[r] = X[j] if kind == "x" else (U[j] if kind == "u" else y[j])  # type: ignore[index]
