"""
RC circuit: the first-order lag
===============================

A 10 V step charges a capacitor through a resistor. Kirchhoff gives ``C dv/dt = (V - v) / R``,
so ``v(t) = V (1 - exp(-t / tau))`` with ``tau = R C``. Values are given with their units
(:func:`bondgraph.Q`) and converted to SI when the model is built.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import Input, Q, simulate
from bondgraph.components import Capacitor, Ground, Model, Resistor, VoltageSource
from bondgraph.units import axis_label

m = Model("rc")
src = m.add(VoltageSource("src", v=Input("V", "V")))
res = m.add(Resistor("R", R=Q(1, "kohm")))
cap = m.add(Capacitor("C", C=Q(100, "uF")))
gnd = m.add(Ground("gnd"))
m.connect(src.p, res.p)
m.connect(res.n, cap.p)
m.connect(cap.n, src.n, gnd.p)
system = m.compile()          # derives the ODE and checks its dimensions
print(system)

# %%
# The time constant is ``R C = 1 kOhm * 100 uF = 0.1 s``; the simulation agrees with the
# analytic solution.
tau = 0.1
result = simulate(system, (0.0, 5 * tau), inputs={"V": 10.0}, t_eval=np.linspace(0, 5 * tau, 201))
exact = 10.0 * (1 - np.exp(-result.t / tau))
print(f"largest deviation from the analytic solution: {np.max(np.abs(result['C.v'] - exact)):.1e} V")

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(result.t, result["C.v"], label="simulated")
ax.plot(result.t, exact, "--", label="V (1 - exp(-t/RC))")
ax.set(xlabel="time [s]", ylabel=axis_label(system, "C.v", "capacitor voltage"))
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
