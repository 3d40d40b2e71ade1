"""The twin supervisor of one stage: the :class:`~stages.supervisor.base.Supervisor` protocol.

Every control tick::

    sup = TwinSupervisor(load_supervisor("supervisor.json"))
    state = sup.init()
    verdict, state = sup.step(state, t, measurement, reference, applied)

``verdict.mode`` is the controller mode to run (``stiff``; ``soft`` while an obstruction is
detected, back to ``stiff`` after ``clear_ticks`` of quiet residuals; ``stop``, latched, after an
encoder or driver fault or a non-finite reading); ``verdict.events`` the detections, isolations,
clearings, switches and adaptations of this tick; ``verdict.residuals`` the disturbance force
[N], its normalised value and the CUSUM statistics, the observer velocity and, with current
sensing, the electrical residual.

The arithmetic is :func:`stages.supervisor.kernel.tick` on floats (about 16 us of CPU time per
tick in CPython; ``benchmarks/faults.py`` measures it).

Examples
--------
>>> from stages import CALIBRATED, Measurement
>>> from stages.supervisor import SupervisorConfig
>>> sup = TwinSupervisor(SupervisorConfig.from_params(CALIBRATED, fitted=True))
>>> s = sup.init()
>>> verdict, s = sup.step(s, 0.001, Measurement(0.001, 0, 0.0), 0.0, 0.0)
>>> verdict.mode.value
'stiff'
>>> verdict, s = sup.step(s, 0.002, Measurement(0.002, 0, float("nan")), 0.0, 0.0)
>>> verdict.mode.value, verdict.events[-1].kind.value
('stop', 'switch')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .base import EventKind, FaultClass, Mode, SupervisorEvent, Verdict
from .config import SupervisorConfig
from .kernel import FAULT_CODES, PENDING, SCALAR, KConfig, KState, initial_state, tick
from ..control.base import Measurement

__all__ = ["TwinSupervisor", "fault_class", "MODES"]

MODES = (Mode.STIFF, Mode.SOFT, Mode.STOP)
_CLASSES = tuple(FaultClass(c) for c in FAULT_CODES)


def fault_class(code: float) -> FaultClass | None:
    """The :class:`FaultClass` of a kernel fault code (``None`` for no fault or pending)."""
    k = int(code)
    return _CLASSES[k - 1] if 1 <= k <= len(_CLASSES) else None


@dataclass(frozen=True)
class TwinSupervisor:
    """The disturbance-observer supervisor of one stage (see the module docstring).

    Parameters
    ----------
    config : SupervisorConfig
        A fitted configuration (:func:`~stages.supervisor.fitting.fit_supervisor` or
        :func:`~stages.supervisor.config.load_supervisor`).
    x0 : float
        Carriage position at :meth:`init` [m] (the first reading re-seeds it).

    Raises
    ------
    SupervisorFileError
        If ``config`` was never fitted.
    """

    config: SupervisorConfig
    x0: float = 0.0
    dt: float = field(init=False)
    _k: KConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.config.require_fitted("TwinSupervisor")
        object.__setattr__(self, "dt", self.config.dt)
        object.__setattr__(self, "_k", self.config.kernel())

    def init(self) -> KState | None:
        """The state before the first tick (seeded by the first reading)."""
        return None

    def step(self, state: KState | None, t: float, measurement: Measurement, reference: float,
             applied: float) -> tuple[Verdict, KState]:
        """One tick: the verdict and the new state.

        Parameters
        ----------
        state : KState or None
            From :meth:`init` or the previous call.
        t : float
            Time of the reading [s].
        measurement : Measurement
            Counts (and current when measured); a non-finite position or current is a latched
            sensor fault (``stop``).
        reference : float
            Reference position [m] (recorded; the residuals need only the applied voltage).
        applied : float
            Voltage applied over the tick that ended at ``t`` [V].
        """
        pos = measurement.position
        c = float(measurement.counts) if math.isfinite(pos) else math.nan
        cur = measurement.current
        if state is None:
            c0 = c if math.isfinite(c) else round(self.x0 * self._k.twin.counts_per_metre)
            state = initial_state(self._k, c0 / self._k.twin.counts_per_metre, c0, 0.0)
        new = tick(SCALAR, self._k, state, t, c, float(applied),
                   math.nan if cur is None else float(cur), cur is not None)
        events: tuple[SupervisorEvent, ...] = ()
        if new.fault != state.fault or new.mode != state.mode:
            events = self._events(state, new, t, measurement)
        res = {"disturbance [N]": new.dh, "z [-]": new.z, "cusum+ [-]": new.gp,
               "cusum- [-]": new.gn, "velocity [m/s]": new.vh}
        if cur is not None:
            res["current residual [-]"] = new.zi
        return Verdict(MODES[int(new.mode)], events, res), new

    def _events(self, old: KState, new: KState, t: float, m: Measurement
                ) -> tuple[SupervisorEvent, ...]:
        ev: list[SupervisorEvent] = []
        was, now = old.fault, new.fault
        if was == 0.0 and now != 0.0:
            why = ("non-finite reading" if not m.finite else
                   f"d = {new.dh:.0f} N (z = {new.z:.1f}): CUSUM beyond h = "
                   f"{self.config.cusum_h:.3g}")
            ev.append(SupervisorEvent(t, EventKind.DETECTION, None, why))
        if now not in (0.0, PENDING) and now != was:
            fc = fault_class(now)
            ev.append(SupervisorEvent(t, EventKind.ISOLATION, fc,
                                      f"{fc.value if fc else '?'}: d = {new.dh:.0f} N"))
        if was not in (0.0, PENDING) and now == 0.0:
            fc = fault_class(was)
            ev.append(SupervisorEvent(t, EventKind.CLEAR, fc, "residual back in its band"))
            if fc in (FaultClass.FRICTION, FaultClass.LOAD):
                ev.append(SupervisorEvent(
                    t, EventKind.ADAPT, fc, f"friction offsets +{new.ap:.0f} N / "
                    f"-{new.an:.0f} N (positive / negative motion)"))
        if new.mode != old.mode:
            ev.append(SupervisorEvent(t, EventKind.SWITCH, fault_class(now),
                                      f"{MODES[int(old.mode)].value} -> "
                                      f"{MODES[int(new.mode)].value}"))
        return tuple(ev)
