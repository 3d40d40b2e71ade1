"""The minimal position controller: discrete PD at 1 kHz, saturated, with a one-sample delay.

The controller sees the encoder position (counts converted to metres) and the reference, and
computes ``u_k = K e_k + Kd (e_k - e_{k-1}) / dt`` clipped to ``+-v_max``. With
``delay_samples = 1`` the voltage computed at tick ``k`` reaches the H-bridge at tick ``k + 1``
(the computation time of the real controller).

The gain ``K`` is in V/m. The paper's ``K = 0.1`` reads as 0.1 V per micrometre, i.e. ``1e5 V/m``
(100 V/mm): a 1 mm step then saturates at 24 V and leaves saturation about 0.24 mm before the
target, as the paper describes (see ``docs/paper-targets.md``).

The state is explicit (:class:`PDState`), so the controller itself is an immutable value::

    ctl = PDController(kp=1e5)
    s = ctl.init()
    u, s = ctl.step(s, t, Measurement(t, counts, position), reference)

Velocity estimate: the backward difference of the error over one sample, ``(e_k - e_{k-1}) /
dt`` (no filter: at 1 kHz one encoder count is 47.6 nm, i.e. 0.048 mm/s of velocity resolution).

Examples
--------
>>> from stages.control import Measurement
>>> ctl = PDController(kp=1e5)
>>> s = ctl.init()
>>> m = Measurement(t=0.0, counts=0, position=0.0)
>>> u, s = ctl.step(s, 0.0, m, 1e-3)      # computed now, applied at the next tick
>>> u
0.0
>>> u, s = ctl.step(s, 1e-3, m, 1e-3)
>>> u
24.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import StageSignalError
from .base import Measurement

__all__ = ["PDController", "PDState", "PAPER_K"]

#: The paper's proportional gain K = 0.1, read as 0.1 V/um [V/m].
PAPER_K = 1e5


@dataclass(frozen=True)
class PDState:
    """Controller memory: the previous error [m] and the voltages still in the delay line [V]."""

    previous_error: float | None = None
    pending: tuple[float, ...] = ()


@dataclass(frozen=True)
class PDController:
    """Discrete PD position controller with output saturation and a transport delay.

    Parameters
    ----------
    kp : float
        Proportional gain K [V/m] (>= 0); the paper's K = 0.1 is ``1e5`` (0.1 V/um).
    kd : float
        Derivative gain [V*s/m] (>= 0), on the backward difference of the error.
    dt : float
        Sample time [s] (1e-3: 1 kHz).
    v_max : float
        Saturation of the output [V] (the 24 V supply).
    delay_samples : int
        Samples between computing and applying a voltage (>= 0; 1 in the paper's loop).
    """

    kp: float
    kd: float = 0.0
    dt: float = 1e-3
    v_max: float = 24.0
    delay_samples: int = 1

    def __post_init__(self) -> None:
        for role, v, unit in (("kp", self.kp, "V/m"), ("kd", self.kd, "V*s/m")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise StageSignalError(f"PDController: {role} must be a finite number >= 0 "
                                       f"[{unit}], got {v!r}")
        for role, v, unit in (("dt", self.dt, "s"), ("v_max", self.v_max, "V")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise StageSignalError(f"PDController: {role} must be a positive number "
                                       f"[{unit}], got {v!r}")
        if isinstance(self.delay_samples, bool) or not isinstance(self.delay_samples, int) \
                or self.delay_samples < 0:
            raise StageSignalError(f"PDController: delay_samples must be an integer >= 0, got "
                                   f"{self.delay_samples!r}")

    def init(self) -> PDState:
        """The state before the first sample (zero voltage in the delay line)."""
        return PDState(None, (0.0,) * self.delay_samples)

    def compute(self, state: PDState, reference: float, position: float) -> tuple[float, PDState]:
        """The saturated voltage computed at this tick [V] (before the delay line)."""
        e = reference - position
        de = 0.0 if state.previous_error is None else (e - state.previous_error) / self.dt
        u = self.kp * e + self.kd * de
        u = min(max(u, -self.v_max), self.v_max)
        return u, PDState(e, state.pending)

    def step(self, state: PDState, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, PDState]:
        """One control tick: returns the voltage to apply now [V] and the new state.

        Parameters
        ----------
        state : PDState
            From :meth:`init` or the previous call.
        t : float
            Time of the tick [s] (unused by the PD law).
        measurement : Measurement
            The encoder reading; its ``position`` [m] is fed back.
        reference : float
            Reference position [m].
        """
        # compute() inlined: one PDState per tick (this runs 1000 times per simulated second)
        e = reference - measurement.position
        prev = state.previous_error
        u = self.kp * e + self.kd * (0.0 if prev is None else (e - prev) / self.dt)
        u = min(max(u, -self.v_max), self.v_max)
        if not self.delay_samples:
            return u, PDState(e, state.pending)
        line = state.pending + (u,)
        return line[0], PDState(e, line[1:])
