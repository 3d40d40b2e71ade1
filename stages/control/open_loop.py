"""Open-loop control: a programmed voltage, applied at the control rate.

Examples
--------
>>> from stages.control import Measurement
>>> ol = OpenLoop(lambda t: 30.0 if t < 0.1 else -6.0)
>>> s = ol.init()
>>> [ol.step(s, t, Measurement(t, 0, 0.0), 0.0)[0] for t in (0.0, 0.2)]
[24.0, -6.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from ..errors import StageSignalError
from .base import Handover, Measurement, check_timing

__all__ = ["OpenLoop"]


@dataclass(frozen=True)
class OpenLoop:
    """A programmed voltage ``voltage(t)`` [V] (or a constant), saturated at ``+-v_max``.

    The measurement and the reference are ignored; there is no velocity estimate and no memory
    (the state is ``None``). With :func:`stages.sim.run_closed_loop` this is the 1 kHz open-loop
    runner: the voltage is held over each tick (zero-order hold), as the H-bridge would hold it.

    Parameters
    ----------
    voltage : float or callable
        The commanded voltage [V], a constant or a function of time [s].
    dt : float
        Sample time [s].
    v_max : float
        Saturation [V] (the supply voltage).
    """

    voltage: float | Callable[[float], float] = 0.0
    dt: float = 1e-3
    v_max: float = 24.0

    def __post_init__(self) -> None:
        check_timing("OpenLoop", self.dt, self.v_max)
        if not callable(self.voltage):
            try:
                v = float(self.voltage)
            except (TypeError, ValueError):
                v = math.nan
            if not math.isfinite(v):
                raise StageSignalError(f"OpenLoop: voltage must be a finite number [V] or a "
                                       f"function of time, got {self.voltage!r}")

    def init(self) -> None:
        """No memory."""
        return None

    def resume(self, handover: Handover) -> None:
        """A programmed voltage continues from nothing."""
        return None

    def step(self, state: None, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, None]:
        """The programmed voltage at ``t`` [V], clipped to ``+-v_max``."""
        v = float(self.voltage(t)) if callable(self.voltage) else float(self.voltage)
        if not math.isfinite(v):
            raise StageSignalError(f"OpenLoop: the programmed voltage is {v} at t = {t} s; "
                                   "give a finite voltage [V]")
        lim = self.v_max
        return (lim if v > lim else (-lim if v < -lim else v)), None
