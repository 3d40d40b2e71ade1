"""Study: how far a rigid DC drive under P control can meet the Fig. 3 numbers (issue 9).

The question: with K = 0.1 V/um (1e5 V/m), saturation at 24 V and the +12.2 / -10.3 mm/s
terminal velocities of Fig. 2b, is there any parameter set whose 1 mm step *leaves saturation
near 0.08 s* and *overshoots 16.25 %*, while every open-loop run settles in 0.05-0.15 s?

The twin's stage (``stages.model``) is a DC motor (R, L, Kb = Ka) driving the reflected rotor
inertia (``J Kg^2 xi / p^2``, about 15.9 t at the carriage) through a rigid gear and screw, with
a memoryless friction law at the carriage. This script integrates the *same* equations
vectorised over thousands of parameter sets (numpy RK4, 8 substeps per 1 ms tick, the same
tanh-regularised flat-band friction, encoder floor quantisation, one sample of control delay),
checks that it reproduces :func:`stages.calibrate.twin_features` for ``CALIBRATED`` to the
printed digits, and then prints:

1. the frontier: over a grid of (R, Kb) inside the physical bound (<= 30 W at 24 V, stall
   <= 12 A), with *no Coulomb friction at all* (the friction a pure viscous line, which is the
   most overshoot any friction law allows: Coulomb friction only brakes), the largest overshoot
   of the sets that leave saturation by 0.088 s (0.08 s + 10 %) and by 0.096 s, for electrical
   time constants ``L / R`` of 0.1 and 1 ms (a real motor) and 5-20 ms (not one), and 1-3
   samples of control delay;
2. the same frontier for other readings of the gain K;
3. what each friction term of the shipped set removes from the overshoot;
4. how the metric definitions move the numbers (2 % / 5 % band, overshoot relative to the
   final value as MATLAB's ``stepinfo`` defines it, delay 0 / 1).

The structure is the averaged bridge's: ``benchmarks/calibration_mechanisms.py`` adds the
VNH5019's one-quadrant PWM-pin drive (``stages.model.BridgeMode.ONE_QUADRANT``) and the other
candidate mechanisms, and finds the set that meets every number (``docs/stage.md``).

Run: ``.venv/bin/python benchmarks/calibration_frontier.py`` (about 2 min on an idle box).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stages import CALIBRATED  # noqa: E402

EPS = 0.02  # corner of the smooth flat band (bondgraph.friction.BAND_CORNER)
NAMES = ("R", "L", "Kb", "Ka", "Kg", "J", "lam", "m", "r_s", "xi", "Fc_pos", "Fs_pos", "vs_pos",
         "b_pos", "Fc_neg", "Fs_neg", "vs_neg", "b_neg")
VOLTS = (24.0, 19.2, 14.4, 9.6, 4.8, 2.4, -2.4, -4.8, -9.6, -14.4, -19.2, -24.0)


def friction(v, P, v_reg=1e-4):  # type: ignore[no-untyped-def]
    """bondgraph.friction.FrictionLaw.smooth_expr for the BAND shape, vectorised."""
    s = np.tanh(v / v_reg)
    av = np.abs(v)

    def g(tag):  # type: ignore[no-untyped-def]
        fc, fs, vs = P["Fc_" + tag], P["Fs_" + tag], P["vs_" + tag]
        a = 1 - av / vs
        return fc + (fs - fc) * (a + np.sqrt(a * a + EPS * EPS)) / 2
    wp, wn = (1 + s) / 2, (1 - s) / 2
    return s * (wp * g("pos") + wn * g("neg")) + v * (wp * P["b_pos"] + wn * P["b_neg"])


def consts(P):  # type: ignore[no-untyped-def]
    p = P["r_s"] * np.tan(P["lam"])
    return (P["Kb"] * P["Kg"] / p, P["Ka"] * P["Kg"] * P["xi"] / p,
            P["J"] * P["Kg"] ** 2 * P["xi"] / p ** 2 + P["m"], p)


def tick(i, v, x, V, P, c, h=1.25e-4, n=8):  # type: ignore[no-untyped-def]
    ke, kt, M, _ = c

    def f(i, v):  # type: ignore[no-untyped-def]
        return (V - P["R"] * i - ke * v) / P["L"], (kt * i - friction(v, P)) / M
    for _ in range(n):
        a1, b1 = f(i, v)
        a2, b2 = f(i + h / 2 * a1, v + h / 2 * b1)
        a3, b3 = f(i + h / 2 * a2, v + h / 2 * b2)
        a4, b4 = f(i + h * a3, v + h * b3)
        x = x + h / 6 * (v + 2 * (v + h / 2 * b1) + 2 * (v + h / 2 * b2) + (v + h * b3))
        i, v = i + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4), v + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
    return i, v, x


def open_loop(P, V, n=400):  # type: ignore[no-untyped-def]
    c = consts(P)
    i = v = x = np.zeros_like(P["R"])
    out = np.zeros((n + 1,) + i.shape)
    for k in range(n):
        i, v, x = tick(i, v, x, V, P, c)
        out[k + 1] = v
    return out


def settle(vs, band=0.02):  # type: ignore[no-untyped-def]
    """stages.identify.rise_and_settling's settling time (final value: mean of the last 20)."""
    vend = vs[-20:].mean(axis=0)
    out = np.abs(vs - vend) > band * np.abs(vend)
    last = vs.shape[0] - 1 - np.argmax(out[::-1], axis=0)
    return vend, np.where(out.any(axis=0), (last + 1) * 1e-3, 0.0)


def step(P, K=1e5, delay=1, n=601):  # type: ignore[no-untyped-def]
    """The Fig. 3 step as stages.calibrate.step_response runs it (P only, floor counts)."""
    c = consts(P)
    cpm = P["Kg"] * 2000 / (2 * np.pi * c[3])
    i = v = x = np.zeros_like(P["R"])
    X, Vv, U = (np.zeros((n,) + i.shape) for _ in range(3))
    line = [np.zeros_like(i)] * delay
    for k in range(n):
        X[k], Vv[k] = x, v
        u = np.clip(K * (1e-3 - np.floor(x * cpm + 1e-9) / cpm), -24.0, 24.0)
        line.append(u)
        U[k] = line.pop(0)
        i, v, x = tick(i, v, x, U[k], P, c)
    return X, Vv, U


def metrics(X, Vv, U, band=0.02):  # type: ignore[no-untyped-def]
    """stages.results.step_metrics, vectorised."""
    n = X.shape[0]
    t = np.arange(n) * 1e-3
    out = np.abs(X - 1e-3) > band * 1e-3
    last = n - 1 - np.argmax(out[::-1], axis=0)
    sat = np.abs(U) >= 24.0 * (1 - 1e-9)
    k0 = np.argmax(sat, axis=0)
    idx = np.arange(n).reshape((n,) + (1,) * (X.ndim - 1))
    yf = X[-10:].mean(axis=0)
    return {"peak": Vv.max(axis=0), "over": (X.max(axis=0) - 1e-3) / 1e-3,
            "over_yfinal": (X.max(axis=0) - yf) / yf,
            "settle": np.where(last == n - 1, np.nan, t[np.minimum(last + 1, n - 1)]),
            "leave": t[np.argmax(~sat & (idx >= k0), axis=0)]}


def params(**over):  # type: ignore[no-untyped-def]
    P = {k: np.atleast_1d(np.asarray(getattr(CALIBRATED, k), dtype=float)) for k in NAMES}
    P.update({k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in over.items()})
    n = max(a.size for a in P.values())
    return {k: np.broadcast_to(a, (n,)).copy() for k, a in P.items()}


def viscous_only(R, Kb, LR):  # type: ignore[no-untyped-def]
    """Sets with no Coulomb friction: b per direction from the terminal velocity, flat band
    level b * 2.5 mm/s."""
    P = params(R=R, Kb=Kb, Ka=Kb, L=LR * np.asarray(R))
    ke, kt, _, _ = consts(P)
    for tag, vt in (("pos", 12.2e-3), ("neg", 10.3e-3)):
        b = kt * (24 - ke * vt) / P["R"] / vt
        P.update({"b_" + tag: b, "Fc_" + tag: 0 * b, "Fs_" + tag: b * 2.5e-3})
    return P, 24 * (24 - ke * 10.3e-3) / P["R"]


def main() -> int:
    from stages.calibrate import twin_features
    from stages.model import build_stage

    P = params()
    X, Vv, U = step(P)
    m = metrics(X, Vv, U)
    f = twin_features(build_stage(CALIBRATED))
    print("check against the twin (CALIBRATED):")
    for a, b in (("peak", "step_peak_velocity"), ("over", "step_overshoot"),
                 ("settle", "step_settling"), ("leave", "step_leaves_saturation")):
        print(f"  {a:8s} this script {float(m[a][0]):.5g}   twin {f[b]:.5g}")

    R, Kb = (a.ravel() for a in np.meshgrid(np.linspace(2, 12, 26), np.linspace(0.020, 0.0299, 21)))
    print("\n1. frontier, no Coulomb friction (the most overshoot any friction allows):")
    print("| L/R [ms] | delay [samples] | leave <= | max overshoot | its R, Kb | its OL 24 V "
          "settling | its peak velocity |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for LR in (1e-4, 1e-3, 5e-3, 1e-2, 2e-2):
        for delay in ((1, 2, 3) if LR <= 1e-3 else (1,)):
            P, pel = viscous_only(R, Kb, LR)
            m = metrics(*step(P, delay=delay))
            _, ts = settle(open_loop(P, 24.0))
            for lim in (0.088, 0.096):
                ok = (m["leave"] <= lim) & (pel <= 30)
                j = np.flatnonzero(ok)[np.argmax(m["over"][ok])]
                print(f"| {LR * 1e3:g} | {delay} | {lim} s | {m['over'][j] * 100:.1f} % | "
                      f"{R[j]:.2f} Ohm, {Kb[j]:.4f} | {ts[j]:.3f} s | {m['peak'][j] * 1e3:.2f} "
                      "mm/s |")

    print("\n2. other readings of K (no Coulomb friction, L/R 0.1 ms, delay 1): best worst miss "
          "of leave / overshoot / peak / settling / OL settling, in 10 % tolerances")
    P, pel = viscous_only(R, Kb, 1e-4)
    _, ts = settle(open_loop(P, 24.0))
    for K in (3e4, 5e4, 7e4, 1e5, 1.5e5, 2.5e5):
        m = metrics(*step(P, K=K))
        err = np.max([np.abs(m["leave"] - 0.08) / 0.008, np.abs(m["over"] - 0.1625) / 0.01625,
                      np.abs(m["peak"] - 11e-3) / 1.1e-3, np.abs(m["settle"] - 0.24) / 0.024,
                      np.maximum(0, ts - 0.15) / 0.015], axis=0)
        err = np.where(pel <= 30, err, np.inf)
        j = int(np.nanargmin(err))
        print(f"  K = {K:.3g} V/m: {err[j]:.2f} (leave {m['leave'][j]:.3f} s, overshoot "
              f"{m['over'][j] * 100:.1f} %, peak {m['peak'][j] * 1e3:.2f} mm/s, settling "
              f"{m['settle'][j]:.3f} s, OL {ts[j]:.3f} s)")

    print("\n3. what each friction term of the shipped set removes (terminal velocities move):")
    C = CALIBRATED
    for label, ch in (("shipped set", {}),
                      ("flat band removed (Fs = Fc)", {"Fs_pos": C.Fc_pos, "Fs_neg": C.Fc_neg}),
                      ("Coulomb removed, band kept", {"Fc_pos": 0, "Fc_neg": 0,
                                                      "Fs_pos": C.b_pos * 2.5e-3,
                                                      "Fs_neg": C.b_neg * 2.5e-3}),
                      ("viscous only", {"Fc_pos": 0, "Fc_neg": 0, "Fs_pos": 0, "Fs_neg": 0}),
                      ("no friction", {"Fc_pos": 0, "Fc_neg": 0, "Fs_pos": 0, "Fs_neg": 0,
                                       "b_pos": 0, "b_neg": 0})):
        m = metrics(*step(params(**ch)))
        print(f"  {label:30s} overshoot {m['over'][0] * 100:5.1f} %  leave {m['leave'][0]:.3f} s"
              f"  settling {m['settle'][0]:.3f} s  peak {m['peak'][0] * 1e3:.2f} mm/s")

    print("\n4. definitions, shipped set:")
    for delay in (0, 1):
        X, Vv, U = step(params(), delay=delay, n=1001)
        m2, m5 = metrics(X, Vv, U), metrics(X, Vv, U, band=0.05)
        print(f"  delay {delay}: overshoot {m2['over'][0] * 100:.2f} % (of the step), "
              f"{m2['over_yfinal'][0] * 100:.2f} % (of the final value, stepinfo); settling "
              f"{m2['settle'][0]:.3f} s (2 %), {m5['settle'][0]:.3f} s (5 %); leaves "
              f"{m2['leave'][0]:.3f} s")
    for V in (24.0, 9.6, -9.6, -24.0):
        vs = open_loop(params(), V)
        print(f"  open loop {V:+5.1f} V: settling {settle(vs)[1][0]:.3f} s (2 %), "
              f"{settle(vs, 0.05)[1][0]:.3f} s (5 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
