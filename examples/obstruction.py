"""An obstruction in the carriage's way, caught by the twin supervisor (the paper's Fig. 8).

1. run the stage nominally for 25 s and fit the supervisor to it (what a user does once per unit:
   ``stage-twin supervisor fit nominal.csv --out supervisor.json``);
2. run again with a rigid wall placed in front of the carriage at 3.3 s: the supervisor detects
   it within milliseconds, names it an obstruction, and the loop switches stiff -> soft; once the
   reference leaves the wall the supervisor clears and switches back to stiff;
3. write both logs, replay the obstructed one offline (monitor mode) as
   ``stage-twin supervisor detect`` does, and plot.

The trajectory, gains and wall are those of ``stage-twin reproduce`` (module
:mod:`stages.reproduce_supervisor`: ``AMPLITUDE``, ``K_STIFF``, ``K_SOFT``, ``WALL_STIFFNESS``,
``T_HIT``), so the example and the reproduction cannot drift apart.
``tests/test_example_obstruction.py`` runs it.

Run: ``python examples/obstruction.py [OUTDIR]``
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from stages import CALIBRATED, PDController
from stages.obstruction import Wall
from stages.reproduce_supervisor import AMPLITUDE, K_SOFT, K_STIFF, T_HIT, WALL_STIFFNESS
from stages.supervisor import (SupervisorLog, TwinSupervisor, detect, fit_supervisor,
                               save_supervisor, write_supervisor_log)
from stages.supervisor.loop import run_supervised


def reference(t: float) -> float:
    """0.5 Hz 1-cos sine of amplitude ``AMPLITUDE`` [m] (the reproduction's Fig. 8)."""
    return AMPLITUDE * (1 - math.cos(2 * math.pi * 0.5 * t))


def main(out: Path, nominal_s: float = 25.0, duration: float = 6.0) -> dict[str, object]:
    """Fit, obstruct, replay, plot; returns what it printed (events, detections, figures)."""
    out.mkdir(parents=True, exist_ok=True)
    stiff, soft = PDController(kp=K_STIFF), PDController(kp=K_SOFT)
    nominal = run_supervised(CALIBRATED, reference, nominal_s, stiff=stiff, soft=soft)
    log = SupervisorLog(nominal.t, nominal.voltage, nominal.counts, nominal.reference,
                        name="nominal.csv")
    write_supervisor_log(out / "nominal.csv", log)
    cfg = fit_supervisor([log])
    save_supervisor(cfg, out / "supervisor.json")
    print(f"fitted: sigma = {cfg.sigma_hi:.1f} N, CUSUM k = {cfg.cusum_k:.2f}, h = "
          f"{cfg.cusum_h:.1f} (ARL0 {cfg.arl0 / 3600:g} h)")
    k = int(round(T_HIT / stiff.dt))
    side = 1 if nominal.position[k + 1] > nominal.position[k] else -1
    wall = Wall(position=float(nominal.position[k]), side=side, stiffness=WALL_STIFFNESS,
                t_on=T_HIT)
    run = run_supervised(CALIBRATED, reference, duration, stiff=stiff, soft=soft,
                         supervisor=TwinSupervisor(cfg), wall=wall)
    for e in run.events:
        print(f"  t = {e.t:.3f} s  {e.kind.value:9s} {e.fault.value if e.fault else '':12s} "
              f"{e.detail}")
    hit = SupervisorLog(run.t, run.voltage, run.counts, run.reference, name="obstructed.csv")
    write_supervisor_log(out / "obstructed.csv", hit)
    found = detect(cfg, [hit])
    for d in found:
        print(f"offline replay: {d.to_json()}")
    print(f"peak contact force {run.contact.max():.0f} N, soft max error "
          f"{np.max(np.abs(run.error[k:k + 1500])) * 1e3:.3f} mm")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
    ax[0].plot(run.t, run.reference * 1e3, "k--", label="reference")
    ax[0].plot(run.t, run.position * 1e3, label="position")
    ax[1].plot(run.t, run.voltage)
    ax[2].plot(run.t, [{"stiff": 0, "soft": 1, "stop": 2}[m] for m in run.mode])
    for a, lab in zip(ax, ("x [mm]", "voltage [V]", "mode (0 stiff, 1 soft)")):
        a.set_ylabel(lab)
        a.axvline(T_HIT, color="r", lw=0.8)
        a.grid(True, alpha=0.3)
    ax[0].legend()
    ax[2].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(out / "obstruction.png", dpi=80)
    plt.close(fig)
    print(f"figure: {out / 'obstruction.png'}")
    return {"events": run.events, "detections": found, "run": run,
            "figure": out / "obstruction.png"}


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/obstruction"))
