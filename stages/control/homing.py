"""Homing: creep slowly until a hard stop (or the encoder index), zero the position there.

A small state machine with explicit state (:class:`HomingState`):

1. ``SEEK``: a PD follows a creeping set-point ``x_0 + direction * speed * (t - t_0)`` from
   where the carriage started, with the voltage limited to ``seek_voltage`` (so it pushes a
   hard stop gently). With ``use_index`` the first crossing of an encoder index (a multiple of
   ``counts_per_rev`` counts, the once-per-revolution Z pulse) is home; otherwise a **hard
   stop** is home: the carriage has moved less than ``stall_distance`` (default a fifth of
   what the set-point moves in ``stall_time``) for ``stall_time`` while seeking (a carriage
   pressed on a stiff stop still creeps by micrometres as the contact loads up).
2. ``BACKOFF``: the home position (the counts there) becomes the zero; the PD moves the
   carriage ``backoff`` away from it (opposite to ``direction``) and holds.

The reference passed to :meth:`Homing.step` is ignored (homing makes its own). After homing,
:meth:`Homing.homed_position` converts a measurement to the homed frame
(``position - zero``).

Velocity estimate: as :class:`~stages.control.PDController` (backward difference of the
error); the stall detector looks at the raw counts.

Examples
--------
>>> h = Homing(direction=-1)
>>> h.init().phase
'seek'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..errors import StageSignalError
from .base import Measurement, check_timing
from .pd import PDController, PDState

__all__ = ["Homing", "HomingState"]


class HomingState(NamedTuple):
    """Memory of the homing sequence.

    Attributes
    ----------
    phase : str
        ``"seek"`` or ``"backoff"`` (homed).
    t_start, x_start : float or None
        Time [s] and position [m] where the seek started.
    last_counts : int or None
        The counts at the previous tick.
    x_ref, t_ref : float
        Position [m] and time [s] of the last move by more than the stall distance.
    zero : float or None
        The home position in the counter's frame [m] (set once homed).
    pd : PDState
        The inner PD's state.
    """

    phase: str = "seek"
    t_start: float | None = None
    x_start: float | None = None
    last_counts: int | None = None
    x_ref: float = 0.0
    t_ref: float = 0.0
    zero: float | None = None
    pd: PDState = PDState()


@dataclass(frozen=True)
class Homing:
    """Home the stage on a hard stop or on the encoder index.

    Parameters
    ----------
    direction : int
        +1 or -1: the direction of the seek.
    speed : float
        Seek speed [m/s] (default 0.5 mm/s).
    seek_voltage : float
        Voltage limit while seeking [V] (default 8 V: enough to break the calibrated friction
        away, 1/3 of the supply against the stop).
    stall_time : float
        Moving less than ``stall_distance`` for this long means the stop is reached [s]
        (default 50 ms).
    stall_distance : float, optional
        [m]; default ``0.2 * speed * stall_time``.
    use_index : bool
        Home on the index pulse instead of a hard stop.
    counts_per_rev : int
        Counts between index pulses (2000 for 500 PPR x4).
    backoff : float
        Distance to move back from home after homing [m] (>= 0).
    kp, kd : float
        The inner PD's gains [V/m], [V*s/m] (default the stiff preset's).
    dt, v_max : float
        Sample time [s] and saturation after homing [V].
    """

    direction: int = -1
    speed: float = 0.5e-3
    seek_voltage: float = 8.0
    stall_time: float = 0.05
    stall_distance: float | None = None
    use_index: bool = False
    counts_per_rev: int = 2000
    backoff: float = 0.2e-3
    kp: float = 1e5
    kd: float = 3800.0
    dt: float = 1e-3
    v_max: float = 24.0

    def __post_init__(self) -> None:
        if self.direction not in (1, -1) or isinstance(self.direction, bool):
            raise StageSignalError(f"Homing: direction must be +1 or -1, got {self.direction!r}")
        for role, v, unit in (("speed", self.speed, "m/s"), ("seek_voltage", self.seek_voltage,
                                                               "V"),
                              ("stall_time", self.stall_time, "s")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise StageSignalError(f"Homing: {role} must be a positive number [{unit}], "
                                       f"got {v!r}")
        if self.stall_distance is not None and not (math.isfinite(self.stall_distance)
                                                    and self.stall_distance > 0):
            raise StageSignalError(f"Homing: stall_distance must be a positive number [m], got "
                                   f"{self.stall_distance!r}")
        if not (math.isfinite(self.backoff) and self.backoff >= 0):
            raise StageSignalError(f"Homing: backoff must be >= 0 [m], got {self.backoff!r}")
        if isinstance(self.counts_per_rev, bool) or not isinstance(self.counts_per_rev, int) \
                or self.counts_per_rev < 1:
            raise StageSignalError(f"Homing: counts_per_rev must be a positive integer, got "
                                   f"{self.counts_per_rev!r}")
        check_timing("Homing", self.dt, self.v_max)

    def _pd(self, v_max: float) -> PDController:
        return PDController(kp=self.kp, kd=self.kd, dt=self.dt, v_max=v_max, delay_samples=0)

    def init(self) -> HomingState:
        """Seeking, nothing seen yet."""
        return HomingState()

    def homed(self, state: HomingState) -> bool:
        """True once home was found."""
        return state.zero is not None

    def homed_position(self, state: HomingState, measurement: Measurement) -> float:
        """The measured position in the homed frame [m] (``position - zero``)."""
        if state.zero is None:
            raise StageSignalError("Homing.homed_position: not homed yet; run the homing "
                                   "sequence until Homing.homed(state) is True")
        return measurement.position - state.zero

    def step(self, state: HomingState, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, HomingState]:
        """One tick of the sequence: the voltage [V] and the new state."""
        c, x = measurement.counts, measurement.position
        if state.phase == "seek":
            first = state.t_start is None
            t0 = t if first else state.t_start
            x0 = x if first else state.x_start
            last = c if state.last_counts is None else state.last_counts
            tol = (0.2 * self.speed * self.stall_time if self.stall_distance is None
                   else self.stall_distance)
            x_ref, t_ref = (x, t) if first or abs(x - state.x_ref) > tol else (
                state.x_ref, state.t_ref)
            home, zero = False, 0.0
            if self.use_index:
                home = c // self.counts_per_rev != last // self.counts_per_rev
                if home:       # the index edge between the previous and this reading
                    zc = max(c, last) // self.counts_per_rev * self.counts_per_rev
                    zero = x * zc / c if c else 0.0
            elif t - t_ref >= self.stall_time - 1e-12:
                home, zero = True, x
            if not home:
                target = x0 + self.direction * self.speed * (t - t0)  # type: ignore[operator]
                u, pd = self._pd(self.seek_voltage).step(state.pd, t, measurement, target)
                return u, HomingState("seek", t0, x0, c, x_ref, t_ref, None, pd)
            state = HomingState("backoff", t0, x0, c, x, t, zero, PDState())
        assert state.zero is not None
        target = state.zero - self.direction * self.backoff
        u, pd = self._pd(self.v_max).step(state.pd, t, measurement, target)
        return u, state._replace(pd=pd)
