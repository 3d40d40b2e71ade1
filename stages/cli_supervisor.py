"""``stage-twin supervisor``: fit the twin supervisor to a unit, replay logs through it.

::

    stage-twin supervisor fit NOMINAL.csv... --out supervisor.json [--params PARAMS.json]
    stage-twin supervisor detect LOG.csv... --supervisor supervisor.json --events EVENTS.jsonl

``fit`` reads about one minute of nominal closed-loop logs (``stage-twin log v1`` CSV with a
``reference [m]`` column) and writes everything the supervisor needs. ``detect`` replays each
log in monitor mode (no switching) and writes one JSON object per detection and line::

    {"log": "run3.csv", "time": 3.312, "class": "obstruction"}

(no line for a log without detection). Both exit 0 when they ran and 2 with a one-line error
on stderr for bad input.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

__all__ = ["add_parser"]


def _fit(args: argparse.Namespace) -> int:
    from .params import CALIBRATED, load_params
    from .supervisor import (SupervisorFileError, fit_supervisor, read_supervisor_log,
                             save_supervisor)

    params = CALIBRATED if args.params is None else load_params(args.params)
    logs = [read_supervisor_log(f) for f in args.logs]
    kw: dict[str, Any] = {}
    if args.arl0 is not None:
        kw["arl0"] = args.arl0 * 3600.0
    cfg = fit_supervisor(logs, params=params, **kw)
    try:
        save_supervisor(cfg, args.out)
    except OSError as exc:
        raise SupervisorFileError(f"cannot write {args.out}: {exc.strerror}") from None
    n = cfg.notes
    print(f"fitted on {len(logs)} log(s), {n['seconds']:.1f} s: sigma = {cfg.sigma_hi:.1f} N "
          f"moving / {cfg.sigma_lo:.1f} N at standstill, CUSUM k = {cfg.cusum_k:.2f}, "
          f"h = {cfg.cusum_h:.1f} (ARL0 {n['arl0_s'] / 3600:g} h)"
          + (f", current sigma = {cfg.sigma_i * 1e3:.1f} mA" if n["current"] else ""))
    print(f"wrote {args.out}")
    return 0


def _detect(args: argparse.Namespace) -> int:
    from .supervisor import SupervisorFileError, detect, load_supervisor, read_supervisor_log

    cfg = load_supervisor(args.supervisor)
    cfg.require_fitted(f"supervisor file {args.supervisor}")
    logs = [read_supervisor_log(f) for f in args.logs]
    found = detect(cfg, logs)
    out = Path(args.events)
    tmp = out.with_name(out.name + ".tmp")
    try:
        tmp.write_text("".join(json.dumps(d.to_json()) + "\n" for d in found))
        os.replace(tmp, out)
    except OSError as exc:
        raise SupervisorFileError(f"cannot write {out}: {exc.strerror}") from None
    print(f"{len(found)} detection(s) in {len(logs)} log(s); wrote {out}")
    return 0


def add_parser(sub: Any) -> None:
    """Add the ``supervisor`` command (with ``fit`` and ``detect``) to ``stage-twin``."""
    s = sub.add_parser("supervisor", help="fit the twin supervisor to a unit; detect faults "
                       "in logs")
    ss = s.add_subparsers(dest="supervisor_command", required=True)
    f = ss.add_parser("fit", help="fit from nominal closed-loop logs (about one minute)")
    f.add_argument("logs", nargs="+", help="CSV logs with time [s], voltage [V], counts [-], "
                   "reference [m] (current [A], mode [-] optional)")
    f.add_argument("--out", required=True, help="supervisor JSON to write")
    f.add_argument("--params", help="parameter JSON the twin starts from (default: calibrated)")
    f.add_argument("--arl0", type=float, help="target mean time between false alarms [h] "
                   "(default 1000)")
    f.set_defaults(fn=_fit)
    d = ss.add_parser("detect", help="replay logs (monitor mode) and write the detections")
    d.add_argument("logs", nargs="+", help="CSV logs with a reference [m] column")
    d.add_argument("--supervisor", required=True, help="supervisor JSON from 'fit'")
    d.add_argument("--events", required=True, help="JSON-lines file to write")
    d.set_defaults(fn=_detect)
