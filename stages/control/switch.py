"""Bumpless switching between controllers, keyed by the supervisor's :class:`Mode`.

:class:`ModeSwitch` holds one controller per mode (``stiff``, ``soft``, ...) and runs the one of
the current mode. A switch happens at a scheduled time or on request (:meth:`ModeSwitch.request`,
which :func:`stages.sim.run_closed_loop` calls when a supervisor's verdict asks for another
mode). It is *bumpless*: the new controller takes over the old one's memory
(:class:`~stages.control.base.Handover`: the previous error, the previous reference, the last
command, the voltages already in the delay line), so its first output is what its own law
demands from the same history: a PD's derivative continues instead of restarting, the voltage
in flight is still applied, a PID's integral is initialised to continue the last command.

``Mode.STOP`` is built in: zero volts from the tick it is requested, latched (later requests for
other modes are ignored) until :meth:`ModeSwitch.clear_stop`.

Examples
--------
>>> from stages.control import Measurement, PDController
>>> from stages.supervisor import Mode
>>> sw = ModeSwitch.of({Mode.STIFF: PDController.stiff(delay_samples=0),
...                     Mode.SOFT: PDController.soft(delay_samples=0)}, schedule=((0.002, Mode.SOFT),))
>>> s = sw.init()
>>> out = []
>>> for k, x in enumerate((0.0, 1e-7, 2e-7)):
...     u, s = sw.step(s, k * 1e-3, Measurement(k * 1e-3, 0, x), 1e-4)
...     out.append(round(u, 3))
>>> out, s.mode.value     # stiff: 10, 9.99 - 0.38; soft: 4.99 - 0.19 (the derivative continues)
([10.0, 9.61, 4.8], 'soft')
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, NamedTuple

from ..errors import StageSignalError
from .base import Controller, Handover, Measurement

if TYPE_CHECKING:  # pragma: no cover
    from ..supervisor.base import Mode

__all__ = ["ModeSwitch", "SwitchState"]


def _mode_type() -> Any:
    from ..supervisor.base import Mode   # lazily: the supervisor package builds on control
    return Mode


class SwitchState(NamedTuple):
    """Memory of a :class:`ModeSwitch`.

    Attributes
    ----------
    mode : Mode
        The current mode.
    inner : Any
        The state of the current mode's controller.
    last : float
        The last voltage output [V].
    next_event : int
        Index of the next scheduled switch.
    """

    mode: "Mode"
    inner: Any
    last: float = 0.0
    next_event: int = 0


@dataclass(frozen=True)
class ModeSwitch:
    """Several controllers, one per mode, switched bumplessly.

    Build with :meth:`of`. ``dt`` and ``v_max`` are those of the controllers (which must agree
    on ``dt``; ``v_max`` is the largest).

    Parameters
    ----------
    controllers : tuple of (Mode, Controller)
        The controller of each mode (``Mode.STOP`` needs none: it is zero volts).
    initial : Mode
        The mode at the start (default the first given).
    schedule : tuple of (float, Mode)
        Switches at given times [s], in time order.
    """

    controllers: tuple[tuple["Mode", Controller], ...]
    initial: "Mode | None" = None
    schedule: tuple[tuple[float, "Mode"], ...] = ()
    dt: float = dataclasses.field(init=False)
    v_max: float = dataclasses.field(init=False)

    def __post_init__(self) -> None:
        mode_t = _mode_type()
        pairs = tuple(self.controllers)
        if not pairs:
            raise StageSignalError("ModeSwitch: give at least one controller, e.g. "
                                   "{Mode.STIFF: PDController.stiff(), Mode.SOFT: "
                                   "PDController.soft()}")
        for m, c in pairs:
            if not isinstance(m, mode_t):
                raise StageSignalError(f"ModeSwitch: keys must be stages.supervisor.Mode "
                                       f"values, got {m!r}")
            if m is mode_t.STOP:
                raise StageSignalError("ModeSwitch: Mode.STOP is built in (zero volts, "
                                       "latched); give controllers for the other modes only")
            if not isinstance(c, Controller):
                raise StageSignalError(f"ModeSwitch: the controller of {m.value!r} must follow "
                                       f"the Controller protocol (dt, v_max, init, step), got "
                                       f"{type(c).__name__}")
        dts = {float(c.dt) for _, c in pairs}
        if len(dts) > 1:
            raise StageSignalError(f"ModeSwitch: the controllers' sample times differ "
                                   f"({sorted(dts)} s); give them one dt")
        initial = pairs[0][0] if self.initial is None else self.initial
        modes = [m for m, _ in pairs]
        if initial not in modes:
            raise StageSignalError(f"ModeSwitch: initial mode {initial!r} has no controller; "
                                   f"modes: {', '.join(m.value for m in modes)}")
        times = [float(t) for t, _ in self.schedule]
        if times != sorted(times):
            raise StageSignalError("ModeSwitch: the schedule must be in time order")
        for _, m in self.schedule:
            if m not in modes and m is not mode_t.STOP:
                raise StageSignalError(f"ModeSwitch: scheduled mode {m!r} has no controller")
        object.__setattr__(self, "controllers", pairs)
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "schedule", tuple((float(t), m) for t, m in self.schedule))
        object.__setattr__(self, "dt", dts.pop())
        object.__setattr__(self, "v_max", max(float(c.v_max) for _, c in pairs))

    @classmethod
    def of(cls, controllers: Mapping["Mode", Controller], *, initial: "Mode | None" = None,
           schedule: tuple[tuple[float, "Mode"], ...] = ()) -> "ModeSwitch":
        """A switch from a mapping ``{Mode: controller}``."""
        if not isinstance(controllers, Mapping):
            raise StageSignalError(f"ModeSwitch.of: controllers must be a mapping {{Mode: "
                                   f"controller}}, got {type(controllers).__name__}")
        return cls(tuple(controllers.items()), initial, tuple(schedule))

    @property
    def modes(self) -> tuple["Mode", ...]:
        """The modes with a controller."""
        return tuple(m for m, _ in self.controllers)

    def controller(self, mode: "Mode") -> Controller:
        """The controller of ``mode``."""
        for m, c in self.controllers:
            if m is mode:
                return c
        raise StageSignalError(f"ModeSwitch: no controller for mode {getattr(mode, 'value', mode)!r}; "
                               f"modes: {', '.join(m.value for m in self.modes)} (add one, e.g. "
                               "Mode.SOFT: PDController.soft())")

    def init(self) -> SwitchState:
        """The initial mode's controller, from its own :meth:`init`."""
        return SwitchState(self.initial, self.controller(self.initial).init(), 0.0, 0)  # type: ignore[arg-type]

    def request(self, state: SwitchState, mode: "Mode") -> SwitchState:
        """Switch to ``mode`` now (bumpless); no change when already there or stopped."""
        stop = _mode_type().STOP
        if mode is state.mode or state.mode is stop:
            return state
        if mode is stop:
            return SwitchState(stop, None, 0.0, state.next_event)
        old = self.controller(state.mode)
        new = self.controller(mode)
        hand = getattr(old, "handover", None)
        h = hand(state.inner) if hand is not None else Handover(last_command=state.last)
        if not h.pending:
            h = dataclasses.replace(h, last_command=state.last)
        resume = getattr(new, "resume", None)
        inner = resume(h) if resume is not None else new.init()
        return SwitchState(mode, inner, state.last, state.next_event)

    def clear_stop(self, state: SwitchState, mode: "Mode | None" = None) -> SwitchState:
        """Leave a latched stop into ``mode`` (default the initial mode), from a fresh state."""
        if state.mode is not _mode_type().STOP:
            return state
        m = self.initial if mode is None else mode
        return SwitchState(m, self.controller(m).init(), 0.0, state.next_event)  # type: ignore[arg-type]

    def step(self, state: SwitchState, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, SwitchState]:
        """One tick: the scheduled switches due at ``t``, then the current controller."""
        sched = self.schedule
        k = state.next_event
        while k < len(sched) and t >= sched[k][0] - 1e-9:
            state = self.request(state, sched[k][1])._replace(next_event=k + 1)
            k += 1
        if state.mode is _mode_type().STOP:
            return 0.0, state
        u, inner = self.controller(state.mode).step(state.inner, t, measurement, reference)
        return u, SwitchState(state.mode, inner, u, k)
