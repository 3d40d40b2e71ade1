"""Closed-loop simulation of the stage: a sampled controller driving the twin at 1 kHz.

At each tick ``t_k = k dt`` the encoder counts of the carriage position are read, the controller
computes a voltage (applied after its delay) and the plant is advanced to ``t_{k+1}`` with the
voltage held (zero-order hold), by a fixed-step *plant stepper*: anything with
``step_list(x: list, u: list) -> list``. The default is :class:`bondgraph.stepper.Stepper` (RK4
substeps) for the smooth friction and :class:`bondgraph.stickslip.StickSlipStepper` for the
stick-slip one; a compiled backend is plugged in with ``stepper_factory=``.

Examples
--------
>>> from stages import build_stage, PDController                      # doctest: +SKIP
>>> res = run_closed_loop(build_stage(), 1e-3, 0.5, PDController(kp=1e5))  # doctest: +SKIP
>>> res.step_metrics(1e-3).overshoot                                  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from bondgraph.stepper import Method, Stepper
from bondgraph.stickslip import StickSlipStepper

from .control import PDController
from .errors import StageSignalError, StageSimulationError
from .model import FrictionModel, StageModel
from .obstruction import Obstruction
from .params import StageParams

__all__ = ["PlantStepper", "ClosedLoopResult", "StepMetrics", "run_closed_loop",
           "make_plant_stepper"]


class PlantStepper(Protocol):
    """What the runner needs from a backend: advance the state by one control period."""

    def step_list(self, x: list[float], u: list[float]) -> list[float]: ...


StepperFactory = Callable[[StageModel, float, int, StageParams], PlantStepper]


def make_plant_stepper(model: StageModel, dt: float, substeps: int, params: StageParams
                       ) -> PlantStepper:
    """The default fixed-step backend for ``model`` with the parameter set ``params``.

    Parameters
    ----------
    model : StageModel
        The compiled stage.
    dt : float
        Control period [s].
    substeps : int
        RK4 steps per period.
    params : StageParams
        Parameter values (applied without recompiling).
    """
    values = model.parameter_values(params)
    if model.friction is FrictionModel.STICK_SLIP:
        assert model.friction_input is not None
        return StickSlipStepper(model.system, model.friction_input, model.velocity_output,
                                params.friction_law(), dt, substeps, values)
    return Stepper(model.system, dt, Method.RK4, substeps, values)


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures: overshoot [%], settling time [s] (band), peak velocity [m/s]."""

    overshoot: float
    settling_time: float
    peak_velocity: float
    steady_state_error: float
    band: float


@dataclass(frozen=True)
class ClosedLoopResult:
    """Sampled trajectories of a closed-loop run (one row per control tick).

    Attributes
    ----------
    t : ndarray
        Tick times [s].
    reference : ndarray
        Reference position [m].
    position : ndarray
        True carriage position [m] at the tick.
    counts : ndarray of int64
        Encoder counts read at the tick.
    voltage : ndarray
        Voltage commanded to the H-bridge over ``[t_k, t_k + dt)`` [V] (after the controller's
        saturation and delay).
    current : ndarray
        Motor current [A] at the tick.
    velocity : ndarray
        Carriage velocity [m/s] at the tick.
    """

    t: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    counts: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    velocity: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``reference - position`` [m]."""
        return self.reference - self.position

    def step_metrics(self, target: float, band: float = 0.02) -> StepMetrics:
        """Overshoot, settling time (last exit from ``+-band*|target|``) and peak velocity."""
        if target == 0:
            raise StageSignalError("step_metrics: target must be non-zero [m]")
        x = self.position / target
        over = max(0.0, float(np.max(x)) - 1.0) * 100.0
        outside = np.nonzero(np.abs(x - 1.0) > band)[0]
        ts = float(self.t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < self.t.size \
            else (math.inf if outside.size else float(self.t[0]))
        return StepMetrics(over, ts, float(np.max(np.abs(self.velocity))),
                           float(target - self.position[-1]), band)

    def plot(self, axes: Any = None) -> Any:
        """Plot position and reference [mm], voltage [V] and current [A] against time."""
        import matplotlib.pyplot as plt
        if axes is None:
            _, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
        axes[0].plot(self.t, self.reference * 1e3, "--", label="reference")
        axes[0].plot(self.t, self.position * 1e3, label="position")
        axes[0].set_ylabel("x [mm]")
        axes[0].legend()
        axes[1].plot(self.t, self.voltage)
        axes[1].set_ylabel("V [V]")
        axes[2].plot(self.t, self.current)
        axes[2].set_ylabel("i [A]")
        axes[2].set_xlabel("time [s]")
        for a in axes:
            a.grid(True, alpha=0.3)
        return axes


def _reference(reference: Any, t: np.ndarray) -> np.ndarray:
    if callable(reference):
        r = np.array([float(reference(tk)) for tk in t])
    else:
        arr = np.asarray(reference, dtype=float)
        if arr.ndim == 0:
            r = np.full(t.shape, float(arr))
        elif arr.shape == t.shape:
            r = arr.copy()
        else:
            raise StageSignalError(f"run_closed_loop: reference has {arr.size} samples but the "
                                   f"run has {t.size} ticks; give one value per tick, a number "
                                   "or a function of time [m]")
    if not np.all(np.isfinite(r)):
        raise StageSignalError("run_closed_loop: the reference contains NaN or inf")
    return r


def run_closed_loop(model: StageModel, reference: Any, duration: float,
                    controller: PDController, *, dt: float | None = None, substeps: int = 10,
                    params: StageParams | None = None, x0: float = 0.0,
                    obstruction: Obstruction | None = None, load: Any = None,
                    stepper_factory: StepperFactory | None = None) -> ClosedLoopResult:
    """Run the stage under a sampled controller.

    Parameters
    ----------
    model : StageModel
        From :func:`stages.model.build_stage` (its friction realisation decides the stepper).
    reference : float, callable or array
        Reference position [m]: a constant, ``reference(t)``, or one value per tick.
    duration : float
        Length of the run [s].
    controller : PDController
        The controller (its ``dt`` is the tick unless ``dt`` is given).
    dt : float, optional
        Control period [s]; default ``controller.dt``.
    substeps : int
        Plant steps per tick (RK4). The calibrated set's electrical time constant ``L/R`` is
        about 0.1 ms, so keep ``dt / substeps`` at or below about 0.2 ms.
    params : StageParams, optional
        Parameter set; default the model's. Applied without recompiling.
    x0 : float
        Initial carriage position [m] (at rest).
    obstruction : Obstruction, optional
        Default the model's; the wall needs a model built with a wall.
    load : float or callable, optional
        Extra load force ``P`` [N] (opposing positive motion), added to the obstruction's.
    stepper_factory : callable, optional
        ``(model, dt, substeps, params) -> PlantStepper``; default :func:`make_plant_stepper`.

    Returns
    -------
    ClosedLoopResult
    """
    if not isinstance(model, StageModel):
        raise StageSignalError(f"run_closed_loop: model must be a StageModel (build_stage()), "
                               f"got {type(model).__name__}")
    if not isinstance(controller, PDController):
        raise StageSignalError(f"run_closed_loop: controller must be a PDController, got "
                               f"{type(controller).__name__}")
    dt = controller.dt if dt is None else float(dt)
    if not (dt > 0 and math.isfinite(duration) and duration > 0):
        raise StageSignalError(f"run_closed_loop: dt = {dt} s and duration = {duration} s must be "
                               "positive")
    p = model.params if params is None else params
    obs = model.obstruction if obstruction is None else obstruction
    if obs is not None and obs.wall is not None and model.wall_input is None:
        raise StageSignalError("run_closed_loop: the obstruction has a wall but the model was "
                               "built without one; use build_stage(params, obstruction=...)")
    factory = make_plant_stepper if stepper_factory is None else stepper_factory
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    ref = _reference(reference, t)
    sysm = model.system
    names = sysm.input_names
    iv, ip = names.index(model.voltage_input), names.index(model.load_input)
    iw = names.index(model.wall_input) if model.wall_input is not None else None
    ix = sysm.state_index(model.position_state)
    io = sysm.output_names
    ii, ivel = io.index(model.current_output), io.index(model.velocity_output)
    from bondgraph.numeric import BoundModel
    change = obs.friction_change if obs is not None else None
    stepper = factory(model, dt, substeps, p)
    outputs = BoundModel(sysm, model.parameter_values(p)).outputs
    enc = model.encoder
    x = model.initial_state(x0).tolist()
    u = [0.0] * len(names)
    state = controller.init()
    pos = np.empty(n + 1)
    cnt = np.empty(n + 1, dtype=np.int64)
    volt = np.empty(n + 1)
    cur = np.empty(n + 1)
    vel = np.empty(n + 1)
    for k in range(n + 1):
        tk = float(t[k])
        if change is not None and tk >= change.t:
            p = change.apply(p)
            stepper = factory(model, dt, substeps, p)
            change = None
        xk = x[ix]
        c = enc.counts(xk)
        v_cmd, state = controller.step(state, float(ref[k]), enc.position(c))
        u[iv] = v_cmd
        u[ip] = (obs.load_at(tk) if obs is not None else 0.0) + (
            0.0 if load is None else float(load(tk) if callable(load) else load))
        if iw is not None:
            u[iw] = obs.wall.active(tk) if obs is not None and obs.wall is not None else 0.0
        y = outputs(np.asarray(x), np.asarray(u))
        pos[k], cnt[k], volt[k], cur[k], vel[k] = xk, c, v_cmd, y[ii], y[ivel]
        if k == n:
            break
        x = stepper.step_list(x, u)
        if not all(map(math.isfinite, x)):
            raise StageSimulationError(f"run_closed_loop: the state became non-finite at t = "
                                       f"{t[k + 1]:.6g} s; raise substeps (dt/substeps must "
                                       "resolve L/R)")
    return ClosedLoopResult(t, ref, pos, cnt, volt, cur, vel)
