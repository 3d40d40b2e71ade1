"""Benchmark: the 25 s sine sweep (0.5 -> 2 Hz, 1 mm) at 1 kHz PD control with encoder
quantisation, saturation and one-sample delay, on the calibrated stage.

Compared in the same run (the baseline rows integrate the plant as before issue 9: RK4 with 8
steps per tick; the others with the default exponential RK4, 2 steps per tick):

* ``run_closed_loop (default)``: the stage's closed loop, :func:`stages.sim.run_closed_loop` with
  :class:`stages.control.PDController`, exactly as users call it: its default plant stepper is
  the compiled ticker of :mod:`bondgraph.codegen` (``Method.EXP_RK4``, 2 steps per tick), the
  controller, encoder and bookkeeping in Python;
* ``run_closed_loop, method=RK4 (baseline)``: the same with ``method=Method.RK4`` (8 steps);
* ``run_closed_loop, controller through the protocol``: the same PD wrapped in a class of its
  own, so that the runner's general loop calls ``step(state, t, measurement, reference)`` every
  tick (what any other Python controller costs);
* ``minimal Python loop, same ticker``: the floor for any Python controller: the PD inlined in
  a bare ``for`` loop around the same compiled ticker (no objects, no faults, no bookkeeping);
* ``run_closed_loop, reference r(t) per tick``: the sweep given as a Python function of time
  (called at every tick) instead of a :class:`stages.control.Chirp`;
* ``run_closed_loop, Backend.NUMPY``: the pure-Python ``Stepper`` (the fallback without a C
  compiler);
* ``whole loop in C``: :func:`bondgraph.codegen.compile_closed_loop` (PD, saturation, delay and
  quantisation in generated C; it rounds counts where the encoder floors them), with the
  exponential RK4 and with the baseline RK4;
* ``solve_ivp <method>``: the naive approach, ``scipy.integrate.solve_ivp`` restarted at every
  control tick (RK45, LSODA, BDF).

Prints a table of median wall times, the speed relative to real time and the ratio to the
baseline row of the same kind; ``--json`` prints JSON.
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
from bondgraph.stepper import Method  # noqa: E402
from stages import CALIBRATED, PDController, run_closed_loop  # noqa: E402
from stages.control import Chirp  # noqa: E402
from stages.model import build_stage  # noqa: E402
from stages.sim import (DEFAULT_SUBSTEPS, RK4_SUBSTEPS, make_plant_stepper,  # noqa: E402
                        plant_linear_part)
from stages.reproduce import KD_STIFF, SINE_AMPLITUDE  # noqa: E402

KP = 1e5
SUBSTEPS = {Method.EXP_RK4: DEFAULT_SUBSTEPS, Method.RK4: RK4_SUBSTEPS}


class ProtocolPD:
    """The PD law behind the plain Controller protocol (not the runner's PDController fast
    path): the runner's general loop then calls ``step`` with a Measurement every tick."""

    def __init__(self, pd: PDController) -> None:
        self.pd = pd
        self.dt, self.v_max = pd.dt, pd.v_max

    def init(self):  # type: ignore[no-untyped-def]
        return self.pd.init()

    def step(self, state, t, measurement, reference):  # type: ignore[no-untyped-def]
        return self.pd.step(state, t, measurement, reference)


def _reference(duration: float):  # type: ignore[no-untyped-def]
    k = 1.5 / duration
    return lambda t: SINE_AMPLITUDE * np.sin(2 * np.pi * (0.5 * t + 0.5 * k * t ** 2))


def run_default(stage, duration: float, backend: Backend = Backend.C,  # type: ignore[no-untyped-def]
                python_reference: bool = False, method: Method | None = None,
                protocol: bool = False) -> tuple[float, float]:
    ctl = PDController(kp=KP, kd=KD_STIFF, dt=1e-3, v_max=CALIBRATED.V_supply, delay_samples=1)
    if protocol:
        ctl = ProtocolPD(ctl)  # type: ignore[assignment]
    kw = {} if method is None else {"method": method}
    # the sweep as the library's Chirp (evaluated once on the tick grid) or as a Python function
    # of time called at every tick
    ref = _reference(duration) if python_reference else Chirp(SINE_AMPLITUDE, 0.5, 2.0, duration)
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_closed_loop(stage, ref, duration, ctl, backend=backend, **kw)
    el = (time.perf_counter() - t0, time.process_time() - c0)
    assert np.max(np.abs(res.error)) < 1e-3
    return el


def run_minimal(stage, duration: float,  # type: ignore[no-untyped-def]
                method: Method = Method.EXP_RK4) -> tuple[float, float]:
    """The PD inlined around the compiled ticker: the floor of a loop with Python control."""
    import math
    tk = make_plant_stepper(stage, 1e-3, SUBSTEPS[method], CALIBRATED, method=method)
    n = int(round(duration / 1e-3)) + 1
    ref = _reference(duration)(np.arange(n) * 1e-3).tolist()
    cpm = stage.encoder.counts_per_metre
    tick, unpack, xb = tk.tick, tk.backend.module.ffi.unpack, tk.x
    t0, c0 = time.perf_counter(), time.process_time()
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
        X.extend(x)              # flat, as the runner keeps it (no GC-tracked list per tick)
    el = (time.perf_counter() - t0, time.process_time() - c0)
    assert np.max(np.abs(np.array(X).reshape(-1, 3)[:, 2] - np.array(ref))) < 1e-3
    return el


def run_whole_loop_c(stage, duration: float,  # type: ignore[no-untyped-def]
                     method: Method = Method.EXP_RK4) -> tuple[float, float]:
    from bondgraph.codegen import DiscretePD as CPD
    from bondgraph.codegen import compile_closed_loop
    lin = plant_linear_part(stage, CALIBRATED) if method is Method.EXP_RK4 else None
    loop = compile_closed_loop(stage.system, actuator=stage.voltage_input,
                               position=stage.position_state, substeps=SUBSTEPS[method],
                               method=method, linear=lin)
    pd = CPD(kp=KP, kd=KD_STIFF, u_max=CALIBRATED.V_supply,
             counts_per_unit=stage.encoder.counts_per_metre, delay=True)
    t = np.arange(int(round(duration / 1e-3))) * 1e-3
    ref = _reference(duration)(t)
    pv = stage.system.parameter_vector(stage.parameter_values())
    t0, c0 = time.perf_counter(), time.process_time()
    res = loop.run(ref, pd, dt=1e-3, p=pv, inputs={stage.load_input: 0.0})
    el = (time.perf_counter() - t0, time.process_time() - c0)
    assert np.max(np.abs(res.position[:-1] - ref)) < 1e-3
    return el


def run_solve_ivp(stage, duration: float, method: str) -> tuple[float, float]:  # type: ignore[no-untyped-def]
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
    t0, c0 = time.perf_counter(), time.process_time()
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
    return (time.perf_counter() - t0, time.process_time() - c0)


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
    default = type(make_plant_stepper(stage, 1e-3, DEFAULT_SUBSTEPS, CALIBRATED)).__name__
    run_default(stage, 0.1)                      # generate/load the C module, warm the caches
    run_default(stage, 0.05, Backend.NUMPY)
    rows = []
    short = min(a.duration, 5.0)
    rk4 = Method.RK4
    # (name, function, simulated seconds, name of the row it is compared with)
    base_rcl = "run_closed_loop, method=RK4 (baseline)"
    cases = [(f"run_closed_loop default ({default})", lambda: run_default(stage, a.duration),
              a.duration, base_rcl),
             (base_rcl, lambda: run_default(stage, a.duration, method=rk4), a.duration, None),
             ("run_closed_loop, controller through the protocol",
              lambda: run_default(stage, a.duration, protocol=True), a.duration,
              "  same, method=RK4 (baseline)"),
             ("  same, method=RK4 (baseline)",
              lambda: run_default(stage, a.duration, protocol=True, method=rk4), a.duration,
              None),
             ("minimal Python loop, same ticker", lambda: run_minimal(stage, a.duration),
              a.duration, "  same ticker with RK4 (baseline)"),
             ("  same ticker with RK4 (baseline)", lambda: run_minimal(stage, a.duration, rk4),
              a.duration, None),
             ("run_closed_loop, reference r(t) per tick",
              lambda: run_default(stage, a.duration, python_reference=True), a.duration, None),
             ("run_closed_loop, Backend.NUMPY", lambda: run_default(stage, short, Backend.NUMPY),
              short, "  Backend.NUMPY, RK4 (baseline)"),
             ("  Backend.NUMPY, RK4 (baseline)",
              lambda: run_default(stage, short, Backend.NUMPY, method=rk4), short, None)]
    if not a.skip_whole_loop:
        run_whole_loop_c(stage, 0.1)
        run_whole_loop_c(stage, 0.1, rk4)
        cases.append(("whole loop in C (reference)", lambda: run_whole_loop_c(stage, a.duration),
                      a.duration, "  whole loop in C, RK4 (baseline)"))
        cases.append(("  whole loop in C, RK4 (baseline)",
                      lambda: run_whole_loop_c(stage, a.duration, rk4), a.duration, None))
    for m in () if a.skip_ivp else ("RK45", "LSODA", "BDF"):
        cases.append((f"solve_ivp {m} per tick",
                      (lambda m=m: run_solve_ivp(stage, a.ivp_duration, m)), a.ivp_duration,
                      None))
    times: dict[str, list[float]] = {name: [] for name, *_ in cases}
    cpu: dict[str, list[float]] = {name: [] for name, *_ in cases}
    for _ in range(a.repeat):                    # interleaved: load drifts hit all rows alike
        for name, fn, simulated, _b in cases:
            wall, proc = fn()
            times[name].append(wall * a.duration / simulated)
            cpu[name].append(proc * a.duration / simulated)
    for name, fn, simulated, vs in cases:
        med = statistics.median(times[name])
        mc = statistics.median(cpu[name])
        rows.append({"case": name, "median_s_for_sweep": med,
                     "x_real_time": a.duration / med, "cpu_s_for_sweep": mc,
                     "x_real_time_cpu": a.duration / mc, "simulated_s": simulated,
                     "baseline": vs, "speedup_vs_baseline":
                         statistics.median(times[vs]) / med if vs else None,
                     "cpu_speedup_vs_baseline":
                         statistics.median(cpu[vs]) / mc if vs else None})
    if a.json:
        print(json.dumps({"sweep_s": a.duration, "rate_hz": 1000, "repeat": a.repeat,
                          "rows": rows}, indent=2))
    else:
        print(f"{a.duration:g} s sine sweep, 1 kHz PD, encoder quantisation (median of "
              f"{a.repeat}, interleaved; slow cases timed on a shorter run and scaled)")
        print("wall: elapsed time; cpu: the process's CPU time (what a loaded box changes less)")
        print(f"{'case':50s} {'wall for sweep [s]':>18s} {'x real time':>11s} "
              f"{'vs baseline':>11s} {'cpu x real time':>15s} {'cpu vs baseline':>15s}")
        for r in rows:
            sp = f"{r['speedup_vs_baseline']:.2f}x" if r["speedup_vs_baseline"] else ""
            sc = f"{r['cpu_speedup_vs_baseline']:.2f}x" if r["cpu_speedup_vs_baseline"] else ""
            print(f"{r['case']:50s} {r['median_s_for_sweep']:18.3f} {r['x_real_time']:11.1f} "
                  f"{sp:>11s} {r['x_real_time_cpu']:15.1f} {sc:>15s}")
        by = {r["case"]: r["median_s_for_sweep"] for r in rows}
        byc = {r["case"]: r["cpu_s_for_sweep"] for r in rows}
        mini = "minimal Python loop, same ticker"
        print(f"cpu per tick: run_closed_loop {byc[rows[0]['case']] / a.duration * 1e3:.2f} us, "
              f"minimal loop {byc[mini] / a.duration * 1e3:.2f} us, through the protocol "
              f"{byc['run_closed_loop, controller through the protocol'] / a.duration * 1e3:.2f}"
              " us")
        base = rows[0]["median_s_for_sweep"]
        print(f"run_closed_loop over the minimal loop: "
              f"{base / by['minimal Python loop, same ticker']:.2f}x; per tick "
              f"{base / a.duration * 1e3:.2f} us vs "
              f"{by['minimal Python loop, same ticker'] / a.duration * 1e3:.2f} us")
        if not a.skip_ivp:
            print("default vs solve_ivp per tick: " + ", ".join(
                f"{r['case'].split()[1]} {r['median_s_for_sweep'] / base:.0f}x"
                for r in rows if r["case"].startswith("solve_ivp")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
