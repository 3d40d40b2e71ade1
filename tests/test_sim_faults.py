"""The one runner with faults, a supervisor, mode switching, open loop and homing."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from scipy.optimize import brentq

from stages import CALIBRATED, StageSignalError, build_stage, run_closed_loop
from stages.control import (Chirp, FeedforwardPD, Homing, ModeSwitch, OpenLoop, PDController,
                            Sine, Trapezoid)
from stages.faults import (BridgeDirectionFailure, DriverFault, EncoderSpike, EncoderStuck,
                           FrictionIncrease, LoadStep, LostCounts, SupplySag, WallFault)
from stages.obstruction import Wall
from stages.supervisor import EventKind, FaultClass, Mode, SupervisorEvent, Verdict


@pytest.fixture(scope="module")
def stage():  # type: ignore[no-untyped-def]
    return build_stage(CALIBRATED)


SINE = Sine(amplitude=1e-3, frequency=1.0)


def sink(v: float) -> float:
    """How far a carriage arriving at ``v`` [m/s] sinks into the 1e8 N/m wall: the reflected
    mass against a carriage force, ``m_eq = J Kg^2 xi / p^2 + m`` (Eq. (4) times xi / p), stops
    on the spring within ``sqrt(m_eq v^2 / k)`` [m]."""
    p = CALIBRATED
    m_eq = p.J * p.Kg ** 2 * p.xi / (p.r_s * math.tan(p.lam)) ** 2 + p.m
    return math.sqrt(m_eq * v ** 2 / 1e8)


def true_counts(stage, r):  # type: ignore[no-untyped-def]
    return np.floor(r.position * stage.encoder.counts_per_metre + 1e-9).astype(np.int64)


def test_a_wall_appears_at_a_time_and_position_and_is_removed(stage) -> None:  # type: ignore[no-untyped-def]
    # 1 Hz sine: crests at 0.25, 1.25, 2.25 s; the wall is there for the second one only
    wall = Wall(position=0.5e-3, t_on=0.5, t_off=1.5)
    r = run_closed_loop(stage, SINE, 2.35, PDController.stiff(), faults=WallFault(wall))
    touching = (r.t >= 0.5 - 1e-9) & (r.t < 1.5 - 1e-9) & (r.position > 0.5e-3)
    assert touching.any()
    assert np.array_equal(r.contact_force != 0, touching)    # force only while in contact
    # pushing while approaching or held (the parallel damper pulls briefly when leaving:
    # the Kelvin-Voigt contact of stages.obstruction has no adhesion clip)
    assert np.all(r.contact_force[touching & (r.velocity >= 0)] > 0)
    on = (r.t > 0.5) & (r.t < 1.5)
    v_hit = 2 * math.pi * 1e-3 * math.cos(math.asin(0.5))   # the sine's speed at 0.5 mm
    assert 0.5e-3 < r.position[on].max() < 0.5e-3 + 1.5 * sink(v_hit)   # held at the wall
    assert r.position[r.t < 0.5].max() > 0.95e-3              # the crests without the wall
    assert r.position[r.t >= 2.0].max() > 0.95e-3


def test_a_wall_placed_ahead_of_the_carriage_at_t_on(stage) -> None:  # type: ignore[no-untyped-def]
    move = Trapezoid(distance=2e-3, v_max=4e-3, a_max=0.04)
    r = run_closed_loop(stage, move, 1.0, PDController.stiff(),
                        faults=[WallFault(Wall(gap=0.3e-3, t_on=0.2))])
    k_on = int(round(0.2 / 1e-3))
    wall_at = r.position[k_on] + 0.3e-3
    assert wall_at < r.position.max() < wall_at + 1.5 * sink(4e-3)   # hit at 4 mm/s
    assert np.array_equal(r.contact_force != 0, (r.t >= 0.2 - 1e-9) & (r.position > wall_at))


def test_bridge_faults_on_the_applied_voltage_tick_by_tick(stage) -> None:  # type: ignore[no-untyped-def]
    faults = [SupplySag(volts=12.0, t_on=0.2, t_off=0.5), BridgeDirectionFailure(
        direction=-1, t_on=0.6), DriverFault(t_on=0.9)]
    r = run_closed_loop(stage, SINE, 1.0, PDController.stiff(), faults=faults)
    t, v, a = r.t, r.voltage, r.applied
    want = np.clip(v, -24.0, 24.0)
    sag = (t >= 0.2 - 1e-9) & (t < 0.5 - 1e-9)
    want[sag] = np.clip(v[sag], -12.0, 12.0)
    dead = (t >= 0.6 - 1e-9) & (v < 0)
    want[dead] = 0.0
    want[t >= 0.9 - 1e-9] = 0.0
    assert np.array_equal(a, want)
    assert np.abs(v[sag]).max() == 24.0 and np.abs(a[sag]).max() == 12.0   # it did bite
    assert np.array_equal(r.driver_fault, t >= 0.9 - 1e-9)


def test_encoder_faults_on_the_counts_tick_by_tick(stage) -> None:  # type: ignore[no-untyped-def]
    spike = EncoderSpike.at(0.1, jump=500)
    r = run_closed_loop(stage, SINE, 0.6, PDController.stiff(),
                        faults=[LostCounts(offset=-40, t_on=0.2), spike, EncoderStuck(t_on=0.4)])
    c, ct, t = r.counts, true_counts(stage, r), r.t
    k1, k2, k4 = 100, 200, 400
    assert np.array_equal(c[:k1], ct[:k1])
    assert c[k1] == ct[k1] + 500 and c[k1 + 1] == ct[k1 + 1]
    assert np.array_equal(c[k2:k4], ct[k2:k4] - 40)
    assert np.all(c[k4:] == c[k4 - 1])                        # frozen at the last reading
    assert np.ptp(r.position[k4:]) > 1e-4                     # while the carriage moves on
    assert t[k4] == pytest.approx(0.4)


def _terminal_velocity(V: float, scale: float) -> float:
    """Steady velocity under a constant voltage, from Eqs. (1)-(4) at rest of di/dt, dv/dt:
    V = R p F_f(v) / (Ka Kg xi) + Kb Kg v / p (the twin's smooth friction law)."""
    p = CALIBRATED
    ff = FeedforwardPD.from_params(p, kp=0.0, kd=0.0)
    law = p.friction_law()
    pr = p.r_s * math.tan(p.lam)
    return brentq(lambda v: p.R * pr * scale * law.smooth(v, p.v_reg) / (p.Ka * p.Kg * p.xi)
                  + p.Kb * p.Kg * v / pr - V, 1e-6, 0.1) if ff else 0.0


def test_open_loop_runner_and_a_friction_increase_against_the_steady_state(stage) -> None:  # type: ignore[no-untyped-def]
    r = run_closed_loop(stage, 0.0, 1.5, OpenLoop(12.0),
                        faults=FrictionIncrease(scale=1.5, t_on=0.7))
    before = r.velocity[(r.t > 0.55) & (r.t < 0.7)].mean()
    after = r.velocity[r.t > 1.35].mean()
    assert before == pytest.approx(_terminal_velocity(12.0, 1.0), rel=2e-3)
    assert after == pytest.approx(_terminal_velocity(12.0, 1.5), rel=2e-3)
    assert np.all(r.applied == 12.0) and np.all(r.mode == "stiff")


def test_a_slow_friction_drift_is_a_fine_staircase(stage) -> None:  # type: ignore[no-untyped-def]
    drift = FrictionIncrease(scale=1.5, t_on=0.2, ramp=1.0)
    r = run_closed_loop(stage, 0.0, 1.5, OpenLoop(12.0), faults=drift)
    # at the end of the ramp the velocity is near the 1.5x steady state
    assert r.velocity[-1] == pytest.approx(_terminal_velocity(12.0, 1.5), rel=5e-3)
    mid = int(round(0.7 / 1e-3))           # half way: scale 1.25, within one resolution step
    # a first-order velocity lags a ramp of its steady state by its time constant tau; the
    # open-loop settling of at most 0.15 s (2 %, Sec. 4.1) bounds tau by 0.15 / 4 s, i.e. a
    # lag in scale of at most 0.5 /s * 0.0375 s
    lag = 0.5 * 0.15 / 4
    lo, hi = _terminal_velocity(12.0, 1.255), _terminal_velocity(12.0, 1.245 - lag)
    assert lo * 0.99 < r.velocity[mid] < hi * 1.01


def test_a_load_step_shows_in_the_load_and_pushes_the_carriage_back(stage) -> None:  # type: ignore[no-untyped-def]
    r0 = run_closed_loop(stage, 1e-3, 1.0, PDController.stiff())
    r = run_closed_loop(stage, 1e-3, 1.0, PDController.stiff(), faults=LoadStep(force=800.0,
                                                                                t_on=0.5))
    assert np.array_equal(r.load, np.where(r.t >= 0.5 - 1e-9, 800.0, 0.0))
    assert np.array_equal(r.position[:500], r0.position[:500])
    # the PD pushes back: more voltage, a larger error (800 N > the 400 N Coulomb level)
    assert r.voltage[-1] > r0.voltage[-1] + 1.0
    assert r.error[-1] > r0.error[-1] + 1e-5


@dataclass(frozen=True)
class ThresholdSupervisor:
    """A minimal supervisor: |reference - measured| above a threshold asks for ``react``."""

    threshold: float
    react: Mode = Mode.SOFT
    dt: float = 1e-3

    def init(self) -> Any:
        return (False, [])

    def step(self, state: Any, t: float, measurement: Any, reference: float, applied: float
             ) -> tuple[Verdict, Any]:
        tripped, seen = state
        seen = seen + [applied]
        events: tuple[SupervisorEvent, ...] = ()
        if not tripped and abs(reference - measurement.position) > self.threshold:
            tripped = True
            events = (SupervisorEvent(t, EventKind.DETECTION, FaultClass.OBSTRUCTION, "err"),)
        return Verdict(self.react if tripped else Mode.STIFF, events), (tripped, seen)


def test_the_supervisor_switches_stiff_to_soft_bumplessly_on_a_wall(stage) -> None:  # type: ignore[no-untyped-def]
    sup = ThresholdSupervisor(threshold=0.15e-3)
    ctl = {Mode.STIFF: PDController.stiff(), Mode.SOFT: PDController.soft()}
    r = run_closed_loop(stage, SINE, 1.0, ctl, supervisor=sup,
                        faults=WallFault(Wall(position=0.5e-3, t_on=0.1)))
    assert len(r.events) == 1 and r.events[0].kind is EventKind.DETECTION
    k = int(round(r.events[0].t / 1e-3))
    assert np.all(r.mode[:k] == "stiff") and np.all(r.mode[k:] == "soft")
    assert r.time_in_mode(Mode.SOFT) == pytest.approx(1.0 - r.events[0].t, abs=2e-3)
    # soft against the wall: half the steady effort of the stiff run
    r_stiff = run_closed_loop(stage, SINE, 1.0, PDController.stiff(),
                              faults=WallFault(Wall(position=0.5e-3, t_on=0.1)))
    assert r.contact_force[k + 150:].max() < r_stiff.contact_force[k + 150:].max()


def test_supervisor_sees_the_voltage_applied_over_the_last_interval(stage) -> None:  # type: ignore[no-untyped-def]
    seen: list[float] = []

    @dataclass(frozen=True)
    class Recorder:
        dt: float = 1e-3

        def init(self) -> None:
            return None

        def step(self, state, t, measurement, reference, applied):  # type: ignore[no-untyped-def]
            seen.append(applied)
            return Verdict(Mode.STIFF), None

    r = run_closed_loop(stage, SINE, 0.1, PDController.stiff(), supervisor=Recorder(),
                        faults=SupplySag(volts=6.0, t_on=0.02))
    # the commanded voltage (clipped at the 24 V supply), not the sagged one: the sag is the
    # fault the supervisor must find
    assert seen[0] == 0.0 and np.array_equal(seen[1:], np.clip(r.voltage[:-1], -24.0, 24.0))
    assert np.any(np.abs(r.applied[:-1] - seen[1:]) > 1.0)


def test_stop_is_zero_volts_latched_even_with_one_controller(stage) -> None:  # type: ignore[no-untyped-def]
    sup = ThresholdSupervisor(threshold=0.1e-3, react=Mode.STOP)
    r = run_closed_loop(stage, Trapezoid(distance=2e-3, v_max=8e-3, a_max=0.08), 0.5,
                        PDController.stiff(), supervisor=sup)
    k = int(round(r.events[0].t / 1e-3))
    assert np.all(r.voltage[k:] == 0.0) and np.all(r.mode[k:] == "stop")


def test_a_scheduled_switch_and_the_chirp_reference(stage) -> None:  # type: ignore[no-untyped-def]
    sw = ModeSwitch.of({Mode.STIFF: PDController.stiff(), Mode.SOFT: PDController.soft()},
                       schedule=((0.25, Mode.SOFT), (0.5, Mode.STIFF)))
    r = run_closed_loop(stage, Chirp(amplitude=0.5e-3), 0.75, sw)
    assert np.array_equal(r.mode == "soft", (r.t >= 0.25 - 1e-9) & (r.t < 0.5 - 1e-9))
    # bumpless: the voltage after each switch is the new law on the same error history (one
    # sample of delay: computed at tick k, applied at k + 1)
    e = r.reference - r.counts / stage.encoder.counts_per_metre
    for k, law in ((250, PDController.soft()), (500, PDController.stiff())):
        want = law.kp * e[k] + law.kd * (e[k] - e[k - 1]) / 1e-3
        assert r.voltage[k + 1] == pytest.approx(np.clip(want, -24, 24), rel=1e-9, abs=1e-12)
        old = PDController.stiff() if k == 250 else PDController.soft()
        prev = old.kp * e[k - 1] + old.kd * (e[k - 1] - e[k - 2]) / 1e-3
        assert r.voltage[k] == pytest.approx(np.clip(prev, -24, 24), rel=1e-9, abs=1e-12)


def test_homing_on_a_hard_stop_zeroes_there(stage) -> None:  # type: ignore[no-untyped-def]
    h = Homing(direction=1, speed=1e-3, backoff=0.2e-3)
    stop = Wall(position=0.4e-3)
    r = run_closed_loop(stage, 0.0, 1.6, h, faults=WallFault(stop))
    hit = np.flatnonzero(r.contact_force > 0)
    # home is the stop (pressed in by the seek force: micrometres), then 0.2 mm back off it
    assert hit.size and r.position[-1] == pytest.approx(0.4e-3 - 0.2e-3, abs=30e-6)
    assert r.contact_force[-100:].max() == 0.0                # backed off the stop
    assert np.abs(r.voltage[:hit[0] + 50]).max() <= h.seek_voltage


def test_homing_on_the_index(stage) -> None:  # type: ignore[no-untyped-def]
    h = Homing(direction=1, speed=2e-3, use_index=True, backoff=0.0)
    cpr = stage.encoder.counts_per_rev
    r = run_closed_loop(stage, 0.0, 0.5, h, x0=10e-6)
    idx = (np.floor(10e-6 * stage.encoder.counts_per_metre) // cpr + 1) * cpr
    # held at the first index, within the PD's friction band (1.84 V / 1e5 V/m = 18 um)
    assert abs(r.counts[-1] - idx) < 18e-6 * stage.encoder.counts_per_metre
    assert r.counts.max() >= idx


def test_runner_rejects_bad_arguments(stage) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageSignalError, match=r"controller must follow the Controller protocol"):
        run_closed_loop(stage, 0.0, 0.1, "pd")                 # type: ignore[arg-type]
    with pytest.raises(StageSignalError, match=r"supervisor must follow the Supervisor protocol"):
        run_closed_loop(stage, 0.0, 0.1, PDController.stiff(), supervisor=3)  # type: ignore
    with pytest.raises(StageSignalError, match=r"a wall is given both in the obstruction"):
        from stages import Obstruction
        run_closed_loop(stage, 0.0, 0.1, PDController.stiff(),
                        obstruction=Obstruction(wall=Wall(position=1.0)),
                        faults=WallFault(Wall(position=2.0)))
    with pytest.raises(StageSignalError, match=r"the load force is NaN"):
        run_closed_loop(stage, 0.0, 0.1, PDController.stiff(), load=math.nan)


def test_plot_shows_modes_and_events(stage) -> None:  # type: ignore[no-untyped-def]
    import matplotlib
    matplotlib.use("Agg")
    sup = ThresholdSupervisor(threshold=0.15e-3)
    r = run_closed_loop(stage, SINE, 0.6, {Mode.STIFF: PDController.stiff(),
                                           Mode.SOFT: PDController.soft()}, supervisor=sup,
                        faults=WallFault(Wall(position=0.5e-3, t_on=0.1)))
    axes = r.plot()
    assert len(axes) == 5 and len(axes[0].patches) >= 1       # the soft span is shaded
    import matplotlib.pyplot as plt
    plt.close("all")


def test_feedforward_and_pid_beat_the_pd_on_the_slow_sine(stage) -> None:  # type: ignore[no-untyped-def]
    # on the twin itself the inverse model cancels friction, back-EMF and inertia: what is left
    # is the discretisation of the reference derivatives and the one-sample delay
    ref = Sine(amplitude=1e-3, frequency=0.5)
    errs = {}
    for name, c in (("pd", PDController.stiff()), ("ff", FeedforwardPD.from_params(CALIBRATED)),
                    ("pid", __import__("stages").PIDController(kp=1e5, ki=1e6, kd=3800.0))):
        r = run_closed_loop(stage, ref, 2.5, c)
        errs[name] = np.abs(r.error[r.t > 1.0]).max()
    assert errs["ff"] < errs["pd"] / 20
    assert errs["pid"] < errs["pd"]
