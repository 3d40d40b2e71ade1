"""Series RLC circuit drawn directly as a bond graph: Se -> 1-junction -> R, I, C.

One current flows through every element (a 1-junction: common flow, efforts sum to zero). With
the charge q of C and the flux linkage p of L as states,

    dq/dt = p / L,    dp/dt = V - R p / L - q / C.

It is a damped oscillator: natural frequency ``w0 = 1/sqrt(L C)``, damping ratio
``zeta = (R/2) sqrt(C/L)``; for ``zeta < 1`` a step overshoots by ``exp(-pi zeta/sqrt(1-zeta^2))``.

Run ``python examples/rlc.py [OUTDIR]``; the plots go to ``out/`` (or OUTDIR).
"""

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bondgraph import C, I, Input, OneJunction, R, Se, BondGraph, simulate  # noqa: E402
from bondgraph.drawing import causality_table, draw_bond_graph  # noqa: E402

Rv, Lv, Cv, V = 20.0, 10e-3, 10e-6, 1.0  # [Ohm], [H], [F], [V]


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    bg = BondGraph("rlc")
    loop = bg.add(OneJunction("loop"))
    bg.connect(Se("V", Input("V")), loop)  # power flows from the source into the loop ...
    bg.connect(loop, R("R", Rv))           # ... and from the loop into each element
    bg.connect(loop, I("L", Lv))
    bg.connect(loop, C("C", Cv))
    system = bg.compile()
    print("derived equations:")
    print(system)
    print("\ncausality:")
    print(causality_table(system))

    w0 = 1 / math.sqrt(Lv * Cv)
    zeta = Rv / 2 * math.sqrt(Cv / Lv)
    wd = w0 * math.sqrt(1 - zeta**2)
    poles = np.sort_complex(system.linearize(u0={"V": V}).poles())
    print(f"\nanalytic: w0 = {w0:.1f} rad/s, zeta = {zeta:.3f}, "
          f"poles = {-zeta * w0:.1f} +- {wd:.1f}j")
    print(f"from the linearized bond graph: poles = {', '.join(f'{p:.1f}' for p in poles)}")

    t_end = 12 * math.pi / wd
    res = simulate(system, (0, t_end), inputs={"V": V}, t_eval=np.linspace(0, t_end, 2001))
    vc = res["C.q"] / Cv
    overshoot = vc.max() / V - 1
    print(f"step overshoot of the capacitor voltage: simulated {100 * overshoot:.2f} %, "
          f"analytic {100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)):.2f} %")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(1e3 * res.t, vc, label="capacitor voltage q/C")
    ax.plot(1e3 * res.t, V - V * np.exp(-zeta * w0 * res.t) * (
        np.cos(wd * res.t) + zeta * w0 / wd * np.sin(wd * res.t)), "--", label="analytic")
    ax.set(xlabel="time [ms]", ylabel="voltage [V]", title="series RLC step response")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rlc_step.png", dpi=120)
    draw_bond_graph(system).figure.savefig(out / "rlc_bond_graph.png", dpi=120)
    print(f"plots written to {out}/rlc_step.png and {out}/rlc_bond_graph.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out"))
