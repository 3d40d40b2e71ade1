"""Cost of the dimensional check (issue 12): ``check_dimensions`` against the compile it follows.

For the stage (motor + gear + lead screw + carriage) and the chain of N = 500 mass-spring-damper
cells: the median time of ``compile(check_units=False)`` (the baseline, same run), of
``check_dimensions`` on the compiled system, and their ratio (target: <= 10 %). The check
starts cold each time (a new memo per call; pint's unit parsing is cached per unit text, as in
any compile after the first).

Usage: ``python benchmarks/bench_units.py [--json] [--repeat N] [--quick]`` (``--quick``: N = 100).
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta, median_time, report  # noqa: E402

from bondgraph.dimensions import check_dimensions
from bondgraph.library import mass_spring_damper_chain, motor_gear_screw_carriage


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="the chain with N = 100, not 500")
    a = ap.parse_args(argv)
    rows: list[dict[str, Any]] = []
    n = 100 if a.quick else 500
    cases = [("stage", motor_gear_screw_carriage), (f"chain N={n}",
                                                    lambda: mass_spring_damper_chain(n))]
    for label, make in cases:
        system = make().compile(check_units=False)  # warm imports, caches and pint
        check_dimensions(system)
        rep = a.repeat if label == "stage" else max(1, a.repeat // 2)
        t_compile = median_time(lambda: make().compile(check_units=False), rep)
        t_check = median_time(lambda: check_dimensions(system), a.repeat)
        ratio = t_check / t_compile
        rows.append(dict(name=f"{label}: build+compile without the check", value=t_compile,
                         unit="s", target="", ok=None))
        rows.append(dict(name=f"{label}: check_dimensions", value=t_check, unit="s", target="",
                         ok=None))
        rows.append(dict(name=f"{label}: check / compile", value=100 * ratio, unit="%",
                         target="<= 10 %", ok=ratio <= 0.10))
    report("dimensional check benchmarks", rows, machine_meta(a.repeat), a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
