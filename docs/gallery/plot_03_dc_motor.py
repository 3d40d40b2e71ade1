"""
DC motor: two domains joined by a gyrator
=========================================

Armature ``L di/dt = V - R i - k w``, rotor ``J dw/dt = k i - d w``. At steady state
``w_ss = k V / (R d + k^2)``. Parameters come with their units, as a datasheet gives them.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import Input, Q, simulate
from bondgraph.components import DCMotor, Ground, Model, VoltageSource
from bondgraph.components import rotational as rot
from bondgraph.units import axis_label

m = Model("dc_motor")
src = m.add(VoltageSource("supply", v=Input("V", "V")))
gnd = m.add(Ground("gnd"))
motor = m.add(DCMotor("motor", R=Q(1.0, "ohm"), L=Q(5, "mH"), k=Q(0.05, "V*s/rad"),
                      J=Q(200, "g*cm^2")))
damper = m.add(rot.Damper("friction", d=Q(1e-4, "N*m*s/rad")))
frame = m.add(rot.Fixed("frame"))
m.connect(src.p, motor.p)
m.connect(motor.n, src.n, gnd.p)
m.connect(motor.shaft, damper.flange_b)
m.connect(damper.flange_a, frame.flange)
system = m.compile()
print(system)
print("J in the model [kg*m^2]:", system.parameter("motor.rotor.J").value)

# %%
R, k, d, V = 1.0, 0.05, 1e-4, 12.0
w_ss = k * V / (R * d + k**2)
res = simulate(system, (0, 0.5), inputs={"V": V}, t_eval=np.linspace(0, 0.5, 501))
print(f"steady speed: analytic {w_ss:.2f} rad/s, simulated {res['motor.rotor.w'][-1]:.2f} rad/s")

fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6, 4.5))
a1.plot(res.t, res["motor.rotor.w"])
a1.axhline(w_ss, ls="--", color="0.4")
a1.set(ylabel=axis_label(system, "motor.rotor.w", "speed"))
a2.plot(res.t, res["motor.L.i"])
a2.set(xlabel="time [s]", ylabel=axis_label(system, "motor.L.i", "current"))
for a in (a1, a2):
    a.grid(alpha=0.3)
fig.tight_layout()
