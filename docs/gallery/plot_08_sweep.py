"""
A parameter sweep: how the lead of the screw sets the stage's speed
===================================================================

``bondgraph.batch`` runs a grid (or Monte Carlo) design over parameters without recompiling:
here the lead of the stage's screw, at 24 V for 0.3 s. A finer thread (smaller lead) moves the
carriage more slowly; at no-load steady state the speed is ``v = lead / (2 pi) * w_motor / n``.
"""

import matplotlib.pyplot as plt
import numpy as np

from bondgraph.batch import FixedStep, grid, sweep
from bondgraph.library import motor_gear_screw_carriage

stage = motor_gear_screw_carriage().compile()
leads = [0.001, 0.002, 0.004]   # [m per revolution]
study = sweep(stage, grid({"screw.lead": leads}), (0.0, 0.3), inputs={"V": 24.0, "P": 0.0},
              integrator=FixedStep(1e-4), progress=False)
final = study.final("encoder.s").data
for lead, s in zip(leads, final):
    print(f"lead {1e3 * lead:.0f} mm: travel in 0.3 s = {1e3 * s:.2f} mm")

# %%
fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(1e3 * np.array(leads), 1e3 * final, "o-")
ax.set(xlabel="screw lead [mm/rev]", ylabel="travel in 0.3 s [mm]")
ax.grid(alpha=0.3)
fig.tight_layout()
