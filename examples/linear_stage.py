"""The linear-stage twin in a few lines: build it, run it open loop, close the loop, identify.

Run: ``.venv/bin/python examples/linear_stage.py`` (writes ``out/example_fig2a.png``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from stages import CALIBRATED, TABLE2  # noqa: E402
from stages.calibrate import open_loop_runs, step_metrics, step_response  # noqa: E402
from stages.identify import Drive, identify_friction  # noqa: E402
from stages.logs import StageLog  # noqa: E402
from stages.model import build_stage  # noqa: E402


def main() -> None:
    stage = build_stage(CALIBRATED)
    # open loop at +-24 V: the two parameter sets side by side
    for p in (TABLE2, CALIBRATED):
        runs = open_loop_runs(stage, p, voltages=(24.0, -24.0), duration=0.3)
        print(f"{p.name:10s} terminal velocity at +-24 V: "
              + " / ".join(f"{r.terminal * 1e3:+.2f} mm/s" for r in runs))
    # the Fig. 3 step: K = 0.1 V/um, saturating at 24 V
    r = step_response(stage, CALIBRATED, step=1e-3)
    m = step_metrics(r.t, r.x, r.v, r.u, 1e-3)
    print(f"1 mm step: peak {m.peak_velocity * 1e3:.2f} mm/s, overshoot {m.overshoot:.1%}, "
          f"settling {m.settling:.3f} s, error {m.steady_state_error * 1e6:.2f} um")
    # Section 3.2 on twin data: encoder counts -> spline velocity -> Eq. (5) -> friction
    logs = []
    for run in open_loop_runs(stage, CALIBRATED, voltages=(24, 14.4, 9.6, -9.6, -14.4, -24)):
        x = np.concatenate([[0.0], np.cumsum(0.5 * (run.v[1:] + run.v[:-1]) * np.diff(run.t))])
        logs.append(StageLog(run.t, np.full(run.t.size, run.voltage), stage.counts(x)))
    fid = identify_friction(logs, Drive.from_params(CALIBRATED))
    print(fid.table())
    out = Path("out")
    out.mkdir(exist_ok=True)
    ax = fid.plot()
    ax.figure.savefig(out / "example_fig2a.png", dpi=80)


if __name__ == "__main__":
    import matplotlib
    matplotlib.use("Agg")
    main()
