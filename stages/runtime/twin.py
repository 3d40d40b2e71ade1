"""The digital twin beside the real stage: the compiled plant under its own copy of the controller.

As in the paper's framework (Fig. 6), the twin follows the same reference with the same
controller as the machine, in lockstep at the control rate; the residual ``x_measured -
x_twin`` is what a supervisor looks at. The twin's plant is the compiled RK4 ticker of
:func:`stages.sim.make_plant_stepper` with the twin's parameters (by default
:data:`~stages.params.CALIBRATED`), its encoder quantised like the real one.

Examples
--------
>>> from stages import PDController
>>> tw = Twin()
>>> s = tw.init(PDController(kp=1e5))
>>> for k in range(200):
...     s = tw.step(s, k * 1e-3, 1e-3)
>>> 0.3e-3 < s.position < 1.3e-3      # 0.2 s into a 1 mm step
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..control.base import Controller, Measurement
from ..encoder import EDGE_EPS as _EDGE_EPS
from ..model import StageModel, build_stage
from ..params import CALIBRATED, StageParams
from ..sim import DEFAULT_SUBSTEPS, PlantStepper, make_plant_stepper

__all__ = ["Twin", "TwinState"]


@dataclass(frozen=True)
class TwinState:
    """The twin's plant state, its controller and the controller's state.

    Attributes
    ----------
    x : tuple of float
        Plant state (``motor.L.i`` [A], ``motor.rotor.w`` [rad/s], ``position.s`` [m]).
    controller : Controller
    ctl_state : Any
    voltage : float
        Voltage the twin's controller applies over the coming tick [V].
    """

    x: tuple[float, ...]
    controller: Any
    ctl_state: Any
    voltage: float = 0.0

    @property
    def position(self) -> float:
        """Twin carriage position [m]."""
        return self.x[2]

    @property
    def current(self) -> float:
        """Twin motor current [A]."""
        return self.x[0]

    @property
    def speed(self) -> float:
        """Twin motor speed [rad/s]."""
        return self.x[1]


@dataclass(frozen=True)
class Twin:
    """The twin's plant, stepped one control tick at a time.

    Parameters
    ----------
    params : StageParams
        The twin's parameters (default :data:`~stages.params.CALIBRATED`).
    dt : float
        Control period [s].
    substeps : int
        RK4 steps per tick.
    """

    params: StageParams = CALIBRATED
    dt: float = 1e-3
    substeps: int = DEFAULT_SUBSTEPS
    model: StageModel = field(init=False, repr=False, compare=False)
    stepper: PlantStepper = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        model = build_stage(self.params)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "stepper",
                           make_plant_stepper(model, self.dt, self.substeps, self.params))

    def init(self, controller: Controller, x0: float = 0.0) -> TwinState:
        """At rest at ``x0`` [m] under ``controller``."""
        return TwinState(tuple(self.model.initial_state(x0).tolist()), controller,
                         controller.init())

    def switch(self, state: TwinState, controller: Controller) -> TwinState:
        """Hand the twin to another controller (fresh controller state)."""
        return TwinState(state.x, controller, controller.init(), state.voltage)

    def step(self, state: TwinState, t: float, reference: float) -> TwinState:
        """Read the twin's encoder at ``t``, run its controller, advance the plant one tick."""
        cpm = self.model.encoder.counts_per_metre
        c = math.floor(state.x[2] * cpm + _EDGE_EPS)
        u, cs = state.controller.step(state.ctl_state, t, Measurement(t, c, c / cpm), reference)
        x = self.stepper.step_list(list(state.x), [u, 0.0])
        return TwinState(tuple(x), state.controller, cs, u)
