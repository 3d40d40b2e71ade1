"""Helpers shared by the benchmark scripts: timing medians, machine facts, the printed table."""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from typing import Any, Callable


def median_time(fn: Callable[[], Any], repeat: int) -> float:
    """Median wall time of ``repeat`` calls of ``fn`` [s]."""
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def machine_meta(repeat: int) -> dict[str, Any]:
    """Date, machine, CPUs, load and Python version, for the table heading and the JSON."""
    return dict(date=time.strftime("%Y-%m-%d"), machine=platform.machine(),
                python=platform.python_version(), processor=platform.processor() or "?",
                cpus=os.cpu_count(), load=os.getloadavg()[0], repeat=repeat)


def report(title: str, rows: list[dict[str, Any]], meta: dict[str, Any], as_json: bool) -> None:
    """Print ``rows`` (name, value, unit, target, ok) as a table, or everything as JSON."""
    if as_json:
        print(json.dumps(dict(meta=meta, rows=rows), indent=2))
        return
    print(f"{title}  ({meta['date']}, {meta['machine']}, {meta['cpus']} CPUs, load "
          f"{meta['load']:.2f}, Python {meta['python']}, median of {meta['repeat']})")
    print(f"{'benchmark':52s} {'value':>10s}     {'target':10s} ok")
    for r in rows:
        ok = "" if r["ok"] is None else ("yes" if r["ok"] else "NO")
        print(f"{r['name']:52s} {r['value']:10.4g} {r['unit']:3s} {r['target']:10s} {ok}")
