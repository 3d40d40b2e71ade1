"""The paper's baseline detector: ``|x_measured - x_twin|`` against a fixed threshold.

A minimal :class:`~stages.supervisor.base.Supervisor` (the paper's Sec. 6 scheme): the twin
(:class:`stages.runtime.twin.Twin`) follows the same reference under a copy of the controller of
the current mode; every ``every`` ticks (20: the paper's 50 Hz) the residual is compared with
``threshold``. Above it: a detection (class ``obstruction``) and the verdict ``soft``; back below
``threshold * clear_ratio`` for ``clear_time``: a clear and the verdict ``stiff`` again. It does
no isolation and no adaptation.

Examples
--------
>>> from stages import PDController
>>> from stages.control import Measurement
>>> sup = ThresholdSupervisor({"stiff": PDController(kp=1e5), "soft": PDController(kp=3e4)},
...                           threshold=0.1e-3, every=1)
>>> s = sup.init()
>>> v, s = sup.step(s, 0.0, Measurement(0.0, 0, 0.0), 0.0, 0.0)
>>> v.mode.value
'stiff'
>>> v, s = sup.step(s, 1e-3, Measurement(1e-3, 21000, 1e-3), 0.0, 0.0)   # 1 mm off the twin
>>> v.mode.value, v.events[0].kind.value
('soft', 'detection')
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..control.base import Controller, Measurement
from ..errors import StageSignalError
from .base import EventKind, FaultClass, Mode, SupervisorEvent, Verdict

__all__ = ["ThresholdSupervisor", "ThresholdState"]


@dataclass(frozen=True)
class ThresholdState:
    """Twin state, current mode, and since when the residual is back below the clear level."""

    twin: Any
    mode: Mode = Mode.STIFF
    below_since: float | None = None
    residual: float = 0.0


@dataclass(frozen=True)
class ThresholdSupervisor:
    """Fixed-threshold detection on the twin residual with stiff -> soft -> stiff switching.

    Parameters
    ----------
    controllers : mapping
        ``{"stiff": ..., "soft": ...}``: the twin runs the one of the current mode.
    threshold : float
        Detection threshold on ``|x_measured - x_twin|`` [m] (> 0).
    every : int
        Compare every so many calls (the loop calls at 1 kHz; 20: 50 Hz).
    clear_ratio : float
        The residual must fall below ``clear_ratio * threshold`` ...
    clear_time : float
        ... for this long [s] before the fault is cleared and the mode goes back to stiff.
    twin : Twin, optional
        The twin's plant (default ``stages.runtime.twin.Twin()``: calibrated parameters).
    dt : float
        Tick of the calls [s].
    """

    controllers: Mapping[str, Controller]
    threshold: float = 0.1e-3
    every: int = 20
    clear_ratio: float = 0.5
    clear_time: float = 0.5
    twin: Any = None
    dt: float = 1e-3

    def __post_init__(self) -> None:
        if not (isinstance(self.threshold, (int, float)) and math.isfinite(self.threshold)
                and self.threshold > 0):
            raise StageSignalError(f"ThresholdSupervisor: threshold must be a positive number "
                                   f"[m], got {self.threshold!r}")
        if set(self.controllers) != {"stiff", "soft"}:
            raise StageSignalError(f"ThresholdSupervisor: controllers must be keyed 'stiff' and "
                                   f"'soft', got {sorted(self.controllers)}")
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise StageSignalError(f"ThresholdSupervisor: every must be a positive integer "
                                   f"[ticks], got {self.every!r}")
        if self.twin is None:
            from ..runtime.twin import Twin
            object.__setattr__(self, "twin", Twin(dt=self.dt))

    def init(self) -> tuple[ThresholdState, int]:
        return ThresholdState(self.twin.init(self.controllers["stiff"])), 0

    def step(self, state: tuple[ThresholdState, int], t: float, measurement: Measurement,
             reference: float, applied: float) -> tuple[Verdict, tuple[ThresholdState, int]]:
        st, k = state
        resid = measurement.position - st.twin.position
        twin = self.twin.step(st.twin, t, reference)
        if not math.isfinite(resid):
            ev = SupervisorEvent(t, EventKind.DETECTION, FaultClass.ENCODER,
                                 f"non-finite measurement {measurement.position!r} m")
            return Verdict(Mode.STOP, (ev,), {"twin": resid}), (ThresholdState(twin, Mode.STOP),
                                                                k + 1)
        mode, below = st.mode, st.below_since
        events: tuple[SupervisorEvent, ...] = ()
        if k % self.every == 0:
            if mode is Mode.STIFF and abs(resid) > self.threshold:
                mode, below = Mode.SOFT, None
                twin = self.twin.switch(twin, self.controllers["soft"])
                events = (SupervisorEvent(t, EventKind.DETECTION, FaultClass.OBSTRUCTION,
                                          f"|x - x_twin| = {abs(resid) * 1e3:.3f} mm > "
                                          f"{self.threshold * 1e3:.3f} mm"),
                          SupervisorEvent(t, EventKind.SWITCH, FaultClass.OBSTRUCTION,
                                          "stiff -> soft"))
            elif mode is Mode.SOFT:
                if abs(resid) < self.clear_ratio * self.threshold:
                    below = t if below is None else below
                    if t - below >= self.clear_time:
                        mode, below = Mode.STIFF, None
                        twin = self.twin.switch(twin, self.controllers["stiff"])
                        events = (SupervisorEvent(t, EventKind.CLEAR, FaultClass.OBSTRUCTION,
                                                  "residual back below the clear level"),
                                  SupervisorEvent(t, EventKind.SWITCH, None, "soft -> stiff"))
                else:
                    below = None
        return (Verdict(mode, events, {"twin": resid}),
                (ThresholdState(twin, mode, below, resid), k + 1))
