"""The stage's one closed-loop runner: any controller against the twin at 1 kHz, with faults.

At each tick ``t_k = k dt``:

1. plant changes due at ``t_k`` are made (a friction change or drift, a wall placed ahead of
   the carriage): the parameter vector is swapped, nothing is recompiled;
2. the encoder counts of the carriage position are read (``floor(x * counts_per_metre)``) and
   passed through the encoder faults; the :class:`~stages.control.Measurement` carries them,
   the position they give, the time and (``measure_current=True``) the motor current;
3. a supervisor, if given, sees the measurement, the reference and the voltage the bridge was
   commanded to hold over the interval that ended at ``t_k`` (the command clipped at the supply:
   a bridge fault is what the supervisor has to find, so it is not in it); when its verdict asks for another mode, the controller is
   switched bumplessly (:class:`~stages.control.ModeSwitch`; ``Mode.STOP`` is zero volts,
   latched);
4. the controller computes its command; the bridge faults (supply sag, a failed direction, a
   driver fault) and the bridge's saturation at the supply give the applied voltage;
5. the plant is advanced to ``t_{k+1}`` with the voltage and the load held (zero-order hold) by
   a fixed-step *plant stepper*: anything with ``step_list(x: list, u: list) -> list``.

The default plant stepper (:func:`make_plant_stepper`) is the compiled ticker of
:mod:`bondgraph.codegen` (``make_backend(system, Backend.C).ticker(...)``) for the smooth
friction, integrating with the exponential RK4 (:data:`DEFAULT_METHOD`, ``Method.EXP_RK4``,
:mod:`bondgraph.exprk`) in :data:`DEFAULT_SUBSTEPS` = 2 steps per tick: the electrical pole
``L/R`` (0.093 ms on ``CALIBRATED``), which held explicit RK4 to 8 steps per tick, is integrated
exactly through the Jacobian at steady motion (:func:`plant_linear_part`). Without a C compiler
it falls back, with a :class:`~bondgraph.codegen.CodegenWarning`, to the pure-Python
:class:`bondgraph.stepper.Stepper`, which integrates the same formula with the same weights
(the two agree to rounding). ``method=Method.RK4`` (8 steps per tick by default) gives the
integrator of earlier versions. The stick-slip friction uses
:class:`bondgraph.stickslip.StickSlipStepper` (Python). Any other backend is plugged in with
``stepper_factory=``.

With :class:`~stages.control.OpenLoop` this is also the 1 kHz open-loop runner.

Examples
--------
>>> from stages import CALIBRATED, build_stage
>>> from stages.control import PDController
>>> res = run_closed_loop(build_stage(CALIBRATED), 1e-3, 0.3, PDController.stiff())
>>> bool(abs(res.position[-1] - 1e-3) < 50e-6), str(res.mode[-1])
(True, 'stiff')
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from bondgraph.codegen import Backend
from bondgraph.codegen.calls import CTicker
from bondgraph.stepper import Method

from .control import Controller, Measurement, ModeSwitch, PDController
from .control.references import Reference
from .encoder import EDGE_EPS
from .errors import StageSignalError, StageSimulationError
from .faults import Fault, FaultSet, as_fault_set
from .model import StageModel, build_stage
from .obstruction import Obstruction, Wall
from .params import StageParams
from .results import ClosedLoopResult, StepMetrics, step_metrics
from .sim_kernels import pd_loop
from .plant import (DEFAULT_METHOD, DEFAULT_SUBSTEPS, EXPLICIT_RATE_STEP, LINEARISATION_SPEED,
                    RK4_SUBSTEPS, PlantStepper, StepperFactory, _bound_model, make_plant_stepper,
                    plant_linear_part, plant_substeps)
from .supervisor.base import Mode, Supervisor, SupervisorEvent

__all__ = ["PlantStepper", "ClosedLoopResult", "StepMetrics", "step_metrics", "run_closed_loop",
           "make_plant_stepper", "plant_linear_part", "DEFAULT_METHOD", "DEFAULT_SUBSTEPS",
           "RK4_SUBSTEPS", "LINEARISATION_SPEED", "EXPLICIT_RATE_STEP", "FRICTION_RESOLUTION",
           "plant_substeps"]

#: A drifting friction factor is applied to the plant whenever it has moved by this much [-]
#: (a 1 -> 1.5 drift is a staircase of 100 steps of 0.5 %).
FRICTION_RESOLUTION = 5e-3
_FRICTION_KEYS = ("Fc_pos", "Fs_pos", "b_pos", "Fc_neg", "Fs_neg", "b_neg")
_MODE_VALUE = {m: m.value for m in Mode}     # Mode.value is a descriptor: slow per tick


def _reference(reference: Any, t: np.ndarray) -> np.ndarray:
    if isinstance(reference, Reference):
        r = np.asarray(reference(t), dtype=float)           # vectorised: one call
    elif callable(reference):
        r = np.array([float(reference(tk)) for tk in t.tolist()])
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


def _controller(controller: Any, supervisor: Any) -> tuple[Controller, ModeSwitch | None]:
    if isinstance(controller, Mapping):
        controller = ModeSwitch.of(controller)
    if not isinstance(controller, Controller):
        raise StageSignalError(f"run_closed_loop: controller must follow the Controller "
                               f"protocol (dt, v_max, init(), step(state, t, measurement, "
                               f"reference)) or be a mapping {{Mode: controller}}, got "
                               f"{type(controller).__name__}")
    if supervisor is not None and not isinstance(supervisor, Supervisor):
        raise StageSignalError(f"run_closed_loop: supervisor must follow the Supervisor "
                               f"protocol (dt, init(), step(state, t, measurement, reference, "
                               f"applied)), got {type(supervisor).__name__}")
    if isinstance(controller, ModeSwitch):
        return controller, controller
    if supervisor is not None:
        sw = ModeSwitch.of({Mode.STIFF: controller})
        return sw, sw
    return controller, None


def _plant_model(model: StageModel, obstruction: Obstruction | None, wall: Wall | None,
                 params: StageParams) -> StageModel:
    """The model to step: with the wall's contact (built once per structure) when needed."""
    if wall is None:
        return model if obstruction is model.obstruction else replace(model,
                                                                      obstruction=obstruction)
    obs = replace(obstruction or Obstruction(), wall=wall)
    if model.wall_input is not None and model.obstruction is not None and \
            model.obstruction.wall is not None and model.obstruction.wall.side == wall.side:
        return replace(model, obstruction=obs)
    built = build_stage(model.params, friction=model.friction, obstruction=obs,
                        ppr=model.encoder.ppr, quadrature=model.encoder.quadrature)
    return built


@dataclass(frozen=True)
class _Plan:
    """What is known before the run: ticks, reference, load, wall gate, parameter epochs."""

    t: np.ndarray
    ref: list[float]
    load: list[float]
    gate: list[float] | None
    epochs: dict[int, StageParams]      # tick -> parameter set from that tick on
    wall: Wall | None
    k_wall: int | None                  # tick at which a gap wall is placed


def _plan(model: StageModel, p: StageParams, reference: Any, n: int, dt: float,
          obs: Obstruction | None, load: Any, faults: FaultSet, resolution: float) -> _Plan:
    t = np.arange(n + 1) * dt
    tl = t.tolist()
    ref = _reference(reference, t).tolist()
    forces = np.zeros(n + 1)
    if obs is not None and obs.load is not None:
        forces += [obs.load_at(tk) for tk in tl]
    if load is not None:
        forces += [float(load(tk)) for tk in tl] if callable(load) else float(load)
    if any(type(f).load is not Fault.load for f in faults.faults):
        forces += [faults.load(tk) for tk in tl]
    P: list[float] = forces.tolist()
    if not all(map(math.isfinite, P)):
        raise StageSignalError("run_closed_loop: the load force is NaN or inf at some tick; "
                               "give a finite load [N]")
    wall = obs.wall if obs is not None else None
    if faults.wall is not None:
        if wall is not None:
            raise StageSignalError("run_closed_loop: a wall is given both in the obstruction "
                                   "and in the faults; the stage has one wall contact")
        wall = faults.wall
    gate = [wall.active(tk) for tk in tl] if wall is not None else None
    k_wall = None
    if wall is not None and wall.gap is not None:
        k_wall = next((k for k, g in enumerate(gate or ()) if g), None)
    change = obs.friction_change if obs is not None else None
    k_change = next((k for k, tk in enumerate(tl) if tk >= change.t), None) if change else None
    epochs: dict[int, StageParams] = {}
    base, applied = p, 1.0
    if faults.changes_friction or k_change is not None:
        for k, tk in enumerate(tl):
            s = faults.friction_scale(tk)
            due = k == k_change or abs(s - applied) > resolution or (s != applied and s == 1.0)
            if not due:
                continue
            if k == k_change:
                assert change is not None
                base = change.apply(base)
            applied = s
            epochs[k] = base if s == 1.0 else base.with_values(
                {key: getattr(base, key) * s for key in _FRICTION_KEYS})
    return _Plan(t, ref, P, gate, epochs, wall, k_wall)


def run_closed_loop(model: StageModel, reference: Any, duration: float,
                    controller: Controller | Mapping[Mode, Controller], *,
                    dt: float | None = None, substeps: int | None = None,
                    params: StageParams | None = None, x0: float = 0.0,
                    obstruction: Obstruction | None = None, load: Any = None,
                    faults: FaultSet | Fault | Any = None, supervisor: Supervisor | None = None,
                    measure_current: bool = False, backend: Backend = Backend.C,
                    stepper_factory: StepperFactory | None = None,
                    friction_resolution: float = FRICTION_RESOLUTION,
                    method: Method = DEFAULT_METHOD) -> ClosedLoopResult:
    """Run the stage under a sampled controller, with faults and a supervisor.

    Parameters
    ----------
    model : StageModel
        From :func:`stages.model.build_stage` (its friction realisation decides the stepper).
    reference : float, callable, array or Reference
        Reference position [m]: a constant, ``reference(t)``, one value per tick, or a
        :class:`~stages.control.references.Reference` (evaluated once on all ticks).
    duration : float
        Length of the run [s].
    controller : Controller or mapping {Mode: Controller}
        Any controller of :mod:`stages.control` (its ``dt`` is the tick unless ``dt`` is given);
        a mapping becomes a bumpless :class:`~stages.control.ModeSwitch`.
    dt : float, optional
        Control period [s]; default ``controller.dt``.
    substeps : int, optional
        Plant integration steps per tick; default :func:`plant_substeps`: 2 for the exponential
        RK4 on ``CALIBRATED`` (more for a narrower friction band), :data:`RK4_SUBSTEPS` (8) for
        ``method=Method.RK4`` (whose stability needs ``dt / substeps`` at or below about 2.78
        ``L/R``, 0.26 ms on ``CALIBRATED``) and for the stick-slip realisation.
    params : StageParams, optional
        Parameter set; default the model's. Applied without recompiling.
    x0 : float
        Initial carriage position [m] (at rest).
    obstruction : Obstruction, optional
        Default the model's (wall, load, friction change).
    load : float or callable, optional
        Extra load force ``P`` [N] (opposing positive motion), added to the obstruction's.
    faults : Fault, iterable of Fault or FaultSet, optional
        Faults of :mod:`stages.faults` appearing during the run. A wall (in the faults or the
        obstruction) on a model built without one is added (the wall's structure is compiled
        once and cached).
    supervisor : Supervisor, optional
        Stepped every tick with ``step(state, t, measurement, reference, applied)``; its
        verdict's mode switches the controller when ``controller`` has one for that mode
        (``Mode.STOP`` always: zero volts, latched); its events are in the result.
    measure_current : bool
        Give the motor current [A] in the measurement (a current sense is fitted).
    backend : Backend
        Plant backend of the default stepper (see :func:`make_plant_stepper`).
    stepper_factory : callable, optional
        ``(model, dt, substeps, params) -> PlantStepper``; replaces :func:`make_plant_stepper`.
    friction_resolution : float
        A drifting friction factor is applied whenever it moved by this much [-].
    method : Method
        Plant integration formula of the default stepper: :data:`DEFAULT_METHOD`
        (``Method.EXP_RK4``) or ``Method.RK4`` (the formula of earlier versions).

    Returns
    -------
    ClosedLoopResult

    Examples
    --------
    >>> from stages import CALIBRATED, build_stage
    >>> from stages.control import PDController
    >>> from stages.faults import SupplySag
    >>> res = run_closed_loop(build_stage(CALIBRATED), 2e-3, 0.2, PDController.stiff(),
    ...                       faults=SupplySag(volts=12.0, t_on=0.0))
    >>> float(res.voltage.max()), float(res.applied.max())
    (24.0, 12.0)
    """
    if not isinstance(model, StageModel):
        raise StageSignalError(f"run_closed_loop: model must be a StageModel (build_stage()), "
                               f"got {type(model).__name__}")
    ctl, switch = _controller(controller, supervisor)
    dt = ctl.dt if dt is None else float(dt)
    if not (dt > 0 and math.isfinite(duration) and duration > 0):
        raise StageSignalError(f"run_closed_loop: dt = {dt} s and duration = {duration} s must be "
                               "positive")
    if substeps is None:
        substeps = plant_substeps(model, model.params if params is None else params, dt,
                                  method) if isinstance(method, Method) else DEFAULT_SUBSTEPS
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise StageSignalError(f"run_closed_loop: substeps must be a positive integer, got "
                               f"{substeps!r}")
    fs = as_fault_set(faults)
    p = model.params if params is None else params
    obs = model.obstruction if obstruction is None else obstruction
    n = int(round(duration / dt))
    plan = _plan(model, p, reference, n, dt, obs, load, fs, float(friction_resolution))
    plant = _plant_model(model, obs, plan.wall, p)
    factory: StepperFactory = (functools.partial(make_plant_stepper, backend=backend,
                                                 method=method)
                               if stepper_factory is None else stepper_factory)
    return _loop(plant, p, plan, ctl, switch, supervisor, fs, x0, dt, substeps, factory,
                 bool(measure_current))


def _loop(plant: StageModel, p: StageParams, plan: _Plan, controller: Controller,
          switch: ModeSwitch | None, supervisor: Supervisor | None, fs: FaultSet, x0: float,
          dt: float, substeps: int, factory: StepperFactory, measure_current: bool
          ) -> ClosedLoopResult:
    sysm = plant.system
    names = sysm.input_names
    iv, ip = names.index(plant.voltage_input), names.index(plant.load_input)
    iw = names.index(plant.wall_input) if plant.wall_input is not None else None
    ix = sysm.state_index(plant.position_state)
    icur = sysm.state_index("motor.L.i")
    n = plan.t.size - 1
    tl, ref, P, gate, epochs = plan.t.tolist(), plan.ref, plan.load, plan.gate, plan.epochs
    segments: list[tuple[int, StageModel, StageParams]] = [(0, plant, p)]
    changes = set(epochs) | ({plan.k_wall} if plan.k_wall is not None else set())
    cpm = plant.encoder.counts_per_metre
    eps, floor = EDGE_EPS, math.floor
    ctl = controller.step
    vs = float(p.V_supply)
    fvolt = fs.voltage if any(type(f).voltage is not Fault.voltage for f in fs.faults) else None
    fcount = fs.read_counts if any(type(f).counts is not Fault.counts or
                                   type(f).counter_frozen is not Fault.counter_frozen
                                   for f in fs.faults) else None
    x = plant.initial_state(x0).tolist()
    step, tick, unpack, xb = _stepper(factory(plant, dt, substeps, p), x)
    nx = len(x)
    u = [0.0] * len(names)
    plain = gate is None and (iv, ip) == (0, 1) and len(names) == 2
    if (type(controller) is PDController and switch is None and supervisor is None
            and fcount is None and fvolt is None and not measure_current and not changes
            and plain and tick is not None and controller.delay_samples <= 1):
        # the loop users run most: the same arithmetic inline (stages.sim_kernels)
        X, cnt, volt, appl = pd_loop(float(controller.kp), float(controller.kd),
                                     float(controller.dt), float(controller.v_max),
                                     controller.delay_samples == 1, x, tick, unpack, xb, ix,
                                     cpm, eps, tl, ref, P, vs)
        return _result(plan, segments, X, cnt, volt, appl, None, [], fs, ix)
    state = controller.init()
    sup_step = supervisor.step if supervisor is not None else None
    sup_state = supervisor.init() if supervisor is not None else None
    modes_ok = set(switch.modes) | {Mode.STOP} if switch is not None else set()
    events: list[SupervisorEvent] = []
    X = list(x)                        # flat: no GC-tracked object per tick (stages.sim_kernels)
    cnt = [0] * (n + 1)
    volt = [0.0] * (n + 1)
    appl = [0.0] * (n + 1)
    mode = [Mode.STIFF] * (n + 1)
    c = 0
    a = a_cmd = a_sup = 0.0
    new = Measurement
    for k in range(n + 1):
        if k in changes:
            plant, p = _epoch(plant, p, epochs.get(k, p), k == plan.k_wall, x[ix])
            segments.append((k, plant, p))
            step, tick, unpack, xb = _stepper(factory(plant, dt, substeps, p), x)
        xp = x[ix]
        if not -1e30 < xp < 1e30:
            raise StageSimulationError(f"run_closed_loop: the state became non-finite at t = "
                                       f"{tl[k]:.6g} s; raise substeps (dt/substeps must "
                                       "resolve the plant's fastest dynamics)")
        tk = tl[k]
        ct = floor(xp * cpm + eps)     # Encoder.counts, inlined (same arithmetic)
        c = ct if fcount is None else fcount(tk, ct, c if k else ct)
        meas = new(tk, c, c / cpm, x[icur] if measure_current else None)
        if sup_step is not None:
            verdict, sup_state = sup_step(sup_state, tk, meas, ref[k], a_sup)
            if verdict.events:
                events.extend(verdict.events)
            if verdict.mode is not state.mode and verdict.mode in modes_ok:
                assert switch is not None
                state = switch.request(state, verdict.mode)
        v, state = ctl(state, tk, meas, ref[k])
        cnt[k], volt[k] = c, v
        if switch is not None:
            mode[k] = state.mode
        a_cmd = vs if v > vs else (-vs if v < -vs else v)   # what the bridge is told
        a = a_cmd if fvolt is None else fvolt(tk, v, vs)
        a = vs if a > vs else (-vs if a < -vs else a)
        appl[k] = a
        a_sup = a_cmd
        if k == n:
            break
        if plain and tick is not None:         # the compiled ticker, inputs (V, P)
            tick(a, P[k])
            x = unpack(xb, nx)
        else:
            u[iv] = a
            u[ip] = P[k]
            if gate is not None:
                u[iw] = gate[k]                # type: ignore[index]
            if tick is not None:
                tick(*u)
                x = unpack(xb, nx)
            else:
                x = step(x, u)
        X.extend(x)
    return _result(plan, segments, X, cnt, volt, appl, mode if switch is not None else None,
                   events, fs, ix)


def _stepper(stepper: PlantStepper, x: list[float]) -> tuple[Any, Any, Any, Any]:
    """``(step_list, tick, unpack, state buffer)``: a compiled ticker is driven through its
    ``tick`` on its own state buffer (loaded with ``x``), saving a copy and a Python frame per
    tick; any other stepper through ``step_list``."""
    if isinstance(stepper, CTicker):
        stepper.set_state(x)
        return stepper.step_list, stepper.tick, stepper.backend.module.ffi.unpack, stepper.x
    return stepper.step_list, None, None, None


def _epoch(plant: StageModel, p: StageParams, new_p: StageParams, place_wall: bool,
           x: float) -> tuple[StageModel, StageParams]:
    """A plant change: new parameter values and/or the gap wall placed at ``x`` [m]."""
    if place_wall:
        assert plant.obstruction is not None and plant.obstruction.wall is not None
        placed = plant.obstruction.wall.placed(x)
        plant = replace(plant, obstruction=replace(plant.obstruction, wall=placed))
    return plant, new_p


def _result(plan: _Plan, segments: list[tuple[int, StageModel, StageParams]], X: list[float],
            cnt: list[int], volt: list[float], appl: list[float], mode: list[Mode] | None,
            events: list[SupervisorEvent], fs: FaultSet, ix: int) -> ClosedLoopResult:
    """The result arrays (``mode=None``: stiff throughout)."""
    n = plan.t.size - 1
    nx = segments[0][1].system.n_states
    # the flat states of the ticks -> (states, ticks)
    Xa = np.array(X, dtype=float).reshape(len(X) // nx, nx).T
    if not np.all(np.isfinite(Xa)):
        k = int(np.flatnonzero(~np.all(np.isfinite(Xa), axis=0))[0])
        raise StageSimulationError(f"run_closed_loop: the state became non-finite at t = "
                                   f"{plan.t[k]:.6g} s; raise substeps (dt/substeps must "
                                   "resolve the plant's fastest dynamics)")
    plant = segments[0][1]
    sysm = plant.system
    names = sysm.input_names
    volt_a = np.array(volt, dtype=float)
    appl_a = volt_a.copy() if appl is volt else np.array(appl, dtype=float)
    load_a = np.array(plan.load, dtype=float)
    U = np.zeros((len(names), n + 1))
    U[names.index(plant.voltage_input)] = appl_a
    U[names.index(plant.load_input)] = load_a
    if plant.wall_input is not None and plan.gate is not None:
        U[names.index(plant.wall_input)] = plan.gate
    io = sysm.output_names
    Y = np.empty((len(io), n + 1))
    bounds = [k for k, _, _ in segments] + [n + 1]
    for (k0, mk, pk), k1 in zip(segments, bounds[1:]):
        if k1 > k0:
            Y[:, k0:k1] = _bound_model(mk, pk).outputs_batch(Xa[:, k0:k1], U[:, k0:k1])
    side = plan.wall.side if plan.wall is not None else 1
    force = side * Y[io.index("wall.force")] if "wall.force" in io else np.zeros(n + 1)
    pin = (np.array([fs.driver_fault(tk) for tk in plan.t.tolist()], dtype=bool) if fs
           else np.zeros(n + 1, bool))
    return ClosedLoopResult(
        plan.t, np.array(plan.ref, dtype=float), Xa[ix].copy(),
        np.array(cnt, dtype=np.int64), volt_a, Y[io.index(plant.current_output)],
        Y[io.index(plant.velocity_output)], applied=appl_a, contact_force=force,
        mode=(np.full(n + 1, Mode.STIFF.value) if mode is None else
              np.array([_MODE_VALUE[m] for m in mode])), events=tuple(events),
        load=load_a, driver_fault=pin)
