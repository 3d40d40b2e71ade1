"""The stage's plant stepper: the compiled fixed-step ticker the closed-loop runner advances.

:func:`make_plant_stepper` builds it for a stage and a parameter set: the compiled ticker of
:mod:`bondgraph.codegen` (one C module per stage structure, cached), integrating with the
exponential RK4 (:data:`DEFAULT_METHOD`) about :func:`plant_linear_part`, the Jacobian at
steady motion, in :func:`plant_substeps` steps per tick; the pure-Python
:class:`~bondgraph.stepper.Stepper` without a C compiler; the stick-slip realisation's
:class:`~bondgraph.stickslip.StickSlipStepper`. :mod:`stages.sim` runs controllers against it
(and re-exports these names).

Examples
--------
>>> from stages import CALIBRATED, build_stage
>>> st = build_stage(CALIBRATED)
>>> plant_substeps(st, CALIBRATED, 1e-3)
2
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from bondgraph.codegen import Backend, CodegenWarning, compiler_available, make_backend
from bondgraph.numeric import BoundModel
from bondgraph.stepper import Method, Stepper
from bondgraph.stickslip import StickSlipStepper

from .errors import StageSignalError
from .model import FrictionModel, StageModel, _compile
from .obstruction import Obstruction
from .params import StageParams

__all__ = ["PlantStepper", "StepperFactory", "make_plant_stepper", "plant_linear_part",
           "plant_substeps", "DEFAULT_METHOD", "DEFAULT_SUBSTEPS", "RK4_SUBSTEPS",
           "LINEARISATION_SPEED", "EXPLICIT_RATE_STEP"]

#: Plant integration formula of the runner: the exponential RK4 about the Jacobian at steady
#: motion (:func:`plant_linear_part`), exact on the electrical pole.
DEFAULT_METHOD = Method.EXP_RK4
#: Steps per 1 ms tick of :data:`DEFAULT_METHOD`: over the 25 s sine sweep its carriage position
#: stays within 0.1 encoder count (47.6 nm) of a Radau reference at rtol 1e-10
#: (``benchmarks/accuracy_stage.py``, ``docs/performance.md``, issue 9).
DEFAULT_SUBSTEPS = 2
#: Steps per tick of ``Method.RK4`` (the default before the exponential step): the fewest
#: whose error after a 24 V step is at most 1e-6 of each state's range against ``solve_ivp`` at
#: rtol 1e-12 (``docs/performance.md``, Code generation); explicit RK4 needs at least 4 for
#: stability (``h <= 2.78 L/R``).
RK4_SUBSTEPS = 8
#: Largest ``h * rate`` of the explicitly integrated remainder of the exponential step [-]:
#: :func:`plant_substeps` takes enough steps per tick that the fastest rate the linear part
#: leaves out (the friction's sticking band, ``Fs / v_reg`` over the reflected mass) is resolved.
EXPLICIT_RATE_STEP = 0.2
#: Carriage speed of the operating point whose Jacobian is the exponential step's linear part
#: [m/s] (steady motion: the viscous slope of the friction, not its steep sticking band).
LINEARISATION_SPEED = 0.01


class PlantStepper(Protocol):
    """What the runner needs from a backend: advance the state by one control period."""

    def step_list(self, x: list[float], u: list[float]) -> list[float]: ...


StepperFactory = Callable[[StageModel, float, int, StageParams], PlantStepper]


@functools.lru_cache(maxsize=8)
def _c_backend(friction: FrictionModel, exponent: float, wall_side: int | None,
               bridge: Any = None) -> Any:
    """The compiled backend of one stage *structure* (parameter values are passed at run time;
    generating the C source takes about a second, so it is done once per structure). It is
    built as a CPython extension (``build="api"``): its tick is called 1000 times a second, and
    cffi's ABI mode costs about 0.2 us more per call (``benchmarks/bench_coldstart.py``)."""
    system = (_compile(friction, exponent, wall_side) if bridge is None
              else _compile(friction, exponent, wall_side, bridge))
    return make_backend(system, Backend.C, fallback=False, build="api")


def plant_linear_part(model: StageModel, params: StageParams,
                      jacobian: Callable[[np.ndarray, np.ndarray], Any] | None = None
                      ) -> np.ndarray:
    """The linear part ``A`` [1/s] of the exponential plant step: the Jacobian of the stage at
    steady motion at :data:`LINEARISATION_SPEED` (current and load zero, no wall contact).

    It holds the electrical pole ``-R/L``, the back-EMF and torque couplings and the viscous
    slope of the friction; the friction's steep band around zero speed and the power-direction
    switches stay in the explicitly integrated remainder. ``jacobian(x, u)`` evaluates it
    (default the generated Python of :class:`~bondgraph.numeric.BoundModel`).

    Examples
    --------
    >>> from stages import CALIBRATED, build_stage
    >>> A = plant_linear_part(build_stage(CALIBRATED), CALIBRATED)
    >>> bool(abs(A[0, 0] + CALIBRATED.R / CALIBRATED.L) < 1e-6 * CALIBRATED.R / CALIBRATED.L)
    True
    """
    sysm = model.system
    x = model.initial_state(0.0)
    iw = sysm.state_index("motor.rotor.w")
    x[iw] = LINEARISATION_SPEED * params.Kg / (params.r_s * math.tan(params.lam))
    if jacobian is None:
        jacobian = _bound_model(model, params).jacobian
    return np.asarray(jacobian(x, np.zeros(len(sysm.input_names))), dtype=float)


def _bound_model(model: StageModel, params: StageParams) -> BoundModel:
    """The generated Python of ``model`` with ``params`` bound (its construction checks the
    parameters, about 2 ms: done once per model, obstruction and parameter set, not once per
    run; the obstruction is part of the key since ``StageModel`` does not compare it)."""
    try:
        return _bound_cached(model, model.obstruction, params)
    except TypeError:                  # an unhashable obstruction (a load given as an array)
        return BoundModel(model.system, model.parameter_values(params))


def plant_substeps(model: StageModel, params: StageParams, dt: float,
                   method: Method = DEFAULT_METHOD) -> int:
    """Steps per tick :func:`run_closed_loop` takes when ``substeps`` is not given.

    ``Method.RK4`` (and the other methods): :data:`RK4_SUBSTEPS`. The stick-slip realisation:
    :data:`DEFAULT_SUBSTEPS` (:func:`make_plant_stepper` turns them into RK4's 8). The
    exponential RK4: at least :data:`DEFAULT_SUBSTEPS`, and enough that ``h`` times the largest rate the linear
    part leaves to the explicit remainder (the spectral radius of the Jacobian at rest minus
    :func:`plant_linear_part`: the friction's sticking band, about 370 1/s on ``CALIBRATED``)
    is at most :data:`EXPLICIT_RATE_STEP`; a narrower band (smaller ``v_reg``) or a higher
    breakaway force takes more steps.

    Examples
    --------
    >>> from stages import CALIBRATED, build_stage
    >>> st = build_stage(CALIBRATED)
    >>> plant_substeps(st, CALIBRATED, 1e-3), plant_substeps(st, CALIBRATED, 1e-3, Method.RK4)
    (2, 8)
    >>> narrow = CALIBRATED.with_values({"v_reg": CALIBRATED.v_reg / 4})
    >>> plant_substeps(build_stage(narrow), narrow, 1e-3)
    8
    """
    if method is not Method.EXP_RK4:
        return RK4_SUBSTEPS              # the default of every method before the exponential
    if model.friction is FrictionModel.STICK_SLIP:
        return DEFAULT_SUBSTEPS          # make_plant_stepper runs RK4 with 4x as many
    J0 = np.asarray(_bound_model(model, params).jacobian(
        model.initial_state(0.0), np.zeros(len(model.system.input_names))), dtype=float)
    rate = float(np.max(np.abs(np.linalg.eigvals(J0 - plant_linear_part(model, params)))))
    return max(DEFAULT_SUBSTEPS, math.ceil(dt * rate / EXPLICIT_RATE_STEP - 1e-9))


@functools.lru_cache(maxsize=16)
def _bound_cached(model: StageModel, obstruction: Obstruction | None,
                  params: StageParams) -> BoundModel:
    return BoundModel(model.system, model.parameter_values(params))


def make_plant_stepper(model: StageModel, dt: float, substeps: int, params: StageParams, *,
                       backend: Backend = Backend.C, method: Method = DEFAULT_METHOD
                       ) -> PlantStepper:
    """The default fixed-step backend for ``model`` with the parameter set ``params``.

    Parameters
    ----------
    model : StageModel
        The compiled stage.
    dt : float
        Control period [s].
    substeps : int
        Integration steps per period (:data:`DEFAULT_SUBSTEPS` for the exponential RK4,
        :data:`RK4_SUBSTEPS` for RK4).
    params : StageParams
        Parameter values (applied without recompiling).
    backend : Backend
        ``Backend.C`` (default): the compiled ticker of :mod:`bondgraph.codegen`; if no C
        compiler is available, a :class:`~bondgraph.codegen.CodegenWarning` is issued and the
        Python :class:`~bondgraph.stepper.Stepper` is used. ``Backend.NUMPY``: the Python
        ``Stepper``. The stick-slip realisation always uses the Python
        :class:`~bondgraph.stickslip.StickSlipStepper` (RK4 between its events).
    method : Method
        ``Method.EXP_RK4`` (default, about :func:`plant_linear_part`) or ``Method.RK4`` (or
        another :class:`~bondgraph.stepper.Method`).

    Returns
    -------
    PlantStepper
        An object with ``step_list(x, u) -> x_next``.

    Examples
    --------
    >>> from stages import CALIBRATED, build_stage
    >>> st = build_stage(CALIBRATED)
    >>> x = make_plant_stepper(st, 1e-3, 2, CALIBRATED).step_list([0.0, 0.0, 0.0], [12.0, 0.0])
    >>> x[0] > 0                       # the current rises under 12 V
    True
    """
    if not isinstance(backend, Backend):
        raise StageSignalError(f"make_plant_stepper: backend must be a bondgraph.codegen.Backend "
                               f"(Backend.C or Backend.NUMPY), got {backend!r}")
    if not isinstance(method, Method):
        raise StageSignalError(f"make_plant_stepper: method must be a bondgraph.Method "
                               f"(Method.EXP_RK4 or Method.RK4), got {method!r}")
    values: Mapping[Any, float] = model.parameter_values(params)
    if model.friction is FrictionModel.STICK_SLIP:
        assert model.friction_input is not None
        # RK4 between the events: the exponential step's count is scaled to RK4's (2 -> 8)
        rk4_steps = substeps * (RK4_SUBSTEPS // DEFAULT_SUBSTEPS) if method is \
            Method.EXP_RK4 else substeps
        return StickSlipStepper(model.system, model.friction_input, model.velocity_output,
                                params.friction_law(), dt, rk4_steps, values)
    exp = method is Method.EXP_RK4
    if backend is Backend.C:
        if compiler_available():
            wall = model.obstruction.wall if model.obstruction is not None else None
            be = _c_backend(model.friction, model.params.friction_exponent,
                            None if wall is None else wall.side,
                            None if model.bridge.value == "averaged" else model.bridge)
            pv = model.system.parameter_vector(values)
            linear = plant_linear_part(model, params, lambda x, u: be.jacobian(x, u, pv)) \
                if exp else None
            return be.ticker(dt, substeps=substeps, method=method, p=pv, linear=linear)
        warnings.warn("make_plant_stepper: no C compiler found (install gcc or clang); the "
                      "stage runs on the pure-Python Stepper (same result, about 100x "
                      "slower)", CodegenWarning, stacklevel=3)
    linear = plant_linear_part(model, params) if exp else None
    return Stepper(model.system, dt, method, substeps, values, linear=linear)
