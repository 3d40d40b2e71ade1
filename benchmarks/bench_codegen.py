"""Benchmarks of bondgraph.codegen (issue 4), each figure next to a baseline from the same run.

* right-hand side of the 3-state stage: compiled compute (loop inside C), called from Python
  through cffi, generated Python (lambdify, math module) and numpy; baselines: hand-written
  Python and numpy;
* 1 ms twin tick of the stage (RK4, substeps chosen for 1e-6 relative accuracy), compiled and
  called from Python; baselines: bondgraph's Python Stepper and scipy ``solve_ivp`` restarted
  every tick;
* 25 s closed-loop sine sweep at 1 kHz (PD, saturation, quantisation, one-sample delay): Python
  controller + compiled twin, and the whole loop compiled; baseline: Python controller + Python
  Stepper;
* batch of N = 10,000 stage samples: ns per sample and RK4 step, compiled and numpy;
* N = 500 mass-spring-damper chain: build + generate C + compile (fresh cache), and N = 100 for
  the growth exponent.

Usage: ``python benchmarks/bench_codegen.py [--json] [--repeat N] [--quick]``. Prints a table;
``--json`` prints one JSON document. Figures are medians of ``--repeat`` repeats.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bondgraph import Method, Stepper, numeric_functions, simulate  # noqa: E402
from bondgraph.numeric import BoundModel  # noqa: E402
from bondgraph.codegen import emit_c  # noqa: E402
from bondgraph.codegen.backends import Backend, make_backend  # noqa: E402
from bondgraph.codegen.closed_loop import DiscretePD, compile_closed_loop  # noqa: E402
from _common import median_time  # noqa: E402

from bondgraph.library import mass_spring_damper_chain, motor_gear_screw_carriage  # noqa: E402


def stage_model():  # type: ignore[no-untyped-def]
    """The linear stage's drive train (paper Table 2, viscous bearing), compiled."""
    return motor_gear_screw_carriage().compile()


def chain_model(n: int):  # type: ignore[no-untyped-def]
    """The mass-spring-damper chain of the core benchmark, compiled."""
    return mass_spring_damper_chain(n).compile()

DT = 1e-3
COUNTS = 2048 / 0.002


def machine() -> str:
    try:
        for ln in open("/proc/cpuinfo"):
            if ln.startswith("model name"):
                return f"{ln.split(':', 1)[1].strip()}, {os.cpu_count()} cores, {platform.system()}"
    except OSError:
        pass
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"


# ------------------------------------------------------------------------------ baselines
def hand_rhs_python(p: list[float]) -> Callable[[list[float], list[float]], list[float]]:
    R, L, k, J, n, lead, eta, m, d = p
    r = lead / (2 * math.pi * n)
    Jt = J + m * r * r / eta

    def f(x: list[float], u: list[float]) -> list[float]:
        i, w, _ = x
        return [(u[0] - R * i - k * w) / L, (k * i + u[1] * r / eta - d * r * r / eta * w) / Jt,
                w * r]
    return f


def hand_rhs_numpy(p: np.ndarray) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    R, L, k, J, n, lead, eta, m, d = p
    r = lead / (2 * np.pi * n)
    Jt = J + m * r * r / eta
    A = np.array([[-R / L, -k / L, 0], [k / Jt, -d * r * r / eta / Jt, 0], [0, r, 0]])
    B = np.array([[1 / L, 0], [0, r / eta / Jt], [0, 0]])
    return lambda x, u: A @ x + B @ u


def per_call(fn: Callable[[], Any], n: int, repeat: int) -> float:
    def loop() -> None:
        for _ in range(n):
            fn()
    return median_time(loop, repeat) / n


# ------------------------------------------------------------------------------ sections
def bench_rhs(rep: int, quick: bool, cache: str) -> dict[str, float]:
    s = stage_model()
    cb = make_backend(s, Backend.C, cache=cache)
    lib, ffi = cb.module.lib, cb.module.ffi
    p = s.parameter_vector()
    x, u = [2.0, 300.0, 0.01], [24.0, 1.0]
    xb, ub, pb, db = (ffi.new("double[]", x), ffi.new("double[]", u),
                      ffi.new("double[]", p.tolist()), ffi.new("double[3]"))
    n_c = 2_000_000 if not quick else 200_000
    compiled = median_time(lambda: lib.bg_rhs_loop(n_c, xb, ub, pb, db, 1), rep) / n_c
    plain = median_time(lambda: lib.bg_rhs_loop(n_c, xb, ub, pb, db, 0), rep) / n_c
    n = 100_000 if not quick else 20_000
    cffi_4ptr = per_call(lambda: lib.bg_rhs(xb, ub, pb, db), n, rep)
    ev = cb.rhs_evaluator(p)
    ev.x[:], ev.u[:] = x, u
    call = ev.call
    cffi_call = per_call(call, n, rep)                 # one pointer, state already in place
    cffi_empty = per_call(lib.bg_nq, n, rep)           # the floor: a cffi call without arguments
    fns = numeric_functions(s)
    pl = p.tolist()
    gen_py_unbound = per_call(lambda: fns.rhs_scalar(x, u, pl), n, rep)
    bound = BoundModel(s).rhs_list                     # what Stepper evaluates
    gen_py = per_call(lambda: bound(x, u), n, rep)
    ev.call()
    assert np.allclose(ev.dx, fns.rhs_scalar(x, u, pl), rtol=1e-12)
    assert np.allclose(bound(x, u), fns.rhs_scalar(x, u, pl), rtol=1e-12)
    xa, ua, pa = np.array(x), np.array(u), p
    gen_np = per_call(lambda: fns.rhs_vector(xa, ua, pa), n // 5, rep)
    hp = hand_rhs_python(pl)
    hand_py = per_call(lambda: hp(x, u), n, rep)
    hn = hand_rhs_numpy(p)
    hand_np = per_call(lambda: hn(xa, ua), n // 5, rep)
    assert np.allclose(hp(x, u), fns.rhs_scalar(x, u, pl), rtol=1e-12)
    return {"rhs_compiled_ns": compiled * 1e9, "rhs_compiled_unhoisted_ns": plain * 1e9,
            "rhs_cffi_call_ns": cffi_call * 1e9, "rhs_cffi_4ptr_ns": cffi_4ptr * 1e9,
            "cffi_empty_call_ns": cffi_empty * 1e9,
            "rhs_generated_python_ns": gen_py * 1e9,
            "rhs_generated_python_unbound_ns": gen_py_unbound * 1e9,
            "rhs_generated_numpy_ns": gen_np * 1e9,
            "rhs_hand_python_ns": hand_py * 1e9, "rhs_hand_numpy_ns": hand_np * 1e9}


def choose_substeps(s: Any, cache: str) -> tuple[int, float]:
    """Smallest RK4 substeps per 1 ms with error <= 1e-6 of each state's range (24 V step)."""
    cb = make_backend(s, Backend.C, cache=cache)
    n = 100
    ref = simulate(s, (0, n * DT), inputs={"V": 24.0, "P": 0.0}, t_eval=np.arange(n + 1) * DT,
                   rtol=1e-12, atol=1e-14).x.T
    scale = np.max(np.abs(ref), axis=0)
    for sub in (1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20):
        r = cb.simulate_fixed(s.x0, [24.0, 0.0], DT, nsteps=n, substeps=sub).x
        err = float(np.max(np.abs(r - ref) / scale))
        if err <= 1e-6:
            return sub, err
    return 20, err


def bench_tick(rep: int, quick: bool, cache: str, sub: int) -> dict[str, float]:
    s = stage_model()
    cb = make_backend(s, Backend.C, cache=cache)
    tk = cb.ticker(DT, substeps=sub)
    st = Stepper(s, DT, Method.RK4, sub)
    x, u = [1.0, 200.0, 0.001], [12.0, 0.0]
    n = 20_000 if not quick else 4000
    tk.set_state(x)
    tick, adv = tk.tick, tk.advance
    compiled = per_call(lambda: tick(12.0, 0.0), n, rep)
    compiled_checked = per_call(lambda: adv(12.0, 0.0), n, rep)
    compiled_list = per_call(lambda: tk.step_list(x, u), n, rep)
    python = per_call(lambda: st.step_list(x, u), n // 20, rep)
    m = st.model
    ua = np.array(u)
    ticks = 200 if not quick else 50

    def scipy_ticks(method: str) -> None:
        xs = np.array(x)
        for _ in range(ticks):
            xs = solve_ivp(lambda t, y: m.rhs(y, ua), (0, DT), xs, method=method,
                           rtol=1e-8, atol=1e-10).y[:, -1]
    scipy_rk45 = median_time(lambda: scipy_ticks("RK45"), max(rep // 2, 1)) / ticks
    scipy_lsoda = median_time(lambda: scipy_ticks("LSODA"), max(rep // 2, 1)) / ticks
    return {"tick_substeps": sub, "tick_compiled_us": compiled * 1e6,
            "tick_compiled_advance_us": compiled_checked * 1e6,
            "tick_compiled_lists_us": compiled_list * 1e6,
            "tick_python_stepper_us": python * 1e6, "tick_scipy_rk45_us": scipy_rk45 * 1e6,
            "tick_scipy_lsoda_us": scipy_lsoda * 1e6}


def sweep_reference(seconds: float) -> np.ndarray:
    t = np.arange(int(round(seconds / DT))) * DT
    f = 0.05 + (0.5 - 0.05) * t / seconds          # linear chirp 0.05 -> 0.5 Hz
    return 0.003 * np.sin(2 * np.pi * np.cumsum(f) * DT)


def python_controller_compiled(tk: Any, ref: np.ndarray, pd: DiscretePD) -> list[float]:
    """The PD loop in Python; the twin is the compiled ticker advanced in place, its tick
    returning the encoder position (``measure="encoder.s"``)."""
    tk.set_state([0.0, 0.0, 0.0])
    tick = tk.tick
    lo, hi = pd.limits
    pending = eprev = 0.0
    c = pd.counts_per_unit
    kp, kd = pd.kp, pd.kd
    floor = math.floor
    y = 0.0
    refs = ref.tolist()
    e = refs[0] - floor(y * c + 0.5) / c              # tick 0: no derivative
    v = kp * e
    eprev = e
    y = tick(pending, 0.0)
    pending = lo if v < lo else (hi if v > hi else v)
    for r in refs[1:]:
        e = r - floor(y * c + 0.5) / c
        v = kp * e + kd * ((e - eprev) / DT)
        eprev = e
        y = tick(pending, 0.0)
        pending = lo if v < lo else (hi if v > hi else v)
    xb = tk.x
    return [xb[0], xb[1], xb[2]]


def python_controller(step: Callable[[list[float], list[float]], list[float]], ref: np.ndarray,
                      pd: DiscretePD) -> list[float]:
    x = [0.0, 0.0, 0.0]
    lo, hi = pd.limits
    pending = eprev = 0.0
    c = pd.counts_per_unit
    kp, kd = pd.kp, pd.kd
    for k, r in enumerate(ref.tolist()):
        yq = math.floor(x[2] * c + 0.5) / c
        e = r - yq
        d = 0.0 if k == 0 else (e - eprev) / DT
        eprev = e
        v = min(max(kp * e + kd * d, lo), hi)
        a, pending = pending, v
        x = step(x, [a, 0.0])
    return x


def bench_sweep(rep: int, quick: bool, cache: str, sub: int) -> dict[str, float]:
    s = stage_model()
    seconds = 25.0
    ref = sweep_reference(seconds)
    pd = DiscretePD(kp=5e4, kd=200.0, u_max=24.0, counts_per_unit=COUNTS)
    tk = make_backend(s, Backend.C, cache=cache).ticker(DT, substeps=sub, measure="encoder.s")
    loop = compile_closed_loop(s, actuator="V", position="encoder.s", substeps=sub, cache=cache)
    r_py = max(rep // 3, 1)
    t_pyc = median_time(lambda: python_controller_compiled(tk, ref, pd), r_py)
    t_loop = median_time(lambda: loop.run(ref, pd, dt=DT), rep)
    st = Stepper(s, DT, Method.RK4, sub)
    short = ref[: int(len(ref) / (10 if quick else 5))]
    t_pyp = median_time(lambda: python_controller(st.step_list, short, pd), 1) * len(ref) / len(short)
    xa = python_controller_compiled(tk, ref, pd)
    assert np.allclose(xa, python_controller(tk.step_list, ref, pd), rtol=1e-12, atol=1e-15)
    xb = loop.run(ref, pd, dt=DT).x[-1]
    assert np.allclose(xa, xb, rtol=1e-9, atol=1e-12), (xa, xb)
    runs = 20 if not quick else 4
    t_many = median_time(lambda: loop.run_many(ref, pd, dt=DT, kp=np.linspace(2e4, 1e5, runs)),
                         max(rep // 3, 1))
    return {"sweep_seconds": seconds, "sweep_python_ctrl_compiled_twin_x": seconds / t_pyc,
            "sweep_compiled_loop_x": seconds / t_loop,
            "sweep_python_ctrl_python_twin_x": seconds / t_pyp,
            "sweep_many_runs_per_s": runs / t_many}


def bench_batch(rep: int, quick: bool, cache: str, sub: int) -> dict[str, float]:
    s = stage_model()
    N = 10_000
    rng = np.random.default_rng(0)
    P = s.parameter_vector()[None, :] * rng.uniform(0.8, 1.2, size=(N, len(s.parameters)))
    X = np.zeros((N, 3))
    U = np.tile([24.0, 0.0], (N, 1))
    cb = make_backend(s, Backend.C, cache=cache)
    nb = make_backend(s, Backend.NUMPY)
    nsteps = 10 if not quick else 2
    steps = N * nsteps * sub
    tc = median_time(lambda: cb.step_batch(X, U, P, dt=DT, substeps=sub, nsteps=nsteps), rep)
    tn = median_time(lambda: nb.step_batch(X, U, P, dt=DT, substeps=sub, nsteps=nsteps),
                     max(rep // 2, 1))
    a = cb.step_batch(X, U, P, dt=DT, substeps=sub, nsteps=2)
    b = nb.step_batch(X, U, P, dt=DT, substeps=sub, nsteps=2)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)))
    hn = hand_rhs_numpy(s.parameter_vector())
    XT = X.T.copy()
    UT = U.T.copy()
    h = DT / sub

    def hand() -> None:
        x = XT
        for _ in range(nsteps * sub):
            k1 = hn(x, UT)
            k2 = hn(x + h / 2 * k1, UT)
            k3 = hn(x + h / 2 * k2, UT)
            k4 = hn(x + h * k3, UT)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    th = median_time(hand, max(rep // 2, 1))
    return {"batch_N": N, "batch_compiled_ns_per_sample_rk4_step": tc / steps * 1e9,
            "batch_numpy_ns_per_sample_rk4_step": tn / steps * 1e9,
            "batch_hand_numpy_linear_ns_per_sample_rk4_step": th / steps * 1e9}


def bench_chain(quick: bool) -> dict[str, float]:
    out: dict[str, float] = {}
    sizes = (100, 500) if not quick else (50, 100)
    for n in sizes:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            s = chain_model(n)
            t1 = time.perf_counter()
            emit_c(s)
            t2 = time.perf_counter()
            be = make_backend(s, Backend.C, cache=tmp)
            t3 = time.perf_counter()
            assert be.module.compiled
        out[f"chain{n}_build_s"] = t1 - t0
        out[f"chain{n}_generate_s"] = t2 - t1
        out[f"chain{n}_generate_compile_s"] = t3 - t1   # the second emit_c is cached
        out[f"chain{n}_total_s"] = (t1 - t0) + (t3 - t1)
    a, b = sizes
    out["chain_growth_exponent"] = math.log(out[f"chain{b}_total_s"] / out[f"chain{a}_total_s"]
                                            ) / math.log(b / a)
    out["chain_generate_growth_exponent"] = math.log(
        out[f"chain{b}_generate_s"] / out[f"chain{a}_generate_s"]) / math.log(b / a)
    return out


ROWS = [  # (key, label, unit, target, baseline key)
    ("rhs_compiled_ns", "rhs, compiled compute (loop in C)", "ns/eval", "<= 50", "rhs_hand_python_ns"),
    ("rhs_compiled_unhoisted_ns", "  same, without hoisting parameter subexpressions", "ns/eval", "", "rhs_hand_python_ns"),
    ("rhs_cffi_call_ns", "rhs, compiled, from Python (cffi, one buffer)", "ns/call", "<= 500", "rhs_hand_python_ns"),
    ("rhs_cffi_4ptr_ns", "  same, four pointer arguments (x, u, p, dx)", "ns/call", "", "rhs_hand_python_ns"),
    ("cffi_empty_call_ns", "  floor: a cffi call without arguments", "ns/call", "", None),
    ("rhs_generated_python_ns", "rhs, generated Python, parameters bound", "ns/call", "<= 1000", "rhs_hand_python_ns"),
    ("rhs_generated_python_unbound_ns", "  same, rhs_scalar(x, u, p) (lambdify+CSE)", "ns/call", "", "rhs_hand_python_ns"),
    ("rhs_generated_numpy_ns", "rhs, generated numpy", "ns/call", "", "rhs_hand_numpy_ns"),
    ("rhs_hand_python_ns", "  baseline: hand-written Python rhs", "ns/call", "", None),
    ("rhs_hand_numpy_ns", "  baseline: hand-written numpy rhs (A x + B u)", "ns/call", "", None),
    ("tick_compiled_us", "1 ms tick, compiled, from Python (tick)", "us", "<= 5", "tick_scipy_rk45_us"),
    ("tick_compiled_advance_us", "  same, advance (checks the status)", "us", "", "tick_scipy_rk45_us"),
    ("tick_compiled_lists_us", "  same, state passed in and out as lists", "us", "", "tick_scipy_rk45_us"),
    ("tick_python_stepper_us", "  baseline: Python Stepper (generated rhs)", "us", "", "tick_scipy_rk45_us"),
    ("tick_scipy_rk45_us", "  baseline: solve_ivp RK45 restarted per tick", "us", "", None),
    ("tick_scipy_lsoda_us", "  baseline: solve_ivp LSODA restarted per tick", "us", "", None),
    ("sweep_python_ctrl_compiled_twin_x", "25 s sweep, Python PD + compiled twin", "x real time", ">= 300", "sweep_python_ctrl_python_twin_x"),
    ("sweep_compiled_loop_x", "25 s sweep, loop compiled", "x real time", ">= 800", "sweep_python_ctrl_python_twin_x"),
    ("sweep_python_ctrl_python_twin_x", "  baseline: Python PD + Python Stepper", "x real time", "", None),
    ("sweep_many_runs_per_s", "25 s sweeps, run_many (compiled)", "runs/s", "", None),
    ("batch_compiled_ns_per_sample_rk4_step", "batch N=10k, compiled", "ns/(sample*RK4 step)", "<= 100", "batch_numpy_ns_per_sample_rk4_step"),
    ("batch_numpy_ns_per_sample_rk4_step", "batch N=10k, generated numpy", "ns/(sample*RK4 step)", "<= 250", "batch_hand_numpy_linear_ns_per_sample_rk4_step"),
    ("batch_hand_numpy_linear_ns_per_sample_rk4_step", "  baseline: hand-written numpy (A X + B U)", "ns/(sample*RK4 step)", "", None),
    ("chain500_total_s", "chain N=500: build + generate C + compile", "s", "<= 10", None),
    ("chain500_build_s", "  of which build (Model + compile)", "s", "", None),
    ("chain500_generate_compile_s", "  of which generate C + cffi compile", "s", "", None),
    ("chain500_generate_s", "  of which generate C (emit_c)", "s", "", None),
    ("chain_growth_exponent", "  growth exponent (N=100 -> 500)", "1", "~1", None),
    ("chain_generate_growth_exponent", "  growth exponent of emit_c alone", "1", "~1", None),
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    ap.add_argument("--repeat", type=int, default=7, help="repeats per figure (median)")
    ap.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke test")
    a = ap.parse_args(argv)
    rep = max(a.repeat, 1)
    res: dict[str, Any] = {"date": datetime.date.today().isoformat(), "machine": machine(),
                           "python": platform.python_version()}
    with tempfile.TemporaryDirectory() as cache:
        s = stage_model()
        sub, err = choose_substeps(s, cache)
        res["tick_substeps_error"] = err
        res.update(bench_rhs(rep, a.quick, cache))
        res.update(bench_tick(rep, a.quick, cache, sub))
        res.update(bench_sweep(rep, a.quick, cache, sub))
        res.update(bench_batch(rep, a.quick, cache, sub))
    res.update(bench_chain(a.quick))
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"bondgraph.codegen benchmarks, {res['date']}, {res['machine']}, Python {res['python']}")
    print(f"stage tick: RK4 with {sub} substeps per 1 ms (max error {err:.1e} of each state's "
          "range vs solve_ivp rtol=1e-12)")
    print(f"{'figure':<48} {'value':>12} {'unit':<22} {'target':<8} ratio to baseline")
    for key, label, unit, target, base in ROWS:
        if key not in res:
            continue
        v = res[key]
        ratio = ""
        if base and base in res:
            r = res[base] / v if unit != "x real time" else v / res[base]
            ratio = f"{r:,.1f}x faster than {base}"
        print(f"{label:<48} {v:>12,.3g} {unit:<22} {target:<8} {ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
