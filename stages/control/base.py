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

from ..errors import StageSignalError

__all__ = ["Measurement", "Controller", "Handover", "check_timing", "carry_pending"]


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

    @property
    def dt(self) -> float:
        """Sample time [s] (a read-only attribute: frozen dataclasses conform)."""
        ...

    @property
    def v_max(self) -> float:
        """Output saturation [V]."""
        ...

    def init(self) -> Any:
        """The state before the first sample."""
        ...

    def step(self, state: Any, t: float, measurement: Measurement, reference: float
             ) -> tuple[float, Any]:
        """One tick: the voltage to apply now [V] and the new state."""
        ...


@dataclass(frozen=True)
class Handover:
    """What a controller leaves to the next one at a bumpless switch.

    A controller that can hand over implements ``handover(state) -> Handover``; one that can take
    over implements ``resume(handover) -> state`` (both optional: a controller without them
    starts from :meth:`Controller.init`). :class:`stages.control.ModeSwitch` calls them.

    Attributes
    ----------
    previous_error : float or None
        The last error ``r - x`` the old controller saw [m] (the new one's derivative then
        continues instead of restarting at zero).
    previous_reference : float or None
        The last reference [m] (for a reference-velocity estimate).
    last_command : float
        The last voltage the old controller computed [V] (integral action is initialised from it).
    pending : tuple of float
        Voltages already computed and not yet applied (the delay line) [V], next first.
    """

    previous_error: float | None = None
    previous_reference: float | None = None
    last_command: float = 0.0
    pending: tuple[float, ...] = ()


def carry_pending(pending: tuple[float, ...], last: float, n: int) -> tuple[float, ...]:
    """A delay line of ``n`` voltages from another controller's ``pending`` line [V]: the next
    ``n`` in order, padded with the most recent voltage (``pending[-1]``, else ``last``).

    Examples
    --------
    >>> carry_pending((1.0, 2.0), 0.5, 3), carry_pending((), 0.5, 1), carry_pending((1.0, 2.0), 0.0, 1)
    ((1.0, 2.0, 2.0), (0.5,), (1.0,))
    """
    line = tuple(pending[:n])
    fill = pending[-1] if pending else last
    return line + (fill,) * (n - len(line))


def check_timing(owner: str, dt: Any, v_max: Any, delay_samples: Any = 0) -> None:
    """Check the common settings of a controller: ``dt`` [s] and ``v_max`` [V] positive and
    finite, ``delay_samples`` an integer >= 0; raise :class:`~stages.errors.StageSignalError`
    naming ``owner`` otherwise."""
    for role, v, unit in (("dt", dt, "s"), ("v_max", v_max, "V")):
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise StageSignalError(f"{owner}: {role} must be a positive number [{unit}], got "
                                   f"{v!r}")
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, int) or delay_samples < 0:
        raise StageSignalError(f"{owner}: delay_samples must be an integer >= 0, got "
                               f"{delay_samples!r}")
