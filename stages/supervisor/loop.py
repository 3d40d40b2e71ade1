"""A supervised closed loop of one stage: stiff and soft controllers switched by a supervisor.

:func:`run_supervised` runs the compiled stage (:func:`stages.make_plant_stepper`, with a wall
when one is given) at the control tick; at every tick the encoder is read, the supervisor is
stepped with the reading and the voltage applied over the past tick, and the controller of the
requested mode computes the next voltage (``stop``: 0 V). Both controllers are stepped at every
tick (each keeps its own memory), so a switch takes the new law's current value (no stale
state). ``monitor=True`` records the supervisor's verdicts without obeying them.

Examples
--------
>>> from stages import CALIBRATED, PDController
>>> run = run_supervised(CALIBRATED, lambda t: 0.0, 0.01, stiff=PDController(kp=1e5),
...                      soft=PDController(kp=3e4))
>>> run.mode[-1]
'stiff'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..control.base import Measurement
from ..control.pd import PDController
from ..model import build_stage
from ..obstruction import Obstruction, Wall
from ..params import StageParams
from ..sim import DEFAULT_SUBSTEPS, make_plant_stepper
from .base import Mode, SupervisorEvent

__all__ = ["SupervisedRun", "run_supervised"]


@dataclass(frozen=True)
class SupervisedRun:
    """One supervised run (one value per tick; ``voltage[k]`` applied over ``[t_k, t_k+dt)``)."""

    t: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    counts: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    contact: np.ndarray
    mode: tuple[str, ...]
    events: tuple[SupervisorEvent, ...]

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``reference - position`` [m]."""
        return self.reference - self.position


def run_supervised(params: StageParams, reference: Callable[[float], float], duration: float, *,
                   stiff: PDController, soft: PDController, supervisor: Any = None,
                   wall: Wall | None = None, monitor: bool = False,
                   current_sensing: bool = False) -> SupervisedRun:
    """Run the stage under a supervisor that switches stiff / soft / stop.

    Parameters
    ----------
    params : StageParams
        The plant.
    reference : callable
        ``reference(t)`` [m].
    duration : float
        Length [s].
    stiff, soft : PDController
        The two controllers (same ``dt``).
    supervisor : Supervisor, optional
        Stepped every tick; without one the stiff controller runs throughout.
    wall : Wall, optional
        An obstruction (with ``t_on`` / ``t_off``).
    monitor : bool
        Record the verdicts but keep the stiff controller.
    current_sensing : bool
        Hand the motor current to the supervisor.
    """
    dt = stiff.dt
    model = build_stage(params, obstruction=Obstruction(wall=wall) if wall else None)
    step = make_plant_stepper(model, dt, DEFAULT_SUBSTEPS, params).step_list
    cpm = model.encoder.counts_per_metre
    names = model.system.input_names
    n = int(round(duration / dt)) + 1
    x = model.initial_state(0.0).tolist()
    ix = model.system.state_index(model.position_state)
    ii = model.system.state_index("motor.L.i")
    u = [0.0] * len(names)
    iw = names.index(model.wall_input) if model.wall_input else None
    ss, sf = stiff.init(), soft.init()
    sup = supervisor.init() if supervisor is not None else None
    mode = Mode.STIFF
    applied = 0.0
    T: list[float] = []
    R: list[float] = []
    X: list[float] = []
    C: list[float] = []
    V: list[float] = []
    I: list[float] = []
    F: list[float] = []
    M: list[str] = []
    events: list[SupervisorEvent] = []
    for k in range(n):
        t = k * dt
        c = math.floor(x[ix] * cpm + 1e-9)
        r = reference(t)
        meas = Measurement(t, c, c / cpm, x[ii] if current_sensing else None)
        if supervisor is not None:
            verdict, sup = supervisor.step(sup, t, meas, r, applied)
            events.extend(verdict.events)
            if not monitor:
                mode = verdict.mode
        us, ss = stiff.step(ss, t, meas, r)
        uf, sf = soft.step(sf, t, meas, r)
        v = 0.0 if mode is Mode.STOP else (uf if mode is Mode.SOFT else us)
        pen = 0.0
        if wall is not None:
            pen = wall.side * (x[ix] - wall.position) * wall.active(t)
        T.append(t)
        R.append(r)
        X.append(x[ix])
        C.append(c)
        V.append(v)
        I.append(x[ii])
        F.append(wall.stiffness * pen if wall is not None and pen > 0 else 0.0)
        M.append(mode.value)
        applied = v
        u[0] = v
        if iw is not None:
            assert wall is not None
            u[iw] = wall.active(t)
        x = step(x, u)
    return SupervisedRun(np.array(T), np.array(R), np.array(X), np.array(C, dtype=np.int64),
                         np.array(V), np.array(I), np.array(F), tuple(M), tuple(events))
