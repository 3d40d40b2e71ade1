"""
Linearisation and root locus of a position loop
===============================================

The DC motor of the earlier example, linearised (``A, B, C, D`` from the sympy Jacobians), under
proportional position control ``V = kp (theta_ref - theta)``. The closed-loop poles are the
eigenvalues of ``A - kp B C``; sweeping ``kp`` traces the root locus. The open loop has the
integrator pole of the angle at 0 and a lightly damped electromechanical pair; as ``kp`` grows the
integrator pole moves left along the real axis while the pair moves right, until it crosses the
imaginary axis: the gain margin of the loop.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import Input
from bondgraph.components import AngleSensor, DCMotor, Ground, Model, VoltageSource
from bondgraph.components import rotational as rot

m = Model("servo")
src = m.add(VoltageSource("supply", v=Input("V", "V")))
gnd = m.add(Ground("gnd"))
motor = m.add(DCMotor("motor", R=1.0, L=5e-3, k=0.05, J=2e-5))
damper = m.add(rot.Damper("friction", d=1e-4))
frame = m.add(rot.Fixed("frame"))
angle = m.add(AngleSensor("encoder"))
m.connect(src.p, motor.p)
m.connect(motor.n, src.n, gnd.p)
m.connect(motor.shaft, damper.flange_b, angle.flange)
m.connect(damper.flange_a, frame.flange)
system = m.compile()
print(system)
lin = system.linearize()
print("A =\n", np.array2string(lin.A, precision=3))
print("open-loop poles:", np.round(lin.poles(), 2))

# %%
# Close the loop on the angle output and sweep the gain.
iy = list(lin.output_names).index("encoder.phi")
gains = np.logspace(-2, 2.5, 200)
loci = np.array([np.linalg.eigvals(lin.A - k * lin.B[:, [0]] @ lin.C[[iy], :]) for k in gains])
unstable = gains[np.max(loci.real, axis=1) > 0]
print(f"the loop becomes unstable at kp = {unstable[0]:.1f} V/rad" if unstable.size else
      "stable over the whole sweep")
# Routh-Hurwitz on s ((L s + R)(J s + d) + k^2) + kp k = 0: stable while a2 a1 > a3 kp k
R, L, k, J, d = 1.0, 5e-3, 0.05, 2e-5, 1e-4
a3, a2, a1 = L * J, L * d + R * J, R * d + k**2
print(f"Routh-Hurwitz by hand: kp < a2 a1 / (a3 k) = {a2 * a1 / (a3 * k):.1f} V/rad")
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(loci.real.ravel(), loci.imag.ravel(), ".", ms=2, color="C0", label="closed loop")
ax.plot(lin.poles().real, lin.poles().imag, "kx", label="open loop")
ax.set(xlabel="real part [1/s]", ylabel="imaginary part [rad/s]", title="root locus, kp [V/rad]",
       xlim=(-250, 10))
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
