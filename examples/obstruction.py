"""An obstruction in the carriage's way, caught by the twin supervisor (the paper's Fig. 8).

What a user does, in four steps:

1. **Fit once per unit.** Run the stage nominally (here 25 s of the 0.5 Hz sine) and fit the
   supervisor to that log: the twin's drive gain, friction and damping, the residual band, the
   CUSUM threshold for a mean time between false alarms of 1000 h. On a real stage this is
   ``stage-twin supervisor fit nominal.csv --out supervisor.json``.
2. **Run supervised.** The same trajectory with a rigid wall placed in front of the carriage at
   3.3 s. At every 1 ms tick the supervisor compares the encoder with its twin (a disturbance
   observer): the wall's force shows within milliseconds, a 60 ms window names it an
   obstruction, and the loop switches from the stiff to the soft controller, which presses on
   the wall with less force. Once the reference leaves the wall the residual falls back, the
   fault clears (with hysteresis) and the stiff law returns.
3. **Compare with the paper.** Table 3 of the paper (its 50 Hz threshold scheme): detection
   0.095 s after the hit, stiff error 0.051 mm, soft error 0.535 mm at 16.77 V.
4. **Replay offline.** The obstructed log replayed in monitor mode, as
   ``stage-twin supervisor detect`` does, finds the same detection and class.

The trajectory, gains and wall are those of ``stage-twin reproduce`` (module
:mod:`stages.reproduce_supervisor`: ``AMPLITUDE``, ``K_STIFF``, ``K_SOFT``, ``WALL_STIFFNESS``,
``T_HIT``; the Table 3 numbers come from its :func:`~stages.reproduce_supervisor.table3_numbers`),
so the example and the reproduction cannot drift apart. Both runs use one compiled plant (the
stage with a wall input; in the nominal run the wall stands 1 m away, out of reach).
``tests/test_example_obstruction.py`` runs it.

Run: ``python examples/obstruction.py [OUTDIR]`` (writes the two logs, ``supervisor.json`` and
``obstruction.png``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from stages import CALIBRATED, PDController
from stages.obstruction import Wall
from stages.reproduce_supervisor import (AMPLITUDE, K_SOFT, K_STIFF, PAPER_TABLE3, T_HIT,
                                         WALL_STIFFNESS, stiff_error, table3_numbers)
from stages.supervisor import (EventKind, SupervisorLog, TwinSupervisor, detect,
                               fit_supervisor, save_supervisor, write_supervisor_log)
from stages.supervisor.loop import SupervisedRun, run_supervised


def reference(t: float) -> float:
    """0.5 Hz 1-cos sine of amplitude ``AMPLITUDE`` [m] (the reproduction's Fig. 8)."""
    return AMPLITUDE * (1 - math.cos(2 * math.pi * 0.5 * t))


def log_of(run: SupervisedRun, name: str) -> SupervisorLog:
    """What a stage logs at 1 kHz: time, applied voltage, encoder counts, reference."""
    return SupervisorLog(run.t, run.voltage, run.counts, run.reference, name=name)


def main(out: Path, nominal_s: float = 25.0, duration: float = 6.0) -> dict[str, object]:
    """Fit, obstruct, compare, replay, plot; returns what it printed (events, detections, the
    Table 3 numbers, the runs and the figure)."""
    out.mkdir(parents=True, exist_ok=True)
    stiff, soft = PDController(kp=K_STIFF), PDController(kp=K_SOFT)
    dt = stiff.dt
    # the wall blocks the direction the carriage moves in at T_HIT
    side = 1 if reference(T_HIT + dt) > reference(T_HIT) else -1

    # 1. nominal running and the fit (the wall 1 m away: the same plant, out of reach)
    nominal = run_supervised(CALIBRATED, reference, nominal_s, stiff=stiff, soft=soft,
                             wall=Wall(position=side * 1.0, side=side))
    write_supervisor_log(out / "nominal.csv", log_of(nominal, "nominal.csv"))
    cfg = fit_supervisor([log_of(nominal, "nominal.csv")])
    save_supervisor(cfg, out / "supervisor.json")
    print(f"1. fitted on {nominal_s:g} s: residual band sigma = {cfg.sigma_hi:.1f} N, CUSUM "
          f"k = {cfg.cusum_k:.2f}, h = {cfg.cusum_h:.1f} (ARL0 {cfg.arl0 / 3600:g} h)")

    # 2. the wall at the carriage's position at T_HIT, the supervisor in the loop
    k = int(round(T_HIT / dt))
    wall = Wall(position=float(nominal.position[k]), side=side, stiffness=WALL_STIFFNESS,
                t_on=T_HIT)
    run = run_supervised(CALIBRATED, reference, duration, stiff=stiff, soft=soft,
                         supervisor=TwinSupervisor(cfg), wall=wall)
    print(f"2. wall ({WALL_STIFFNESS:.0e} N/m) at {T_HIT} s; the supervisor's events:")
    for e in run.events:
        print(f"   t = {e.t:.3f} s  {e.kind.value:9s} {e.fault.value if e.fault else '':12s} "
              f"{e.detail}")

    # 3. Table 3: the paper against this run
    n = table3_numbers(run, T_HIT)
    ours = {"delay": n["delay"], "e_stiff": stiff_error(nominal, T_HIT),
            "v_stiff": n["v_stiff"], "e_soft": n["e_soft"], "v_soft": n["v_soft"]}
    rows = (("detection delay [s]", "delay", 1.0, "{:.3f}"),
            ("stiff: max error before the obstruction [mm]", "e_stiff", 1e3, "{:.3f}"),
            ("stiff: peak voltage until the switch [V]", "v_stiff", 1.0, "{:.2f}"),
            ("soft: max error [mm]", "e_soft", 1e3, "{:.3f}"),
            ("soft: peak voltage [V]", "v_soft", 1.0, "{:.2f}"))
    print("3. Table 3          | paper  | this run")
    for label, key, scale, fmt in rows:
        print(f"   {label:45s} | {fmt.format(PAPER_TABLE3[key] * scale):>6s} | "
              f"{fmt.format(ours[key] * scale):>6s}")
    print(f"   (switched to soft {n['switch'] * 1e3:.0f} ms after the hit; the paper's stiff law "
          f"reached 24 V in its 95 ms; peak contact force {n['force']:.0f} N)")

    # 4. offline replay of the obstructed log (monitor mode: no switching)
    hit = log_of(run, "obstructed.csv")
    write_supervisor_log(out / "obstructed.csv", hit)
    found = detect(cfg, [hit])
    for d in found:
        print(f"4. offline replay: {d.to_json()}")

    figure = _plot(run, out / "obstruction.png")
    print(f"figure: {figure}")
    return {"events": run.events, "detections": found, "run": run, "nominal": nominal,
            "table3": ours, "figure": figure}


def _plot(run: SupervisedRun, path: Path) -> Path:
    """Position against reference, voltage, contact force and the controller mode, with the
    supervisor's detection and switch marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8, 8))
    ax[0].plot(run.t, run.reference * 1e3, "k--", lw=1, label="reference")
    ax[0].plot(run.t, run.position * 1e3, label="position")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(run.t, run.voltage)
    ax[2].plot(run.t, run.contact)
    ax[3].plot(run.t, [{"stiff": 0, "soft": 1, "stop": 2}[m] for m in run.mode])
    ax[3].set_yticks([0, 1, 2], ["stiff", "soft", "stop"])
    marks = {EventKind.DETECTION: ("r", "detection"), EventKind.SWITCH: ("g", "switch")}
    for a, lab in zip(ax, ("x [mm]", "voltage [V]", "contact force [N]", "mode")):
        a.set_ylabel(lab)
        a.axvline(T_HIT, color="k", lw=0.6, ls=":")
        a.grid(True, alpha=0.3)
        for e in run.events:
            if e.kind in marks:
                a.axvline(e.t, color=marks[e.kind][0], lw=0.8)
    ax[0].set_title("wall at 3.3 s (dotted), detection (red), switches (green)", fontsize=9)
    ax[3].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/obstruction"))
