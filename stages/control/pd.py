"""The minimal position controller: discrete PD at 1 kHz, saturated, with a one-sample delay.

The controller sees the encoder position (counts converted to metres) and the reference, and
computes ``u_k = K e_k + Kd (e_k - e_{k-1}) / dt`` clipped to ``+-v_max``. With
``delay_samples = 1`` the voltage computed at tick ``k`` reaches the H-bridge at tick ``k + 1``
(the computation time of the real controller).

The gain ``K`` is in V/m. The paper's ``K = 0.1`` reads as 0.1 V per micrometre, i.e. ``1e5 V/m``
(100 V/mm): a 1 mm step then saturates at 24 V and leaves saturation about 0.24 mm before the
target, as the paper describes (see ``../shared/paper/TARGETS.md``).

Programmable stiffness: the paper switches between a stiff and a soft controller but does not
give the derivative gain or the soft gains. This project's choices:

* **stiff** (:meth:`PDController.stiff`): ``kp = 1e5 V/m`` (the paper's K), ``kd = 3800 V*s/m``
  (:data:`STIFF_KD`: the calibration's choice, which damps the calibrated twin's dominant
  closed-loop pair and keeps the 0.5 Hz sine's tracking error small);
* **soft** (:meth:`PDController.soft`): both gains times :data:`SOFT_SCALE` = 0.5 (half the
  servo stiffness: against a wall the steady force and the effort are lower);
* any stiffness in between or beyond (:meth:`PDController.at_stiffness`): ``kp = s * 1e5``,
  ``kd = s * 3800``; scaling both keeps the closed-loop zero ``kp / kd`` where it is.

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
from typing import NamedTuple

from ..errors import StageSignalError
from .base import Handover, Measurement, carry_pending, check_timing

__all__ = ["PDController", "PDState", "PAPER_K", "STIFF_KD", "SOFT_SCALE"]

#: The paper's proportional gain K = 0.1, read as 0.1 V/um [V/m]; the stiff preset's kp.
PAPER_K = 1e5
#: Derivative gain of the stiff preset [V*s/m].
STIFF_KD = 3800.0
#: Factor from the stiff to the soft preset's gains [-].
SOFT_SCALE = 0.5


class PDState(NamedTuple):
    """Controller memory: the previous error [m] and the voltages still in the delay line [V]
    (next first). An immutable tuple: one is made per tick, so it is the cheapest value."""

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
        check_timing("PDController", self.dt, self.v_max, self.delay_samples)

    @classmethod
    def at_stiffness(cls, stiffness: float, *, dt: float = 1e-3, v_max: float = 24.0,
                     delay_samples: int = 1) -> "PDController":
        """The PD of relative stiffness ``stiffness`` [-]: ``kp = stiffness * 1e5 V/m``,
        ``kd = stiffness * 3800 V*s/m`` (1: :meth:`stiff`, 0.5: :meth:`soft`).

        Examples
        --------
        >>> c = PDController.at_stiffness(0.25)
        >>> c.kp, c.kd, c.stiffness
        (25000.0, 950.0, 0.25)
        """
        s = float(stiffness)
        if not (math.isfinite(s) and s >= 0):
            raise StageSignalError(f"PDController.at_stiffness: stiffness must be a finite "
                                   f"number >= 0 [-] (1 = stiff, 0.5 = soft), got {stiffness!r}")
        return cls(kp=s * PAPER_K, kd=s * STIFF_KD, dt=dt, v_max=v_max,
                   delay_samples=delay_samples)

    @classmethod
    def stiff(cls, *, dt: float = 1e-3, v_max: float = 24.0,
              delay_samples: int = 1) -> "PDController":
        """The stiff preset: ``kp = 1e5 V/m``, ``kd = 3800 V*s/m``.

        Examples
        --------
        >>> PDController.stiff().kd
        3800.0
        """
        return cls.at_stiffness(1.0, dt=dt, v_max=v_max, delay_samples=delay_samples)

    @classmethod
    def soft(cls, *, dt: float = 1e-3, v_max: float = 24.0,
             delay_samples: int = 1) -> "PDController":
        """The soft preset: half the stiff gains, ``kp = 5e4 V/m``, ``kd = 1900 V*s/m``.

        Examples
        --------
        >>> PDController.soft().kp
        50000.0
        """
        return cls.at_stiffness(SOFT_SCALE, dt=dt, v_max=v_max, delay_samples=delay_samples)

    @property
    def stiffness(self) -> float:
        """Relative stiffness ``kp / 1e5`` [-]."""
        return self.kp / PAPER_K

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

    def handover(self, state: PDState) -> Handover:
        """What this controller leaves at a switch: its previous error and delay line."""
        last = state.pending[-1] if state.pending else 0.0   # no delay: the switch knows it
        return Handover(state.previous_error, None, last, state.pending)

    def resume(self, handover: Handover) -> PDState:
        """The state that continues from another controller's ``handover``: the derivative
        continues on its previous error, the voltages in flight stay in the delay line."""
        return PDState(handover.previous_error,
                       carry_pending(handover.pending, handover.last_command,
                                     self.delay_samples))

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
        d = self.delay_samples
        if d == 1 and state.pending:         # the usual case: no tuple arithmetic
            return state.pending[0], PDState(e, (u,))
        if not d:
            return u, PDState(e, state.pending)
        line = state.pending + (u,)
        return line[0], PDState(e, line[1:])
