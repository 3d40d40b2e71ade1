"""Runtime safety: each trigger drives the outputs to the safe state within one tick, latches,
and the log holds every tick afterwards (simulated stage, virtual clock: real loop, real log)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from stages import PDController, Wall
from stages.control import Measurement
from stages.faults import DriverFault, EncoderSpike, EncoderStuck, WallFault
from stages.logs import read_log
from stages.runtime import (Backend, Lifecycle, LifecycleError, LoopConfig, SafetyLimits,
                            Trigger, run_loop)
from stages.runtime.backends.sim import SimConfig, sim_backend
from stages.runtime.safety import TRIGGER_BITS
from stages.runtime.scenario import read_columns
from stages.supervisor import FaultClass, Mode, Verdict
from stages.supervisor.base import EventKind, SupervisorEvent

PD = {"stiff": PDController(kp=1e5, kd=3800.0)}
CPM = 2.1e7


def sine(a: float = 1e-3, f: float = 1.0):  # type: ignore[no-untyped-def]
    return lambda t: a * math.sin(2 * math.pi * f * t)


def run(tmp_path: Path, *, faults=(), estop=None, ref=sine(),  # type: ignore[no-untyped-def]
        limits: SafetyLimits = SafetyLimits(), duration: float = 0.6, controllers=PD,
        backend: Backend | None = None, **kw):
    be = backend or sim_backend(SimConfig(realtime=False, faults=faults, estop=estop))
    cfg = LoopConfig(duration=duration, limits=limits, stop_on_fault=False)
    log = tmp_path / "run.csv"
    res = run_loop(be, controllers, ref, cfg, log_path=log, **kw)
    return be, res, read_columns(log), log


def assert_safe_and_latched(res, cols, log, trigger: Trigger) -> float:  # type: ignore[no-untyped-def]
    assert res.faults, "no fault latched"
    t_f, trig, detail = res.faults[0]
    assert trig is trigger, (trig, detail)
    assert res.lifecycle.state.value == "faulted" and res.lifecycle.trigger is trigger
    t = cols["time"]
    i = int(abs(t - t_f).argmin())
    assert abs(t[i] - t_f) < 1e-9
    # the tick that detected it applied no voltage; so did every later one (latched)
    assert all(v == 0.0 for v in cols["voltage"][i:])
    assert all(m == 2 for m in cols["mode"][i:])
    assert all(int(f) & TRIGGER_BITS[trigger] for f in cols["faults"][i:])
    assert not any(int(f) for f in cols["faults"][:i])
    # the log is complete: every tick of the run, readable by the project's log reader
    assert len(t) == res.ticks == read_log(log).n
    return t_f


def test_lifecycle_latches_until_cleared() -> None:
    life = Lifecycle().configure().arm().fault(Trigger.ESTOP, "pressed", 1.0)
    assert life.fault(Trigger.OVERSPEED, "later").trigger is Trigger.ESTOP   # first one stays
    with pytest.raises(LifecycleError, match=r"faulted \(estop: pressed\); clear\(\) the fault"):
        life.arm()
    assert life.clear().arm().armed
    with pytest.raises(LifecycleError, match="unconfigured; configure"):
        Lifecycle().arm()
    with pytest.raises(LifecycleError, match="no fault to clear"):
        Lifecycle().configure().clear()


def test_nominal_run_has_no_fault_and_tracks(tmp_path: Path) -> None:
    be, res, cols, log = run(tmp_path, duration=1.0)
    assert not res.faults and res.stopped_by == "duration"
    err = cols["reference"] - cols["counts"] / CPM
    assert abs(err[cols["time"] > 0.3]).max() < 0.3e-3       # 1 mm, 1 Hz sine
    assert be.drive.duty == 0.0                               # safe after the run


@pytest.mark.parametrize("faults, estop, trigger", [
    ((), 0.2, Trigger.ESTOP),
    (DriverFault(t_on=0.2, t_off=0.25), None, Trigger.DRIVER_FAULT),   # latched after it clears
    (EncoderSpike.at(0.2, jump=40000), None, Trigger.ENCODER),
])
def test_injected_faults(tmp_path: Path, faults, estop, trigger: Trigger) -> None:  # type: ignore[no-untyped-def]
    be, res, cols, log = run(tmp_path, faults=faults, estop=estop)
    t_f = assert_safe_and_latched(res, cols, log, trigger)
    assert abs(t_f - 0.2) <= 1.5e-3
    assert be.drive.duty == 0.0


def test_following_error(tmp_path: Path) -> None:
    # a stuck counter: the loop believes the carriage stands still while the reference moves
    _, res, cols, log = run(tmp_path, faults=EncoderStuck(t_on=0.1),
                            limits=SafetyLimits(following_error=0.5e-3, max_speed=None,
                                                stall_voltage=None))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.FOLLOWING_ERROR)
    assert 0.1 < t_f < 0.3


def test_soft_travel_limit(tmp_path: Path) -> None:
    _, res, cols, log = run(tmp_path, ref=lambda t: 2e-3,
                            limits=SafetyLimits(travel=(-1e-3, 1e-3), following_error=None))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.TRAVEL_LIMIT)
    x = cols["counts"] / CPM
    i = int(abs(cols["time"] - t_f).argmin())
    assert x[i] > 1e-3 >= x[i - 1]                  # the first tick beyond the limit


def test_overcurrent_overspeed_stall(tmp_path: Path) -> None:
    _, res, cols, log = run(tmp_path, ref=lambda t: 2e-3,
                            limits=SafetyLimits(max_current=1.0))
    assert_safe_and_latched(res, cols, log, Trigger.OVERCURRENT)
    _, res, cols, log = run(tmp_path, ref=lambda t: 2e-3,
                            limits=SafetyLimits(max_speed=5e-3, following_error=None))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.OVERSPEED)
    assert t_f < 0.1                                # 24 V reaches 5 mm/s within tens of ms
    wall = WallFault(Wall(position=0.2e-3))
    _, res, cols, log = run(tmp_path, faults=wall, ref=lambda t: 2e-3,
                            limits=SafetyLimits(stall_time=0.2, following_error=None))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.STALL)
    assert 0.2 < t_f < 0.4


class _Backwards:
    """An encoder wired with the wrong sign (the real sim encoder, negated)."""

    def __init__(self, enc):  # type: ignore[no-untyped-def]
        self.enc = enc

    def read(self):  # type: ignore[no-untyped-def]
        r = self.enc.read()
        return type(r)(r.t, -r.counts, r.fault)


def test_runaway_with_a_backwards_encoder(tmp_path: Path) -> None:
    be = sim_backend(SimConfig(realtime=False))
    wrong = Backend("sim", be.drive, _Backwards(be.encoder), be.clock, be.counts_per_metre,
                    homed=True)
    _, res, cols, log = run(tmp_path, backend=wrong, ref=lambda t: 1e-3,
                            limits=SafetyLimits(following_error=None, max_speed=None))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.RUNAWAY)
    assert t_f < 0.4


class _Slow:
    """A controller whose step takes `work` seconds of (virtual) time."""

    def __init__(self, clock, work: float) -> None:  # type: ignore[no-untyped-def]
        self.clock, self.work = clock, work
        self.pd = PDController(kp=1e5)
        self.dt, self.v_max = self.pd.dt, self.pd.v_max

    def init(self):  # type: ignore[no-untyped-def]
        return self.pd.init()

    def step(self, state, t, m, r):  # type: ignore[no-untyped-def]
        if t >= 0.1:
            self.clock.advance(self.work)
        return self.pd.step(state, t, m, r)


def test_overruns_skip_slots_and_fault(tmp_path: Path) -> None:
    be = sim_backend(SimConfig(realtime=False))
    _, res, cols, log = run(tmp_path, backend=be, controllers={"stiff": _Slow(be.clock, 1.5e-3)},
                            limits=SafetyLimits(max_overruns=20, watchdog=None))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.OVERRUNS)
    t = cols["time"]
    # missed slots were skipped, never caught up in a burst: no two ticks closer than 1 ms, and
    # every slot is either run or counted as an overrun
    steps = (1000 * (t[1:] - t[:-1])).round(6)
    assert set(steps) == {1.0, 2.0}
    run_slots = int(((t >= 0.1) & (t <= t_f + 1e-9)).sum())
    all_slots = int(round((t_f - 0.1) / 1e-3)) + 1
    assert all_slots - run_slots == 21 == res.jitter.overruns     # limit 20 per window
    assert t_f < 0.2


def test_watchdog(tmp_path: Path) -> None:
    be = sim_backend(SimConfig(realtime=False))
    _, res, cols, log = run(tmp_path, backend=be, controllers={"stiff": _Slow(be.clock, 25e-3)},
                            limits=SafetyLimits(max_overruns=10 ** 6, watchdog=20e-3))
    t_f = assert_safe_and_latched(res, cols, log, Trigger.WATCHDOG)
    assert 0.1 < t_f < 0.2


class _Raises:
    dt, v_max = 1e-3, 24.0

    def init(self) -> None:
        return None

    def step(self, state, t, m, r):  # type: ignore[no-untyped-def]
        if t >= 0.05:
            raise ZeroDivisionError("bad controller")
        return 24.0, None


def test_exception_in_the_loop(tmp_path: Path) -> None:
    be, res, cols, log = run(tmp_path, controllers={"stiff": _Raises()})
    t_f = assert_safe_and_latched(res, cols, log, Trigger.EXCEPTION)
    assert t_f == pytest.approx(0.05) and "ZeroDivisionError: bad controller" in res.faults[0][2]


class _Stopper:
    dt = 1e-3

    def init(self) -> int:
        return 0

    def step(self, state, t, m, r, applied):  # type: ignore[no-untyped-def]
        if t >= 0.3:
            ev = SupervisorEvent(t, EventKind.ISOLATION, FaultClass.ENCODER, "encoder fault")
            return Verdict(Mode.STOP, (ev,)), state
        return Verdict(Mode.STIFF), state


def test_supervisor_stop(tmp_path: Path) -> None:
    _, res, cols, log = run(tmp_path, supervisor=_Stopper())
    t_f = assert_safe_and_latched(res, cols, log, Trigger.SUPERVISOR)
    assert t_f == pytest.approx(0.3) and res.faults[0][2] == "encoder fault"
    # the supervisor's stop acts after this tick's command: the row of 0.3 s shows 0 V
    assert cols["voltage"][cols["time"] >= 0.3].max() == 0.0


def test_measurement_passes_through() -> None:
    m = Measurement(0.0, 21000, 1e-3)
    assert m.finite
