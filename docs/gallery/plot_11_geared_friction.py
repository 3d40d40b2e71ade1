"""
A geared drive with asymmetric friction
=======================================

A DC motor drives a load through a 10:1 gear; the load rubs with Coulomb, Stribeck and viscous
friction, stronger in the negative direction. Friction is a nonlinear R element
(:class:`~bondgraph.components.friction.RotationalFriction`, smooth tanh-regularised law). Below
the breakaway torque the drive cannot move the load; above it the steady speed grows with the
voltage. The load inertia is rigidly geared to the rotor: dependent storage, merged into one
state with the reflected inertia. Balancing torques at the load at steady state (``w_m = n w``,
speeds well above the Stribeck velocity):

    n k (V - k n w) / R = Fc + b w   so   w = (n k V / R - Fc) / (b + n^2 k^2 / R),

and each direction starts moving past its own breakaway voltage ``R Fs / (n k)``.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import Input, simulate
from bondgraph.components import DCMotor, Ground, IdealGear, Model, VoltageSource
from bondgraph.components import rotational as rot
from bondgraph.components.friction import RotationalFriction
from bondgraph.friction import FrictionBranch, FrictionLaw

R, k, n = 2.0, 0.05, 10.0
law = FrictionLaw(FrictionBranch(0.2, 0.25, 0.05, 0.01),      # positive: Fc, Fs [N*m], vs, b
                  FrictionBranch(0.3, 0.35, 0.05, 0.01))      # negative: stronger
m = Model("geared_drive")
src = m.add(VoltageSource("supply", v=Input("V", "V")))
gnd = m.add(Ground("gnd"))
motor = m.add(DCMotor("motor", R=R, L=1e-3, k=k, J=1e-5))
gear = m.add(IdealGear("gear", ratio=n))
load = m.add(rot.Inertia("load", J=1e-3))
fr = m.add(RotationalFriction("bearing", law=law, v_reg=1e-3))
frame = m.add(rot.Fixed("frame"))
m.connect(src.p, motor.p)
m.connect(motor.n, src.n, gnd.p)
m.connect(motor.shaft, gear.flange_a)
m.connect(gear.flange_b, load.flange, fr.flange_b)
m.connect(fr.flange_a, frame.flange)
system = m.compile()
print("states:", system.state_names)
print("d/dt motor.L.i =", system.rhs[0])

# %%
# Steady speed against voltage, in both directions.
volts = np.array([-8, -6, -4, -3, -2, -0.5, 0.5, 2, 3, 4, 6, 8], dtype=float)
speeds = []
for v in volts:
    res = simulate(system, (0, 1.0), inputs={"V": v}, method="LSODA", t_eval=[1.0])
    speeds.append(res["motor.rotor.w"][-1] / n)
speeds = np.array(speeds)
for v, w in zip(volts, speeds):
    fc, b = (0.2, 0.01) if v > 0 else (-0.3, 0.01)
    hand = (n * k * v / R - fc) / (b + n**2 * k**2 / R) if abs(v) > 1.4 else 0.0  # stuck
    print(f"V = {v:+.1f} V: load speed {w:+.3f} rad/s, by hand {hand:+.3f} rad/s")
print(f"breakaway voltages by hand: +{R * 0.25 / (n * k):.2f} V / -{R * 0.35 / (n * k):.2f} V")

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(volts, speeds, "o-")
ax.axhline(0, color="0.6", lw=0.8)
ax.set(xlabel="motor voltage [V]", ylabel="steady load speed [rad/s]")
ax.grid(alpha=0.3)
fig.tight_layout()
