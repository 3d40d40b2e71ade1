"""RC circuit: a capacitor charged through a resistor (the first-order lag).

A 10 V step charges C = 100 uF through R = 1 kOhm. Kirchhoff gives ``C dv/dt = (V - v) / R``, so
``v(t) = V (1 - exp(-t / tau))`` with the time constant ``tau = R C`` = 0.1 s: after one ``tau``
the capacitor holds 63.2 % of the final voltage.

Run ``python examples/rc.py [OUTDIR]``; the plots go to ``out/`` (or OUTDIR).
"""

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bondgraph import Input, simulate  # noqa: E402
from bondgraph.components import Capacitor, Ground, Model, Resistor, VoltageSource  # noqa: E402
from bondgraph.drawing import causality_table, draw_bond_graph  # noqa: E402

R, C, V = 1e3, 100e-6, 10.0  # [Ohm], [F], [V]


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    # the circuit, wired like a schematic: source -> resistor -> capacitor -> back to ground
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    res = m.add(Resistor("R", R=R))
    cap = m.add(Capacitor("C", C=C))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, res.p)
    m.connect(res.n, cap.p)
    m.connect(cap.n, src.n, gnd.p)
    system = m.compile()

    print("derived equations (from the bond graph, no hand derivation):")
    print(system)
    print("\ncausality (who imposes the effort on each bond):")
    print(causality_table(system))

    tau = R * C
    res_ = simulate(system, (0.0, 5 * tau), inputs={"V": V}, t_eval=np.linspace(0, 5 * tau, 501))
    v = res_["C.v"]
    t63 = float(np.interp(V * (1 - math.exp(-1)), v, res_.t))  # v rises monotonically
    exact = V * (1 - np.exp(-res_.t / tau))
    print(f"\ntime constant: analytic tau = R*C = {tau:.4f} s, from the simulation "
          f"(time to 63.2 %) = {t63:.4f} s")
    print(f"largest deviation from V*(1 - exp(-t/tau)): {np.max(np.abs(v - exact)):.2e} V")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(res_.t, v, label="simulated v_C")
    ax.plot(res_.t, exact, "--", label="V (1 - exp(-t/RC))")
    ax.axvline(tau, color="0.6", lw=0.8)
    ax.annotate("t = RC", (tau, 0.3 * V), xytext=(4, 0), textcoords="offset points")
    ax.set(xlabel="time [s]", ylabel="capacitor voltage [V]", title="RC step response")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rc_step.png", dpi=120)
    draw_bond_graph(system).figure.savefig(out / "rc_bond_graph.png", dpi=120)
    print(f"plots written to {out}/rc_step.png and {out}/rc_bond_graph.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out"))
