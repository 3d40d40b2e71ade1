"""Benchmark: the closed loop of two source trees side by side (e.g. this branch and main).

The workload of ``benchmarks/bench_stage.py`` (the sine sweep under 1 kHz PD, ``CALIBRATED``):
``run_closed_loop`` with its defaults and the whole loop compiled
(:func:`bondgraph.codegen.compile_closed_loop`, with each tree's default plant integrator: RK4
with 8 steps per tick before issue 9, the exponential RK4 with 2 after). Each tree runs in its
own process (its ``stages`` and ``bondgraph`` first on ``sys.path``), the trees alternating,
so that a drifting load hits both alike. Prints wall and CPU-time speeds (x real time) and
the ratios of the first tree to the second; the CPU time is what a loaded machine changes
least.

Run: ``.venv/bin/python benchmarks/bench_stage_trees.py . /work/main [--duration 10]
[--repeat 3] [--rounds 3] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

_CHILD = r"""
import json, statistics, sys, time
tree, D, R = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
sys.path.insert(0, tree)
import numpy as np
import stages
assert stages.__file__.startswith(tree), stages.__file__
from stages import CALIBRATED, PDController, build_stage, run_closed_loop
from stages.control import Chirp
from stages.reproduce import KD_STIFF, SINE_AMPLITUDE
from bondgraph.codegen import DiscretePD, compile_closed_loop
st = build_stage(CALIBRATED)
ctl = PDController(kp=1e5, kd=KD_STIFF, dt=1e-3, v_max=CALIBRATED.V_supply, delay_samples=1)
try:                                      # the exponential step (issue 9) where there is one
    from bondgraph.stepper import Method
    from stages.sim import DEFAULT_SUBSTEPS, plant_linear_part
    kw = dict(substeps=DEFAULT_SUBSTEPS, method=Method.EXP_RK4,
              linear=plant_linear_part(st, CALIBRATED))
except ImportError:
    kw = dict(substeps=8)
loop = compile_closed_loop(st.system, actuator=st.voltage_input, position=st.position_state,
                           **kw)
pd = DiscretePD(kp=1e5, kd=KD_STIFF, u_max=CALIBRATED.V_supply,
                counts_per_unit=st.encoder.counts_per_metre, delay=True)
t = np.arange(int(round(D / 1e-3))) * 1e-3
ref = SINE_AMPLITUDE * np.sin(2 * np.pi * (0.5 * t + 0.5 * (1.5 / D) * t ** 2))
pv = st.system.parameter_vector(st.parameter_values())
run_closed_loop(st, Chirp(SINE_AMPLITUDE, 0.5, 2.0, 0.1), 0.1, ctl)
loop.run(ref[:100], pd, dt=1e-3, p=pv, inputs={st.load_input: 0.0})
out = {"rcl_wall": [], "rcl_cpu": [], "c_wall": [], "c_cpu": []}
for _ in range(R):
    t0, c0 = time.perf_counter(), time.process_time()
    run_closed_loop(st, Chirp(SINE_AMPLITUDE, 0.5, 2.0, D), D, ctl)
    out["rcl_wall"].append(time.perf_counter() - t0)
    out["rcl_cpu"].append(time.process_time() - c0)
    t0, c0 = time.perf_counter(), time.process_time()
    loop.run(ref, pd, dt=1e-3, p=pv, inputs={st.load_input: 0.0})
    out["c_wall"].append(time.perf_counter() - t0)
    out["c_cpu"].append(time.process_time() - c0)
print(json.dumps({k: D / statistics.median(v) for k, v in out.items()}))
"""

LABELS = {"rcl_wall": "run_closed_loop, wall", "rcl_cpu": "run_closed_loop, CPU",
          "c_wall": "whole loop in C, wall", "c_cpu": "whole loop in C, CPU"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tree", help="source tree measured (e.g. .)")
    ap.add_argument("baseline", help="source tree it is compared with (e.g. /work/main)")
    ap.add_argument("--duration", type=float, default=10.0, help="sweep length [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs per process (median)")
    ap.add_argument("--rounds", type=int, default=3, help="processes per tree, alternating")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    trees = [str(Path(a.tree).resolve()), str(Path(a.baseline).resolve())]
    got: dict[str, list[dict[str, float]]] = {t: [] for t in trees}
    for _ in range(a.rounds):
        for t in trees:
            r = subprocess.run([sys.executable, "-c", _CHILD, t, str(a.duration), str(a.repeat)],
                               capture_output=True, text=True, check=True)
            got[t].append(json.loads(r.stdout.strip().splitlines()[-1]))
    med = {t: {k: statistics.median(d[k] for d in got[t]) for k in LABELS} for t in trees}
    if a.json:
        print(json.dumps({"duration_s": a.duration, "x_real_time": med, "rounds": got},
                         indent=2))
        return 0
    print(f"{a.duration:g} s sweep, x real time (median of {a.rounds} processes x "
          f"{a.repeat} runs)")
    print(f"{'':26s} {Path(trees[0]).name:>12s} {Path(trees[1]).name:>12s} {'ratio':>8s}")
    for k, label in LABELS.items():
        x, b = med[trees[0]][k], med[trees[1]][k]
        print(f"{label:26s} {x:12.1f} {b:12.1f} {x / b:7.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
