"""Write ``obstructed_wall.csv``: a 1.2 s closed-loop log of the calibrated stage hitting a wall.

The stage follows a 0.5 Hz, 0.3 mm 1-cos reference under the stiff PD controller (1e5 V/m); a
rigid wall (1e8 N/m) appears at the carriage's position at 0.6 s, blocking positive motion.
No supervisor acts (the log is what a plain controller records); the gallery example
``plot_13_obstruction.py`` replays it through the supervisor. Regenerate with
``python docs/gallery/data/make_obstructed_log.py`` (about a minute of CPU).
"""

from __future__ import annotations

import math
from pathlib import Path

from stages import CALIBRATED, PDController
from stages.obstruction import Wall
from stages.supervisor import SupervisorLog, write_supervisor_log
from stages.supervisor.loop import run_supervised

T_ON = 0.6      # [s]


def reference(t: float) -> float:
    """A 0.5 Hz, 0.3 mm 1-cos move [m]."""
    return 0.3e-3 * (1 - math.cos(2 * math.pi * 0.5 * t))


def main() -> None:
    stiff, soft = PDController(kp=1e5), PDController(kp=16.77 / 0.535e-3)
    probe = run_supervised(CALIBRATED, reference, T_ON + 0.002, stiff=stiff, soft=soft)
    wall = Wall(position=float(probe.position[int(round(T_ON / 1e-3))]), side=1,
                stiffness=1e8, t_on=T_ON)
    run = run_supervised(CALIBRATED, reference, 1.2, stiff=stiff, soft=soft, wall=wall)
    out = Path(__file__).resolve().parent / "obstructed_wall.csv"
    write_supervisor_log(out, SupervisorLog(run.t, run.voltage, run.counts, run.reference,
                                            name="obstructed_wall.csv"))
    print(f"{out}: wall at {wall.position * 1e3:.4f} mm from {T_ON} s, peak contact force "
          f"{run.contact.max():.0f} N")


if __name__ == "__main__":
    main()
