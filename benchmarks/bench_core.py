"""Benchmarks of the modelling core (issue "bondgraph core").

* build + compile of the motor + gear + lead screw + carriage model;
* compile time of a chain of N mass-spring-damper cells, N = 10, 100, 500, and its growth exponent;
* simulating 1 s of the N = 100 chain with the numpy/Python backend against a hand-written numpy
  right-hand side in the same run (same solver, same tolerances).

Usage: ``python benchmarks/bench_core.py [--json] [--repeat N] [--quick]``. Prints a table; with
``--json`` prints one JSON document. Medians of repeats; ratios to the baseline.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Any, Callable

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta, median_time, report  # noqa: E402

from bondgraph import simulate
from bondgraph.components import Model
from bondgraph.library import mass_spring_damper_chain, motor_gear_screw_carriage


def stage_model() -> Model:
    return motor_gear_screw_carriage()


def chain_model(n: int, m_: float = 1.0, c: float = 100.0, d: float = 0.5) -> Model:
    return mass_spring_damper_chain(n, m_, c, d)


def chain_rhs_numpy(n: int, m_: float = 1.0, c: float = 100.0, d: float = 0.5,
                    F: float = 1.0) -> Callable[[float, np.ndarray], np.ndarray]:
    """Hand-written numpy rhs of the same chain, in the same state order as the compiled one
    (per cell: mass velocity, spring deflection)."""

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        v = x[0::2]
        s = x[1::2]
        vprev = np.concatenate(([0.0], v[:-1]))
        fk = c * s + d * (v - vprev)         # force in each spring||damper (on the mass side)
        fnext = np.concatenate((fk[1:], [0.0]))
        out = np.empty_like(x)
        out[0::2] = (-fk + fnext) / m_
        out[0::2][-1] += F / m_
        out[1::2] = v - vprev
        return out
    return rhs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip N = 500")
    a = ap.parse_args(argv)
    rows: list[dict[str, Any]] = []

    stage_model().compile()  # warm imports and sympy caches
    t_stage = median_time(lambda: stage_model().compile(), a.repeat)
    rows.append(dict(name="stage build+compile", value=t_stage, unit="s", target="< 0.3 s",
                     ok=t_stage < 0.3))

    sizes = [10, 100] if a.quick else [10, 100, 500]
    times = {}
    for n in sizes:
        rep = a.repeat if n <= 100 else max(1, a.repeat // 2)
        times[n] = median_time(lambda n=n: chain_model(n).compile(), rep)
        rows.append(dict(name=f"chain N={n} build+compile", value=times[n], unit="s",
                         target="< 5 s" if n == 500 else "", ok=(times[n] < 5) if n == 500 else None))
    ns = sorted(times)
    slope = (math.log(times[ns[-1]]) - math.log(times[ns[-2]])) / (math.log(ns[-1]) - math.log(ns[-2]))
    rows.append(dict(name=f"chain growth exponent N={ns[-2]}..{ns[-1]}", value=slope, unit="",
                     target="<= 1.3", ok=slope <= 1.3))

    sysc = chain_model(100).compile()
    hand = chain_rhs_numpy(100)
    x0 = np.zeros(sysc.n_states)
    # the compiled state order: check the hand rhs matches it before timing anything
    names = sysc.state_names
    assert names[0] == "m0.v" and names[1] == "k0.deflection", names[:4]
    from bondgraph.numeric import BoundModel
    bm = BoundModel(sysc)
    xr = np.random.default_rng(0).normal(size=sysc.n_states)
    err = np.max(np.abs(bm.rhs(xr, np.array([1.0])) - hand(0.0, xr)))
    if err > 1e-9:
        raise SystemExit(f"hand-written chain rhs disagrees with the compiled one: {err}")
    simulate(sysc, (0, 0.01), inputs={"F": 1.0}, method="RK45")  # lambdify once (cached)
    t_ours = median_time(lambda: simulate(sysc, (0, 1.0), inputs={"F": 1.0}, method="RK45",
                                          rtol=1e-6, atol=1e-9), a.repeat)
    t_hand = median_time(lambda: solve_ivp(hand, (0, 1.0), x0, method="RK45", rtol=1e-6,
                                           atol=1e-9, t_eval=np.linspace(0, 1, 501)), a.repeat)
    rows.append(dict(name="simulate chain N=100, 1 s, numpy backend (RK45)", value=t_ours,
                     unit="s", target="", ok=None))
    rows.append(dict(name="  baseline: hand-written numpy rhs (RK45)", value=t_hand, unit="s",
                     target="", ok=None))
    rows.append(dict(name="  ratio ours / hand-written", value=t_ours / t_hand, unit="x",
                     target="<= 2", ok=t_ours / t_hand <= 2))

    report("bondgraph core benchmarks", rows, machine_meta(a.repeat), a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
