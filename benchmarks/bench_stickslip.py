"""Speed of the compiled stick-slip stepper against the Python one (same run, same model).

The two-mass model of ``tests/test_stickslip_multi.py`` (two friction inputs, a spring, a
push that breaks both masses away): ``N`` steps of 0.1 ms with the Python
:class:`~bondgraph.stickslip.StickSlipStepper` (the baseline) and with
:func:`~bondgraph.stickslip_c.compiled_stick_slip`; medians and their ratio, and the largest
difference of the two trajectories.

Usage: ``python benchmarks/bench_stickslip.py [--json] [--repeat N] [--steps N]``.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta, median_time, report  # noqa: E402

from bondgraph.components import Model
from bondgraph.components import translational as tr
from bondgraph.components.friction import FrictionRealisation, TranslationalFriction
from bondgraph.friction import FrictionLaw
from bondgraph.stickslip import StickSlipStepper
from bondgraph.stickslip_c import compiled_stick_slip


def _stepper() -> StickSlipStepper:
    laws = [FrictionLaw.symmetric(2.0, 3.0, stribeck_velocity=1e-6),
            FrictionLaw.symmetric(4.0, 5.0, stribeck_velocity=1e-6)]
    m = Model("two")
    a, b = m.add(tr.Mass("m1", m=1.0)), m.add(tr.Mass("m2", m=2.0))
    spring = m.add(tr.Spring("k", c=100.0))
    push = m.add(tr.ForceSource("push", f=5.0))
    f1 = m.add(TranslationalFriction("fr1", law=laws[0], realisation=FrictionRealisation.INPUT))
    f2 = m.add(TranslationalFriction("fr2", law=laws[1], realisation=FrictionRealisation.INPUT))
    m.connect(a.flange, push.flange, f1.flange_b, spring.flange_a)
    m.connect(b.flange, spring.flange_b, f2.flange_b)
    m.connect(f1.flange_a, f2.flange_a, m.add(tr.Fixed("ground")).flange)
    return StickSlipStepper(m.compile(), ["fr1.f", "fr2.f"], ["m1.v", "m2.v"], laws, dt=1e-4,
                            stick_velocity=1e-3)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    a = ap.parse_args(argv)
    st = _stepper()
    fast = compiled_stick_slip(st)
    x0 = list(st.system.x0)

    def python() -> np.ndarray:
        x, xs = x0, [x0]
        for _ in range(a.steps):
            x = st.step_list(x, [0.0, 0.0])
            xs.append(x)
        return np.array(xs)

    def compiled() -> np.ndarray:
        return fast.run(x0, [0.0, 0.0], a.steps)
    diff = float(np.abs(python() - compiled()).max())
    t_py = median_time(python, max(1, a.repeat // 2))
    t_c = median_time(compiled, a.repeat)
    rows: list[dict[str, Any]] = [
        dict(name=f"Python stick-slip, 2 frictions, {a.steps} steps", value=t_py * 1e3,
             unit="ms", target="baseline", ok=None),
        dict(name=f"C stick-slip, 2 frictions, {a.steps} steps", value=t_c * 1e3, unit="ms",
             target="", ok=None),
        dict(name="speed-up (Python / C)", value=t_py / t_c, unit="x", target="", ok=None),
        dict(name="max |x_C - x_Python|", value=diff, unit="", target="<= 1e-12",
             ok=diff <= 1e-12),
    ]
    report("stick-slip stepper", rows, machine_meta(a.repeat), a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
