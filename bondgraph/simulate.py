"""Simulation with scipy's ``solve_ivp`` and named, plottable results."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from .errors import AlgebraicSolveError, BondGraphError, InputError, SimulationError
from .numeric import BoundModel
from .signals import Signal, as_signal

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["simulate", "SimulationResult", "Status"]

_SEGMENT_LIMIT = 5000  # above this many input jumps, bound the step instead of restarting


class Status(Enum):
    """Outcome of a simulation."""

    SUCCESS = "success"
    FAILED = "failed"


@dataclass(frozen=True)
class SimulationResult:
    """Trajectories of a simulation, with access by name.

    ``result["inertia.w"]`` returns the trajectory of a state, output or input.

    Attributes
    ----------
    t : ndarray, shape (nt,)
        Time [s].
    x : ndarray, shape (n_states, nt)
        States.
    y : ndarray, shape (n_outputs, nt)
        Outputs.
    u : ndarray, shape (n_inputs, nt)
        Inputs as applied.
    status : Status
        Success or failure; ``message`` says why.
    """

    system: "ODESystem"
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    status: Status = Status.SUCCESS
    message: str = ""
    n_rhs: int = 0

    def __getitem__(self, name: str) -> np.ndarray:
        s = self.system
        if name in s.state_names:
            return self.x[s.state_names.index(name)]
        if name in s.output_names:
            return self.y[s.output_names.index(name)]
        if name in s.input_names:
            return self.u[s.input_names.index(name)]
        known = s.state_names + s.output_names + s.input_names
        import difflib
        close = difflib.get_close_matches(name, known, n=3)
        raise KeyError(f"no signal {name!r} in the result" + (
            f"; did you mean {', '.join(map(repr, close))}?" if close else
            f"; known: {', '.join(known)}"))

    @property
    def names(self) -> tuple[str, ...]:
        s = self.system
        return s.state_names + s.output_names + s.input_names

    def plot(self, names: Sequence[str] | None = None, ax: Any = None, **kwargs: Any) -> Any:
        """Plot the named signals (default: all states and outputs) against time."""
        import matplotlib.pyplot as plt
        names = list(names) if names is not None else list(
            self.system.state_names + self.system.output_names)
        if ax is None:
            fig, grid = plt.subplots(len(names), 1, sharex=True,
                                     figsize=(7, 1.8 * max(len(names), 1)), squeeze=False)
            axes = list(grid[:, 0])
        else:
            axes = [ax] * len(names)
        for a, n in zip(axes, names):
            a.plot(self.t, self[n], label=n, **kwargs)
            a.set_ylabel(n)
            a.grid(True, alpha=0.3)
        axes[-1].set_xlabel("time [s]")
        return axes


def _signals(system: "ODESystem", inputs: Mapping[Any, Any] | None) -> list[Signal]:
    given = dict(inputs or {})
    sig: list[Signal | None] = [None] * len(system.inputs)
    for k, v in given.items():
        i = system.input_index(k)
        sig[i] = as_signal(v, system.inputs[i].name)
    missing = [system.inputs[i].name for i, s in enumerate(sig) if s is None]
    if missing:
        raise InputError(f"system {system.name!r}: no value given for input(s) "
                         f"{', '.join(map(repr, missing))}; pass inputs={{name: value}} with a "
                         "number, a function of time or a Sampled signal")
    return sig  # type: ignore[return-value]


def simulate(system: "ODESystem", t_span: tuple[float, float] | Sequence[float], *,
             inputs: Mapping[Any, Any] | None = None, x0: Any = None,
             params: Mapping[Any, float] | None = None, t_eval: Any = None,
             method: str = "LSODA", rtol: float = 1e-8, atol: float = 1e-10,
             max_step: float = np.inf) -> SimulationResult:
    """Simulate ``system`` over ``t_span`` with scipy's ``solve_ivp``.

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    t_span : (float, float)
        Start and end time [s].
    inputs : mapping, optional
        Input name (or Input object) -> number, function of time, or :class:`Sampled` array.
        Zero-order-hold samples are honoured exactly: the solver restarts at each jump (or, for
        more than 5000 jumps, its step is bounded by the sample interval), so no jump is skipped.
    x0 : mapping or array, optional
        Initial state; default each state's ``start``.
    params : mapping, optional
        Parameter overrides, without recompiling.
    t_eval : array_like, optional
        Output instants; default 501 points over ``t_span``.
    method : str
        A ``solve_ivp`` method. The default LSODA switches between non-stiff (Adams) and stiff
        (BDF) formulas by itself, with the analytic sparse Jacobian.
    rtol, atol : float
        Tolerances.
    max_step : float
        Largest step [s].

    Returns
    -------
    SimulationResult
    """
    from scipy.integrate import solve_ivp  # imported on use: keeps `import bondgraph` light
    t0, t1 = float(t_span[0]), float(t_span[-1])
    if not t1 > t0:
        raise SimulationError(f"t_span must increase, got ({t0}, {t1})")
    model = BoundModel(system, params)
    sigs = _signals(system, inputs)
    xs = system.state_vector(x0)
    te = np.linspace(t0, t1, 501) if t_eval is None else np.asarray(t_eval, dtype=float)
    bps = sorted({float(b) for s in sigs for b in s.breakpoints if t0 < b < t1})
    segments = [t0, *bps, t1] if len(bps) <= _SEGMENT_LIMIT else [t0, t1]
    if len(bps) > _SEGMENT_LIMIT:
        max_step = min(max_step, float(np.min(np.diff(bps))))
    n_rhs = 0
    ts: list[np.ndarray] = []
    xsol: list[np.ndarray] = []
    use_jac = method in ("LSODA", "BDF", "Radau")
    for a, b in zip(segments[:-1], segments[1:]):
        frozen = [s.value_on(a, b) for s in sigs]

        def u_at(t: float, frozen: list[float | None] = frozen) -> np.ndarray:
            return np.array([f if f is not None else s(t) for f, s in zip(frozen, sigs)])

        def fun(t: float, x: np.ndarray) -> np.ndarray:
            try:
                return model.rhs(x, u_at(t))
            except AlgebraicSolveError as exc:  # an implicit block: name the time
                raise AlgebraicSolveError(f"system {system.name!r}: {exc} at t = {t:.9g} s"
                                          ) from None

        def jac(t: float, x: np.ndarray) -> np.ndarray:
            return model.jacobian(x, u_at(t))

        last = b == t1
        mask = (te >= a) & ((te <= b) if last else (te < b))
        pts = te[mask]
        if system.n_states == 0:
            ts.append(pts)
            xsol.append(np.zeros((0, pts.size)))
            continue
        kw: dict[str, Any] = dict(method=method, rtol=rtol, atol=atol, max_step=max_step,
                                  t_eval=np.concatenate([pts, [b]]) if pts.size == 0 or pts[-1] < b else pts)
        if use_jac:
            kw["jac"] = jac
        try:
            sol = solve_ivp(fun, (a, b), xs, **kw)
        except BondGraphError:
            raise  # already ours and specific (e.g. an input function's InputError)
        except (ValueError, ZeroDivisionError, OverflowError, ArithmeticError) as exc:
            raise SimulationError(f"system {system.name!r}: the solver failed at t in [{a}, {b}]:"
                                  f" {type(exc).__name__}: {exc}") from None
        n_rhs += int(sol.nfev)
        if sol.status < 0:
            return _result(system, model, sigs, np.concatenate(ts + [sol.t]) if ts else sol.t,
                           np.concatenate(xsol + [sol.y], axis=1) if xsol else sol.y,
                           Status.FAILED, f"{method} failed at t={sol.t[-1] if sol.t.size else a}:"
                           f" {sol.message}", n_rhs)
        xs = sol.y[:, -1].copy()
        keep = np.isin(sol.t, pts)
        ts.append(sol.t[keep])
        xsol.append(sol.y[:, keep])
    return _result(system, model, sigs, np.concatenate(ts), np.concatenate(xsol, axis=1),
                   Status.SUCCESS, "", n_rhs)


def _result(system: "ODESystem", model: BoundModel, sigs: list[Signal], t: np.ndarray,
            x: np.ndarray, status: Status, msg: str, n_rhs: int) -> SimulationResult:
    U = np.array([[s(tk) for tk in t] for s in sigs]).reshape(len(sigs), t.size)
    Y = (model.outputs_batch(x, U) if system.outputs and t.size else
         np.zeros((len(system.outputs), t.size)))
    return SimulationResult(system, t, x, Y, U, status, msg, n_rhs)
