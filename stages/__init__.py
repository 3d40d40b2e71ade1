"""stages: a digital twin of an industrial linear stage, built on :mod:`bondgraph`.

Entry points: :func:`build_stage` (the model, :class:`StageModel`), :data:`TABLE2` /
:data:`CALIBRATED` (parameter sets, :class:`StageParams`), the controllers of
:mod:`stages.control` and :func:`run_closed_loop` (the one closed-loop runner, with the faults of
:mod:`stages.faults`), :func:`closed_loop_study` (sweeps and Monte
Carlo over it), :class:`Obstruction` (wall, load, friction
change), :class:`Encoder` (counts) and :class:`PWM` (the switched H-bridge, optional).

Examples
--------
>>> from stages import CALIBRATED, build_stage, PDController, run_closed_loop
>>> res = run_closed_loop(build_stage(CALIBRATED), 1e-3, 0.5, PDController.stiff())
>>> err = 1e-3 - float(res.position[-1])   # the PD holds 1.84 V of Coulomb friction: 18 um
>>> bool(0 < err < 25e-6)
True

The public names are loaded on first use (PEP 562, as in :mod:`bondgraph`): ``import
stages.model`` does not import the runner, the studies or the controllers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from bondgraph._lazy import lazy_attributes
from bondgraph._version import __version__

# public name -> the submodule that defines it
_WHERE: dict[str, str] = {
    **dict.fromkeys(("PAPER_K", "Controller", "FeedforwardPD", "Homing", "Measurement",
                     "ModeSwitch", "OpenLoop", "PDController", "PDState", "PIDController"),
                    "control"),
    "Encoder": "encoder",
    **dict.fromkeys(("StageError", "StageModelError", "StageParameterError", "StageSignalError",
                     "StageSimulationError"), "errors"),
    **dict.fromkeys(("FrictionModel", "HBridge", "StageModel", "build_stage"), "model"),
    **dict.fromkeys(("FrictionChange", "Obstruction", "Wall"), "obstruction"),
    **dict.fromkeys(("CALIBRATED", "TABLE2", "ParamInfo", "StageParams", "load_params"),
                    "params"),
    **dict.fromkeys(("PWM", "PWMMode", "PWMRun", "run_pwm"), "pwm"),
    **dict.fromkeys(("ClosedLoopResult", "StepMetrics", "step_metrics"), "results"),
    **dict.fromkeys(("make_plant_stepper", "run_closed_loop"), "sim"),
    **dict.fromkeys(("ClosedLoopStudy", "closed_loop_study"), "study"),
}

__all__ = ["StageError", "StageModelError", "StageParameterError", "StageSignalError",
           "StageSimulationError", "CALIBRATED", "TABLE2", "ParamInfo", "StageParams",
           "load_params", "Encoder", "FrictionModel", "HBridge", "StageModel", "build_stage",
           "FrictionChange", "Obstruction", "Wall", "PAPER_K", "Controller", "Measurement",
           "PDController", "PDState", "PIDController", "FeedforwardPD", "OpenLoop", "Homing",
           "ModeSwitch", "ClosedLoopResult", "StepMetrics", "step_metrics",
           "make_plant_stepper", "run_closed_loop", "PWM", "PWMMode", "PWMRun", "run_pwm",
           "ClosedLoopStudy", "closed_loop_study", "__version__"]

if TYPE_CHECKING:  # pragma: no cover - what the names are, for type checkers
    from .control import (PAPER_K, Controller, FeedforwardPD, Homing, Measurement, ModeSwitch,
                          OpenLoop, PDController, PDState, PIDController)
    from .encoder import Encoder
    from .errors import (StageError, StageModelError, StageParameterError, StageSignalError,
                         StageSimulationError)
    from .model import FrictionModel, HBridge, StageModel, build_stage
    from .obstruction import FrictionChange, Obstruction, Wall
    from .params import CALIBRATED, TABLE2, ParamInfo, StageParams, load_params
    from .pwm import PWM, PWMMode, PWMRun, run_pwm
    from .results import ClosedLoopResult, StepMetrics, step_metrics
    from .sim import make_plant_stepper, run_closed_loop
    from .study import ClosedLoopStudy, closed_loop_study


__getattr__, __dir__ = lazy_attributes(__name__, _WHERE, globals())
