"""The safety layer: lifecycle states, what trips a fault, and the safe state.

Lifecycle (as in ros2_control's hardware components and ODrive's axis states)::

    UNCONFIGURED --configure--> CONFIGURED --arm--> ARMED
          ARMED --fault(trigger)--> FAULTED --clear--> CONFIGURED --arm--> ARMED
          ARMED --disarm--> CONFIGURED

A fault *latches*: the outputs stay in the safe state until the fault is explicitly cleared and
the axis re-armed, even when its cause went away. The safe state is zero duty with the bridge
coasting (all switches off) or braking (motor shorted), as configured (:class:`SafeAction`).

:class:`SafetyMonitor` checks one tick's signals against :class:`SafetyLimits` and names the
first trigger that fired (:class:`Trigger`); it has explicit state (timers of the stall and
runaway checks, the overrun window).

Examples
--------
>>> life = Lifecycle().configure().arm()
>>> life.state.value
'armed'
>>> life = life.fault(Trigger.ESTOP, "e-stop pressed")
>>> life.state.value, life.armed
('faulted', False)
>>> life.clear().arm().state.value
'armed'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from .errors import LifecycleError, RuntimeConfigError

__all__ = ["LifecycleState", "Lifecycle", "Trigger", "SafeAction", "SafetyLimits",
           "SafetyMonitor", "MonitorState", "TickSignals", "TRIGGER_BITS"]


class LifecycleState(str, Enum):
    UNCONFIGURED = "unconfigured"
    CONFIGURED = "configured"
    ARMED = "armed"
    FAULTED = "faulted"


class Trigger(str, Enum):
    """What drove the outputs to the safe state."""

    EXCEPTION = "exception"              # any exception inside the loop
    IO_ERROR = "io_error"                # a device read or write failed
    DRIVER_FAULT = "driver_fault"        # the H-bridge's fault pin (VNH5019 EN/DIAG low)
    FOLLOWING_ERROR = "following_error"  # |reference - position| above its limit
    TRAVEL_LIMIT = "travel_limit"        # outside the soft travel limits (after homing)
    OVERCURRENT = "overcurrent"
    OVERSPEED = "overspeed"
    STALL = "stall"                      # full command, no motion, for too long
    RUNAWAY = "runaway"                  # moving fast against the command (sign error)
    ENCODER = "encoder"                  # implausible jump, lost or non-finite reading
    OVERRUNS = "overruns"                # too many missed deadlines
    WATCHDOG = "watchdog"                # no command reached the drive in time
    ESTOP = "estop"                      # emergency stop input
    SUPERVISOR = "supervisor"            # the twin supervisor asked for a stop


#: Bit of each trigger in the ``faults [-]`` log column.
TRIGGER_BITS: dict[Trigger, int] = {t: 1 << i for i, t in enumerate(Trigger)}


class SafeAction(str, Enum):
    """The safe state's bridge configuration (the duty is zero either way)."""

    COAST = "coast"   # all switches off: the motor spins down freely
    BRAKE = "brake"   # both low sides on: the motor is shorted (VNH5019 INA = INB = 0)


@dataclass(frozen=True)
class Lifecycle:
    """The axis lifecycle as an immutable value; transitions return a new value.

    Attributes
    ----------
    state : LifecycleState
    trigger : Trigger or None
        The latched fault (``FAULTED`` only).
    detail : str
        What happened, for the operator.
    t : float or None
        Time of the fault [s].
    """

    state: LifecycleState = LifecycleState.UNCONFIGURED
    trigger: Trigger | None = None
    detail: str = ""
    t: float | None = None

    @property
    def armed(self) -> bool:
        return self.state is LifecycleState.ARMED

    def configure(self) -> "Lifecycle":
        if self.state is not LifecycleState.UNCONFIGURED:
            raise LifecycleError(f"configure: the axis is {self.state.value}, not unconfigured")
        return Lifecycle(LifecycleState.CONFIGURED)

    def arm(self) -> "Lifecycle":
        if self.state is LifecycleState.FAULTED:
            what = self.trigger.value if self.trigger is not None else "?"
            raise LifecycleError(f"arm: the axis is faulted ({what}: {self.detail}); clear() "
                                 "the fault first")
        if self.state is LifecycleState.UNCONFIGURED:
            raise LifecycleError("arm: the axis is unconfigured; configure() it first")
        return Lifecycle(LifecycleState.ARMED)

    def disarm(self) -> "Lifecycle":
        if self.state is LifecycleState.FAULTED:
            return self
        return Lifecycle(LifecycleState.CONFIGURED if self.state is not
                         LifecycleState.UNCONFIGURED else LifecycleState.UNCONFIGURED)

    def fault(self, trigger: Trigger, detail: str = "", t: float | None = None) -> "Lifecycle":
        """Latch a fault (the first one stays: later triggers do not overwrite it)."""
        if self.state is LifecycleState.FAULTED:
            return self
        return Lifecycle(LifecycleState.FAULTED, trigger, detail, t)

    def clear(self) -> "Lifecycle":
        """Clear a latched fault: back to ``CONFIGURED`` (arm again to drive)."""
        if self.state is not LifecycleState.FAULTED:
            raise LifecycleError(f"clear: the axis is {self.state.value}, there is no fault to "
                                 "clear")
        return Lifecycle(LifecycleState.CONFIGURED)


def _positive(name: str, v: float | None, unit: str) -> None:
    if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool)
                              and math.isfinite(v) and v > 0):
        raise RuntimeConfigError(f"SafetyLimits: {name} must be a positive number [{unit}] or "
                                 f"None (check off), got {v!r}")


@dataclass(frozen=True)
class SafetyLimits:
    """Limits checked every tick; ``None`` switches a check off.

    Parameters
    ----------
    following_error : float or None
        Largest ``|reference - position|`` [m] (default 3 mm).
    travel : tuple of float or None
        Soft travel limits ``(min, max)`` [m], enforced only when the backend is homed.
    max_current : float or None
        Over-current limit on ``|i|`` [A] (default 12 A; needs a current sense).
    max_speed : float or None
        Overspeed limit on the carriage speed [m/s] (default 25 mm/s; the stage reaches
        about 12 mm/s at 24 V).
    stall_voltage, stall_speed, stall_time : float or None
        Stall: ``|command| >= stall_voltage`` [V] with ``|speed| < stall_speed`` [m/s] for
        longer than ``stall_time`` [s] (default 21.6 V, 0.2 mm/s, 1 s).
    runaway_speed, runaway_time : float or None
        Runaway: moving faster than ``runaway_speed`` [m/s] against a command of more than
        ``runaway_voltage`` [V] for longer than ``runaway_time`` [s] (defaults 6 mm/s, 6 V,
        0.15 s): a motor or encoder wired with the wrong sign.
    max_overruns : int
        Missed deadlines allowed within ``overrun_window`` ticks (default 50 in 1000).
    watchdog : float or None
        Longest gap between two commands reaching the drive [s] (default 20 ms).
    """

    following_error: float | None = 3e-3
    travel: tuple[float, float] | None = None
    max_current: float | None = 12.0
    max_speed: float | None = 25e-3
    stall_voltage: float | None = 21.6
    stall_speed: float = 0.2e-3
    stall_time: float = 1.0
    runaway_speed: float | None = 6e-3
    runaway_voltage: float = 6.0
    runaway_time: float = 0.15
    max_overruns: int = 50
    overrun_window: int = 1000
    watchdog: float | None = 20e-3

    def __post_init__(self) -> None:
        for name, unit in (("following_error", "m"), ("max_current", "A"), ("max_speed", "m/s"),
                           ("stall_voltage", "V"), ("runaway_speed", "m/s"), ("watchdog", "s")):
            _positive(name, getattr(self, name), unit)
        for name, unit in (("stall_speed", "m/s"), ("stall_time", "s"),
                           ("runaway_voltage", "V"), ("runaway_time", "s")):
            _positive(name, getattr(self, name), unit)
        if self.travel is not None:
            lo, hi = self.travel
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise RuntimeConfigError(f"SafetyLimits: travel must be (min, max) [m] with "
                                         f"min < max, got {self.travel!r}")
        for name in ("max_overruns", "overrun_window"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name == "max_overruns"
                                                                        else 1):
                raise RuntimeConfigError(f"SafetyLimits: {name} must be a non-negative integer "
                                         f"[ticks], got {v!r}")


@dataclass(frozen=True)
class TickSignals:
    """What the monitor looks at in one tick (SI units)."""

    t: float
    position: float
    reference: float
    speed: float
    command: float
    current: float | None = None
    driver_fault: str | None = None
    encoder_fault: str | None = None
    estop: bool = False
    overruns_in_window: int = 0
    command_gap: float = 0.0


@dataclass(frozen=True)
class MonitorState:
    """Timers of the stall and runaway checks: since when the condition holds [s]."""

    stall_since: float | None = None
    runaway_since: float | None = None


@dataclass(frozen=True)
class SafetyMonitor:
    """Checks :class:`TickSignals` against :class:`SafetyLimits`.

    Examples
    --------
    >>> mon = SafetyMonitor(SafetyLimits(following_error=1e-3))
    >>> s = mon.init()
    >>> sig = TickSignals(t=0.0, position=0.0, reference=2e-3, speed=0.0, command=0.0)
    >>> trig, detail, s = mon.check(s, sig, homed=False)
    >>> trig.value
    'following_error'
    """

    limits: SafetyLimits = SafetyLimits()

    def init(self) -> MonitorState:
        return MonitorState()

    def check(self, state: MonitorState, s: TickSignals, *, homed: bool
              ) -> tuple[Trigger | None, str, MonitorState]:
        """The first trigger that fires at this tick (``None`` if all is well), its detail and
        the new state."""
        lim = self.limits
        if s.estop:
            return Trigger.ESTOP, "e-stop input active", state
        if s.driver_fault is not None:
            return Trigger.DRIVER_FAULT, s.driver_fault, state
        if s.encoder_fault is not None:
            return Trigger.ENCODER, s.encoder_fault, state
        if not (math.isfinite(s.position) and math.isfinite(s.speed)):
            return Trigger.ENCODER, f"non-finite position {s.position!r} m", state
        if lim.watchdog is not None and s.command_gap > lim.watchdog:
            return (Trigger.WATCHDOG, f"{s.command_gap * 1e3:.1f} ms since the last command "
                    f"(limit {lim.watchdog * 1e3:.1f} ms)", state)
        if s.overruns_in_window > lim.max_overruns:
            return (Trigger.OVERRUNS, f"{s.overruns_in_window} missed deadlines in the last "
                    f"{lim.overrun_window} ticks (limit {lim.max_overruns})", state)
        err = s.reference - s.position
        if lim.following_error is not None and abs(err) > lim.following_error:
            return (Trigger.FOLLOWING_ERROR, f"following error {err * 1e3:+.3f} mm beyond "
                    f"{lim.following_error * 1e3:.3f} mm", state)
        if homed and lim.travel is not None and not lim.travel[0] <= s.position <= lim.travel[1]:
            return (Trigger.TRAVEL_LIMIT, f"position {s.position * 1e3:.3f} mm outside the soft "
                    f"limits [{lim.travel[0] * 1e3:.3f}, {lim.travel[1] * 1e3:.3f}] mm", state)
        if lim.max_current is not None and s.current is not None:
            if not math.isfinite(s.current) or abs(s.current) > lim.max_current:
                return (Trigger.OVERCURRENT, f"current {s.current:.2f} A beyond "
                        f"{lim.max_current:.2f} A", state)
        if lim.max_speed is not None and abs(s.speed) > lim.max_speed:
            return (Trigger.OVERSPEED, f"speed {s.speed * 1e3:+.2f} mm/s beyond "
                    f"{lim.max_speed * 1e3:.2f} mm/s", state)
        stall_since, run_since = state.stall_since, state.runaway_since
        if lim.stall_voltage is not None and abs(s.command) >= lim.stall_voltage \
                and abs(s.speed) < lim.stall_speed:
            stall_since = s.t if stall_since is None else stall_since
            if s.t - stall_since > lim.stall_time:
                return (Trigger.STALL, f"{s.command:+.1f} V for {s.t - stall_since:.2f} s with "
                        f"the carriage at {s.speed * 1e3:+.3f} mm/s", MonitorState(stall_since,
                                                                                  run_since))
        else:
            stall_since = None
        if lim.runaway_speed is not None and abs(s.speed) > lim.runaway_speed \
                and abs(s.command) > lim.runaway_voltage and s.speed * s.command < 0:
            run_since = s.t if run_since is None else run_since
            if s.t - run_since > lim.runaway_time:
                return (Trigger.RUNAWAY, f"moving at {s.speed * 1e3:+.2f} mm/s against "
                        f"{s.command:+.1f} V for {s.t - run_since:.3f} s (motor or encoder sign?)",
                        MonitorState(stall_since, run_since))
        else:
            run_since = None
        if stall_since is state.stall_since and run_since is state.runaway_since:
            return None, "", state
        return None, "", MonitorState(stall_since, run_since)
