"""The ``sim`` backend: the stage simulated tick by tick, in real time or faster.

The simulated stage has its own "true" parameters (:func:`true_params`, a perturbed copy of
:data:`~stages.params.CALIBRATED`, so the twin beside it is never exactly right), encoder
quantisation (counts of a 500 PPR x4 encoder presented as a wrapping unsigned 32-bit hardware
counter, decoded by the same :class:`~stages.runtime.interfaces.WrapCounter` as on hardware),
noise, and the injectable faults of :mod:`stages.faults` (a wall, a load step, a friction
increase or drift, supply sag, one bridge direction failing, a driver fault with its fault pin,
lost counts, encoder spikes, a stuck counter) plus an e-stop press.

The plant is the compiled ticker (exponential RK4) of :func:`stages.sim.make_plant_stepper`, advanced to the
clock's time whenever the encoder is read, the voltage held in between (zero-order hold). With
``realtime=False`` the clock is a :class:`~stages.runtime.interfaces.VirtualClock` and a run goes
as fast as the computer allows.

A wall is not compiled into the plant: the plant is always the stage *without* a wall (one
compiled structure, shared with every nominal run), and while the wall is present its contact
force, the law of :class:`~stages.obstruction.Wall` (``F = k ramp(d) + c sigma(d) v``, the
penetration ``d`` and the carriage velocity ``v`` of the true state), is added to the load input
``P`` and updated at every plant substep (the plant then advances one substep per ticker call).
Placing a wall, wherever and whenever, costs nothing; deriving and generating C for the walled
structure costs a minute of CPU per process, which no runtime user should wait for.
:attr:`SimStage.contact_force` is the force of the last substep [N].

Examples
--------
>>> be = sim_backend(SimConfig(realtime=False))
>>> be.drive.enable(); be.drive.set_voltage(24.0)
>>> be.clock.sleep_until(0.1); r = be.encoder.read()
>>> 0 < r.counts / be.counts_per_metre < 2e-3     # about 1 mm in 0.1 s at 24 V
True
>>> be.close()
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any

from ...encoder import EDGE_EPS as _EDGE_EPS
from ...model import build_stage
from ...faults import FaultSet, as_fault_set
from ...obstruction import FrictionChange, Wall
from ...params import CALIBRATED, StageParams
from ...sim import RK4_SUBSTEPS, make_plant_stepper
from ..errors import RuntimeConfigError
from ..interfaces import (Backend, EncoderReading, MonotonicClock, VirtualClock, WrapCounter,
                          WrapState)

__all__ = ["SimConfig", "SimStage", "sim_backend", "true_params"]


def true_params(base: StageParams = CALIBRATED) -> StageParams:
    """The simulated stage's "true" parameters: ``base`` with every loss a few % off.

    Resistance +4 %, motor constant -2 %, Coulomb friction +8 % / -5 % (positive / negative
    motion), viscous friction +10 % / -7 %: inside what a calibration leaves open, so the twin
    (built on ``base``) shows small nominal residuals, as it would on the real stage.
    """
    k = base.Kb * 0.98
    return base.with_values({"R": base.R * 1.04, "Kb": k, "Ka": k,
                             "Fc_pos": base.Fc_pos * 1.08, "Fc_neg": base.Fc_neg * 0.95,
                             "Fs_pos": base.Fs_pos * 1.08, "Fs_neg": base.Fs_neg * 0.95,
                             "b_pos": base.b_pos * 1.10, "b_neg": base.b_neg * 0.93},
                            name="sim-true", fitted_to="stages.runtime.backends.sim.true_params")


@dataclass(frozen=True)
class SimConfig:
    """Settings of the simulated stage.

    Parameters
    ----------
    params : StageParams
        The stage's true parameters (default :func:`true_params`).
    realtime : bool
        True: the monotonic clock (sleeps to each deadline); False: virtual time.
    dt : float
        Plant tick [s] (the control period).
    substeps : int
        Plant steps per tick (the exponential RK4 of :func:`stages.sim.make_plant_stepper`);
        with a wall, the contact force is Heun-updated once per step, so the default is
        :data:`stages.sim.RK4_SUBSTEPS` (8: 0.125 ms at 1 kHz, what the contact needs), not
        the runner's 2.
    x0 : float
        Initial carriage position [m].
    count_noise : float
        Standard deviation of the encoder noise [counts] (0: quantisation only).
    current_noise : float
        Standard deviation of the current-sense noise [A].
    raw_offset : int
        Initial value of the simulated 32-bit hardware counter (e.g. ``2**32 - 1000`` to cross
        the wrap early).
    seed : int
        Noise seed.
    faults : Fault, iterable of Fault or FaultSet
        Faults of :mod:`stages.faults` appearing during the run.
    estop : float or None
        Time the e-stop is pressed [s] (it stays pressed).
    spin : float
        Busy-wait before each deadline of the real-time clock [s].
    """

    params: StageParams = field(default_factory=true_params)
    realtime: bool = True
    dt: float = 1e-3
    substeps: int = RK4_SUBSTEPS
    x0: float = 0.0
    count_noise: float = 0.0
    current_noise: float = 0.02
    raw_offset: int = 0
    seed: int = 0
    faults: Any = None
    estop: float | None = None
    spin: float = 100e-6

    def __post_init__(self) -> None:
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise RuntimeConfigError(f"SimConfig: dt must be a positive number [s], got "
                                     f"{self.dt!r}")
        if not (self.count_noise >= 0 and self.current_noise >= 0):
            raise RuntimeConfigError("SimConfig: count_noise [counts] and current_noise [A] "
                                     "must be >= 0")
        object.__setattr__(self, "faults", as_fault_set(self.faults))


class SimStage:
    """The simulated stage: plant state, H-bridge, encoder, current sense and e-stop.

    It implements :class:`~stages.runtime.interfaces.Drive` itself; :attr:`encoder_input`,
    :attr:`current_input` and :attr:`estop_input` are its other faces.
    """

    def __init__(self, config: SimConfig, clock: Any) -> None:
        self.config = c = config
        self.clock = clock
        self.v_supply = float(c.params.V_supply)
        self.faults: FaultSet = c.faults
        # the plant without a wall (the wall's force enters through the load input P)
        self.model = m = build_stage(c.params)
        names = m.system.input_names
        self._iv, self._ip = names.index(m.voltage_input), names.index(m.load_input)
        self._ix = m.system.state_index(m.position_state)
        self._ii = m.system.state_index("motor.L.i")
        self._iomega = m.system.state_index("motor.rotor.w")
        self._scale = 1.0
        self._make_steppers(c.params)
        wall = self.faults.wall
        self._wall: Wall | None = None
        self._wall_at = 0.0                # its position [m] once placed
        if wall is not None and wall.gap is None:
            self._place(wall)
        self.contact_force = 0.0
        self.x: list[float] = m.initial_state(c.x0).tolist()
        self._u = [0.0] * len(names)
        self.cpm = m.encoder.counts_per_metre
        self.ticks = 0                    # plant ticks done
        self.origin: float | None = None  # clock time of plant t = 0
        self.duty = 0.0
        self.enabled = False
        self.braking = False
        self.commands = 0
        self._rng = random.Random(c.seed)
        self._wrap = WrapCounter(32, max_jump=2000)
        self._wrap_state: WrapState | None = None
        self._last_counts = 0
        self._read_ticks = 0
        self.closed = False

    # ---------------------------------------------------------------- time
    @property
    def t(self) -> float:
        """Plant time [s]."""
        return self.ticks * self.config.dt

    def _advance(self) -> float:
        now = self.clock.now()
        if self.origin is None:
            self.origin = now
        target = int(math.floor((now - self.origin) / self.config.dt + 1e-6))
        while self.ticks < target:
            self._tick()
        return now - self.origin

    def _applied_voltage(self, t: float) -> float:
        if not self.enabled or self.braking:
            return 0.0
        if self.faults.driver_fault(t):
            return self._coast_voltage()
        if self.duty == 0.0:
            return self._coast_voltage()
        return self.faults.voltage(t, self.duty * self.v_supply, self.v_supply)

    def _coast_voltage(self) -> float:
        # all switches off: no current path; held at the back-EMF the current decays in ~L/R
        return self.config.params.Kb * self.x[self._iomega] if abs(self.x[self._ii]) < 0.05 \
            else 0.0

    def _make_steppers(self, params: StageParams) -> None:
        c = self.config
        self._step = make_plant_stepper(self.model, c.dt, c.substeps, params).step_list
        self._substep = make_plant_stepper(self.model, c.dt / c.substeps, 1, params).step_list
        self._v_per_omega = _carriage_per_rotor(params)

    def _place(self, wall: Wall) -> None:
        self._wall = wall
        self._wall_at = wall.parameter_values()["wall.position"]

    def wall_force(self, x: list[float]) -> float:
        """Contact force of the present wall on the carriage in the state ``x`` [N] (positive
        pushing it towards -x, like the load ``P``); 0.0 without a placed wall.

        The law of :class:`~stages.obstruction.Wall` (the same as the compiled contact element
        of :func:`stages.model.build_stage`): with the penetration ``d = side (x - position)``
        and ``s = clip(d / delta, 0, 1)``, ``F = side (k ramp(d) + c sigma(d) side v)``,
        ``ramp = delta s**2 / 2 + max(d - delta, 0)``, ``sigma = s**2 (3 - 2 s)``.
        """
        w = self._wall
        if w is None:
            return 0.0
        side = w.side
        d = side * (x[self._ix] - self._wall_at)
        if d <= 0.0:
            return 0.0
        delta = w.smoothing
        s = min(d / delta, 1.0)
        ramp = delta * s * s / 2.0 + max(d - delta, 0.0)
        sigma = s * s * (3.0 - 2.0 * s)
        v = x[self._iomega] * self._v_per_omega
        return side * (w.stiffness * ramp + w.damping * sigma * side * v)

    def _wall_substep(self, x: list[float], u: list[float], load: float) -> list[float]:
        # Heun on the contact force (second order): a step with the force at the start predicts
        # the end; the step is redone with the mean of the forces at both ends. Off the wall
        # both are zero and the prediction is the step.
        f0 = self.wall_force(x)
        u[self._ip] = load + f0
        pred = self._substep(x, u)
        f1 = self.wall_force(pred)
        self.contact_force = f1
        if f0 == 0.0 and f1 == 0.0:
            return pred
        u[self._ip] = load + 0.5 * (f0 + f1)
        return self._substep(x, u)

    def _tick(self) -> None:
        c = self.config
        t = self.t
        f = self.faults
        if f.changes_friction:
            scale = f.friction_scale(t)
            if abs(scale - self._scale) > 1e-3 * self._scale:     # a drift is a fine staircase
                self._scale = scale
                self._make_steppers(FrictionChange(0.0, scale).apply(c.params))
        wall = f.wall
        if wall is not None and self._wall is None and wall.active(t):
            self._place(wall.placed(self.x[self._ix]))            # a gap wall: placed now
        u = self._u
        u[self._iv] = self._applied_voltage(t)
        load = f.load(t)
        if self._wall is not None and self._wall.active(t):
            x = self.x
            for _ in range(c.substeps):       # the contact force updated at every substep
                x = self._wall_substep(x, u, load)
            self.x = x
        else:
            self.contact_force = 0.0
            u[self._ip] = load
            self.x = self._step(self.x, u)
        self.ticks += 1

    # ---------------------------------------------------------------- drive
    def enable(self) -> None:
        self._advance()
        self.enabled = True

    def set_duty(self, duty: float) -> None:
        self._advance()
        self.duty = min(max(float(duty), -1.0), 1.0)
        self.braking = False
        self.commands += 1

    def set_voltage(self, volts: float) -> None:
        self.set_duty(volts / self.v_supply)

    def coast(self) -> None:
        self._advance()
        self.duty = 0.0
        self.braking = False

    def brake(self) -> None:
        self._advance()
        self.duty = 0.0
        self.braking = True

    def fault(self) -> str | None:
        if self.faults.driver_fault(self.t):
            return "H-bridge fault pin active (simulated over-temperature)"
        return None

    def close(self) -> None:
        if not self.closed:
            self.coast()
            self.enabled = False
            self.closed = True

    # ---------------------------------------------------------------- sensors
    def read_encoder(self) -> EncoderReading:
        t = self._advance()
        c = self.config
        true = math.floor(self.x[self._ix] * self.cpm + _EDGE_EPS)
        if c.count_noise:
            true += int(round(self._rng.gauss(0.0, c.count_noise)))
        counts = self.faults.read_counts(self.t, true, self._last_counts)
        self._last_counts = counts
        raw = (counts + c.raw_offset) % (1 << 32)
        if self._wrap_state is None:
            self._read_ticks = self.ticks
            self._wrap_state = self._wrap.start(raw, counts)
            return EncoderReading(t, counts)
        before = self._wrap_state.counts
        ticks = max(1, self.ticks - self._read_ticks)
        self._read_ticks = self.ticks
        value, jump, self._wrap_state = self._wrap.update(self._wrap_state, raw, ticks)
        return EncoderReading(t, value, f"encoder jumped {value - before:+d} counts in {ticks} "
                              "tick(s)" if jump else None)

    def read_current(self) -> float:
        return self.x[self._ii] + (self._rng.gauss(0.0, self.config.current_noise)
                                   if self.config.current_noise else 0.0)

    def estop_pressed(self) -> bool:
        e = self.config.estop
        return e is not None and self.t >= e

    @property
    def position(self) -> float:
        """True carriage position [m]."""
        return self.x[self._ix]


class _Face:
    def __init__(self, fn: Any) -> None:
        self._fn = fn


class _EncoderFace(_Face):
    def read(self) -> EncoderReading:
        return self._fn()  # type: ignore[no-any-return]


class _CurrentFace(_Face):
    def read(self) -> float:
        return self._fn()  # type: ignore[no-any-return]


class _EStopFace(_Face):
    def pressed(self) -> bool:
        return self._fn()  # type: ignore[no-any-return]


def _carriage_per_rotor(p: StageParams) -> float:
    """Carriage velocity per rotor speed of the rigid drive train [m/rad]: the lead screw's
    ``r_s tan(lambda)`` over the gear ratio."""
    return p.r_s * math.tan(p.lam) / p.Kg


def sim_backend(config: SimConfig | None = None) -> Backend:
    """The simulated stage as a :class:`~stages.runtime.interfaces.Backend`.

    Parameters
    ----------
    config : SimConfig, optional
        Default: real time, :func:`true_params`, no faults.

    Returns
    -------
    Backend
        ``name="sim"``, homed at the start position; ``backend.drive`` is the
        :class:`SimStage` (its ``position`` is the true carriage position).
    """
    config = SimConfig() if config is None else config
    if not isinstance(config, SimConfig):
        raise RuntimeConfigError(f"sim_backend: config must be a SimConfig, got {config!r}")
    clock = MonotonicClock(config.spin) if config.realtime else VirtualClock()
    stage = SimStage(config, clock)
    return Backend("sim", stage, _EncoderFace(stage.read_encoder), clock, stage.cpm,
                   current=_CurrentFace(stage.read_current),
                   estop=_EStopFace(stage.estop_pressed), homed=True, close=stage.close)
