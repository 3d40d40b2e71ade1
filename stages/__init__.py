"""stages: a digital twin of an industrial linear stage, built on :mod:`bondgraph`.

Entry points: :func:`build_stage` (the model), :data:`TABLE2` / :data:`CALIBRATED` (parameter
sets), :class:`PDController` and :func:`run_closed_loop` (closed-loop simulation).
"""

from .errors import (StageError, StageModelError, StageParameterError, StageSignalError,
                     StageSimulationError)
from .params import CALIBRATED, TABLE2, ParamInfo, StageParams, load_params

__all__ = ["StageError", "StageModelError", "StageParameterError", "StageSignalError",
           "StageSimulationError", "CALIBRATED", "TABLE2", "ParamInfo", "StageParams",
           "load_params"]
