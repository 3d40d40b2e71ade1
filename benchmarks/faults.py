"""Fault benchmark of the twin supervisor (issue 7): detection, isolation, reaction, adaptation.

Units drawn 10-20 % away from the twin, each fitted on 30 s of its nominal running; faults of
three sizes at random onsets on random trajectories (closed loop: the supervisor's requested
mode is obeyed), with and without current sensing; nominal runs count false alarms; the scalar
supervisor's cost per tick is timed on a replay. All runs are batches (numpy over runs).

    python benchmarks/faults.py [--units 2] [--runs 50] [--hours 10] [--duration 3] [--json]
                                [--plots DIR]

Prints the table of ``docs/anomaly.md`` (per fault kind and size: runs, missed, delay p50/p95,
isolated correctly 100 ms after the detection, false alarms before the onset, peak contact
force and time at saturated voltage after an obstruction, adaptation error after a 1.5x
friction change) and the summary against the issue's targets.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_meta  # noqa: E402

from stages import Measurement  # noqa: E402
from stages.supervisor import TwinSupervisor  # noqa: E402
from stages.supervisor.benchmark import (ABRUPT, CATALOGUE, FaultResult,  # noqa: E402
                                         draw_unit, fault_batch, fit_units, nominal_runs,
                                         summarize)


def _cost_per_tick(cfg, n: int = 20000) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """CPU time and wall time per scalar supervisor tick [s] (the CPU time is what the tick
    costs; the wall time also counts the other processes of a loaded machine)."""
    sup = TwinSupervisor(cfg)
    s = sup.init()
    cpm = cfg.twin.counts_per_metre
    ms = [Measurement(k * 1e-3, c, c / cpm)
          for k, c in ((k, int(2000 * math.sin(k * 3e-3))) for k in range(n))]
    t0, c0 = time.perf_counter(), time.process_time()
    for m in ms:
        s = sup.step(s, m.t, m, 0.0, 3.0)[1]
    return (time.process_time() - c0) / n, (time.perf_counter() - t0) / n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--units", type=int, default=2, help="units (parameter draws)")
    ap.add_argument("--runs", type=int, default=50, help="runs per fault, size and sensing")
    ap.add_argument("--hours", type=float, default=10.0, help="simulated nominal hours")
    ap.add_argument("--duration", type=float, default=3.0, help="length of a fault run [s]")
    ap.add_argument("--nominal-run", type=float, default=60.0, help="length of a nominal run [s]")
    ap.add_argument("--batch", type=int, default=400, help="nominal runs per batch")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--plots", help="folder for the figures")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    units = [draw_unit(rng) for _ in range(args.units)]
    cfgs = fit_units(units, seed=args.seed)
    t_fit = time.perf_counter() - t_start
    results = []
    per = max(1, args.runs // args.units // 2)          # half the runs on each wall side
    cases = [(kind, si) for kind in CATALOGUE for si in range(3)]
    total = 2 * 2 * args.units
    done = 0
    for cur in (False, True):
        for side in (1, -1):
            for u, p in enumerate(units):
                results += fault_batch(cfgs[(u, cur)], p, cases, per, has_current=cur,
                                       duration=args.duration, side=side,
                                       seed=args.seed * 1000 + done)
                done += 1
                print(f"\r  fault batches {done}/{total}", end="", file=sys.stderr)
    print(file=sys.stderr)
    merged = []
    for kind in CATALOGUE:
        for si in range(3):
            for cur in (False, True):
                rs = [r for r in results if r.kind == kind and r.size_index == si
                      and r.current == cur]
                merged.append(FaultResult(kind, si, cur, *(np.concatenate(
                    [getattr(r, f) for r in rs]) for f in ("delay", "early")),
                    sum((r.klass for r in rs), []),
                    *(np.concatenate([getattr(r, f) for r in rs])
                      for f in ("peak_force", "saturated", "adapt_error"))))
    table = summarize(merged)
    t_faults = time.perf_counter() - t_start - t_fit
    secs, alarms = 0.0, 0
    n_runs = max(1, int(round(args.hours * 3600 / args.nominal_run)))
    left = n_runs
    b = 0
    while left > 0:
        m = min(args.batch, left)
        u = b % len(units)
        s, a = nominal_runs(cfgs[(u, False)], units[u], m, args.nominal_run, seed=b)
        secs += s
        alarms += a
        left -= m
        b += 1
        print(f"\r  nominal hours {secs / 3600:.2f}/{args.hours:g}", end="", file=sys.stderr)
    print(file=sys.stderr)
    t_nom = time.perf_counter() - t_start - t_fit - t_faults
    cost, cost_wall = _cost_per_tick(cfgs[(0, False)])
    iso = [v["isolated_ok"] for k, v in table.items()
           if k.split("[")[0] in ABRUPT and not k.startswith("encoder_lost[0")]
    hard = [v for k, v in table.items() if k.startswith("wall_hard")]
    missed_ml = sum(v["missed"] for k, v in table.items()
                    if k.split("[")[0] in ABRUPT and "[0]" not in k)
    adapt = [v["adapt_error"] for k, v in table.items() if k.startswith("friction[1]")]
    summary = {
        "hard obstruction delay p95 [ms]": max(v["p95_ms"] for v in hard),
        "false alarms per hour (nominal)": alarms / (secs / 3600),
        "nominal hours": secs / 3600,
        "missed medium/large abrupt faults": missed_ml,
        "isolation correct 100 ms after detection (abrupt, mean)": float(np.mean(iso)),
        "adapted friction error 2 s after 1.5x [-]": float(np.nanmax(adapt)),
        "supervisor cost per tick, Python, CPU time [us]": cost * 1e6,
        "supervisor cost per tick, Python, wall time (loaded machine) [us]": cost_wall * 1e6,
        "wall time [s]": time.perf_counter() - t_start,
        "fit / faults / nominal [s]": f"{t_fit:.0f} / {t_faults:.0f} / {t_nom:.0f}"}
    meta = machine_meta(1)
    meta.update(units=args.units, runs=2 * per * args.units, duration=args.duration)
    if args.json:
        print(json.dumps({"meta": meta, "table": table, "summary": summary}, indent=2,
                         default=float))
    else:
        print(f"fault benchmark ({meta['date']}, {meta['cpus']} CPUs, load {meta['load']:.2f}; "
              f"{args.units} units, {2 * per * args.units} runs per fault/size/sensing)")
        print("| fault [size] (+i: current) | runs | missed | delay p50 [ms] | p95 [ms] | "
              "isolated ok | early alarms | peak force [N] | saturated [s] | adapt err |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for k, v in table.items():
            print(f"| {k} | {v['runs']} | {v['missed']} | {v['p50_ms']:.1f} | {v['p95_ms']:.1f} "
                  f"| {v['isolated_ok'] * 100:.0f} % | {v['early']} | {v['peak_force_N']:.0f} | "
                  f"{v['saturated_s']:.3f} | {v['adapt_error']:.3f} |")
        print()
        for k, v in summary.items():
            print(f"{k}: {v if isinstance(v, str) else f'{v:.4g}'}")
    if args.plots:
        _plots(Path(args.plots), table)
    return 0


def _plots(out: Path, table: dict) -> None:  # type: ignore[type-arg]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out.mkdir(parents=True, exist_ok=True)
    keys = [k for k in table if not k.endswith("+i")]          # without current sensing
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    x = np.arange(len(keys))
    ax[0].bar(x, [table[k]["p95_ms"] for k in keys], label="p95")
    ax[0].bar(x, [table[k]["p50_ms"] for k in keys], label="p50")
    ax[0].set_ylabel("detection delay [ms]")
    ax[0].set_yscale("log")
    ax[0].set_ylim(bottom=0.5)                   # encoder faults: 0 ms (decided at once)
    ax[0].legend()
    ax[1].bar(x, [table[k]["isolated_ok"] * 100 for k in keys])
    ax[1].set_ylabel("isolated correctly [%]")
    ax[1].set_xticks(x, keys, rotation=70, fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "faults_delay_isolation.png", dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
