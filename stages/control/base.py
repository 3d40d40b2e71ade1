"""What every stage controller sees and promises: the measurement and the controller protocol.

A controller is an immutable value with explicit state, discrete at its sample time ``dt``
(1 ms: 1 kHz)::

    state = controller.init()
    command, state = controller.step(state, t, measurement, reference)

``measurement`` is a :class:`Measurement` (encoder counts and the position they give, the motor
current when it is measured, the time of the reading); ``reference`` is the reference position
[m] at ``t``; ``command`` is the H-bridge voltage [V] to apply from now until the next tick,
already saturated at the controller's ``v_max`` (the supply voltage).

The same protocol is used by the simulated closed loop (:func:`stages.sim.run_closed_loop`), by
the twin inside the supervisor and by the runtime on real hardware.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

__all__ = ["Measurement", "Controller"]


@dataclass(frozen=True)
class Measurement:
    """One sensor reading of the stage.

    Attributes
    ----------
    t : float
        Time of the reading [s].
    counts : int
        Encoder counts (signed, unbounded: wraparound already removed).
    position : float
        Carriage position from the counts [m] (``counts / counts_per_metre``).
    current : float or None
        Motor current [A] when a current sense is fitted, else ``None``.
    """

    t: float
    counts: int
    position: float
    current: float | None = None

    @property
    def finite(self) -> bool:
        """True when the position (and the current, when present) are finite numbers."""
        return math.isfinite(self.position) and (
            self.current is None or math.isfinite(self.current))


@runtime_checkable
class Controller(Protocol):
    """A discrete position controller of the stage with explicit state.

    Attributes
    ----------
    dt : float
        Sample time [s].
    v_max : float
        Output saturation [V] (the supply voltage).
    """

    dt: float
    v_max: float

    def init(self) -> Any:
        """The state before the first sample."""
        ...

    def step(self, state: Any, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, Any]:
        """One tick: the voltage to apply now [V] and the new state."""
        ...
