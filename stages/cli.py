"""``stage-twin``: identify friction from logs, calibrate the twin, reproduce the paper.

::

    stage-twin identify LOG.csv [LOG.csv ...] [--params calibrated.json] [--out DIR]
    stage-twin calibrate [--out stages/calibrated.json] [--max-nfev 40]
    stage-twin reproduce [--out DIR] [--sweep-duration 25]
    stage-twin supervisor fit NOMINAL.csv... --out supervisor.json [--params PARAMS.json]
    stage-twin supervisor detect LOG.csv... --supervisor supervisor.json --events EVENTS.jsonl
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from .errors import StageError

__all__ = ["main"]


def _params(path: str | None):  # type: ignore[no-untyped-def]
    from .params import CALIBRATED, load_params
    return CALIBRATED if path is None else load_params(path)


def _identify(args: argparse.Namespace) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .identify import Drive, identify_friction
    from .logs import read_log

    p = _params(args.params)
    logs = [read_log(f) for f in args.logs]
    fid = identify_friction(logs, Drive.from_params(p), band=args.band * 1e-3)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ax = fid.plot()
    ax.figure.tight_layout()
    ax.figure.savefig(out / "friction.png", dpi=100)
    plt.close(ax.figure)
    print(fid.table())
    forces = fid.carriage_forces(p.screw_ratio, p.xi)
    print("\nat the carriage: " + ", ".join(f"{k} = {v:.4g}" for k, v in forces.items()))
    for r in fid.runs:
        print(f"  {r.name}: {r.kind}, V = {r.voltage:+.2f} V, v_end = "
              f"{r.terminal_velocity * 1e3:+.3f} mm/s, t70 = {r.t_rise:.3f} s, "
              f"settle = {r.t_settle:.3f} s")
    print(f"figure: {out / 'friction.png'}")
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from .calibrate import calibrate

    rep = calibrate(_params(args.params) if args.params else None,
                    free=tuple(args.free.split(",")), max_nfev=args.max_nfev, progress=True)
    print(rep.table())
    rep.params.to_json(args.out)
    print(f"\nwrote {args.out}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    rep = reproduce(args.out, _params(args.params), sweep_duration=args.sweep_duration)
    print(rep.markdown())
    from .reproduce_supervisor import reproduce_supervisor
    print("\n" + reproduce_supervisor(args.out, _params(args.params)).markdown())
    print(f"\nfigures, report.md and report_supervisor.md in {rep.outdir}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``stage-twin``; returns the exit status."""
    ap = argparse.ArgumentParser(prog="stage-twin", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    a = sub.add_parser("identify", help="friction from constant-voltage logs (Sec. 3.2)")
    a.add_argument("logs", nargs="+", help="CSV logs: time [s], voltage [V], counts [-]")
    a.add_argument("--params", help="parameter JSON for the motor constants (default: calibrated)")
    a.add_argument("--band", type=float, default=2.5, help="static band [mm/s] (default 2.5)")
    a.add_argument("--out", default="out/identify", help="folder for the figure")
    a.set_defaults(fn=_identify)
    c = sub.add_parser("calibrate", help="fit the twin to the paper's reported numbers")
    c.add_argument("--params", help="starting parameter JSON (default: calibrated)")
    c.add_argument("--free", default="Kb,R,b_pos,b_neg", help="comma-separated names to fit")
    c.add_argument("--max-nfev", type=int, default=40, help="budget of twin evaluations")
    c.add_argument("--out", default="calibrated.json", help="where to write the fitted set")
    c.set_defaults(fn=_calibrate)
    r = sub.add_parser("reproduce", help="figures and tables paper vs twin (Figs. 2-5, 7, 8, "
                       "Table 3)")
    r.add_argument("--out", default="out/reproduce", help="output folder")
    r.add_argument("--params", help="parameter JSON (default: calibrated)")
    r.add_argument("--sweep-duration", type=float, default=25.0,
                   help="length of the Fig. 4 sweep [s] (paper: 25)")
    r.set_defaults(fn=_reproduce)
    from .cli_supervisor import add_parser as _add_supervisor
    _add_supervisor(sub)
    from .cli_runtime import add_commands
    add_commands(sub, list(sys.argv[1:] if argv is None else argv))
    args = ap.parse_args(argv)
    try:
        return int(args.fn(args))
    except StageError as exc:
        print(f"stage-twin {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
