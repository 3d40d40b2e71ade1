"""The paper's scheme (its Fig. 6): a twin in its own closed loop, compared every 20 ms.

The twin (the compiled stage, :func:`stages.make_plant_stepper`) is driven by its own copy of the
stiff controller from the same reference, in lockstep at the control tick. Every
``compare_every`` ticks (20 ms: 50 Hz) the measured and the twin's positions are compared:
``|x_measured - x_twin|`` against an envelope taken from nominal runs over the phase of the
(periodic) trajectory (:func:`envelope_from_runs`: the largest nominal difference in each of
``bins`` phase bins, times ``margin``, plus ``floor``). An exceedance is a detection
(class ``unknown``: the scheme cannot isolate); the requested mode turns ``soft``, and back to
``stiff`` after ``clear_samples`` comparisons inside the envelope.

Examples
--------
>>> import numpy as np
>>> env = envelope_from_runs([np.zeros(100)], np.arange(100) * 1e-3, period=0.05, bins=5)
>>> env.shape
(5,)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from ..control.base import Measurement
from ..control.pd import PDController
from ..errors import StageSignalError
from ..model import build_stage
from ..params import StageParams
from ..sim import DEFAULT_SUBSTEPS, make_plant_stepper
from .base import EventKind, FaultClass, Mode, SupervisorEvent, Verdict

__all__ = ["PaperBaseline", "BaselineState", "envelope_from_runs"]


def envelope_from_runs(differences: Sequence[np.ndarray], t: np.ndarray, *, period: float,
                       bins: int = 50, margin: float = 1.5, floor: float = 5e-6) -> np.ndarray:
    """The threshold envelope [m] per phase bin from nominal ``|x_measured - x_twin|`` runs.

    Parameters
    ----------
    differences : sequence of ndarray
        ``x_measured - x_twin`` of nominal runs, sampled at ``t`` [m].
    t : ndarray
        Sample times [s].
    period : float
        Period of the trajectory [s].
    bins : int
        Phase bins.
    margin, floor : float
        Envelope ``= margin * max + floor`` [-], [m].
    """
    if not period > 0:
        raise StageSignalError(f"envelope_from_runs: period must be > 0 [s], got {period!r}")
    idx = (np.floor((np.asarray(t) % period) / period * bins).astype(int)) % bins
    env = np.zeros(bins)
    for d in differences:
        np.maximum.at(env, idx[: len(d)], np.abs(np.asarray(d))[: len(idx)])
    return margin * env + floor


class BaselineState(NamedTuple):
    """The twin's plant state, its controller state, the tick count and the alarm memory."""

    x: list[float]
    ctl: Any
    k: int
    alarm: bool
    quiet: int
    difference: float


@dataclass(frozen=True)
class PaperBaseline:
    """The paper's 50 Hz envelope scheme as a :class:`~stages.supervisor.base.Supervisor`.

    Parameters
    ----------
    params : StageParams
        The twin's parameters.
    controller : PDController
        The twin's (stiff) controller.
    reference : callable
        ``reference(t)`` [m] (the twin's own loop follows it).
    envelope : ndarray
        Threshold per phase bin [m] (:func:`envelope_from_runs`).
    period : float
        Trajectory period [s] (phase of the envelope).
    compare_every : int
        Ticks between comparisons (20 at 1 kHz: 50 Hz).
    clear_samples : int
        Comparisons inside the envelope before switching back to stiff.
    """

    params: StageParams
    controller: PDController
    reference: Callable[[float], float]
    envelope: np.ndarray
    period: float
    compare_every: int = 20
    clear_samples: int = 10
    dt: float = field(init=False)
    _step: Any = field(init=False, repr=False, compare=False)
    _x0: Any = field(init=False, repr=False, compare=False)
    _cpm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        model = build_stage(self.params)
        object.__setattr__(self, "dt", self.controller.dt)
        stepper = make_plant_stepper(model, self.dt, DEFAULT_SUBSTEPS, self.params)
        object.__setattr__(self, "_step", stepper.step_list)
        object.__setattr__(self, "_x0", model.initial_state(0.0).tolist())
        object.__setattr__(self, "_cpm", model.encoder.counts_per_metre)

    def init(self) -> BaselineState:
        """The twin at rest at 0 with its controller's initial state."""
        return BaselineState(list(self._x0), self.controller.init(), 0, False, 0, 0.0)

    def step(self, state: BaselineState, t: float, measurement: Measurement, reference: float,
             applied: float) -> tuple[Verdict, BaselineState]:
        """One tick: advance the twin's own loop; compare every ``compare_every`` ticks."""
        x = state.x
        c = math.floor(x[2] * self._cpm + 1e-9)
        u, ctl = self.controller.step(state.ctl, t, Measurement(t, c, c / self._cpm),
                                      self.reference(t))
        alarm, quiet, diff = state.alarm, state.quiet, state.difference
        events: list[SupervisorEvent] = []
        if state.k % self.compare_every == 0:
            diff = measurement.position - c / self._cpm
            nb = len(self.envelope)
            b = int((t % self.period) / self.period * nb) % nb
            out = not (abs(diff) <= self.envelope[b])
            if out and not alarm:
                alarm, quiet = True, 0
                detail = f"|x - x_twin| = {abs(diff) * 1e3:.3f} mm > {self.envelope[b] * 1e3:.3f}"
                events += [SupervisorEvent(t, EventKind.DETECTION, None, detail),
                           SupervisorEvent(t, EventKind.ISOLATION, FaultClass.UNKNOWN, detail),
                           SupervisorEvent(t, EventKind.SWITCH, None, "stiff -> soft")]
            elif alarm:
                quiet = 0 if out else quiet + 1
                if quiet >= self.clear_samples:
                    alarm = False
                    events += [SupervisorEvent(t, EventKind.CLEAR, FaultClass.UNKNOWN),
                               SupervisorEvent(t, EventKind.SWITCH, None, "soft -> stiff")]
        x = self._step(x, [u, 0.0])
        new = BaselineState(x, ctl, state.k + 1, alarm, quiet, diff)
        return Verdict(Mode.SOFT if alarm else Mode.STIFF, tuple(events),
                       {"difference [m]": diff}), new
