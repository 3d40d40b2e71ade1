"""The main job (`make demo`): the paper's Fig. 8 on the simulated stage, in real time.

The runtime (``stages.runtime``) runs the stage at 1 kHz on its simulated backend (its own
"true" parameters, encoder quantisation), with the twin and the supervisor in lockstep: a 0.5 Hz
sine tracked by the stiff controller, an obstruction at 3.3 s, its detection, the switch to the
soft controller and the recovery. It prints the Table 3 comparison (paper vs this run) and writes
the log (``stage-twin log v1``), the plot and the table into ``out/demo/`` (or the folder given
as the first argument). Same as ``stage-twin demo``.
"""

from __future__ import annotations

import sys


def main(argv: list[str]) -> int:
    from stages.cli import main as stage_twin
    out = argv[0] if argv else "out/demo"
    return stage_twin(["demo", "--out", out, *argv[1:]])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
