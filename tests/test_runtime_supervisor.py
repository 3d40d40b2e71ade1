"""The supervisor in the runtime loop (the demo's scenario at CI size): a wall appears, it is
detected and isolated, the loop goes soft; the wall is removed, the fault clears and the loop
returns to stiff; a nominal run raises no alarm in its first second; the supervisor is handed
the voltage the drive held over the tick that ended (the Supervisor protocol's ``applied``).

The supervisor is fitted on 20 s of nominal running of the simulated stage's true parameters
(``stages.sim.run_closed_loop``, the same plant as the runtime's sim backend)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from stages import build_stage
from stages.runtime.backends.sim import SimConfig, sim_backend, true_params
from stages.runtime.loop import LoopConfig, run_loop
from stages.runtime.safety import SafetyLimits
from stages.runtime.scenario import Fig8, read_columns
from stages.sim import run_closed_loop
from stages.supervisor import (EventKind, FaultClass, SupervisorLog, TwinSupervisor,
                               fit_supervisor)

SCENARIO = Fig8(t_on=1.3, t_off=2.4, duration=3.4)


@pytest.fixture(scope="module")
def supervisor() -> TwinSupervisor:
    r = run_closed_loop(build_stage(true_params()), SCENARIO.reference(), 20.0,
                        SCENARIO.controllers()["stiff"])
    log = SupervisorLog(r.t, r.applied, r.counts, r.reference, name="nominal")
    return TwinSupervisor(fit_supervisor([log]))


def _run(sup: Any, faults: Any, duration: float) -> Any:
    be = sim_backend(SimConfig(realtime=False, faults=faults))
    try:
        return run_loop(be, SCENARIO.controllers(), SCENARIO.reference(),
                        LoopConfig(duration=duration,
                                   limits=SafetyLimits(max_overruns=900, watchdog=0.25)),
                        supervisor=sup)
    finally:
        be.close()


def test_wall_detected_soft_then_removed_back_to_stiff(supervisor: TwinSupervisor) -> None:
    res = _run(supervisor, SCENARIO.fault(), SCENARIO.duration)
    assert not res.faults
    det = [e for e in res.events if e.kind is EventKind.DETECTION]
    iso = [e for e in res.events if e.kind is EventKind.ISOLATION]
    clr = [e for e in res.events if e.kind is EventKind.CLEAR]
    assert det and SCENARIO.t_on <= det[0].t < SCENARIO.t_on + 0.1
    assert iso[0].fault is FaultClass.OBSTRUCTION
    modes = [m for _, m in res.switches]
    assert modes == ["soft", "stiff"]                        # one switch each way
    t_soft, t_stiff = (t for t, _ in res.switches)
    assert t_soft < SCENARIO.t_off < t_stiff < SCENARIO.t_off + 0.6
    assert clr and clr[0].fault is FaultClass.OBSTRUCTION


def test_no_alarm_in_the_first_second_of_a_nominal_run(supervisor: TwinSupervisor) -> None:
    res = _run(supervisor, None, 1.2)
    assert res.events == () and res.switches == () and not res.faults


@dataclass(frozen=True)
class _Spy:
    """A Supervisor that records the ``applied`` it is handed and never objects."""

    seen: list[float]
    dt: float = 1e-3

    def init(self) -> None:
        return None

    def step(self, state: Any, t: float, measurement: Any, reference: float,
             applied: float) -> tuple[Any, None]:
        from stages.supervisor import Mode, Verdict
        self.seen.append(applied)
        return Verdict(Mode.STIFF), None


def test_supervisor_gets_the_voltage_held_over_the_last_tick(tmp_path: Any) -> None:
    seen: list[float] = []
    be = sim_backend(SimConfig(realtime=False))
    try:
        run_loop(be, SCENARIO.controllers(), SCENARIO.reference(),
                 LoopConfig(duration=0.2, auto=False), supervisor=_Spy(seen),
                 log_path=tmp_path / "run.csv")
    finally:
        be.close()
    applied = read_columns(tmp_path / "run.csv")["voltage"]     # applied from row k on
    assert len(seen) == applied.size
    assert seen[0] == 0.0                                    # nothing applied before tick 0
    np.testing.assert_allclose(seen[1:], applied[:-1], rtol=1e-9)   # row k: set at tick k
    assert np.any(applied != 0.0)
