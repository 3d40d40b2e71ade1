"""Discrete PID position control with anti-windup (conditional integration).

``u_k = kp e_k + I_k + kd (e_k - e_{k-1}) / dt``, clipped to ``+-v_max``, with the integral (in
volts) ``I_k = I_{k-1} + ki e_k dt``. Anti-windup by clamping: the integral is *not* advanced at
a tick where the unclipped output is beyond ``v_max`` and the error would push it further (same
sign), so a long saturation (a big step, a wall) does not charge the integral and the
overshoot after it stays that of the PD.

Velocity estimate: the backward difference of the error over one sample, as
:class:`~stages.control.PDController` (no filter; one count is 47.6 nm, 0.048 mm/s at 1 kHz).
Integral action removes the PD's steady-state error against the carriage's Coulomb friction
(about 18 um at kp = 1e5 V/m for the calibrated 400 N).

Examples
--------
>>> from stages.control import Measurement
>>> c = PIDController(kp=1e5, ki=1e6, kd=0.0, delay_samples=0)
>>> s = c.init()
>>> u, s = c.step(s, 0.0, Measurement(0.0, 0, 0.0), 1e-5)   # 1 V + I = 1e6 * 1e-5 * 1e-3
>>> round(u, 6), round(s.integral, 6)
(1.01, 0.01)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..errors import StageSignalError
from .base import Handover, Measurement, carry_pending, check_timing

__all__ = ["PIDController", "PIDState"]


class PIDState(NamedTuple):
    """Memory: the previous error [m], the integral term [V] and the delay line [V]."""

    previous_error: float | None = None
    integral: float = 0.0
    pending: tuple[float, ...] = ()


@dataclass(frozen=True)
class PIDController:
    """Discrete PID with output saturation, clamping anti-windup and a transport delay.

    Parameters
    ----------
    kp : float
        Proportional gain [V/m] (>= 0).
    ki : float
        Integral gain [V/(m*s)] (>= 0).
    kd : float
        Derivative gain [V*s/m] (>= 0).
    dt : float
        Sample time [s].
    v_max : float
        Saturation [V] (the supply voltage).
    delay_samples : int
        Samples between computing and applying a voltage (>= 0).
    """

    kp: float
    ki: float
    kd: float = 0.0
    dt: float = 1e-3
    v_max: float = 24.0
    delay_samples: int = 1

    def __post_init__(self) -> None:
        for role, v, unit in (("kp", self.kp, "V/m"), ("ki", self.ki, "V/(m*s)"),
                              ("kd", self.kd, "V*s/m")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise StageSignalError(f"PIDController: {role} must be a finite number >= 0 "
                                       f"[{unit}], got {v!r}")
        check_timing("PIDController", self.dt, self.v_max, self.delay_samples)

    def init(self) -> PIDState:
        """Zero integral, no previous error, zeros in the delay line."""
        return PIDState(None, 0.0, (0.0,) * self.delay_samples)

    def handover(self, state: PIDState) -> Handover:
        """The previous error and the delay line (the integral is this law's own)."""
        last = state.pending[-1] if state.pending else 0.0
        return Handover(state.previous_error, None, last, state.pending)

    def resume(self, handover: Handover) -> PIDState:
        """Bumpless transfer: the integral is set so that the first output, at an unchanged
        error, is the old controller's last command: ``I = u_last - kp e_prev`` (within
        ``+-v_max``)."""
        e = handover.previous_error
        integ = 0.0 if e is None or self.ki == 0 else handover.last_command - self.kp * e
        integ = min(max(integ, -self.v_max), self.v_max)
        return PIDState(e, integ, carry_pending(handover.pending, handover.last_command,
                                                self.delay_samples))

    def step(self, state: PIDState, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, PIDState]:
        """One tick: the voltage to apply now [V] and the new state."""
        e = reference - measurement.position
        prev = state.previous_error
        pd = self.kp * e + self.kd * (0.0 if prev is None else (e - prev) / self.dt)
        integ = state.integral + self.ki * e * self.dt
        u = pd + integ
        lim = self.v_max
        if (u > lim and e > 0) or (u < -lim and e < 0):
            integ = state.integral                     # clamp: do not wind up
            u = pd + integ
        u = lim if u > lim else (-lim if u < -lim else u)
        if not self.delay_samples:
            return u, PIDState(e, integ, state.pending)
        line = state.pending + (u,)
        return line[0], PIDState(e, integ, line[1:])
