"""
Wheatstone bridge: a resistive network solved exactly
=====================================================

Four resistors in a bridge, fed by a source ``V``, with a capacitor ``C`` across the bridge's
middle nodes A and B (a measuring instrument with some input capacitance). The resistors form
an algebraic network: the library solves it symbolically, leaving one state, the capacitor
voltage ``v_AB``. At steady state no current flows into ``C`` and

    v_AB = V (R2 / (R1 + R2) - R4 / (R3 + R4)),

zero when the bridge is balanced (``R1/R2 = R3/R4``). The capacitor sees the Thevenin
resistance ``R1 || R2 + R3 || R4``, so ``tau = C (R1 || R2 + R3 || R4)``.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import Input, Q, simulate
from bondgraph.components import Capacitor, Ground, Model, Resistor, VoltageSource
from bondgraph.units import axis_label

R1, R2, R3, R4, C, V = 1e3, 1e3, 1e3, 1.2e3, 1e-6, 10.0  # [Ohm], [F], [V]
m = Model("bridge")
src = m.add(VoltageSource("src", v=Input("V", "V")))
gnd = m.add(Ground("gnd"))
r1, r2 = m.add(Resistor("R1", R=R1)), m.add(Resistor("R2", R=R2))
r3, r4 = m.add(Resistor("R3", R=R3)), m.add(Resistor("R4", R=Q(1.2, "kohm")))
cap = m.add(Capacitor("C", C=C))
m.connect(src.p, r1.p, r3.p)             # top node
m.connect(r1.n, r2.p, cap.p)             # node A
m.connect(r3.n, r4.p, cap.n)             # node B
m.connect(r2.n, r4.n, src.n, gnd.p)      # bottom node, grounded
system = m.compile()
print(system)

# %%
v_ab = V * (R2 / (R1 + R2) - R4 / (R3 + R4))
tau = C * (R1 * R2 / (R1 + R2) + R3 * R4 / (R3 + R4))
res = simulate(system, (0, 15 * tau), inputs={"V": V}, t_eval=np.linspace(0, 15 * tau, 300))
print(f"v_AB at steady state: analytic {v_ab:.4f} V, simulated {res['C.v'][-1]:.4f} V")
print(f"time constant: analytic {1e3 * tau:.4f} ms, from the pole "
      f"{-1e3 / system.linearize().poles()[0].real:.4f} ms")

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(1e3 * res.t, res["C.v"])
ax.axhline(v_ab, ls="--", color="0.4", label="V (R2/(R1+R2) - R4/(R3+R4))")
ax.set(xlabel="time [ms]", ylabel=axis_label(system, "C.v", "bridge voltage v_AB"))
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
