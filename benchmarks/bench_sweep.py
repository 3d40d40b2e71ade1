"""Benchmarks of batch studies (bondgraph.batch) on the linear stage's 3-state model.

* vectorised fixed-step RK4 over N = 10,000 Monte Carlo cases: ns per sample-step (one case
  advanced by one step), next to a per-case loop of the core ``Stepper`` and a hand-written
  numpy RK4 of the same equations, measured in the same run;
* a local process pool of 2 workers against the same sweep case by case in one process
  (adaptive LSODA per case; pool start-up included): the speed-up.

Usage: ``python benchmarks/bench_sweep.py [--json] [--repeat N] [--quick]``. Prints a table; with
``--json`` one JSON document. Medians of repeats.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta, median_time, report  # noqa: E402
from bench_core import stage_model  # noqa: E402

from bondgraph import Method, Stepper  # noqa: E402
from bondgraph.batch import Adaptive, FixedStep, LogNormal, Normal, monte_carlo, sweep  # noqa: E402

DT = 1e-4


def _spin(n: int) -> int:
    """A pure-Python CPU-bound task (module-level so it pickles)."""
    s = 0
    for i in range(n):
        s += i * i
    return s


def ideal_pool_speedup(repeat: int, workers: int = 2) -> float:
    """Speed-up of 2 processes on 8 independent CPU-bound tasks: what the machine gives now
    (other load on the cores shows here first)."""
    from concurrent.futures import ProcessPoolExecutor
    tasks = [1_500_000] * 8
    t_serial = median_time(lambda: [_spin(n) for n in tasks], repeat)

    def pooled() -> None:
        with ProcessPoolExecutor(workers) as ex:
            list(ex.map(_spin, tasks))
    return t_serial / median_time(pooled, repeat)


def design(n: int, seed: int = 0) -> Any:
    return monte_carlo({"motor.R.R": LogNormal(0.399, 0.05), "carriage.m": LogNormal(1.37, 0.1),
                        "bearing.d": Normal(100.0, 10.0), "P": Normal(0.0, 5.0)}, n, seed=seed)


def hand_numpy_rk4(cases: Any, n_steps: int) -> np.ndarray:
    """The stage's equations written by hand in numpy, same RK4, all cases at once."""
    R = cases.values["motor.R.R"]
    m = cases.values["carriage.m"]
    d = cases.values["bearing.d"]
    P = cases.values["P"]
    L, k, J, n, lead, eta, V = 0.556e-3, 0.03525, 46.1e-7, 21.0, 0.002, 0.79, 24.0
    a = 4 * np.pi**2 * n**2 * eta
    den = m * lead**2 + a * J

    def f(x: np.ndarray) -> np.ndarray:
        i, w = x[0], x[1]
        return np.stack([(V - R * i - k * w) / L,
                         (2 * np.pi * P * n * lead - d * w * lead**2 + a * k * i) / den,
                         w * lead / (2 * np.pi * n)])
    x = np.zeros((3, R.size))
    h = DT
    for _ in range(n_steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="fewer steps and cases")
    a = ap.parse_args(argv)
    rows: list[dict[str, Any]] = []
    stage = stage_model().compile()
    inputs = {"V": 24.0}

    # ---------------------------------------------------------------- vectorised at N = 10,000
    N, steps = 10_000, (50 if a.quick else 200)
    cases = design(N)
    kw = dict(inputs=inputs, integrator=FixedStep(DT), progress=False,
              t_eval=[0.0, steps * DT])
    sweep(stage, design(10), (0.0, steps * DT), **kw)  # lambdify once
    t_vec = median_time(lambda: sweep(stage, cases, (0.0, steps * DT), **kw), a.repeat)
    ns_vec = t_vec / (N * steps) * 1e9
    t_hand = median_time(lambda: hand_numpy_rk4(cases, steps), a.repeat)
    ns_hand = t_hand / (N * steps) * 1e9
    n_loop = 100 if a.quick else 300
    small = design(n_loop)
    t_loop = median_time(lambda: sweep(stage, small, (0.0, steps * DT), vectorise=False, **kw),
                         a.repeat)
    ns_loop = t_loop / (n_loop * steps) * 1e9
    st = Stepper(stage, DT, Method.RK4)
    x, u = [0.0] * 3, [24.0, 0.0]
    t_step = median_time(lambda: [st.step_list(x, u) for _ in range(10_000)], a.repeat) / 1e4
    rows += [
        dict(name=f"vectorised RK4, N={N}: per sample-step", value=ns_vec, unit="ns",
             target="<= 250 ns", ok=ns_vec <= 250),
        dict(name="  baseline: hand-written numpy RK4, same N", value=ns_hand, unit="ns",
             target="", ok=None),
        dict(name="  ratio ours / hand-written", value=ns_vec / ns_hand, unit="x", target="",
             ok=None),
        dict(name=f"  baseline: per-case Stepper loop (N={n_loop})", value=ns_loop, unit="ns",
             target="", ok=None),
        dict(name="  speed-up vectorised vs per-case loop", value=ns_loop / ns_vec, unit="x",
             target="", ok=None),
        dict(name="  bare Stepper.step_list RK4 (one case)", value=t_step * 1e9, unit="ns",
             target="", ok=None),
    ]

    # ---------------------------------------------------------------- process pool, 2 workers
    n_cases = 24 if a.quick else 96
    mc = design(n_cases, seed=1)
    pkw = dict(inputs=inputs, integrator=Adaptive(method="LSODA"), progress=False,
               t_eval=np.linspace(0.0, 0.2, 201))
    t_serial = median_time(lambda: sweep(stage, mc, (0.0, 0.2), **pkw), a.repeat)
    t_pool = median_time(lambda: sweep(stage, mc, (0.0, 0.2), workers=2, **pkw), a.repeat)
    rows += [
        dict(name=f"serial, {n_cases} cases LSODA 0.2 s", value=t_serial, unit="s", target="",
             ok=None),
        dict(name="process pool, 2 workers (start-up included)", value=t_pool, unit="s",
             target="", ok=None),
        dict(name="  speed-up pool / serial", value=t_serial / t_pool, unit="x",
             target=">= 1.6x", ok=t_serial / t_pool >= 1.6),
    ]
    ideal = ideal_pool_speedup(a.repeat)
    rows += [
        dict(name="  baseline: ideal CPU-bound tasks, same pool", value=ideal, unit="x",
             target="", ok=None),
        dict(name="  sweep speed-up / ideal speed-up", value=t_serial / t_pool / ideal,
             unit="", target="", ok=None),
    ]

    report("bondgraph batch benchmarks", rows, machine_meta(a.repeat), a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
