"""
An obstruction caught by the supervisor
=======================================

The supervisor runs the stage's twin next to the plant at every 1 kHz tick: from the applied
voltage and the encoder counts a disturbance observer estimates the force ``d`` the twin's
carriage force balance cannot explain. Nominally ``d`` stays inside its noise band; a CUSUM
test on ``d / sigma`` raises an alarm, a short isolation window names the fault from its
signature (a force that grows with the position past a point is a wall, a constant one a
load), and on the stage the loop would then switch from the stiff to the soft controller.

Here the supervisor replays, offline, a logged run (``docs/gallery/data/obstructed_wall.csv``,
written by ``make_obstructed_log.py`` next to it): the calibrated stage follows a 0.5 Hz,
0.3 mm move under the stiff controller, and a rigid wall appears in the carriage's way at
0.6 s. This is what ``stage-twin supervisor detect`` does with a log. The supervisor uses the
calibrated twin with its default thresholds
(:meth:`~stages.supervisor.SupervisorConfig.from_params`); on a real unit they are fitted to a
nominal log (``stage-twin supervisor fit``, see ``examples/obstruction.py``).
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from stages import CALIBRATED
from stages.supervisor import SupervisorConfig, detect, read_supervisor_log
from stages.supervisor.replay import trace

try:
    HERE = Path(__file__).resolve().parent
except NameError:      # run by sphinx-gallery: the working directory is the gallery folder
    HERE = Path.cwd()
log = read_supervisor_log(HERE / "data" / "obstructed_wall.csv")
cfg = SupervisorConfig.from_params(CALIBRATED, fitted=True)
found = detect(cfg, [log])
for d in found:
    print(d.to_json())

# %%
# Where the wall stops the carriage the controller keeps pushing: the command grows with the
# following error, ``V = kp (x_ref - x)``, until the bridge saturates at 24 V, and the wall
# takes the motor's force. The estimated disturbance follows that force; before the contact it
# stays within a few ``sigma`` of zero.
tr, _ = trace(cfg, log, fields=("dh",))
x = log.counts / cfg.twin.counts_per_metre
before = np.abs(tr["dh"][(log.t > 0.1) & (log.t < 0.6)]).max()
print(f"|d| before the contact: at most {before:.0f} N (sigma_hi = {cfg.sigma_hi:.0f} N); "
      f"after it up to {tr['dh'].max():.0f} N")
print(f"detected {found[0].fault} {1e3 * (found[0].time - 0.6):.0f} ms after the wall appeared")

fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
ax[0].plot(log.t, log.reference * 1e3, "k--", label="reference")
ax[0].plot(log.t, x * 1e3, label="carriage (encoder)")
ax[1].plot(log.t, log.applied)
ax[2].plot(log.t, tr["dh"])
for a, lab in zip(ax, ("position [mm]", "voltage [V]", "disturbance d [N]")):
    a.set_ylabel(lab)
    a.axvline(0.6, color="grey", lw=0.8)
    a.grid(True, alpha=0.3)
for d in found:
    ax[2].axvline(d.time, color="r", lw=1.0, label=f"detected: {d.fault}")
ax[0].legend(fontsize=8)
ax[2].legend(fontsize=8)
ax[2].set_xlabel("time [s]")
fig.tight_layout()
plt.show()
