"""The small interfaces a runtime backend provides: drive, encoder, current sense, clock, e-stop.

A backend (:class:`Backend`) bundles them; the loop (:func:`stages.runtime.loop.run_loop`) only
talks to these interfaces, so the same loop runs the simulated stage, a BeagleBone's sysfs and a
microcontroller over a serial link.

* :class:`Drive`: the H-bridge. A signed duty ``d`` in ``[-1, 1]`` (or a voltage ``d *
  v_supply`` [V]), coast (all switches off), brake (motor terminals shorted), the driver's fault
  pin.
* :class:`EncoderInput`: the position in counts, signed and unbounded (the wraparound of a
  hardware counter already removed by :class:`WrapCounter`), with the time of the reading.
* :class:`CurrentSense`: the motor current [A] (optional).
* :class:`Clock`: monotonic time [s] and an absolute-deadline sleep.

Examples
--------
>>> wc = WrapCounter(bits=32, max_jump=1000)
>>> s = wc.start(2**32 - 2)            # the raw counter just below its wrap
>>> counts, jump, s = wc.update(s, 3)  # ... and 5 counts later, past the wrap
>>> counts, jump
(5, False)
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

from .errors import RuntimeConfigError

__all__ = ["Drive", "EncoderInput", "EncoderReading", "CurrentSense", "Clock", "EStopInput",
           "Backend", "WrapCounter", "WrapState", "MonotonicClock", "VirtualClock"]


@runtime_checkable
class Drive(Protocol):
    """An H-bridge driving the motor.

    Attributes
    ----------
    v_supply : float
        Nominal supply voltage [V]: ``set_voltage(v)`` commands the duty ``v / v_supply``.
    """

    v_supply: float

    def enable(self) -> None:
        """Power the bridge (after :meth:`set_duty` ``(0)``)."""
        ...

    def set_duty(self, duty: float) -> None:
        """Signed duty in ``[-1, 1]`` (+: forward, -: reverse)."""
        ...

    def set_voltage(self, volts: float) -> None:
        """Signed voltage [V], clipped to ``+-v_supply``."""
        ...

    def coast(self) -> None:
        """Zero duty, all switches off (the motor spins down freely)."""
        ...

    def brake(self) -> None:
        """Zero drive, motor terminals shorted (dynamic brake)."""
        ...

    def fault(self) -> str | None:
        """The driver's fault input: ``None`` when healthy, else what it reports."""
        ...

    def close(self) -> None:
        """Release the device (outputs already safe)."""
        ...


@dataclass(frozen=True)
class EncoderReading:
    """One encoder reading.

    Attributes
    ----------
    t : float
        Time of the reading on the backend's clock [s].
    counts : int
        Signed, unbounded position [counts] (wraparound removed).
    fault : str or None
        Why the reading cannot be trusted (an implausible jump, a stuck or lost counter), else
        ``None``.
    """

    t: float
    counts: int
    fault: str | None = None


@runtime_checkable
class EncoderInput(Protocol):
    """The position sensor."""

    def read(self) -> EncoderReading:
        """Read the counter now."""
        ...


@runtime_checkable
class CurrentSense(Protocol):
    """A motor current measurement."""

    def read(self) -> float:
        """Motor current [A] (signed when the sense is; the VNH5019's is unsigned)."""
        ...


@runtime_checkable
class EStopInput(Protocol):
    """An emergency-stop input."""

    def pressed(self) -> bool:
        """True while the e-stop is pressed (or its wire is broken)."""
        ...


@runtime_checkable
class Clock(Protocol):
    """A monotonic clock with an absolute-deadline sleep."""

    def now(self) -> float:
        """Monotonic time [s]."""
        ...

    def sleep_until(self, deadline: float) -> None:
        """Return at (or as soon as possible after) ``deadline`` [s] on :meth:`now`'s scale."""
        ...


class MonotonicClock:
    """``CLOCK_MONOTONIC`` with an absolute-deadline sleep: sleep, then spin the last ``spin`` [s].

    Parameters
    ----------
    spin : float
        Busy-wait before each deadline [s] (default 100 us): ``time.sleep`` wakes up to the
        kernel's timer slack late; the spin takes the rest. 0 sleeps only.

    Examples
    --------
    >>> c = MonotonicClock(spin=0.0)
    >>> t = c.now(); c.sleep_until(t + 1e-3); c.now() >= t + 1e-3
    True
    """

    def __init__(self, spin: float = 100e-6) -> None:
        if not spin >= 0:
            raise RuntimeConfigError(f"MonotonicClock: spin must be >= 0 [s], got {spin!r}")
        self.spin = float(spin)
        self._now: Callable[[], float] = time.monotonic

    def now(self) -> float:
        return self._now()

    def sleep_until(self, deadline: float) -> None:
        now = self._now
        rest = deadline - now() - self.spin
        if rest > 0:
            time.sleep(rest)
        while now() < deadline:
            pass


class VirtualClock:
    """Simulated time: :meth:`sleep_until` jumps to the deadline (faster than real time).

    Examples
    --------
    >>> c = VirtualClock()
    >>> c.sleep_until(0.25); c.now()
    0.25
    """

    def __init__(self, t0: float = 0.0) -> None:
        self._t = float(t0)

    def now(self) -> float:
        return self._t

    def sleep_until(self, deadline: float) -> None:
        if deadline > self._t:
            self._t = float(deadline)

    def advance(self, dt: float) -> None:
        """Let ``dt`` [s] pass (the time the tick's own work would take)."""
        self._t += dt


@dataclass(frozen=True)
class WrapState:
    """Memory of :class:`WrapCounter`: last raw value and the accumulated position [counts]."""

    raw: int
    counts: int


@dataclass(frozen=True)
class WrapCounter:
    """Unbounded signed position from a wrapping unsigned hardware counter.

    The difference of two raw readings is taken modulo ``2**bits`` and read as signed (so a
    counter passing from ``2**bits - 1`` to ``0`` moves by +1, not by ``-(2**bits - 1)``) and
    accumulated into an unbounded integer. A difference larger than ``max_jump`` per elapsed
    tick is physically impossible for the machine and is flagged (an encoder glitch, a counter
    reset, a lost reading).

    Parameters
    ----------
    bits : int
        Counter width [bit] (32 for the Linux counter subsystem with ceiling 4294967295).
    max_jump : int
        Largest plausible move in one tick [counts] (> 0).
    """

    bits: int = 32
    max_jump: int = 2000

    def __post_init__(self) -> None:
        if isinstance(self.bits, bool) or not isinstance(self.bits, int) or not 2 <= self.bits <= 64:
            raise RuntimeConfigError(f"WrapCounter: bits must be an integer in 2..64, got "
                                     f"{self.bits!r}")
        if isinstance(self.max_jump, bool) or not isinstance(self.max_jump, int) \
                or self.max_jump < 1:
            raise RuntimeConfigError(f"WrapCounter: max_jump must be a positive integer "
                                     f"[counts per tick], got {self.max_jump!r}")

    def start(self, raw: int, counts: int = 0) -> WrapState:
        """The state at the first reading ``raw``, which is taken as position ``counts``."""
        return WrapState(int(raw) % (1 << self.bits), int(counts))

    def update(self, state: WrapState, raw: int, ticks: int = 1
               ) -> tuple[int, bool, WrapState]:
        """Fold in a new raw reading ``ticks`` ticks after the previous one.

        Returns the position [counts], whether the move was implausible, and the new state.
        """
        m = 1 << self.bits
        raw = int(raw) % m
        d = (raw - state.raw) % m
        if d >= m >> 1:
            d -= m
        c = state.counts + d
        return c, abs(d) > self.max_jump * max(1, ticks), WrapState(raw, c)


@dataclass(frozen=True)
class Backend:
    """The devices of one runtime backend.

    Attributes
    ----------
    name : str
        ``"sim"``, ``"beaglebone"`` or ``"serial"``.
    drive : Drive
    encoder : EncoderInput
    clock : Clock
    counts_per_metre : float
        Encoder scaling [counts/m] (2.1e7 for the paper's stage: 21,000 counts per mm).
    current : CurrentSense or None
    estop : EStopInput or None
    homed : bool
        True when the encoder's zero is the machine's reference (soft travel limits apply).
    close : callable
        Releases everything (the outputs are made safe first).
    """

    name: str
    drive: Drive
    encoder: EncoderInput
    clock: Clock
    counts_per_metre: float
    current: CurrentSense | None = None
    estop: EStopInput | None = None
    homed: bool = False
    close: Callable[[], None] = lambda: None
