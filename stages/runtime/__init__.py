"""The runtime: the twin, the controllers and the supervisor coupled to a stage at 1 kHz, safely.

* interfaces (:mod:`.interfaces`): drive, encoder, current sense, clock, e-stop; a backend
  bundles them;
* backends: :func:`~.backends.sim.sim_backend` (the simulated stage, the default),
  :func:`~.backends.beaglebone.beaglebone_backend` (PWM, counter, GPIO and IIO sysfs of a
  BeagleBone driving a VNH5019), :func:`~.backends.serial.serial_backend` (a microcontroller over
  a framed serial protocol);
* the loop (:func:`~.loop.run_loop`), the safety layer (:mod:`.safety`), the crash-safe log
  (:class:`~.logwriter.LogWriter`) and the guard process (:mod:`.guard`).

See ``docs/runtime.md``.
"""

from .errors import HardwareError, LifecycleError, RuntimeConfigError
from .interfaces import (Backend, Clock, CurrentSense, Drive, EncoderInput, EncoderReading,
                         EStopInput, MonotonicClock, VirtualClock, WrapCounter)
from .logwriter import LogWriter
from .loop import JitterStats, LoopConfig, Progress, RunResult, make_safe, run_loop
from .safety import (Lifecycle, LifecycleState, SafeAction, SafetyLimits, SafetyMonitor,
                     Trigger)
from .twin import Twin, TwinState

__all__ = ["HardwareError", "LifecycleError", "RuntimeConfigError", "Backend", "Clock",
           "CurrentSense", "Drive", "EncoderInput", "EncoderReading", "EStopInput",
           "MonotonicClock", "VirtualClock", "WrapCounter", "LogWriter", "JitterStats",
           "LoopConfig", "Progress", "RunResult", "make_safe", "run_loop", "Lifecycle",
           "LifecycleState", "SafeAction", "SafetyLimits", "SafetyMonitor", "Trigger", "Twin",
           "TwinState"]
