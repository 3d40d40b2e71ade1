"""Benchmark: the 25 s sine sweep (0.5 -> 2 Hz, 1 mm) at 1 kHz PD control with encoder
quantisation, saturation and one-sample delay, on the calibrated stage.

Compared in the same run:

* ``run_closed_loop (default)``: the stage's closed loop, :func:`stages.sim.run_closed_loop` with
  :class:`stages.control.PDController`, exactly as users call it: its default plant stepper is
  the compiled RK4 ticker of :mod:`bondgraph.codegen` (8 substeps per tick), the controller,
  encoder and bookkeeping in Python;
* ``minimal Python loop, same ticker``: the floor for any Python controller: the PD inlined in
  a bare ``for`` loop around the same compiled ticker (no objects, no faults, no bookkeeping);
  ``run_closed_loop``'s time over it is the price of the controller protocol and the runner;
* ``run_closed_loop, reference r(t) per tick``: the same with the sweep given as a Python
  function of time (called at every tick) instead of a :class:`stages.control.Chirp`;
* ``run_closed_loop, Backend.NUMPY``: the same loop on the pure-Python ``Stepper`` (the fallback
  without a C compiler);
* ``whole loop in C``: :func:`bondgraph.codegen.compile_closed_loop` (PD, saturation, delay and
  quantisation in generated C; it rounds counts where the encoder floors them), for reference;
* ``solve_ivp <method>``: the naive approach, ``scipy.integrate.solve_ivp`` restarted at every
  control tick (RK45, LSODA, BDF).

Prints a table of median wall times and the speed relative to real time; ``--json`` prints JSON.
Run: ``.venv/bin/python benchmarks/bench_stage.py [--repeat 3] [--duration 25] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bondgraph.codegen import Backend  # noqa: E402
from stages import CALIBRATED, PDController, run_closed_loop  # noqa: E402
from stages.control import Chirp  # noqa: E402
from stages.model import build_stage  # noqa: E402
from stages.sim import make_plant_stepper  # noqa: E402
from stages.reproduce import KD_STIFF, SINE_AMPLITUDE  # noqa: E402

KP = 1e5


def _reference(duration: float):  # type: ignore[no-untyped-def]
    k = 1.5 / duration
    return lambda t: SINE_AMPLITUDE * np.sin(2 * np.pi * (0.5 * t + 0.5 * k * t ** 2))


def run_default(stage, duration: float, backend: Backend = Backend.C,  # type: ignore[no-untyped-def]
                python_reference: bool = False) -> float:
    ctl = PDController(kp=KP, kd=KD_STIFF, dt=1e-3, v_max=CALIBRATED.V_supply, delay_samples=1)
    # the sweep as the library's Chirp (evaluated once on the tick grid) or as a Python function
    # of time called at every tick
    ref = _reference(duration) if python_reference else Chirp(SINE_AMPLITUDE, 0.5, 2.0, duration)
    t0 = time.perf_counter()
    res = run_closed_loop(stage, ref, duration, ctl, backend=backend)
    el = time.perf_counter() - t0
    assert np.max(np.abs(res.error)) < 1e-3
    return el


def run_minimal(stage, duration: float) -> float:  # type: ignore[no-untyped-def]
    """The PD inlined around the compiled ticker: the floor of a loop with Python control."""
    import math
    tk = make_plant_stepper(stage, 1e-3, 8, CALIBRATED)
    n = int(round(duration / 1e-3)) + 1
    ref = _reference(duration)(np.arange(n) * 1e-3).tolist()
    cpm = stage.encoder.counts_per_metre
    tick, unpack, xb = tk.tick, tk.backend.module.ffi.unpack, tk.x
    t0 = time.perf_counter()
    x = [0.0, 0.0, 0.0]
    tk.set_state(x)
    e_prev, pending, X = None, 0.0, []
    for k in range(n):
        c = math.floor(x[2] * cpm + 1e-9)
        e = ref[k] - c / cpm
        u = KP * e + (0.0 if e_prev is None else KD_STIFF * (e - e_prev) / 1e-3)
        e_prev = e
        u = 24.0 if u > 24.0 else (-24.0 if u < -24.0 else u)
        tick(pending, 0.0)
        pending = u
        x = unpack(xb, 3)
        X.append(x)
    el = time.perf_counter() - t0
    assert np.max(np.abs(np.array(X)[:, 2] - np.array(ref))) < 1e-3
    return el


def run_whole_loop_c(stage, duration: float) -> float:  # type: ignore[no-untyped-def]
    from bondgraph.codegen import DiscretePD as CPD
    from bondgraph.codegen import compile_closed_loop
    loop = compile_closed_loop(stage.system, actuator=stage.voltage_input,
                               position=stage.position_state, substeps=8)
    pd = CPD(kp=KP, kd=KD_STIFF, u_max=CALIBRATED.V_supply,
             counts_per_unit=stage.encoder.counts_per_metre, delay=True)
    t = np.arange(int(round(duration / 1e-3))) * 1e-3
    ref = _reference(duration)(t)
    pv = stage.system.parameter_vector(stage.parameter_values())
    t0 = time.perf_counter()
    res = loop.run(ref, pd, dt=1e-3, p=pv, inputs={stage.load_input: 0.0})
    el = time.perf_counter() - t0
    assert np.max(np.abs(res.position[:-1] - ref)) < 1e-3
    return el


def run_solve_ivp(stage, duration: float, method: str) -> float:  # type: ignore[no-untyped-def]
    from scipy.integrate import solve_ivp

    from bondgraph import BoundModel
    model = BoundModel(stage.system, stage.parameter_values())
    names = stage.system.input_names
    iv = names.index(stage.voltage_input)
    xi = stage.system.state_names.index(stage.position_state)
    cpm = stage.encoder.counts_per_metre
    ref = _reference(duration)
    u = np.zeros(len(names))
    x = stage.initial_state().copy()
    pending, e_prev = 0.0, 0.0
    n = int(round(duration / 1e-3))
    t0 = time.perf_counter()
    for k in range(n):
        tk = k * 1e-3
        e = float(ref(tk)) - np.floor(x[xi] * cpm + 1e-9) / cpm
        cmd = KP * e + (KD_STIFF * (e - e_prev) / 1e-3 if k else 0.0)
        e_prev = e
        u[iv] = pending
        pending = min(max(cmd, -24.0), 24.0)
        kw = {"jac": lambda t, y: model.jacobian(y, u)} if method in ("LSODA", "BDF") else {}
        sol = solve_ivp(lambda t, y: model.rhs(y, u), (tk, tk + 1e-3), x, method=method,
                        rtol=1e-6, atol=1e-9, **kw)
        x = sol.y[:, -1]
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=25.0, help="sweep length [s]")
    ap.add_argument("--ivp-duration", type=float, default=2.0,
                    help="simulated seconds for the (slow) solve_ivp variants, scaled to the "
                         "sweep length in the table")
    ap.add_argument("--skip-whole-loop", action="store_true",
                    help="leave out the compile_closed_loop reference row")
    ap.add_argument("--skip-ivp", action="store_true",
                    help="leave out the (slow) solve_ivp rows")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    stage = build_stage(CALIBRATED)
    default = type(make_plant_stepper(stage, 1e-3, 8, CALIBRATED)).__name__
    run_default(stage, 0.1)                      # generate/load the C module, warm the caches
    run_default(stage, 0.05, Backend.NUMPY)
    rows = []
    short = min(a.duration, 5.0)
    cases = [(f"run_closed_loop default ({default})", lambda: run_default(stage, a.duration),
              a.duration),
             ("minimal Python loop, same ticker", lambda: run_minimal(stage, a.duration),
              a.duration),
             ("run_closed_loop, reference r(t) per tick",
              lambda: run_default(stage, a.duration, python_reference=True), a.duration),
             ("run_closed_loop, Backend.NUMPY", lambda: run_default(stage, short, Backend.NUMPY),
              short)]
    if not a.skip_whole_loop:
        run_whole_loop_c(stage, 0.1)
        cases.append(("whole loop in C (reference)", lambda: run_whole_loop_c(stage, a.duration),
                      a.duration))
    for m in () if a.skip_ivp else ("RK45", "LSODA", "BDF"):
        cases.append((f"solve_ivp {m} per tick",
                      (lambda m=m: run_solve_ivp(stage, a.ivp_duration, m)), a.ivp_duration))
    for name, fn, simulated in cases:
        times = [fn() for _ in range(a.repeat)]
        med = statistics.median(times) * a.duration / simulated
        rows.append({"case": name, "median_s_for_sweep": med,
                     "x_real_time": a.duration / med, "simulated_s": simulated})
    if a.json:
        print(json.dumps({"sweep_s": a.duration, "rate_hz": 1000, "rows": rows}, indent=2))
    else:
        print(f"{a.duration:g} s sine sweep, 1 kHz PD, encoder quantisation (median of "
              f"{a.repeat}; slow cases timed on a shorter run and scaled)")
        print(f"{'case':40s} {'time for sweep [s]':>20s} {'x real time':>12s}")
        for r in rows:
            print(f"{r['case']:40s} {r['median_s_for_sweep']:20.3f} {r['x_real_time']:12.1f}")
        base = rows[0]["median_s_for_sweep"]
        print(f"run_closed_loop over the minimal loop: "
              f"{base / rows[1]['median_s_for_sweep']:.2f}x; per tick "
              f"{base / a.duration * 1e3:.2f} us vs {rows[1]['median_s_for_sweep'] / a.duration * 1e3:.2f} us")
        print("default vs solve_ivp per tick: " + ", ".join(
            f"{r['case'].split()[1]} {r['median_s_for_sweep'] / base:.0f}x"
            for r in rows if r["case"].startswith("solve_ivp")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
