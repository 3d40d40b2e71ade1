"""
Friction identification from logged runs
========================================

The paper identifies the stage's friction (Sec. 3.2) from open-loop runs at constant voltage:
once a run has settled, the motor torque balances the friction, and Eq. (5) gives that torque
from the voltage and the measured velocity alone,

    T = eta_g Ka Kg (V - Kb Kg w_screw) / R,   w_screw = 2 pi v / lead,

so each run is one point ``(v, T)`` of the friction curve. Points beyond the static band lie on
a straight line per direction (Coulomb intercept plus viscous slope); the runs that did not
move bracket the breakaway level. The logs read here ship with the package
(``stages/data/logs/``, simulated with stick-slip friction, encoder jitter of one count); their
friction is the calibrated set's, so the identified values can be compared with it.
"""

from importlib.resources import files

import matplotlib.pyplot as plt
import numpy as np

from stages import CALIBRATED
from stages.identify import Drive, identify_friction
from stages.logs import read_log

folder = files("stages") / "data" / "logs"
paths = sorted(p for p in folder.iterdir() if p.name.startswith("open_loop_"))
logs = [read_log(p) for p in paths]
drive = Drive.from_params(CALIBRATED)
print(f"{len(logs)} runs:", ", ".join(lg.name for lg in logs))
fid = identify_friction(logs, drive)

# %%
# Each run gives one terminal point. Eq. (5) evaluated by hand for one of them:
run = max(fid.runs, key=lambda r: r.voltage)
w = run.terminal_velocity * 2 * np.pi / drive.lead
hand = drive.eta_g * drive.Ka * drive.Kg * (run.voltage - drive.Kb * drive.Kg * w) / drive.R
print(f"{run.voltage:+.1f} V: v = {run.terminal_velocity * 1e3:.2f} mm/s, "
      f"T = {run.terminal_torque:.4f} N*m (Eq. 5 by hand: {hand:.4f} N*m)")

# %%
# The identified curve against the calibrated set it was simulated with, as forces at the
# carriage (``F = xi T / p`` with the screw ratio ``p = lead / 2 pi``).
p_screw = CALIBRATED.lead / (2 * np.pi)
got = fid.carriage_forces(p_screw, CALIBRATED.xi)
for key in ("Fs_pos", "Fc_pos", "b_pos", "Fs_neg", "Fc_neg", "b_neg"):
    unit = "N" if key.startswith("F") else "N*s/m"
    print(f"{key}: identified {got[key]:10.4g} {unit}, calibrated {getattr(CALIBRATED, key):10.4g}"
          f" {unit}")
for note in fid.notes:
    print("note:", note)

fig, ax = plt.subplots(figsize=(6.4, 4.0))
mov = [r for r in fid.runs if r.kind == "moving"]
ax.plot([r.terminal_velocity * 1e3 for r in mov], [r.terminal_torque for r in mov], "o",
        label="terminal points (Eq. 5)")
v = np.linspace(-12e-3, 13e-3, 501)
ax.plot(v * 1e3, fid.torque(v), "-", label="identified friction curve")
ax.set_xlabel("carriage velocity [mm/s]")
ax.set_ylabel("torque at the screw [N*m]")
ax.grid(True, alpha=0.3)
ax.legend()
plt.show()
