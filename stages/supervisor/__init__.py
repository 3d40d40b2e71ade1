"""The digital-twin supervisor: residuals, detection, isolation, adaptation, mode switching."""

from .base import EventKind, FaultClass, Mode, Supervisor, SupervisorEvent, Verdict

__all__ = ["EventKind", "FaultClass", "Mode", "Supervisor", "SupervisorEvent", "Verdict"]
