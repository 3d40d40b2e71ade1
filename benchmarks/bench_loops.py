"""Benchmarks of algebraic loops at scale and of first use (issue 8).

* compile time of n x n resistor grids (``2 n (n-1)`` resistors, odd values) with one and with
  four capacitors, n = 5, 10, 20, 30, its growth exponent against the number of elements, the
  size of the implicit blocks and the cost of one right-hand side;
* the Wheatstone bridge with a capacitor: compile time, against the closed-form solution of its
  loop (``algebraic="symbolic"``, what every loop got before) in the same run;
* first use, each in a fresh process: ``import bondgraph``, ``stages.build_stage(CALIBRATED)``,
  the first compiled C module of the RC circuit with a cold cache;
* a chain of 500 masses simulated with the numpy/Python backend against a hand-written numpy rhs;
* implicit blocks in the compiled C backend (bridge, grids with four capacitors): cold build,
  the first call at a parameter set (the block's LU), one rhs against the numpy backend.

* ``--modulated N [N ...]``: n x n grids with one resistor replaced by a modulated one (an
  input): the block's matrix varies with the input, so the generated C factors it densely at
  every evaluation (kind ``direct``); the cost of one compiled rhs against the number of
  unknowns, and its growth exponent (dense LU: 3).

Usage: ``python benchmarks/bench_loops.py [--json] [--repeat N] [--quick] [--compiled-only]``
(``--quick``: grids up to n = 10, no closed-form baseline; ``--compiled-only``: the compiled C
rows alone). Prints a table; with ``--json`` one JSON document.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta, median_time, report  # noqa: E402

from bondgraph.networks import from_netlist, resistor_grid, wheatstone_bridge  # noqa: E402
from bondgraph.numeric import BoundModel  # noqa: E402


def _fresh(code: str, env: dict[str, str] | None = None) -> float:
    """Run ``code`` in a fresh interpreter; it prints one number (seconds)."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, **(env or {})}, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def grid_rows(sizes: list[int], repeat: int) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    fits: dict[str, Any] = {}
    for caps in (1, 4):
        pts = []
        for n in sizes:
            net = resistor_grid(n, capacitors=caps)
            n_r = sum(b.kind == "R" for b in net)
            t0, c0 = time.perf_counter(), time.process_time()
            s = from_netlist(net, f"grid{n}").compile()
            tc, cpu = time.perf_counter() - t0, time.process_time() - c0
            m = BoundModel(s)
            x, u = s.x0 + 0.1, np.array([1.0])
            t_rhs = median_time(lambda: m.rhs(x, u), max(repeat * 20, 20))
            nz = sum(b.size for b in s.blocks)
            pts.append((n_r, tc, t_rhs, nz, cpu))
            target = "<= 2 s" if n == 10 else "<= 20 s" if n == 30 else ""
            ok = (tc <= 2.0) if n == 10 else (tc <= 20.0) if n == 30 else None
            rows.append(dict(name=f"grid {n}x{n}, {caps} C ({n_r} R): compile", value=tc,
                             unit="s", target=target, ok=ok))
            rows.append(dict(name="  its CPU time (less sensitive to the load)", value=cpu,
                             unit="s", target="", ok=None))
            rows.append(dict(name=f"grid {n}x{n}, {caps} C: rhs ({nz} block unknowns)",
                             value=t_rhs * 1e6, unit="us", target="", ok=None))
        if len(pts) >= 2:
            lr = np.log([p[0] for p in pts])
            fits[f"compile_exponent_{caps}C"] = float(np.polyfit(lr, np.log([p[1] for p in pts]),
                                                                 1)[0])
            fits[f"rhs_exponent_{caps}C"] = float(np.polyfit(lr, np.log([p[2] for p in pts]),
                                                             1)[0])
            fits[f"compile_cpu_exponent_{caps}C"] = float(np.polyfit(
                lr, np.log([p[4] for p in pts]), 1)[0])
            fits[f"unknowns_per_resistor_{caps}C"] = pts[-1][3] / pts[-1][0]
            rows.append(dict(name=f"grid, {caps} C: compile time ~ elements^k, k",
                             value=fits[f"compile_exponent_{caps}C"], unit="", target="~1",
                             ok=fits[f"compile_exponent_{caps}C"] < 1.5))
            rows.append(dict(name=f"grid, {caps} C: compile CPU time ~ elements^k, k",
                             value=fits[f"compile_cpu_exponent_{caps}C"], unit="",
                             target="~1", ok=fits[f"compile_cpu_exponent_{caps}C"] < 1.5))
            rows.append(dict(name=f"grid, {caps} C: rhs time ~ elements^k, k",
                             value=fits[f"rhs_exponent_{caps}C"], unit="", target="",
                             ok=None))
    return rows, fits


def bridge_rows(quick: bool) -> list[dict[str, Any]]:
    model = from_netlist(wheatstone_bridge(), "bridge")
    model.compile()  # warm the imports and sympy's caches once
    t0 = time.perf_counter()
    from_netlist(wheatstone_bridge(), "bridge").compile()
    t_auto = time.perf_counter() - t0
    rows = [dict(name="Wheatstone bridge + C: compile (auto: implicit)", value=t_auto, unit="s",
                 target="<= 0.2 s", ok=t_auto <= 0.2)]
    if not quick:
        t0 = time.perf_counter()
        from_netlist(wheatstone_bridge(), "bridge").compile(algebraic="symbolic")
        t_sym = time.perf_counter() - t0
        rows.append(dict(name="  baseline: closed form (algebraic='symbolic')", value=t_sym,
                         unit="s", target="", ok=None))
        rows.append(dict(name="  speed-up", value=t_sym / t_auto, unit="x", target="",
                         ok=None))
    return rows


def first_use_rows() -> list[dict[str, Any]]:
    t_import = _fresh("import time; t = time.perf_counter(); import bondgraph; "
                      "print(time.perf_counter() - t)")
    t_deps = _fresh("import time; t = time.perf_counter(); import sympy, numpy; "
                    "print(time.perf_counter() - t)")
    t_stage = _fresh("import stages.model as sm, time; t = time.perf_counter(); "
                     "sm.build_stage(sm.CALIBRATED); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        t_c = _fresh("from bondgraph.library import rc_circuit; from bondgraph.codegen.cmodule "
                     "import c_module; import time; s = rc_circuit().compile(); "
                     "t = time.perf_counter(); c_module(s); print(time.perf_counter() - t)",
                     env={"BONDGRAPH_CACHE": cache})
    return [dict(name="import bondgraph (fresh process)", value=t_import, unit="s",
                 target="<= 0.4 s", ok=t_import <= 0.4),
            dict(name="  baseline: import sympy, numpy (its floor)", value=t_deps, unit="s",
                 target="", ok=None),
            dict(name="build_stage(CALIBRATED) (fresh process)", value=t_stage, unit="s",
                 target="<= 0.3 s", ok=t_stage <= 0.3),
            dict(name="first C module, cold cache (RC circuit)", value=t_c, unit="s",
                 target="<= 0.5 s", ok=t_c <= 0.5)]


def chain_rows(repeat: int) -> list[dict[str, Any]]:
    from bench_core import chain_model, chain_rhs_numpy
    from scipy.integrate import solve_ivp

    from bondgraph import simulate
    n = 500
    s = chain_model(n).compile()
    simulate(s, (0, 0.01), inputs={"F": 1.0}, method="RK45")  # lambdify once
    hand = chain_rhs_numpy(n)
    grid = np.linspace(0.0, 1.0, 501)  # simulate's default output grid, for both
    t_lib = median_time(lambda: simulate(s, (0, 1), inputs={"F": 1.0}, method="RK45",
                                         rtol=1e-6, atol=1e-9), repeat)
    t_ref = median_time(lambda: solve_ivp(hand, (0, 1), np.zeros(2 * n), method="RK45",
                                          rtol=1e-6, atol=1e-9, t_eval=grid), repeat)
    bound = BoundModel(s)
    u = np.array([1.0])
    t_rhs = median_time(lambda: solve_ivp(lambda t, x: bound.rhs(x, u), (0, 1),
                                          np.zeros(2 * n), method="RK45", rtol=1e-6,
                                          atol=1e-9), repeat)
    t_hand = median_time(lambda: solve_ivp(hand, (0, 1), np.zeros(2 * n), method="RK45",
                                           rtol=1e-6, atol=1e-9), repeat)
    return [dict(name="chain of 500 masses, 1 s RK45: simulate()", value=t_lib, unit="s",
                 target="", ok=None),
            dict(name="  baseline: hand-written numpy rhs, same t_eval", value=t_ref, unit="s",
                 target="", ok=None),
            dict(name="  ratio", value=t_lib / t_ref, unit="x", target="<= 2",
                 ok=t_lib / t_ref <= 2.0),
            dict(name="  solve_ivp on BoundModel.rhs / on the hand rhs", value=t_rhs / t_hand,
                 unit="x", target="", ok=None)]


def compiled_rows(sizes: list[int], repeat: int) -> list[dict[str, Any]]:
    """Implicit blocks in the compiled C backend: build with a cold cache, the first call at a
    parameter set (``bg_pre``: the block's LU and ``Z = -M^-1 K``), one rhs, against numpy."""
    from bondgraph.codegen import Backend, make_backend
    rows: list[dict[str, Any]] = []
    nets = [("Wheatstone bridge + C", wheatstone_bridge())]
    nets += [(f"grid {n}x{n}, 4 C", resistor_grid(n, capacitors=4)) for n in sizes]
    for label, net in nets:
        s = from_netlist(net, "net").compile()
        with tempfile.TemporaryDirectory() as cache:
            t0 = time.perf_counter()
            be = make_backend(s, Backend.C, fallback=False, cache=cache)
            t_build = time.perf_counter() - t0
        x, u = s.x0 + 0.1, np.array([1.0])
        t0 = time.perf_counter()
        be.rhs(x, u)
        t_pre = time.perf_counter() - t0
        m = BoundModel(s)
        t_c = median_time(lambda: be.rhs(x, u), max(repeat * 20, 20))
        t_np = median_time(lambda: m.rhs(x, u), max(repeat * 20, 20))
        ev = be.rhs_evaluator()
        ev.x[:] = x
        ev.u[:] = u
        t_w = median_time(ev.call, max(repeat * 200, 200))
        rows += [dict(name=f"{label}: C module build (cold cache)", value=t_build, unit="s",
                      target="", ok=None),
                 dict(name="  first CBackend.rhs (parameter checks, bg_pre: LU, Z)", value=t_pre,
                      unit="s", target="", ok=None),
                 dict(name="  compiled rhs (CRhs.call, one pointer)", value=t_w * 1e6,
                      unit="us", target="", ok=None),
                 dict(name="  compiled rhs (CBackend.rhs, arrays)", value=t_c * 1e6, unit="us",
                      target="", ok=None),
                 dict(name="  baseline: numpy BoundModel.rhs", value=t_np * 1e6, unit="us",
                      target="", ok=None),
                 dict(name="  speed-up of CRhs over numpy", value=t_np / t_w, unit="x",
                      target="", ok=None)]
    return rows


def modulated_rows(sizes: list[int], repeat: int) -> list[dict[str, Any]]:
    """Grids with a modulated resistor: one compiled rhs (a dense LU of the block at every
    evaluation) against the block size."""
    from dataclasses import dataclass
    from typing import ClassVar

    from bondgraph import Input, R
    from bondgraph.codegen import Backend, emit_c, make_backend
    from bondgraph.components.base import BuildContext, Component, Domain

    @dataclass(frozen=True, eq=False, repr=False)
    class ModulatedResistor(Component):
        """``v = r(t) * i`` with the resistance an input ``r`` [Ohm]."""

        name: str
        r: Input = Input("r", "Ohm")
        PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL))

        def build(self, ctx: BuildContext) -> None:
            r = self.r.symbol
            ctx.bg.connect(ctx.branch(self, self.p, self.n),  # type: ignore[attr-defined]
                           R(ctx.qual(self), effort_law=lambda f: r * f,
                             flow_law=lambda e: e / r, uses=[self.r]))
    rows: list[dict[str, Any]] = []
    pts: list[tuple[int, float]] = []
    for n in sizes:
        net = tuple(b for b in resistor_grid(n, capacitors=1) if b.name != "Rh1_0")
        m = from_netlist(net, "modgrid")
        rm = m.add(ModulatedResistor("Rm"))
        comps = {c.name: c for c in m.components}
        m.connect(rm.p, comps["Rv0_0"].n)
        m.connect(rm.n, comps["Rv0_1"].n)
        s = m.compile(algebraic="implicit")
        kinds = emit_c(s).block_kinds
        size = max(b.size for b in s.blocks)
        with tempfile.TemporaryDirectory() as cache:
            t0 = time.perf_counter()
            be = make_backend(s, Backend.C, fallback=False, cache=cache)
            t_build = time.perf_counter() - t0
        ev = be.rhs_evaluator()
        ev.x[:] = s.x0 + 0.1
        ev.u[:] = [2.0 if nm == "V" else 3.0 for nm in s.input_names]
        t_w = median_time(ev.call, max(repeat * 20, 20))
        pts.append((size, t_w))
        rows += [dict(name=f"modulated grid {n}x{n}: block of {size} unknowns "
                           f"({', '.join(sorted(set(kinds)))}), C build", value=t_build,
                      unit="s", target="", ok=None),
                 dict(name="  compiled rhs (CRhs.call; the block factored per call)",
                      value=t_w * 1e6, unit="us", target="", ok=None)]
    if len(pts) >= 2 and pts[-1][0] > pts[0][0]:
        (n0, t0_), (n1, t1_) = pts[-2], pts[-1]  # the largest two: the asymptote
        rows.append(dict(name=f"  growth exponent of the rhs, {n0} -> {n1} unknowns",
                         value=math.log(t1_ / t0_) / math.log(n1 / n0), unit="", target="",
                         ok=None))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--repeat", type=int, default=3, help="repeats per timing (median)")
    ap.add_argument("--quick", action="store_true", help="small grids, no closed-form baseline")
    ap.add_argument("--compiled-only", action="store_true",
                    help="only the implicit blocks in the compiled C backend")
    ap.add_argument("--compile", nargs=2, type=int, metavar=("N", "CAPS"),
                    help="print one compile time of the N x N grid with CAPS capacitors (pint "
                         "loaded first; for A/B runs against an exported older tree on "
                         "PYTHONPATH)")
    ap.add_argument("--modulated", nargs="+", type=int, metavar="N",
                    help="only the grids with a modulated resistor (dense LU per evaluation)")
    ap.add_argument("--cpu", action="store_true",
                    help="with --compile: also print the compile's CPU time on a second line")
    a = ap.parse_args(argv)
    if a.compile:
        from bondgraph.units import registry
        registry()
        model = from_netlist(resistor_grid(a.compile[0], capacitors=a.compile[1]), "grid")
        t0 = time.perf_counter()
        c0 = time.process_time()
        model.compile()
        print(f"{time.perf_counter() - t0:.2f}")
        if a.cpu:
            print(f"cpu {time.process_time() - c0:.2f}")
        return 0
    if a.modulated:
        rows = modulated_rows(a.modulated, a.repeat)
        report("bondgraph: varying implicit blocks in compiled C", rows,
               machine_meta(a.repeat), a.json)
        return 0
    if a.compiled_only:
        rows = compiled_rows([5, 10] if a.quick else [5, 10, 30], a.repeat)
        report("bondgraph: implicit blocks in compiled C", rows, machine_meta(a.repeat), a.json)
        return 0
    sizes = [5, 10] if a.quick else [5, 10, 20, 30]
    rows = bridge_rows(a.quick)
    grid, fits = grid_rows(sizes, a.repeat)
    rows += grid + compiled_rows([5, 10] if a.quick else [5, 10, 30], a.repeat)
    rows += first_use_rows() + chain_rows(a.repeat)
    meta = {**machine_meta(a.repeat), **fits}
    report("bondgraph: algebraic loops and first use", rows, meta, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
