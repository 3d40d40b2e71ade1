"""Regenerate the sample logs in ``stages/data/logs`` (run: ``python -m stages.data.make_sample_logs``).

Provenance: every file is a run of the *simulated* stage (the calibrated twin of the package at
the time of writing, with Karnopp stick-slip friction, 1 kHz, 8 RK4 substeps), logged through the
500 PPR x4 encoder (floor quantisation) with +-1 count of jitter (seed 2026). Open-loop runs:
0 V at rest for 50 ms, then a constant voltage for 0.35 s; 2.2 / -3.0 V stay at rest and 2.4 /
-3.2 V just move (they bracket the breakaway voltages 2.27 / -3.11 V of the set). Closed-loop
runs: the Fig. 3 step (P
control, K = 1e5 V/m, saturating at 24 V) with the voltage the controller applied.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OPEN_LOOP = (24.0, 14.4, 9.6, 2.4, 2.2, -24.0, -14.4, -9.6, -3.2, -3.0)


def main(folder: Path = Path(__file__).with_name("logs")) -> None:
    from bondgraph.stickslip import StickSlipStepper
    from stages import CALIBRATED as p
    from stages.calibrate import step_response
    from stages.logs import StageLog, write_log
    from stages.model import FrictionModel, build_stage

    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2026)
    stage = build_stage(p, friction=FrictionModel.STICK_SLIP)
    pv = stage.parameter_values(p)
    assert stage.friction_input is not None
    names = stage.system.input_names
    k_x = stage.system.state_names.index(stage.position_state)
    n_lead, n_run = 50, 350
    t = np.arange(n_lead + n_run) * 1e-3
    src = ("simulated stage (stages.CALIBRATED, stick-slip friction), encoder floor + "
           "+-1 count jitter; stages/data/make_sample_logs.py")
    for V in OPEN_LOOP:
        st = StickSlipStepper(stage.system, stage.friction_input, stage.velocity_output,
                              p.friction_law(), 1e-3, 8, pv)
        u = [V if n == stage.voltage_input else 0.0 for n in names]
        x = list(stage.initial_state())
        pos = np.zeros(t.size)
        for k in range(n_lead, t.size - 1):
            x = st.step_list(x, list(u))
            pos[k + 1] = x[k_x]
        counts = stage.counts(pos) + rng.integers(-1, 2, t.size)
        volt = np.where(np.arange(t.size) <= n_lead, 0.0, V)
        write_log(folder / f"open_loop_{V:+05.1f}V.csv".replace("+", "p").replace("-", "m"),
                  StageLog(t, volt, counts, metadata={"run": f"open loop, 0 V then {V:+g} V",
                                             "source": src}))
    smooth = build_stage(p)
    r = step_response(smooth, p, step=1e-3)
    counts = np.asarray(r.counts) + rng.integers(-1, 2, r.t.size)
    write_log(folder / "closed_loop_step_1mm.csv",
              StageLog(r.t, r.u, counts, metadata={"run": "closed loop, 1 mm step, P K = 1e5 V/m (Fig. 3)",
                                          "source": src.replace("stick-slip", "smooth")}))


if __name__ == "__main__":
    main()
