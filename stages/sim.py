"""Closed-loop simulation of the stage: a sampled controller driving the twin at 1 kHz.

At each tick ``t_k = k dt`` the encoder counts of the carriage position are read, the controller
computes a voltage (applied after its delay) and the plant is advanced to ``t_{k+1}`` with the
voltage held (zero-order hold), by a fixed-step *plant stepper*: anything with
``step_list(x: list, u: list) -> list``.

The default plant stepper (:func:`make_plant_stepper`) is the compiled RK4 ticker of
:mod:`bondgraph.codegen` (``make_backend(system, Backend.C).ticker(...)``) for the smooth
friction; without a C compiler it falls back, with a :class:`~bondgraph.codegen.CodegenWarning`,
to the pure-Python :class:`bondgraph.stepper.Stepper`, which integrates the same RK4 formula
(the two agree to rounding). The stick-slip friction uses
:class:`bondgraph.stickslip.StickSlipStepper` (Python). Any other backend is plugged in with
``stepper_factory=``.

This is the one closed loop of the stage: :mod:`stages.calibrate`, :mod:`stages.reproduce` and
``benchmarks/bench_stage.py`` all run through :func:`run_closed_loop`.

Examples
--------
>>> from stages import build_stage, PDController                      # doctest: +SKIP
>>> res = run_closed_loop(build_stage(), 1e-3, 0.5, PDController(kp=1e5))  # doctest: +SKIP
>>> res.step_metrics(1e-3).overshoot                                  # doctest: +SKIP
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from bondgraph.codegen import Backend, CodegenWarning, compiler_available, make_backend
from bondgraph.numeric import BoundModel
from bondgraph.stepper import Method, Stepper
from bondgraph.stickslip import StickSlipStepper

from .control import Measurement, PDController
from .encoder import _EDGE_EPS
from .errors import StageSignalError, StageSimulationError
from .model import FrictionModel, StageModel, _compile
from .obstruction import Obstruction
from .params import StageParams

__all__ = ["PlantStepper", "ClosedLoopResult", "StepMetrics", "run_closed_loop",
           "make_plant_stepper", "DEFAULT_SUBSTEPS"]

#: RK4 steps per 1 ms tick: the fewest whose error after a 24 V step is at most 1e-6 of each
#: state's range against ``solve_ivp`` at rtol 1e-12 (``docs/performance.md``, Code generation).
DEFAULT_SUBSTEPS = 8


class PlantStepper(Protocol):
    """What the runner needs from a backend: advance the state by one control period."""

    def step_list(self, x: list[float], u: list[float]) -> list[float]: ...


StepperFactory = Callable[[StageModel, float, int, StageParams], PlantStepper]


@functools.lru_cache(maxsize=8)
def _c_backend(friction: FrictionModel, exponent: float, wall_side: int | None) -> Any:
    """The compiled backend of one stage *structure* (parameter values are passed at run time;
    generating the C source takes about a second, so it is done once per structure)."""
    return make_backend(_compile(friction, exponent, wall_side), Backend.C, fallback=False)


def make_plant_stepper(model: StageModel, dt: float, substeps: int, params: StageParams, *,
                       backend: Backend = Backend.C) -> PlantStepper:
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
    backend : Backend
        ``Backend.C`` (default): the compiled RK4 ticker of :mod:`bondgraph.codegen`; if no C
        compiler is available, a :class:`~bondgraph.codegen.CodegenWarning` is issued and the
        Python :class:`~bondgraph.stepper.Stepper` is used. ``Backend.NUMPY``: the Python
        ``Stepper``. The stick-slip realisation always uses the Python
        :class:`~bondgraph.stickslip.StickSlipStepper`.

    Returns
    -------
    PlantStepper
        An object with ``step_list(x, u) -> x_next``.
    """
    if not isinstance(backend, Backend):
        raise StageSignalError(f"make_plant_stepper: backend must be a bondgraph.codegen.Backend "
                               f"(Backend.C or Backend.NUMPY), got {backend!r}")
    values: Mapping[Any, float] = model.parameter_values(params)
    if model.friction is FrictionModel.STICK_SLIP:
        assert model.friction_input is not None
        return StickSlipStepper(model.system, model.friction_input, model.velocity_output,
                                params.friction_law(), dt, substeps, values)
    if backend is Backend.C:
        if compiler_available():
            wall = model.obstruction.wall if model.obstruction is not None else None
            be = _c_backend(model.friction, model.params.friction_exponent,
                            None if wall is None else wall.side)
            return be.ticker(dt, substeps=substeps, method=Method.RK4,
                             p=model.system.parameter_vector(values))
        warnings.warn("make_plant_stepper: no C compiler found (install gcc or clang); the "
                      "stage runs on the pure-Python Stepper (same RK4 result, about 100x "
                      "slower)", CodegenWarning, stacklevel=3)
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
                    controller: PDController, *, dt: float | None = None,
                    substeps: int = DEFAULT_SUBSTEPS, params: StageParams | None = None,
                    x0: float = 0.0, obstruction: Obstruction | None = None, load: Any = None,
                    backend: Backend = Backend.C,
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
        Plant RK4 steps per tick (default :data:`DEFAULT_SUBSTEPS` = 8). The calibrated set's
        electrical time constant ``L/R`` is about 0.1 ms, so keep ``dt / substeps`` at or below
        about 0.2 ms.
    params : StageParams, optional
        Parameter set; default the model's. Applied without recompiling.
    x0 : float
        Initial carriage position [m] (at rest).
    obstruction : Obstruction, optional
        Default the model's; the wall needs a model built with a wall.
    load : float or callable, optional
        Extra load force ``P`` [N] (opposing positive motion), added to the obstruction's.
    backend : Backend
        Plant backend of the default stepper (see :func:`make_plant_stepper`): ``Backend.C``
        (compiled, the default; Python with a warning when no compiler exists) or
        ``Backend.NUMPY`` (the pure-Python ``Stepper``).
    stepper_factory : callable, optional
        ``(model, dt, substeps, params) -> PlantStepper``; replaces :func:`make_plant_stepper`.

    Returns
    -------
    ClosedLoopResult

    Examples
    --------
    >>> from stages import CALIBRATED, PAPER_K, build_stage                 # doctest: +SKIP
    >>> stage = build_stage(CALIBRATED)                                    # doctest: +SKIP
    >>> res = run_closed_loop(stage, 1e-3, 0.6, PDController(kp=PAPER_K))  # doctest: +SKIP
    >>> round(res.step_metrics(1e-3).peak_velocity * 1e3, 1)               # doctest: +SKIP
    11.2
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
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise StageSignalError(f"run_closed_loop: substeps must be a positive integer, got "
                               f"{substeps!r}")
    p = model.params if params is None else params
    obs = model.obstruction if obstruction is None else obstruction
    if obs is not None and obs.wall is not None and model.wall_input is None:
        raise StageSignalError("run_closed_loop: the obstruction has a wall but the model was "
                               "built without one; use build_stage(params, obstruction=...)")
    factory: StepperFactory = (functools.partial(make_plant_stepper, backend=backend)
                               if stepper_factory is None else stepper_factory)
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    ref = _reference(reference, t).tolist()
    sysm = model.system
    names = sysm.input_names
    iv, ip = names.index(model.voltage_input), names.index(model.load_input)
    iw = names.index(model.wall_input) if model.wall_input is not None else None
    ix = sysm.state_index(model.position_state)
    # inputs other than the voltage are known in advance: one value per tick
    tl = t.tolist()
    P = [(obs.load_at(tk) if obs is not None else 0.0)
         + (0.0 if load is None else float(load(tk) if callable(load) else load)) for tk in tl]
    gate = [obs.wall.active(tk) for tk in tl] if (
        iw is not None and obs is not None and obs.wall is not None) else None
    change = obs.friction_change if obs is not None else None
    k_change = next((k for k, tk in enumerate(tl) if tk >= change.t), None) if change else None
    segments = [(0, p)]                        # (first tick, parameter set) for the outputs
    stepper = factory(model, dt, substeps, p)
    step = stepper.step_list
    cpm = model.encoder.counts_per_metre
    eps = _EDGE_EPS
    ctl = controller.step
    x = model.initial_state(x0).tolist()
    u = [0.0] * len(names)
    state = controller.init()
    X = [x]
    cnt = [0] * (n + 1)
    volt = [0.0] * (n + 1)
    finite = math.isfinite
    for k in range(n + 1):
        if k == k_change:
            assert change is not None
            p = change.apply(p)
            segments.append((k, p))
            step = factory(model, dt, substeps, p).step_list
        c = math.floor(x[ix] * cpm + eps)     # Encoder.counts, inlined (same arithmetic)
        tk = tl[k]
        v_cmd, state = ctl(state, tk, Measurement(tk, c, c / cpm), ref[k])
        cnt[k], volt[k] = c, v_cmd
        if k == n:
            break
        u[iv] = v_cmd
        u[ip] = P[k]
        if gate is not None:
            u[iw] = gate[k]                    # type: ignore[index]
        x = step(x, u)
        if not all(map(finite, x)):
            raise StageSimulationError(f"run_closed_loop: the state became non-finite at t = "
                                       f"{t[k + 1]:.6g} s; raise substeps (dt/substeps must "
                                       "resolve L/R)")
        X.append(x)
    Xa = np.array(X).T
    U = np.zeros((len(names), n + 1))
    U[iv], U[ip] = volt, P
    if gate is not None:
        U[iw] = gate
    io = sysm.output_names
    ii, ivel = io.index(model.current_output), io.index(model.velocity_output)
    Y = np.empty((len(io), n + 1))
    bounds = [k for k, _ in segments] + [n + 1]
    for (k0, pk), k1 in zip(segments, bounds[1:]):
        pv: Mapping[Any, float] = model.parameter_values(pk)
        Y[:, k0:k1] = BoundModel(sysm, pv).outputs_batch(
            Xa[:, k0:k1], U[:, k0:k1])
    return ClosedLoopResult(t, np.asarray(ref), Xa[ix].copy(), np.asarray(cnt, dtype=np.int64),
                            np.asarray(volt), Y[ii], Y[ivel])
