"""
The linear stage: motor, 21:1 gear, 2 mm lead screw and a rubbing carriage
==========================================================================

The stage of the paper, as :mod:`stages` builds it from its calibrated parameter set: a PMDC
motor, a planetary gear, a lead screw with its thread efficiency, and a carriage on a linear
bearing with large asymmetric friction. Open loop at +24 V and -24 V the carriage reaches a
terminal speed of about 12 mm/s; the asymmetric friction makes the two directions differ.
Parameter files may state values in any convertible unit (``"470 mOhm"``, ``"g*cm^2"``).
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph import simulate
from bondgraph.units import axis_label
from stages import CALIBRATED, StageParams, build_stage

print("\n".join(f"{n:18s} {v:12.5g} {u}" for n, v, u, _ in CALIBRATED.table()[:9]))
data = CALIBRATED.to_dict()
data["parameters"]["J"] = {"value": f"{CALIBRATED.J * 1e7:.6g} g*cm^2"}
print("J read back from 'g*cm^2' [kg*m^2]:", StageParams.from_dict(data).J)

stage = build_stage(CALIBRATED)
system = stage.system
print(system)

# %%
t = np.linspace(0, 0.5, 251)
fig, ax = plt.subplots(figsize=(6, 3.2))
for volts in (24.0, -24.0):
    res = simulate(system, (0, 0.5), inputs={"V": volts, "P": 0.0}, t_eval=t, method="LSODA")
    v = res["velocity.v"]
    print(f"{volts:+.0f} V: terminal speed {1e3 * v[-1]:+.2f} mm/s")
    ax.plot(t, 1e3 * v, label=f"{volts:+.0f} V")
ax.set(xlabel="time [s]", ylabel=axis_label(system, "velocity.v", "carriage velocity")
       .replace("[m/s]", "[mm/s]"))
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
