"""What the twin supervisor promises to the closed loop and to the runtime.

Every control tick the loop hands the supervisor what it measured and what it commanded::

    state = supervisor.init()
    verdict, state = supervisor.step(state, t, measurement, reference, applied)

``applied`` is the H-bridge voltage [V] that was applied over the interval that ended at ``t``
(the one that produced ``measurement``). The :class:`Verdict` says which controller mode the loop
should run (``stiff``, ``soft`` or ``stop`` = safe state), the events raised at this tick
(detection, isolation, clear, switch, adaptation) and the current residual values by name.

Fault classes are the strings of :class:`FaultClass`; they are also the ``"class"`` field of the
``stage-twin supervisor detect`` JSON lines.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Mapping, Protocol, runtime_checkable

from ..control.base import Measurement

__all__ = ["FaultClass", "Mode", "EventKind", "SupervisorEvent", "Verdict", "Supervisor"]


class FaultClass(str, Enum):
    """What went wrong (the isolation result)."""

    OBSTRUCTION = "obstruction"   # a wall or hard stop in the carriage's way
    LOAD = "load"                 # an added load force
    FRICTION = "friction"         # friction increase (sudden or drift)
    ENCODER = "encoder"           # lost counts, spikes, stuck counter
    SUPPLY = "supply"             # supply voltage sag
    DRIVER = "driver"             # one H-bridge direction (or the whole bridge) failing
    UNKNOWN = "unknown"


class Mode(str, Enum):
    """Controller mode the supervisor asks for."""

    STIFF = "stiff"
    SOFT = "soft"
    STOP = "stop"                 # safe state: zero duty, latched until cleared


class EventKind(str, Enum):
    """Kinds of supervisor events."""

    DETECTION = "detection"       # a residual crossed its threshold
    ISOLATION = "isolation"       # the fault class was decided
    CLEAR = "clear"               # the fault is gone (hysteresis passed)
    SWITCH = "switch"             # the requested mode changed
    ADAPT = "adapt"               # the twin's parameters were updated


@dataclass(frozen=True)
class SupervisorEvent:
    """One supervisor event.

    Attributes
    ----------
    t : float
        Time of the event [s].
    kind : EventKind
    fault : FaultClass or None
        The fault class, when known.
    detail : str
        Human-readable detail (which residual, its value and threshold).
    """

    t: float
    kind: EventKind
    fault: FaultClass | None = None
    detail: str = ""


@dataclass(frozen=True)
class Verdict:
    """What the supervisor decided at one tick."""

    mode: Mode
    events: tuple[SupervisorEvent, ...] = ()
    residuals: Mapping[str, float] = field(default_factory=dict)


@runtime_checkable
class Supervisor(Protocol):
    """A twin supervisor with explicit state, stepped at the control rate."""

    @property
    def dt(self) -> float:
        """Sample time [s] (a read-only attribute: frozen dataclasses conform)."""
        ...

    def init(self) -> Any:
        """The state before the first tick."""
        ...

    def step(self, state: Any, t: float, measurement: Measurement, reference: float,
             applied: float) -> tuple[Verdict, Any]:
        """One tick: the verdict and the new state.

        ``applied`` is the voltage [V] the drive was commanded to hold over the tick that
        ended at ``t`` (set at the previous tick, clipped at the supply). A bridge fault (a
        supply sag, a failed direction) is not in it: finding one is the supervisor's job.
        """
        ...
