"""stages: a digital twin of an industrial linear stage, built on :mod:`bondgraph`.

Entry points: :func:`build_stage` (the model, :class:`StageModel`), :data:`TABLE2` /
:data:`CALIBRATED` (parameter sets, :class:`StageParams`), :class:`PDController` and
:func:`run_closed_loop` (closed-loop simulation), :func:`closed_loop_study` (sweeps and Monte
Carlo over it), :class:`Obstruction` (wall, load, friction
change), :class:`Encoder` (counts) and :class:`PWM` (the switched H-bridge, optional).

Examples
--------
>>> from stages import CALIBRATED, build_stage, PDController, run_closed_loop   # doctest: +SKIP
>>> res = run_closed_loop(build_stage(CALIBRATED), 1e-3, 0.5, PDController(kp=1e5))  # doctest: +SKIP
"""

from bondgraph._version import __version__

from .control import PAPER_K, Controller, Measurement, PDController, PDState
from .encoder import Encoder
from .errors import (StageError, StageModelError, StageParameterError, StageSignalError,
                     StageSimulationError)
from .model import FrictionModel, HBridge, StageModel, build_stage
from .obstruction import FrictionChange, Obstruction, Wall
from .params import CALIBRATED, TABLE2, ParamInfo, StageParams, load_params
from .pwm import PWM, PWMMode, PWMRun, run_pwm
from .sim import ClosedLoopResult, StepMetrics, make_plant_stepper, run_closed_loop
from .study import ClosedLoopStudy, closed_loop_study

__all__ = ["StageError", "StageModelError", "StageParameterError", "StageSignalError",
           "StageSimulationError", "CALIBRATED", "TABLE2", "ParamInfo", "StageParams",
           "load_params", "Encoder", "FrictionModel", "HBridge", "StageModel", "build_stage",
           "FrictionChange", "Obstruction", "Wall", "PAPER_K", "Controller", "Measurement",
           "PDController", "PDState",
           "ClosedLoopResult", "StepMetrics", "make_plant_stepper", "run_closed_loop", "PWM",
           "PWMMode", "PWMRun", "run_pwm", "ClosedLoopStudy", "closed_loop_study", "__version__"]
