"""Benchmark: the runtime's 1 kHz loop on the simulated stage (``stages.runtime``).

Measured in the same run:

* the loop in real time (monotonic clock, absolute deadlines, skipped slots) with the stiff
  PD, the twin in lockstep and the twin supervisor (:class:`stages.supervisor.TwinSupervisor`),
  once at normal priority and once asking for SCHED_FIFO + mlockall (reported as obtained or
  refused): ``|period error|`` p50 / p99 / max (target p99 <= 100 us), deadline overruns, the
  whole tick's work;
* the tick's own work, twin + controller + supervisor, from a faster-than-real-time run of the
  same loop (virtual clock, so nothing waits): p50 / p99 (target <= 50 us), against the plant
  step alone as the baseline of the same run.

Timing depends on the machine's load (shown in the heading); nothing here is asserted in tests.
Run: ``.venv/bin/python benchmarks/loop_jitter.py [--duration 5] [--json]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import machine_meta, report  # noqa: E402

from stages import CALIBRATED  # noqa: E402
from stages.control import PDController, Sine  # noqa: E402
from stages.runtime import LoopConfig, SafetyLimits, Twin, run_loop  # noqa: E402
from stages.runtime.backends.sim import SimConfig, sim_backend  # noqa: E402
from stages.supervisor import SupervisorConfig, TwinSupervisor  # noqa: E402

US = 1e6


def _run(realtime: bool, duration: float, priority: int | None, lock: bool):  # type: ignore[no-untyped-def]
    be = sim_backend(SimConfig(realtime=realtime))
    ctl = {"stiff": PDController.stiff(), "soft": PDController.soft()}
    sup = TwinSupervisor(SupervisorConfig.from_params(CALIBRATED, fitted=True))
    cfg = LoopConfig(duration=duration, priority=priority, lock_memory=lock,
                     limits=SafetyLimits(max_overruns=10 ** 9, watchdog=None))
    try:
        return run_loop(be, ctl, Sine(amplitude=1e-3, frequency=0.5), cfg, supervisor=sup,
                        twin=Twin()).jitter
    finally:
        be.close()


def _plant_step_us(n: int = 5000) -> float:
    tw = Twin()
    x = tw.model.initial_state(0.0).tolist()
    step = tw.stepper.step_list
    t0 = time.perf_counter()
    for _ in range(n):
        x = step(x, [1.0, 0.0])
    return (time.perf_counter() - t0) / n * US


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="seconds per real-time run")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    sched = []
    for label, prio, lock in (("normal priority", None, False), ("SCHED_FIFO 80 + mlockall", 80,
                                                                 True)):
        j = _run(True, args.duration, prio, lock)
        sched.append(j.realtime)
        rows += [
            dict(name=f"real time, {label}: |period error| p50", value=j.period_p50 * US,
                 unit="us", target="", ok=None),
            dict(name=f"real time, {label}: |period error| p99", value=j.period_p99 * US,
                 unit="us", target="<= 100", ok=j.period_p99 * US <= 100),
            dict(name=f"real time, {label}: |period error| max", value=j.period_max * US,
                 unit="us", target="", ok=None),
            dict(name=f"real time, {label}: overruns (skipped slots)", value=float(j.overruns),
                 unit="", target="", ok=None),
            dict(name=f"real time, {label}: whole tick p99", value=j.work_p99 * US, unit="us",
                 target="", ok=None),
        ]
    # faster than real time (nothing waits), at SCHED_FIFO when permitted so that the figure is
    # the tick's work, not the time slices of other processes on a loaded machine
    fast = _run(False, min(args.duration, 2.0), 80, False)
    base = statistics.median(_plant_step_us() for _ in range(3))
    rows += [
        dict(name="tick work (twin + controller + supervisor) p50", value=fast.core_p50 * US,
             unit="us", target="<= 50", ok=fast.core_p50 * US <= 50),
        dict(name="tick work (twin + controller + supervisor) p99", value=fast.core_p99 * US,
             unit="us", target="", ok=None),
        dict(name="baseline: one plant step of the twin (compiled RK4)", value=base, unit="us",
             target="", ok=None),
        dict(name="tick work p50 / plant step", value=fast.core_p50 * US / base, unit="x",
             target="", ok=None),
    ]
    meta = machine_meta(1)
    meta["euid"] = os.geteuid()
    meta["scheduling"] = {"normal priority": sched[0], "SCHED_FIFO 80 + mlockall": sched[1],
                          "tick work run": fast.realtime}
    report("Runtime loop jitter (stages.runtime, sim backend)", rows, meta, args.json)
    if not args.json:
        for k, v in meta["scheduling"].items():
            print(f"scheduling obtained, {k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
