"""Study: which model detail lets one set meet every Sec. 3-4 number (issue 9).

``benchmarks/calibration_frontier.py`` showed that the twin's structure (an averaged H-bridge,
a DC motor, the rigid rotor inertia, a memoryless friction law) cannot meet overshoot 16.25 %
and leaving saturation at 0.08 s together. This script tries candidate mechanisms, each a
small change of the same vectorised equations, and for each finds by differential evolution
the set with the smallest *worst* normalised miss over every Sec. 3-4 number (1.0 = 10 % off):

* Fig. 2b terminal velocities +12.2 / -10.3 mm/s;
* every open-loop run beyond the band (+-9.6 ... +-24 V) settling (2 %) inside 0.05-0.15 s;
* the +-2.4 / +-4.8 V runs barely move (< 1 mm/s);
* Fig. 3 (1 mm step, K = 1e5 V/m, 24 V): peak velocity 11 mm/s, overshoot 16.25 %, settling
  (2 %) 0.24 s, leaves saturation at 0.08 s, steady-state error < 10 um;
* the physical bound (<= 30 W at +-24 V, stall <= 12 A unless a current limit is the mechanism).

The friction is the flat band of Fig. 2a (``F = max(Fs, Fc + b |v|)``, edge 2.5 mm/s, so
``Fs = Fc + b 2.5 mm/s``); ``b`` per direction follows from the terminal velocity, so the free
values are R, Kb (= Ka unless the mechanism frees Ka), Fc per direction and the mechanism's own.

Mechanisms (``--only NAME`` runs one):

``averaged``      the twin as it is (averaged bridge, regenerative braking at any command);
``ka_free``       Ka != Kb;
``delay5``        5 samples of control delay (the twin has one);
``lr10``          an electrical lag L / R = 10 ms (not a motor: the frontier's reference);
``ilimit``        a driver current limit |i| <= I (free, R free down to Table 2's 0.399 Ohm);
``ilimit_t2``     Table 2's R = 0.399 Ohm with the VNH5019's 30 A limit;
``one_quadrant``  the VNH5019 driven as the paper's hardware drives it: PWM on the PWM pin,
                  direction on INA/INB. "A 0 on the PWM pin turns off both LS switches"
                  (VNH5019A-E datasheet, Sec. 2.4), so in the off-time the current freewheels
                  through the high side's body diode: the bridge conducts only in the direction
                  of the command's sign, and while the back-EMF exceeds the commanded voltage of
                  the same sign the current is zero (no regenerative braking: the carriage
                  coasts against friction until the command reverses).

and combinations of the last with the others, with the gain K fitted (``*_K*``), with the bands
hard (``*_hard``: 1 % outside a band counts as 10 %), with "barely move" read as "stays in the
static band" (``*_band``), with a visible viscous rise (``*_visc``) and without the physical bound
(``*_nobound``). The table and the proposal they led to: ``docs/stage.md``, "What it takes to
meet every Sec. 3-4 number". ``--verify JSON`` runs every target on the twin itself.

Run: ``nice -n 10 .venv/bin/python benchmarks/calibration_mechanisms.py --maxiter 60 --popsize 15
[--only NAME] [--json]`` (1-2 min per mechanism at load 6; the table used ``--maxiter 60`` or
``80``); ``--verify stages/data/calibrated_proposed.json --step-gain 64986.52056974814``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stages import CALIBRATED  # noqa: E402

EPS = 0.02
VOLTS = np.array([24.0, 19.2, 14.4, 9.6, 4.8, 2.4, -2.4, -4.8, -9.6, -14.4, -19.2, -24.0])
MOVING = np.abs(VOLTS) > 5.0
LOW = ~MOVING
BAND = 2.5e-3
P_LEAD = CALIBRATED.r_s * math.tan(CALIBRATED.lam)
CPM = CALIBRATED.Kg * 2000 / (2 * math.pi * P_LEAD)


@dataclass(frozen=True)
class Mechanism:
    """One model variant: which values are free (name -> (low, high)) and fixed options."""

    name: str
    free: dict[str, tuple[float, float]]
    fixed: dict[str, float] = field(default_factory=dict)
    one_quadrant: bool = False
    delay: int = 1
    stall_bound: bool = True
    low_limit: float = 1e-3
    viscous_share: float = 0.0
    strict_bands: bool = False
    note: str = ""


BASE = {"R": (2.0, 12.0), "Kb": (0.012, 0.0299), "Fc_pos": (0.0, 3000.0),
        "Fc_neg": (0.0, 3000.0)}
MECHANISMS = (
    Mechanism("averaged", dict(BASE), note="the twin's structure"),
    Mechanism("ka_free", {**BASE, "Ka": (0.008, 0.06)}, note="Ka != Kb"),
    Mechanism("delay5", dict(BASE), delay=5, note="5 samples of control delay"),
    Mechanism("lr10", dict(BASE), fixed={"LR": 1e-2}, note="L/R = 10 ms (not a motor)"),
    Mechanism("ilimit", {**BASE, "R": (0.399, 12.0), "I_lim": (0.2, 30.0)}, stall_bound=False,
              note="driver current limit, R free"),
    Mechanism("ilimit_t2", {"Kb": (0.012, 0.0299), "Fc_pos": (0.0, 1500.0),
                            "Fc_neg": (0.0, 1500.0)},
              fixed={"R": 0.399, "I_lim": 30.0}, stall_bound=False,
              note="Table 2 R = 0.399 Ohm + VNH5019 30 A limit"),
    Mechanism("one_quadrant", dict(BASE), one_quadrant=True,
              note="VNH5019 PWM-pin drive: no regenerative current"),
    Mechanism("one_quadrant_ka", {**BASE, "Ka": (0.008, 0.06)}, one_quadrant=True,
              note="one-quadrant drive, Ka != Kb"),
    Mechanism("one_quadrant_d3", dict(BASE), one_quadrant=True, delay=3,
              note="one-quadrant drive, 3 samples of delay"),
    Mechanism("one_quadrant_nobound", dict(BASE), one_quadrant=True, stall_bound=False,
              fixed={"P_max": 1e9}, note="one-quadrant drive without the 30 W / 12 A bound"),
    Mechanism("one_quadrant_K", {**BASE, "K": (4e4, 2.5e5)}, one_quadrant=True,
              note="one-quadrant drive, the gain K free"),
    Mechanism("one_quadrant_band", dict(BASE), one_quadrant=True, low_limit=BAND,
              note="one-quadrant drive, 'barely move' read as 'stays in the static band'"),
    Mechanism("one_quadrant_visc", dict(BASE), one_quadrant=True, viscous_share=0.25,
              note="one-quadrant drive, viscous rise >= 25 % of the band level (Fig. 2a)"),
    Mechanism("one_quadrant_K_visc", {**BASE, "K": (4e4, 2.5e5)}, one_quadrant=True,
              viscous_share=0.25, note="one-quadrant drive, K free, viscous rise >= 25 %"),
    Mechanism("one_quadrant_K_strict", {**BASE, "K": (4e4, 2.5e5)}, one_quadrant=True,
              viscous_share=0.25, strict_bands=True,
              note="one-quadrant drive, K free, viscous rise >= 25 %, the bands (settling, "
                   "low speed, 30 W) hard"),
    Mechanism("one_quadrant_K_hard", {**BASE, "K": (4e4, 2.5e5)}, one_quadrant=True,
              strict_bands=True, note="one-quadrant drive, K free, the bands hard"),
    Mechanism("averaged_band", dict(BASE), low_limit=BAND,
              note="the twin's structure, 'barely move' read as 'stays in the static band'"),
    Mechanism("averaged_nobound", dict(BASE), stall_bound=False, fixed={"P_max": 1e9},
              note="the twin's structure without the 30 W / 12 A bound"),
)


def values(mech: Mechanism, x: np.ndarray) -> dict[str, np.ndarray]:
    """Parameter arrays (shape (n,)) from DE's x (shape (dims, n))."""
    n = x.shape[1]
    V = {k: np.full(n, float(v)) for k, v in mech.fixed.items()}
    for j, k in enumerate(mech.free):
        V[k] = x[j]
    V.setdefault("Ka", V["Kb"])
    V.setdefault("P_max", np.full(n, 30.0))
    V.setdefault("I_lim", np.full(n, np.inf))
    V["L"] = V.pop("LR") * V["R"] if "LR" in V else np.full(n, CALIBRATED.L)
    C = CALIBRATED
    V["ke"] = V["Kb"] * C.Kg / P_LEAD
    V["kt"] = V["Ka"] * C.Kg * C.xi / P_LEAD
    V["M"] = np.full(n, C.J * C.Kg ** 2 * C.xi / P_LEAD ** 2 + C.m)
    for tag, vt in (("pos", 12.2e-3), ("neg", 10.3e-3)):
        i_ss = np.minimum((24 - V["ke"] * vt) / V["R"], V["I_lim"])
        V["b_" + tag] = (V["kt"] * i_ss - V["Fc_" + tag]) / vt
        V["Fs_" + tag] = V["Fc_" + tag] + V["b_" + tag] * BAND
    return V


def friction(v: np.ndarray, V: dict[str, np.ndarray], v_reg: float = 1e-4) -> np.ndarray:
    """The twin's smooth flat-band law (bondgraph.friction BAND shape), vectorised."""
    s = np.tanh(v / v_reg)
    av = np.abs(v)

    def g(tag: str) -> np.ndarray:
        a = 1 - av / BAND
        return V["Fc_" + tag] + (V["Fs_" + tag] - V["Fc_" + tag]) * (
            a + np.sqrt(a * a + EPS * EPS)) / 2
    wp, wn = (1 + s) / 2, (1 - s) / 2
    return s * (wp * g("pos") + wn * g("neg")) + v * (wp * V["b_pos"] + wn * V["b_neg"])


def simulate(mech: Mechanism, V: dict[str, np.ndarray], n_ticks: int = 601, K: float = 1e5,
             sub: int = 4) -> dict[str, np.ndarray]:
    """12 open-loop runs and the Fig. 3 step, shape (n_ticks, 13, n)."""
    n = V["R"].size
    shape = (13, n)
    i, v, x = (np.zeros(shape) for _ in range(3))
    P = {k: np.broadcast_to(a, shape) for k, a in V.items()}
    ol = np.broadcast_to(VOLTS[:, None], (12, n))
    h = 1e-3 / sub
    decay = np.exp(-h * P["R"] / P["L"])
    X, Vv, U, I = (np.zeros((n_ticks,) + shape) for _ in range(4))
    line = [np.zeros(n)] * mech.delay
    for k in range(n_ticks):
        X[k], Vv[k] = x, v
        u = np.clip(K * (1e-3 - np.floor(x[12] * CPM + 1e-9) / CPM), -24.0, 24.0)
        line.append(u)
        u_now = line.pop(0) if mech.delay else u
        cmd = np.concatenate([ol, u_now[None]], axis=0)
        U[k] = cmd
        sgn = np.sign(cmd)
        for _ in range(sub):
            i_inf = (cmd - P["ke"] * v) / P["R"]
            i = i_inf + (i - i_inf) * decay
            if mech.one_quadrant:
                i = np.where(sgn > 0, np.maximum(i, 0.0), np.where(sgn < 0, np.minimum(i, 0.0),
                                                                   0.0))
            i = np.clip(i, -P["I_lim"], P["I_lim"])
            a1 = (P["kt"] * i - friction(v, P)) / P["M"]
            v1 = v + h * a1
            a2 = (P["kt"] * i - friction(v1, P)) / P["M"]
            x = x + h * (v + v1) / 2
            v = v + h * (a1 + a2) / 2
        I[k] = i
    return {"X": X, "V": Vv, "U": U, "I": I}


def features(sim: dict[str, np.ndarray], V: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The numbers the targets compare, per set."""
    Vv, X, U, I = sim["V"], sim["X"][:, 12], sim["U"][:, 12], sim["I"]
    ol = Vv[:401, :12]
    vend = ol[-20:].mean(axis=0)
    out = np.abs(ol - vend) > 0.02 * np.abs(vend)
    last = ol.shape[0] - 1 - np.argmax(out[::-1], axis=0)
    ts = np.where(out.any(axis=0), (last + 1) * 1e-3, 0.0)
    n = X.shape[0]
    t = np.arange(n) * 1e-3
    bad = np.abs(X - 1e-3) > 0.02e-3
    lastb = n - 1 - np.argmax(bad[::-1], axis=0)
    sat = np.abs(U) >= 24.0 * (1 - 1e-9)
    k0 = np.argmax(sat, axis=0)
    idx = np.arange(n)[:, None]
    power = np.stack([24 * I[400, 0], 24 * np.abs(I[400, 11])])
    return {"v_pos": vend[0], "v_neg": vend[11], "ol_settle": ts, "vend": vend,
            "peak": Vv[:, 12].max(axis=0), "over": (X.max(axis=0) - 1e-3) / 1e-3,
            "settle": np.where(lastb == n - 1, np.inf, t[np.minimum(lastb + 1, n - 1)]),
            "leave": t[np.argmax(~sat & (idx >= k0), axis=0)],
            "sse": np.abs(X[-20:].mean(axis=0) - 1e-3), "power": power.max(axis=0)}


def misses(F: dict[str, np.ndarray], V: dict[str, np.ndarray], mech: Mechanism
           ) -> dict[str, np.ndarray]:
    """Normalised misses per target (1.0 = 10 % of the paper's value)."""
    tsm = F["ol_settle"][MOVING]
    m = {"v_pos": np.abs(F["v_pos"] - 12.2e-3) / 1.22e-3,
         "v_neg": np.abs(F["v_neg"] + 10.3e-3) / 1.03e-3,
         "ol_settle": np.max(np.maximum(np.maximum(0.05 - tsm, 0) / 0.005,
                                        np.maximum(tsm - 0.15, 0) / 0.015), axis=0),
         "low_move": np.max(np.maximum(np.abs(F["vend"][LOW]) - mech.low_limit, 0)
                            / (0.1 * mech.low_limit), axis=0),
         "peak": np.abs(F["peak"] - 11e-3) / 1.1e-3,
         "over": np.abs(F["over"] - 0.1625) / 0.01625,
         "settle": np.abs(F["settle"] - 0.24) / 0.024,
         "leave": np.abs(F["leave"] - 0.08) / 0.008,
         "sse": np.maximum(F["sse"] - 1e-5, 0) / 1e-6,
         "power": np.maximum(F["power"] - V["P_max"], 0) / 3.0,
         "b>=0": np.maximum(-np.minimum(V["b_pos"], V["b_neg"]), 0) / 100.0}
    if mech.viscous_share:
        # Fig. 2a: "beyond this interval, viscous friction was dominant": the viscous rise
        # from the band edge to the terminal velocity, relative to the band level
        for tag, vt in (("pos", 12.2e-3), ("neg", 10.3e-3)):
            rise = V["b_" + tag] * (vt - BAND) / np.maximum(V["Fs_" + tag], 1e-9)
            m["viscous_" + tag] = np.maximum(mech.viscous_share - rise, 0) / (
                0.1 * mech.viscous_share)
    if mech.stall_bound:
        m["stall"] = np.maximum(24 / V["R"] - 12, 0) / 1.2
    if mech.strict_bands:      # a band's edge is a limit, not a value: 1 % counts as 10 %
        for k in ("ol_settle", "low_move", "power", "stall"):
            if k in m:
                m[k] = m[k] * 10.0
    return {k: np.nan_to_num(a, nan=1e3, posinf=1e3) for k, a in m.items()}


def objective(mech: Mechanism):  # type: ignore[no-untyped-def]
    def f(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(x.T).T if x.ndim == 1 else x
        V = values(mech, x)
        K = V["K"] if "K" in V else 1e5
        m = misses(features(simulate(mech, V, K=K), V), V, mech)
        return np.max(np.stack(list(m.values())), axis=0)
    return f


def search(mech: Mechanism, maxiter: int, popsize: int, seed: int = 1) -> dict[str, Any]:
    from scipy.optimize import differential_evolution

    bounds = list(mech.free.values())
    t0 = time.perf_counter()
    res = differential_evolution(objective(mech), bounds, maxiter=maxiter, popsize=popsize,
                                 seed=seed, vectorized=True, updating="deferred", polish=False,
                                 tol=1e-6)
    x = np.asarray(res.x)[:, None]
    V = values(mech, x)
    F = features(simulate(mech, V, K=V["K"] if "K" in V else 1e5), V)
    m = misses(F, V, mech)
    return {"mechanism": mech.name, "note": mech.note, "worst": float(res.fun),
            "x": {k: float(v) for k, v in zip(mech.free, res.x)},
            "misses": {k: float(a[0]) for k, a in m.items()},
            "features": {k: (np.asarray(a)[..., 0].tolist()) for k, a in F.items()},
            "b": [float(V["b_pos"][0]), float(V["b_neg"][0])],
            "seconds": time.perf_counter() - t0}


def check_against_twin() -> None:
    """The averaged variant reproduces twin_features(CALIBRATED)."""
    from stages.calibrate import twin_features
    from stages.model import build_stage

    C = CALIBRATED
    mech = Mechanism("check", {})
    n = 1
    V = {"R": np.full(n, C.R), "Kb": np.full(n, C.Kb), "Ka": np.full(n, C.Ka),
         "I_lim": np.full(n, np.inf), "L": np.full(n, C.L)}
    V["ke"] = V["Kb"] * C.Kg / P_LEAD
    V["kt"] = V["Ka"] * C.Kg * C.xi / P_LEAD
    V["M"] = np.full(n, C.J * C.Kg ** 2 * C.xi / P_LEAD ** 2 + C.m)
    for k in ("Fc_pos", "Fs_pos", "b_pos", "Fc_neg", "Fs_neg", "b_neg"):
        V[k] = np.full(n, getattr(C, k))
    F = features(simulate(mech, V), V)
    f = twin_features(build_stage(C))
    print("check (averaged, CALIBRATED): this script vs twin_features")
    for a, b in (("peak", "step_peak_velocity"), ("over", "step_overshoot"),
                 ("settle", "step_settling"), ("leave", "step_leaves_saturation")):
        print(f"  {a:8s} {float(F[a][0]):.5g}   twin {f[b]:.5g}")
    print(f"  OL settling {F['ol_settle'][MOVING, 0].min():.3f}-"
          f"{F['ol_settle'][MOVING, 0].max():.3f} s")


def verify(path: str, bridge: str, step_gain: float) -> int:
    """Every target on the twin itself (``stages.model``, compiled RK4 ticker), with misses in
    10 % tolerances; returns 0 when every target is met (:meth:`stages.calibrate.Target.met`:
    point targets within 10 %, bands strictly)."""
    from stages.calibrate import PAPER_TARGETS, PHYSICAL_BOUND, twin_features
    from stages.model import BridgeMode, build_stage
    from stages.params import load_params

    p = load_params(path)
    f = twin_features(build_stage(p, bridge=BridgeMode(bridge)), p, kp=step_gain)
    print(f"{path}: bridge {bridge}, Fig. 3 gain {step_gain:.6g} V/m")
    print("| target | paper | twin | miss [10 % tolerances] | met |")
    print("| --- | --- | --- | --- | --- |")
    worst, ok = 0.0, True
    for t in tuple(PAPER_TARGETS) + PHYSICAL_BOUND.targets():
        v = f[t.name]
        if t.band is not None:        # a band: the distance outside it, per 10 % of its edge
            lo, hi = t.band
            miss = (max(lo - v, 0.0) + max(v - hi, 0.0)) / (0.1 * max(abs(lo), abs(hi)))
            paper = f"{lo:g}-{hi:g}"
        else:
            miss = abs(v - t.paper) / (0.1 * abs(t.paper))
            paper = f"{t.paper:g}"
        worst, ok = max(worst, miss), ok and t.met(v)
        print(f"| {t.name} | {paper} {t.unit} | {v:.4g} | {miss:.2f} | "
              f"{'yes' if t.met(v) else 'no'} |")
    print(f"worst miss {worst:.2f} (1.00 = 10 %); every target met (bands strictly): "
          f"{'yes' if ok else 'no'}")
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", action="append", help="mechanism name (repeatable)")
    ap.add_argument("--maxiter", type=int, default=40)
    ap.add_argument("--popsize", type=int, default=12)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--check", action="store_true", help="compare with the twin first")
    ap.add_argument("--verify", metavar="JSON", help="check a parameter set on the twin")
    ap.add_argument("--bridge", default="one_quadrant", choices=("averaged", "one_quadrant"))
    ap.add_argument("--step-gain", type=float, default=1e5, help="Fig. 3 gain K [V/m]")
    a = ap.parse_args(argv)
    if a.verify:
        return verify(a.verify, a.bridge, a.step_gain)
    if a.check:
        check_against_twin()
    rows = []
    for mech in MECHANISMS:
        if a.only and mech.name not in a.only:
            continue
        r = search(mech, a.maxiter, a.popsize)
        rows.append(r)
        if a.json:
            print(json.dumps(r))
        else:
            mm = r["misses"]
            worst = max(mm, key=lambda k: mm[k])
            F = r["features"]
            ts = np.asarray(F["ol_settle"])[MOVING]
            print(f"{r['mechanism']:13s} worst {r['worst']:.2f} ({worst}) | "
                  + " ".join(f"{k}={v:.4g}" for k, v in r["x"].items())
                  + f" | b {r['b'][0]:.3g}/{r['b'][1]:.3g} | peak {F['peak'] * 1e3:.2f} "
                  f"over {F['over'] * 100:.1f} % settle {F['settle']:.3f} leave "
                  f"{F['leave']:.3f} OL {ts.min():.3f}-{ts.max():.3f} low "
                  f"{np.abs(np.asarray(F['vend'])[LOW]).max() * 1e3:.2f} mm/s P "
                  f"{F['power']:.1f} W [{r['seconds']:.0f} s]", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
