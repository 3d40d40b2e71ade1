"""
Causality and dependent storage, drawn
======================================

A motor-side inertia ``J1`` drives a load inertia ``J2`` through an ideal gear of ratio ``n``
(``w1 = n w2``). Two storage elements, but the gear ties their speeds together: only one can be
in integral causality. The other is *dependent storage* (derivative causality), and the library
merges it exactly into one state with the reflected inertia

    J_eq = J1 + J2 / n^2   (seen from the motor),

so a torque ``tau`` on the motor shaft accelerates it at ``tau / J_eq``. The drawing shows the
power half-arrows and the causal strokes; the table says which element imposes the effort.
"""

import matplotlib.pyplot as plt

from bondgraph import Input
from bondgraph.components import IdealGear, Model
from bondgraph.components import rotational as rot
from bondgraph.drawing import causality_table, draw_bond_graph

J1, J2, n = 2e-5, 4e-3, 20.0
m = Model("geared_inertias")
drive = m.add(rot.TorqueSource("drive", tau=Input("tau", "N*m")))
j1 = m.add(rot.Inertia("J1", J=J1))
gear = m.add(IdealGear("gear", ratio=n))
j2 = m.add(rot.Inertia("J2", J=J2))
m.connect(drive.flange, j1.flange, gear.flange_a)
m.connect(gear.flange_b, j2.flange)
system = m.compile()
print(system)
print()
print(causality_table(system))

# %%
# One state remains; its equation is ``tau / J_eq``. Evaluate it for a unit torque:
import sympy  # noqa: E402

rhs = system.rhs[0].subs({p.symbol: p.value for p in system.parameters})
accel = float(rhs.subs({system.inputs[0].symbol: 1.0}))
expected = 1 / (J1 + J2 / n**2) if system.state_names[0].startswith("J1") else 1 / (J2 + J1 * n**2)
print(f"state {system.state_names[0]}: acceleration per N*m {accel:.2f}, hand result {expected:.2f}")
print("simplified law:", sympy.simplify(system.rhs[0]))

ax = draw_bond_graph(system)
ax.set_title("causal strokes: the dependent inertia is in derivative causality")
plt.tight_layout()
