"""Fault benchmark of the twin supervisor (issue 7): detection, isolation, reaction, adaptation.

Units drawn 10-20 % away from the twin, each fitted on 30 s of its nominal running; faults of
three sizes at random onsets on random trajectories (closed loop: the supervisor's requested
mode is obeyed), with and without current sensing; nominal runs count false alarms (half of
the nominal hours without, half with current sensing); the scalar supervisor's cost per tick
is timed on a replay. All runs are numpy batches (the compiled plant's ``step_batch`` and the
batch supervisor), split over ``--workers`` processes: each worker compiles the plant of one
wall side and runs that side's fault batches and one nominal batch.

    python benchmarks/faults.py                 # the issue's scale: >= 50 runs per cell, 10 h
    python benchmarks/faults.py --quick         # reduced size while iterating (~1 min)
    python benchmarks/faults.py [--units 2] [--runs 50] [--hours 10] [--duration 3]
                                [--workers 2] [--json] [--plots DIR] [--no-progress]

Prints the table of ``docs/anomaly.md`` (per fault kind and size: runs, missed, delay p50/p95,
isolated correctly 100 ms after the detection, false alarms before the onset, peak contact
force and time at saturated voltage after an obstruction, adaptation error after a 1.5x
friction change), the confusion matrix and the summary against the issue's targets; ``--plots``
writes the delay/isolation bars, the confusion matrix and the delay distributions.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_meta  # noqa: E402

from stages import Measurement  # noqa: E402
from stages.supervisor import TwinSupervisor  # noqa: E402
from stages.supervisor.benchmark import (ABRUPT, CATALOGUE, EXPECTED, NO_EFFECT,  # noqa: E402
                                         FaultResult,
                                         draw_unit, fault_batch, fit_units, nominal_runs,
                                         summarize)
from stages.supervisor.kernel import FAULT_CODES  # noqa: E402

#: columns of the confusion matrix (the classes, then no detection)
PREDICTED = (*FAULT_CODES, "none")
TRUE_CLASSES = ("obstruction", "load", "friction", "encoder", "supply", "driver")
FIT_SECONDS = 30.0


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


def _plan(args: argparse.Namespace) -> dict[str, Any]:
    """The jobs: one fault batch per (sensing, wall side, unit), nominal batches (half the
    hours without, half with current sensing); dealt round-robin to the workers."""
    per = max(1, math.ceil(args.runs / (2 * args.units)))   # half the runs on each wall side
    n_nom = max(1, int(round(args.hours * 3600 / args.nominal_run)))
    half = [(n_nom + 1) // 2, n_nom // 2]
    jobs: list[tuple[Any, ...]] = [("nominal", i % args.units, bool(i % 2), m, i)
                                   for i, m in enumerate(half) if m > 0]
    jobs += [("faults", u, cur, side, (2 * int(cur) + (0 if side == 1 else 1)) * args.units + u)
             for cur in (False, True) for side in (1, -1) for u in range(args.units)]
    cases = [(kind, si) for kind in CATALOGUE for si in range(3)]
    n = int(round(args.duration / 1e-3))
    ticks_fault = 2 * 2 * args.units * len(cases) * per * n
    ticks_nom = n_nom * int(round(args.nominal_run / 1e-3))
    return dict(per=per, jobs=jobs, cases=cases, n_nominal=n_nom,
                total=ticks_fault + ticks_nom)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the benchmark as planned; the table, confusion matrix, distributions, summary."""
    from stages.supervisor.batchsim import _plant
    from stages.supervisor.parallel import fork_map
    t_start = time.perf_counter()
    load0 = os.getloadavg()[0]
    rng = np.random.default_rng(args.seed)
    units = [draw_unit(rng) for _ in range(args.units)]
    plan = _plan(args)
    cases, per = plan["cases"], plan["per"]
    if not args.no_progress:
        print("compiling the plant, fitting the units ...", file=sys.stderr)
    _plant(1)        # one compiled plant serves both wall sides (mirrored): before the fork
    t_compile = time.perf_counter() - t_start
    cfgs = fit_units(units, FIT_SECONDS, seed=args.seed)
    t_fit = time.perf_counter() - t_start - t_compile

    def job(j: tuple[Any, ...], progress: Any) -> tuple[Any, ...]:
        c0 = time.process_time()
        if j[0] == "faults":
            _, u, cur, side, idx = j
            out: Any = fault_batch(cfgs[(u, cur)], units[u], cases, per, has_current=cur,
                                   duration=args.duration, side=side,
                                   seed=args.seed * 1000 + idx, progress=progress)
        else:
            _, u, cur, m, i = j
            out = (*nominal_runs(cfgs[(u, cur)], units[u], m, args.nominal_run,
                                 has_current=cur, seed=args.seed * 7 + 100 * i,
                                 progress=progress), cur)
        return j[0], out, time.process_time() - c0, os.getloadavg()[0]

    done = fork_map(job, plan["jobs"], workers=args.workers, total=float(plan["total"]),
                    desc="fault benchmark", show=not args.no_progress)
    results: list[FaultResult] = [r for kind, out, _, _ in done if kind == "faults" for r in out]
    nominal: list[tuple[float, int, bool]] = [out for kind, out, _, _ in done
                                              if kind == "nominal"]
    cpu = {k: sum(c for kk, _, c, _ in done if kk == k) for k in ("faults", "nominal")}
    loads = [ld for *_, ld in done]
    t_runs = time.perf_counter() - t_start
    merged = _merge(results)
    table = summarize(merged)
    secs = sum(s for s, _, _ in nominal)
    alarms = sum(a for _, a, _ in nominal)
    by_sense = {c: (sum(s for s, _, cc in nominal if cc == c) / 3600,
                    sum(a for _, a, cc in nominal if cc == c)) for c in (False, True)}
    cost, cost_wall = _cost_per_tick(cfgs[(0, False)])
    confusion = _confusion(merged)
    delays = {f"{r.kind}[{r.size_index}]{'+i' if r.current else ''}":
              [float(d) for d in r.delay if np.isfinite(d)] for r in merged}
    adapt = {("+i" if r.current else "no current"): [float(a) for a in r.adapt_error
                                                     if np.isfinite(a)]
             for r in merged if r.kind == "friction" and r.size_index == 1}
    adapt_w = {("+i" if r.current else "no current"): [float(a) for a in r.adapt_total
                                                       if np.isfinite(a)]
               for r in merged if r.kind == "friction" and r.size_index == 1}
    iso = [v["isolated_ok"] for k, v in table.items()
           if k.split("[")[0] in ABRUPT and not k.startswith("encoder_lost[0")]
    iso_runs = [(v["isolated_ok"], v["runs"]) for k, v in table.items()
                if k.split("[")[0] in ABRUPT and not k.startswith("encoder_lost[0")]
    hard = [v for k, v in table.items() if k.startswith("wall_hard")]
    missed_ml = sum(v["missed"] for k, v in table.items()
                    if k.split("[")[0] in ABRUPT and "[0]" not in k)
    missed_runs = [f"{r.kind}[{r.size_index}]{'+i' if r.current else ''}: peak contact "
                   f"{r.peak_force[i]:.0f} N" for r in merged
                   if r.kind in ABRUPT and r.size_index > 0
                   for i, k in enumerate(r.klass) if k != NO_EFFECT and not np.isfinite(r.delay[i])]
    all_adapt = [a for v in adapt.values() for a in v]
    all_w = [a for v in adapt_w.values() for a in v]
    summary = {
        "hard obstruction delay p95 [ms]": max(v["p95_ms"] for v in hard),
        "false alarms per hour (nominal)": alarms / (secs / 3600),
        "nominal hours": secs / 3600,
        "nominal hours / false alarms without current": list(by_sense[False]),
        "nominal hours / false alarms with current": list(by_sense[True]),
        "early alarms in fault runs": int(sum(v["early"] for v in table.values())),
        "missed medium/large abrupt faults": missed_ml,
        "missed medium/large abrupt runs (peak contact force of walls)": missed_runs,
        "isolation correct 100 ms after detection (abrupt, mean of cells)": float(np.mean(iso)),
        "isolation correct 100 ms after detection (abrupt, all runs)":
            float(sum(a * n for a, n in iso_runs) / max(1, sum(n for _, n in iso_runs))),
        "adapted friction error 2 s after 1.5x, median [-]":
            float(np.median(all_adapt)) if all_adapt else math.nan,
        "adapted friction error 2 s after 1.5x, p90 [-]":
            float(np.quantile(all_adapt, 0.9)) if all_adapt else math.nan,
        "adapted friction within 5 % after 2 s [share of runs]":
            float(np.mean(np.array(all_adapt) <= 0.05)) if all_adapt else math.nan,
        "whole twin friction error 2 s after 1.5x, median / p90 [-]":
            [float(np.median(all_w)), float(np.quantile(all_w, 0.9))] if all_w else [],
        "whole twin friction within 5 % after 2 s [share of runs]":
            float(np.mean(np.array(all_w) <= 0.05)) if all_w else math.nan,
        "supervisor cost per tick, Python, CPU time [us]": cost * 1e6,
        "supervisor cost per tick, Python, wall time [us]": cost_wall * 1e6,
        "wall time [s]": time.perf_counter() - t_start,
        "compile / fit / runs (all workers) [s]": [t_compile, t_fit,
                                                   t_runs - t_compile - t_fit],
        "load at start / mean at job ends / end": [load0, float(np.mean(loads)),
                                                   os.getloadavg()[0]],
        "CPU time of the fault / nominal jobs [s]": [cpu["faults"], cpu["nominal"]]}
    meta = machine_meta(1)
    meta.update(units=args.units, runs=2 * plan["per"] * args.units, duration=args.duration,
                workers=args.workers, hours=args.hours, seed=args.seed)
    return {"meta": meta, "table": table, "summary": summary, "confusion": confusion,
            "delays_s": delays, "adapt_error": adapt, "adapt_error_whole": adapt_w}


def _merge(results: list[FaultResult]) -> list[FaultResult]:
    merged = []
    for kind in CATALOGUE:
        for si in range(3):
            for cur in (False, True):
                rs = [r for r in results if r.kind == kind and r.size_index == si
                      and r.current == cur]
                if not rs:
                    continue
                arrays = {f: np.concatenate([getattr(r, f) for r in rs])
                          for f in ("delay", "early", "peak_force", "saturated", "adapt_error",
                                    "adapt_total")}
                merged.append(FaultResult(kind, si, cur, klass=sum((r.klass for r in rs), []),
                                          **arrays))
    return merged


def _confusion(merged: list[FaultResult]) -> dict[str, dict[str, dict[str, int]]]:
    """Counts of (true class -> class 100 ms after the detection) over the abrupt faults
    (medium and large; small sizes separately), by sensing."""
    out: dict[str, dict[str, dict[str, int]]] = {}
    for cur in (False, True):
        for small in (False, True):
            key = f"{'current' if cur else 'no current'}, {'small' if small else 'medium+large'}"
            m = {t: {p: 0 for p in PREDICTED} for t in TRUE_CLASSES}
            for r in merged:
                if r.current != cur or r.kind not in ABRUPT or (r.size_index == 0) != small:
                    continue
                for k in r.klass:
                    if k == NO_EFFECT:
                        continue
                    m[EXPECTED[r.kind]][k if k in PREDICTED else "unknown"] += 1
            out[key] = m
    return out


def _print(res: dict[str, Any]) -> None:
    meta, table, summary = res["meta"], res["table"], res["summary"]
    print(f"fault benchmark ({meta['date']}, {meta['cpus']} CPUs, {meta['workers']} workers, "
          f"load {meta['load']:.2f}; {meta['units']} units, {meta['runs']} runs per "
          f"fault/size/sensing, {meta['hours']:g} nominal h)")
    print("| fault [size] (+i: current) | runs | missed | delay p50 [ms] | p95 [ms] | "
          "isolated ok | early alarms | peak force [N] | saturated [s] | adapt err |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for k, v in table.items():
        print(f"| {k} | {v['runs']} | {v['missed']} | {v['p50_ms']:.1f} | {v['p95_ms']:.1f} "
              f"| {v['isolated_ok'] * 100:.0f} % | {v['early']} | {v['peak_force_N']:.0f} | "
              f"{v['saturated_s']:.3f} | {v['adapt_error']:.3f} |")
    for key, m in res["confusion"].items():
        print(f"\nconfusion ({key}; rows: true class, columns: class 100 ms after detection)")
        print("| true \\ isolated | " + " | ".join(PREDICTED) + " |")
        print("| --- " * (len(PREDICTED) + 1) + "|")
        for t, row in m.items():
            print(f"| {t} | " + " | ".join(str(row[p]) for p in PREDICTED) + " |")
    print()
    for k, v in summary.items():
        print(f"{k}: {v if isinstance(v, (str, list, dict)) else f'{v:.4g}'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="reduced size: --runs 8 --hours 0.2 (unless given)")
    ap.add_argument("--units", type=int, default=2, help="units (parameter draws)")
    ap.add_argument("--runs", type=int, default=None,
                    help="runs per fault, size and sensing (default 50)")
    ap.add_argument("--hours", type=float, default=None,
                    help="simulated nominal hours (default 10)")
    ap.add_argument("--duration", type=float, default=3.0, help="length of a fault run [s]")
    ap.add_argument("--nominal-run", type=float, default=60.0, help="length of a nominal run [s]")
    ap.add_argument("--workers", type=int, choices=(1, 2), default=2, help="processes")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", help="also write the JSON here")
    ap.add_argument("--plots", help="folder for the figures")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    if args.runs is None:
        args.runs = 8 if args.quick else 50
    if args.hours is None:
        args.hours = 0.2 if args.quick else 10.0
    res = run(args)
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1, default=float) + "\n")
    if args.json:
        print(json.dumps(res, indent=1, default=float))
    else:
        _print(res)
    if args.plots:
        _plots(Path(args.plots), res)
    return 0


def _plots(out: Path, res: dict[str, Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    table = res["table"]
    out.mkdir(parents=True, exist_ok=True)
    keys = [k for k in table if not k.endswith("+i")]          # without current sensing
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    x = np.arange(len(keys))
    ax[0].bar(x - 0.2, [table[k]["p95_ms"] for k in keys], 0.4, label="p95")
    ax[0].bar(x - 0.2, [table[k]["p50_ms"] for k in keys], 0.4, label="p50")
    ax[0].bar(x + 0.2, [table[k + "+i"]["p95_ms"] for k in keys], 0.4, label="p95 (+i)",
              alpha=0.6)
    ax[0].set_ylabel("detection delay [ms]")
    ax[0].set_yscale("log")
    ax[0].set_ylim(bottom=0.5)                   # encoder faults: 0 ms (decided at once)
    ax[0].legend(fontsize=7)
    ax[1].bar(x - 0.2, [table[k]["isolated_ok"] * 100 for k in keys], 0.4, label="no current")
    ax[1].bar(x + 0.2, [table[k + "+i"]["isolated_ok"] * 100 for k in keys], 0.4,
              label="current")
    ax[1].axhline(90, color="k", lw=0.8, ls="--")
    ax[1].set_ylabel("isolated correctly [%]")
    ax[1].set_xticks(x, keys, rotation=70, fontsize=7)
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "faults_delay_isolation.png", dpi=80)
    plt.close(fig)
    conf = res["confusion"]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for a, key in zip(axs, ("no current, medium+large", "current, medium+large")):
        m = np.array([[conf[key][t][p] for p in PREDICTED] for t in TRUE_CLASSES], float)
        frac = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
        a.imshow(frac, cmap="Blues", vmin=0, vmax=1)
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                if m[i, j]:
                    a.text(j, i, f"{int(m[i, j])}", ha="center", va="center", fontsize=7,
                           color="w" if frac[i, j] > 0.5 else "k")
        a.set_xticks(range(len(PREDICTED)), PREDICTED, rotation=45, fontsize=7)
        a.set_yticks(range(len(TRUE_CLASSES)), TRUE_CLASSES, fontsize=7)
        a.set_title(f"{key} (runs)", fontsize=9)
        a.set_xlabel("class 100 ms after the detection")
    axs[0].set_ylabel("injected fault")
    fig.tight_layout()
    fig.savefig(out / "faults_confusion.png", dpi=80)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    groups = [k for k in CATALOGUE if not k.startswith("encoder")]
    for kind in groups:
        d = np.sort(np.concatenate([np.asarray(v, dtype=float)
                                    for k, v in res["delays_s"].items()
                                    if k.split("[")[0] == kind and "[0]" not in k]
                                   or [np.zeros(0)]))
        if d.size:
            ax.step(d * 1e3, np.arange(1, d.size + 1) / d.size, where="post", label=kind)
    ax.set_xscale("log")
    ax.set_xlabel("detection delay [ms] (medium and large sizes, both sensings)")
    ax.set_ylabel("share of detected runs")
    ax.axvline(20, color="k", lw=0.8, ls="--")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "faults_delay_cdf.png", dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
