"""Cold start of bondgraph (issue 8): each figure is the median over fresh interpreters.

* ``import bondgraph`` (lazy public names) and, as its floor, ``import sympy, numpy``;
* the symbolic core's first names (``from bondgraph import BondGraph, R, C ...``);
* a small model's first compile (the RC circuit) and ``stages.build_stage(CALIBRATED)``,
  each timed after its imports; the stage with a cold and with a warm system cache
  (:mod:`bondgraph.syscache`, a fresh temporary directory per process, or one filled before),
  and ``import stages.model`` + ``build_stage`` together (warm cache);
* the first compiled C module of the RC circuit with a cold cache: a plain shared library
  loaded with cffi's ABI mode (the default) against the CPython extension (``build="api"``)
  in the same run;
* the cost of one compiled real-time tick and one bound rhs call of the stage in both build
  modes (in one process, after the builds: what the cheaper build costs per call).

Usage: ``python benchmarks/bench_coldstart.py [--json] [--repeat N]`` (default 5 fresh
processes per figure). Prints a table; with ``--json`` one JSON document.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from typing import Any

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta, report  # noqa: E402

_IMPORT = "import time; t = time.perf_counter(); import bondgraph; print(time.perf_counter() - t)"
_FLOOR = ("import time; t = time.perf_counter(); import sympy, numpy; "
          "print(time.perf_counter() - t)")
_CORE = ("import time; t = time.perf_counter(); from bondgraph import BondGraph, R, C, Se, "
         "OneJunction; print(time.perf_counter() - t)")
_RC = ("from bondgraph.library import rc_circuit; import time; t = time.perf_counter(); "
       "rc_circuit().compile(); print(time.perf_counter() - t)")
_STAGE = ("import stages.model as sm, time; t = time.perf_counter(); "
          "sm.build_stage(sm.CALIBRATED); print(time.perf_counter() - t)")
_STAGE_ALL = ("import time; t = time.perf_counter(); import stages.model as sm; "
              "sm.build_stage(sm.CALIBRATED); print(time.perf_counter() - t)")
_CMOD = ("from bondgraph.library import rc_circuit; from bondgraph.codegen.cmodule import "
         "c_module; import time; s = rc_circuit().compile(); t = time.perf_counter(); "
         "c_module(s, mode={mode!r}); print(time.perf_counter() - t)")
_CALLS = """
import statistics, tempfile, time
import numpy as np
import stages.model as sm
from bondgraph.codegen import Backend, make_backend
s = sm.build_stage(sm.CALIBRATED).system
out = []
with tempfile.TemporaryDirectory() as d:
    for mode in ("abi", "api"):
        be = make_backend(s, Backend.C, fallback=False, cache=d, build=mode)
        tick = be.ticker(1e-3, substeps=1).tick
        call = be.rhs_evaluator().call
        u = [1.0] * len(s.inputs)
        x, ua = s.x0 + 0.1, np.ones(len(s.inputs))
        for fn in (lambda: tick(*u), call, lambda: be.rhs(x, ua)):
            n = 20000 if fn is not call else 50000
            ts = []
            for _ in range(7):
                t = time.perf_counter()
                for _ in range(n // 10):
                    fn()
                ts.append((time.perf_counter() - t) / (n // 10))
            out.append(statistics.median(ts))
print(" ".join(repr(v) for v in out))
"""


def _fresh(code: str, env: dict[str, str] | None = None) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, check=True)
    return done.stdout.strip().splitlines()[-1]


def _median_fresh(code: str, repeat: int, cold_cache: bool = False,
                  env: dict[str, str] | None = None) -> float:
    vals = []
    for _ in range(repeat):
        if cold_cache:
            with tempfile.TemporaryDirectory() as cache:
                vals.append(float(_fresh(code, {"BONDGRAPH_CACHE": cache,
                                                "BONDGRAPH_SYSTEM_CACHE": cache})))
        else:
            vals.append(float(_fresh(code, env)))
    return statistics.median(vals)


def rows(repeat: int) -> list[dict[str, Any]]:
    t_imp = _median_fresh(_IMPORT, repeat)
    t_floor = _median_fresh(_FLOOR, repeat)
    t_core = _median_fresh(_CORE, repeat)
    t_rc = _median_fresh(_RC, repeat)
    t_cold = _median_fresh(_STAGE, repeat, cold_cache=True)
    with tempfile.TemporaryDirectory() as warm:
        env = {"BONDGRAPH_SYSTEM_CACHE": warm}
        _fresh(_STAGE, env)  # fills the cache
        t_stage = _median_fresh(_STAGE, repeat, env=env)
        t_all = _median_fresh(_STAGE_ALL, repeat, env=env)
    t_abi = _median_fresh(_CMOD.format(mode="abi"), repeat, cold_cache=True)
    t_api = _median_fresh(_CMOD.format(mode="api"), max(1, repeat // 2), cold_cache=True)
    calls = [float(v) * 1e6 for v in _fresh(_CALLS).split()]
    out = [
        dict(name="import bondgraph", value=t_imp, unit="s", target="<= 0.4 s",
             ok=t_imp <= 0.4),
        dict(name="from bondgraph import BondGraph, R, C, Se, OneJunction", value=t_core,
             unit="s", target="", ok=None),
        dict(name="  baseline: import sympy, numpy", value=t_floor, unit="s", target="",
             ok=None),
        dict(name="RC circuit: first compile (after imports)", value=t_rc, unit="s",
             target="", ok=None),
        dict(name="build_stage(CALIBRATED) (after imports), warm system cache", value=t_stage,
             unit="s", target="<= 0.3 s", ok=t_stage <= 0.3),
        dict(name="  baseline: same, cold system cache (derived with sympy)", value=t_cold,
             unit="s", target="", ok=None),
        dict(name="  speed-up", value=t_cold / t_stage, unit="x", target="", ok=None),
        dict(name="import stages.model + build_stage, warm cache", value=t_all, unit="s",
             target="", ok=None),
        dict(name="first C module, cold cache (RC, shared library)", value=t_abi, unit="s",
             target="<= 0.5 s", ok=t_abi <= 0.5),
        dict(name="  baseline: as a CPython extension (build='api')", value=t_api, unit="s",
             target="", ok=None),
        dict(name="  speed-up", value=t_api / t_abi, unit="x", target="", ok=None),
    ]
    labels = ("stage tick (1 RK4 step)", "stage rhs, one buffer (CRhs.call)",
              "stage rhs on arrays (CBackend.rhs)")
    for k, label in enumerate(labels):
        abi, api = calls[k], calls[k + 3]
        out.append(dict(name=f"{label}: shared library", value=abi, unit="us", target="",
                        ok=None))
        out.append(dict(name="  baseline: CPython extension", value=api, unit="us",
                        target="", ok=None))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--repeat", type=int, default=5, help="fresh processes per figure")
    a = ap.parse_args(argv)
    report("bondgraph: cold start", rows(a.repeat), machine_meta(a.repeat), a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
