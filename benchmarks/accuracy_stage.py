"""Accuracy of the plant integrators of the closed-loop runner against a tight reference.

For each parameter set (``CALIBRATED`` and off-nominal variants: smaller inductance, larger
resistance, a narrower friction band), a closed-loop run of the sine sweep (1 kHz PD, encoder,
saturation, delay; plant at ``Method.EXP_RK4`` with 8 steps per tick) gives the voltage applied
at every tick. That voltage sequence is then replayed, open loop with the zero-order hold,
through each integrator, and through a reference:

* ``scipy.integrate.solve_ivp`` with ``Radau`` at ``rtol=1e-10`` (and tiny ``atol``), restarted
  at every tick (the ODE of the compiled stage, with its analytic Jacobian): slow, so run on
  the first ``--radau-duration`` seconds;
* RK4 with 1024 steps per tick (``h`` about 1 us), checked against Radau on the same stretch
  and used as the reference for the whole run.

Open loop the errors accumulate (the controller is not there to correct them), so the figures
are an upper bound on what the integrator changes in a closed-loop run. Printed per set and
integrator: the largest position error [nm] and in encoder counts (47.6 nm per count), the
largest current error [A], or "diverged".

Run: ``.venv/bin/python benchmarks/accuracy_stage.py [--duration 5] [--radau-duration 1]
[--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bondgraph import BoundModel  # noqa: E402
from bondgraph.stepper import Method  # noqa: E402
from stages import CALIBRATED, PDController, build_stage, run_closed_loop  # noqa: E402
from stages.control import Chirp  # noqa: E402
from stages.reproduce import KD_STIFF, SINE_AMPLITUDE  # noqa: E402
from stages.sim import make_plant_stepper, plant_substeps  # noqa: E402

#: (name, multipliers of parameters)
CASES = [("CALIBRATED", {}), ("L / 2", {"L": 0.5}), ("L / 4", {"L": 0.25}),
         ("R x 2", {"R": 2.0}), ("L / 10, R x 2", {"L": 0.1, "R": 2.0}),
         ("v_reg / 4 (steeper band)", {"v_reg": 0.25})]
#: (name, method, steps per tick)
INTEGRATORS = [("RK4, 8 (before)", Method.RK4, 8), ("EXP_RK4, default", Method.EXP_RK4, None),
               ("EXP_RK4, 2", Method.EXP_RK4, 2),
               ("EXP_RK4, 1", Method.EXP_RK4, 1), ("EXP_RK4, 4", Method.EXP_RK4, 4),
               ("RK4, 4", Method.RK4, 4)]


def _inputs(stage, p, duration: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    ctl = PDController(kp=1e5, kd=KD_STIFF, dt=1e-3, v_max=p.V_supply, delay_samples=1)
    res = run_closed_loop(stage, Chirp(SINE_AMPLITUDE, 0.5, 2.0, duration), duration, ctl,
                          params=p, method=Method.EXP_RK4, substeps=8)
    return np.stack([res.applied[:-1], res.load[:-1]], axis=1)


def _replay(stage, p, U: np.ndarray, method: Method,  # type: ignore[no-untyped-def]
            substeps: int | None) -> np.ndarray:
    if substeps is None:
        substeps = plant_substeps(stage, p, 1e-3, method)
    st = make_plant_stepper(stage, 1e-3, substeps, p, method=method)
    x = stage.initial_state(0.0).tolist()
    X = [x]
    for u in U.tolist():
        x = st.step_list(x, u)
        X.append(x)
    return np.array(X)


def _radau(stage, p, U: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    from scipy.integrate import solve_ivp
    m = BoundModel(stage.system, stage.parameter_values(p))
    x = stage.initial_state(0.0)
    X = [x]
    for u in U:
        sol = solve_ivp(lambda t, y: m.rhs(y, u), (0.0, 1e-3), x, method="Radau", rtol=1e-10,
                        atol=1e-14, jac=lambda t, y: m.jacobian(y, u))
        x = sol.y[:, -1]
        X.append(x)
    return np.array(X)


def _errors(X: np.ndarray, ref: np.ndarray, ix: int, icur: int, cpm: float) -> dict:
    n = min(len(X), len(ref))
    if not np.all(np.isfinite(X[:n])):
        return {"diverged": True}
    dp = float(np.max(np.abs(X[:n, ix] - ref[:n, ix])))
    return {"diverged": False, "position_nm": dp * 1e9, "position_counts": dp * cpm,
            "current_A": float(np.max(np.abs(X[:n, icur] - ref[:n, icur])))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="sweep length [s]")
    ap.add_argument("--radau-duration", type=float, default=1.0,
                    help="stretch checked against Radau [s] (about 40 s of CPU per second)")
    ap.add_argument("--radau-all", action="store_true",
                    help="check every parameter set against Radau (default: CALIBRATED only)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = []
    for name, scale in CASES:
        p = CALIBRATED.with_values({k: getattr(CALIBRATED, k) * v for k, v in scale.items()}) \
            if scale else CALIBRATED
        stage = build_stage(p)
        sysm = stage.system
        ix, icur = sysm.state_index(stage.position_state), sysm.state_index("motor.L.i")
        cpm = stage.encoder.counts_per_metre
        U = _inputs(stage, p, a.duration)
        t0 = time.perf_counter()
        fine = _replay(stage, p, U, Method.RK4, 1024)
        row: dict = {"case": name, "L_over_R_ms": p.L / p.R * 1e3, "rows": {},
                     "default_substeps": plant_substeps(stage, p, 1e-3)}
        if a.radau_all or not scale:
            nr = int(round(a.radau_duration / 1e-3))
            rad = _radau(stage, p, U[:nr])
            row["fine_vs_radau"] = _errors(fine[:nr + 1], rad, ix, icur, cpm)
            row["radau_s"] = a.radau_duration
            for iname, meth, ns in INTEGRATORS:
                row["rows"][iname + " vs Radau"] = _errors(
                    _replay(stage, p, U[:nr], meth, ns), rad, ix, icur, cpm)
        for iname, meth, ns in INTEGRATORS:
            row["rows"][iname] = _errors(_replay(stage, p, U, meth, ns), fine, ix, icur, cpm)
        row["elapsed_s"] = time.perf_counter() - t0
        out.append(row)
        if not a.json:
            print(f"{name} (L/R = {row['L_over_R_ms']:.4f} ms, default "
                  f"{row['default_substeps']} steps per tick), {a.duration:g} s sweep replayed")
            if "fine_vs_radau" in row:
                f = row["fine_vs_radau"]
                print(f"  reference RK4 x 1024 vs Radau rtol 1e-10 over {a.radau_duration:g} s: "
                      f"position {f['position_nm']:.2e} nm, current {f['current_A']:.2e} A")
            for k, e in row["rows"].items():
                if e["diverged"]:
                    print(f"  {k:32s} diverged")
                else:
                    print(f"  {k:32s} position {e['position_nm']:10.4f} nm "
                          f"({e['position_counts']:.4f} counts), current {e['current_A']:.2e} A")
    if a.json:
        print(json.dumps({"duration_s": a.duration, "cases": out}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
