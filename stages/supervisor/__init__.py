"""The digital-twin supervisor: residuals, detection, isolation, adaptation, mode switching.

* :mod:`.base`: the protocol the loop and the runtime rely on (:class:`Supervisor`,
  :class:`Verdict`, :class:`Mode`, :class:`FaultClass`, :class:`SupervisorEvent`);
* :mod:`.twin`: the twin's carriage force balance and the observer gains;
* :mod:`.kernel`: one tick as arithmetic (floats or numpy arrays), :mod:`.isolation` the
  signature table;
* :mod:`.supervisor`: :class:`TwinSupervisor` (one stage), :mod:`.batch`:
  :class:`BatchSupervisor` (many runs);
* :mod:`.config`: :class:`SupervisorConfig`, :func:`save_supervisor`, :func:`load_supervisor`;
* :mod:`.fitting`: :func:`fit_supervisor` (to a unit, from nominal logs);
* :mod:`.logio` / :mod:`.replay`: closed-loop logs with a reference column, :func:`detect`;
* :mod:`.baseline`: the paper's 50 Hz envelope scheme;
* :mod:`.batchsim`: many closed-loop runs with faults at once (the benchmark's engine).
"""

from .base import EventKind, FaultClass, Mode, Supervisor, SupervisorEvent, Verdict
from .batch import BatchSupervisor
from .config import (SupervisorConfig, SupervisorFileError, load_supervisor, save_supervisor)
from .fitting import fit_supervisor
from .logio import SupervisorLog, read_supervisor_log, write_supervisor_log
from .replay import Detection, detect
from .supervisor import TwinSupervisor
from .twin import TwinModel

__all__ = ["EventKind", "FaultClass", "Mode", "Supervisor", "SupervisorEvent", "Verdict",
           "BatchSupervisor", "SupervisorConfig", "SupervisorFileError", "load_supervisor",
           "save_supervisor", "fit_supervisor", "SupervisorLog", "read_supervisor_log",
           "write_supervisor_log", "Detection", "detect", "TwinSupervisor", "TwinModel"]
