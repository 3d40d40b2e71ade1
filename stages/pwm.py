"""The H-bridge's 20 kHz PWM, for fidelity studies (the twin's default is the averaged bridge).

The compiled stage treats the H-bridge as an averaged, saturating voltage source: the motor sees
``clip(V, -V_supply, V_supply)``. A real bridge switches: over each PWM period ``T = 1/f`` its
output is ``+V_supply`` for a fraction ``d`` (the duty) and ``-V_supply`` (bipolar, locked
anti-phase) or ``0`` (unipolar, sign-magnitude) for the rest, so that its *mean over a period*
is the commanded voltage. :class:`PWM` turns a command into that switched signal, its exact mean
over any interval and its ripple (switched minus averaged); :func:`run_pwm` drives the stage
with it, open loop, stepping a fixed number of steps per PWM period.

With the calibrated set (``L / R`` about 93 us against ``T`` = 50 us) the current ripples by
about an ampere peak to peak, while the carriage velocity, behind the gear and the rotor
inertia, ripples by far less than 0.1 % (``tests/test_stage_pwm.py``): the averaged model is
what the paper's 1 kHz loop sees.

Examples
--------
>>> pwm = PWM()                         # 20 kHz, 24 V, bipolar
>>> pwm.duty(12.0)
0.75
>>> pwm.voltage(12.0, 0.0), pwm.voltage(12.0, 40e-6)
(24.0, -24.0)
>>> round(pwm.mean(12.0, 0.0, 50e-6), 12)
12.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable

import numpy as np

from .errors import StageParameterError, StageSignalError

__all__ = ["PWMMode", "PWM", "PWMRun", "run_pwm"]


class PWMMode(Enum):
    """How the bridge switches."""

    BIPOLAR = "bipolar"      # locked anti-phase: +Vs for d T, -Vs for (1 - d) T; d = (1 + V/Vs)/2
    UNIPOLAR = "unipolar"    # sign-magnitude: sign(V) Vs for d T, 0 for (1 - d) T; d = |V|/Vs


@dataclass(frozen=True)
class PWM:
    """A pulse-width-modulated H-bridge (edge-aligned: each period starts with the on-phase).

    Parameters
    ----------
    frequency : float
        Switching frequency [Hz] (20 kHz).
    v_supply : float
        Supply voltage [V] (24 V); commands beyond it saturate.
    mode : PWMMode
        ``BIPOLAR`` (default) or ``UNIPOLAR``.
    """

    frequency: float = 20e3
    v_supply: float = 24.0
    mode: PWMMode = PWMMode.BIPOLAR

    def __post_init__(self) -> None:
        for role, v, unit in (("frequency", self.frequency, "Hz"),
                              ("v_supply", self.v_supply, "V")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise StageParameterError(f"PWM: {role} must be a positive number [{unit}], "
                                          f"got {v!r}")
        if not isinstance(self.mode, PWMMode):
            raise StageParameterError(f"PWM: mode must be a PWMMode (BIPOLAR or UNIPOLAR), got "
                                      f"{self.mode!r}")

    @property
    def period(self) -> float:
        """PWM period ``1 / frequency`` [s]."""
        return 1.0 / self.frequency

    def _levels(self, v: float) -> tuple[float, float, float]:
        """(duty, on level, off level) of a command [-, V, V]."""
        if not math.isfinite(v):
            raise StageSignalError(f"PWM: the voltage command must be finite [V], got {v!r}")
        vs = self.v_supply
        v = min(max(v, -vs), vs)
        if self.mode is PWMMode.BIPOLAR:
            return 0.5 * (1.0 + v / vs), vs, -vs
        return abs(v) / vs, math.copysign(vs, v), 0.0

    def duty(self, v: float) -> float:
        """Duty cycle of the command ``v`` [V] (saturated at the supply) [-]."""
        return self._levels(float(v))[0]

    def voltage(self, v: float, t: float) -> float:
        """The switched bridge voltage at time ``t`` [s] for the command ``v`` [V] [V]."""
        d, hi, lo = self._levels(float(v))
        phase = (t * self.frequency) % 1.0
        return hi if phase < d else lo

    def _on_time(self, t: float, d: float) -> float:
        """Time spent in the on-phase over ``[0, t]`` [s]."""
        n, frac = divmod(t * self.frequency, 1.0)
        return (n * d + min(frac, d)) / self.frequency

    def mean(self, v: float, t0: float, t1: float) -> float:
        """Exact mean of the switched voltage over ``[t0, t1]`` [V]; over whole periods it is the
        (saturated) command."""
        if not t1 > t0:
            raise StageSignalError(f"PWM.mean: t1 = {t1} s must be after t0 = {t0} s")
        d, hi, lo = self._levels(float(v))
        on = self._on_time(t1, d) - self._on_time(t0, d)
        return (hi * on + lo * ((t1 - t0) - on)) / (t1 - t0)

    def ripple(self, v: float, t: float) -> float:
        """Switched minus averaged voltage [V]: the separate ripple input of an averaged model
        (its mean over a period is zero)."""
        vs = self.v_supply
        return self.voltage(v, t) - min(max(float(v), -vs), vs)


@dataclass(frozen=True)
class PWMRun:
    """A run under switched voltage, one row per integration step.

    Attributes
    ----------
    t : ndarray
        Step boundaries [s].
    voltage : ndarray
        Mean bridge voltage over the step that starts at ``t`` [V] (the last row repeats).
    current : ndarray
        Motor current [A].
    velocity : ndarray
        Carriage velocity [m/s].
    position : ndarray
        Carriage position [m].
    """

    t: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    velocity: np.ndarray
    position: np.ndarray


def run_pwm(model: Any, command: float | Callable[[float], float], duration: float, *,
            pwm: PWM = PWM(), steps_per_period: int = 20, params: Any = None,
            load: float = 0.0) -> PWMRun:
    """Drive the stage open loop through a switching H-bridge.

    The duty is latched at the start of each PWM period from ``command(t)`` (as a PWM
    peripheral does); each of the ``steps_per_period`` RK4 steps applies the exact mean of the
    switched voltage over that step, so the on/off edges need not fall on step boundaries.

    Parameters
    ----------
    model : StageModel
        A smooth-friction stage (:func:`stages.model.build_stage`).
    command : float or callable
        Voltage command [V], constant or ``command(t)``.
    duration : float
        Length of the run [s].
    pwm : PWM
        The bridge (default 20 kHz, 24 V, bipolar).
    steps_per_period : int
        Integration steps per PWM period (>= 2).
    params : StageParams, optional
        Parameter set (default the model's).
    load : float
        Load force ``P`` [N].

    Returns
    -------
    PWMRun
    """
    from bondgraph.numeric import BoundModel

    from .sim import make_plant_stepper

    if isinstance(steps_per_period, bool) or not isinstance(steps_per_period, int) \
            or steps_per_period < 2:
        raise StageSignalError(f"run_pwm: steps_per_period must be an integer >= 2, got "
                               f"{steps_per_period!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise StageSignalError(f"run_pwm: duration must be positive [s], got {duration!r}")
    p = model.params if params is None else params
    T = pwm.period
    h = T / steps_per_period
    n_per = int(math.ceil(duration / T - 1e-9))
    stepper = make_plant_stepper(model, h, 1, p)
    sysm = model.system
    names = sysm.input_names
    iv, ip = names.index(model.voltage_input), names.index(model.load_input)
    u = [0.0] * len(names)
    u[ip] = float(load)
    x = model.initial_state(0.0).tolist()
    N = n_per * steps_per_period
    X = np.empty((sysm.n_states, N + 1))
    V = np.empty(N + 1)
    X[:, 0] = x
    k = 0
    for j in range(n_per):
        t0 = j * T
        v_cmd = float(command(t0)) if callable(command) else float(command)
        for s in range(steps_per_period):
            a = t0 + s * h
            u[iv] = V[k] = pwm.mean(v_cmd, a, a + h)
            x = stepper.step_list(x, u)
            k += 1
            X[:, k] = x
    V[N] = V[N - 1]
    U = np.zeros((len(names), N + 1))
    U[iv], U[ip] = V, float(load)
    Y = BoundModel(sysm, model.parameter_values(p)).outputs_batch(X, U)
    io = sysm.output_names
    return PWMRun(np.arange(N + 1) * h, V, Y[io.index(model.current_output)],
                  Y[io.index(model.velocity_output)], X[sysm.state_index(model.position_state)])
