"""Controllers and references of the stage: one family with explicit state.

Every controller follows :class:`~stages.control.base.Controller` (``init()``,
``step(state, t, measurement, reference) -> (voltage, state)``) and saturates at its ``v_max``
(the supply voltage):

* :class:`OpenLoop`: a programmed voltage;
* :class:`PDController`: PD with programmable stiffness (``stiff()``, ``soft()``,
  ``at_stiffness(s)``);
* :class:`PIDController`: PID with clamping anti-windup;
* :class:`FeedforwardPD`: PD plus the twin's inverse model (friction, back-EMF, inertia);
* :class:`Homing`: creep to a hard stop or the index and zero there;
* :class:`ModeSwitch`: one controller per supervisor mode, switched bumplessly.

References (:mod:`stages.control.references`): :class:`Step`, :class:`Sine`, :class:`Chirp`,
:class:`Trapezoid`.
"""

from .base import Controller, Handover, Measurement
from .feedforward import FeedforwardPD, FeedforwardState
from .homing import Homing, HomingState
from .open_loop import OpenLoop
from .pd import PAPER_K, SOFT_SCALE, STIFF_KD, PDController, PDState
from .pid import PIDController, PIDState
from .references import Chirp, Reference, Sine, Step, Trapezoid
from .switch import ModeSwitch, SwitchState

__all__ = ["Controller", "Measurement", "Handover", "PAPER_K", "STIFF_KD", "SOFT_SCALE",
           "PDController", "PDState", "PIDController", "PIDState", "FeedforwardPD",
           "FeedforwardState", "OpenLoop", "Homing", "HomingState", "ModeSwitch", "SwitchState",
           "Reference", "Step", "Sine", "Chirp", "Trapezoid"]
