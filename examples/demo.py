"""The main job (`make demo`): the linear-stage twin on the simulated stage.

Until the twin supervisor lands, this runs the paper reproduction (the twin with its discrete PD
controller at 1 kHz, encoder quantisation and the calibrated parameters, Figs. 2-5) and writes the
report and plots into ``out/reproduce/``; without the ``stages`` package it falls back to an
open-loop run of the stage model.
"""

from __future__ import annotations

import pathlib
import sys


def main() -> int:
    out = pathlib.Path("out")
    out.mkdir(exist_ok=True)
    try:
        from stages.reproduce import reproduce  # type: ignore[attr-defined]
    except ImportError:
        reproduce = None
    if reproduce is not None:
        report = reproduce(out / "reproduce")
        print(report.markdown())
        print(f"\nreport and figures written to {report.outdir}/")
        return 0
    import matplotlib
    matplotlib.use("Agg")
    from bondgraph import simulate
    from bondgraph.library import motor_gear_screw_carriage
    system = motor_gear_screw_carriage().compile()
    print(system)
    print(system.causality)
    res = simulate(system, (0, 0.5), inputs={"V": 24.0, "P": 0.0})
    axes = res.plot(["motor.L.i", "motor.rotor.w", "encoder.s"])
    axes[0].figure.savefig(out / "stage_open_loop.png", dpi=120)
    (out / "report.md").write_text(
        "# Stage, open loop at 24 V\n\n"
        f"final position {res['encoder.s'][-1] * 1e3:.3f} mm, "
        f"final current {res['ammeter.i'][-1]:.3f} A\n")
    print(f"wrote {out / 'stage_open_loop.png'} and {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
