"""A DC motor driving a damped inertia: electrical and mechanical domains joined by a gyrator.

Armature ``L di/dt = V - R i - k w``, rotor and load ``(J + J_load) dw/dt = k i - d w``. The load
inertia sits on the same shaft as the rotor, so it is *dependent storage* (derivative causality):
the library merges it into the rotor exactly. At steady state ``di/dt = dw/dt = 0``:

    w_ss = k V / (R d + k^2),    i_ss = d V / (R d + k^2).

Run ``python examples/dc_motor.py [OUTDIR]``; the plots go to ``out/`` (or OUTDIR).
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bondgraph import Input, simulate  # noqa: E402
from bondgraph.components import DCMotor, Ground, Model, VoltageSource  # noqa: E402
from bondgraph.components import rotational as rot  # noqa: E402
from bondgraph.drawing import causality_table, draw_bond_graph  # noqa: E402

Rv, Lv, k, J, J_load, d, V = 1.0, 5e-3, 0.05, 2e-5, 8e-5, 1e-4, 12.0  # SI units


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    m = Model("dc_motor")
    src = m.add(VoltageSource("supply", v=Input("V")))
    gnd = m.add(Ground("gnd"))
    motor = m.add(DCMotor("motor", R=Rv, L=Lv, k=k, J=J))
    load = m.add(rot.Inertia("load", J=J_load))
    damper = m.add(rot.Damper("friction", d=d))
    frame = m.add(rot.Fixed("frame"))
    m.connect(src.p, motor.p)
    m.connect(motor.n, src.n, gnd.p)
    m.connect(motor.shaft, load.flange, damper.flange_b)
    m.connect(damper.flange_a, frame.flange)
    system = m.compile()
    print("derived equations (the load inertia is merged into the rotor's):")
    print(system)
    print("\ncausality:")
    print(causality_table(system))

    w_ss = k * V / (Rv * d + k**2)
    i_ss = d * V / (Rv * d + k**2)
    res = simulate(system, (0, 1.0), inputs={"V": V}, t_eval=np.linspace(0, 1.0, 1001))
    w, i = res["motor.rotor.w"], res["motor.L.i"]
    print(f"\nsteady speed:   analytic {w_ss:.3f} rad/s, simulated {w[-1]:.3f} rad/s")
    print(f"steady current: analytic {i_ss:.4f} A,     simulated {i[-1]:.4f} A")
    tau_m = (J + J_load) * Rv / (Rv * d + k**2)
    print(f"mechanical time constant (J+J_load) R/(R d + k^2) = {1e3 * tau_m:.1f} ms")

    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6, 4.5))
    a1.plot(res.t, w, label="simulated")
    a1.axhline(w_ss, ls="--", color="0.4", label="k V / (R d + k^2)")
    a1.set(ylabel="speed [rad/s]", title="DC motor start-up at 12 V")
    a1.legend()
    a2.plot(res.t, i)
    a2.axhline(i_ss, ls="--", color="0.4")
    a2.set(xlabel="time [s]", ylabel="current [A]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "dc_motor.png", dpi=120)
    draw_bond_graph(system).figure.savefig(out / "dc_motor_bond_graph.png", dpi=120)
    print(f"plots written to {out}/dc_motor.png and {out}/dc_motor_bond_graph.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out"))
