"""stage-twin: identify friction from logs, calibrate the twin, reproduce the paper.

Usage::

    stage-twin identify LOG.csv [LOG.csv ...] [--columns time=t,voltage=u,counts=enc]
                        [--params FILE] [--band 2.5] [--out DIR]
    stage-twin calibrate --out FILE [--params FILE] [--free Kb,R,...] [--max-nfev 40]
                         [--allow-miss]
    stage-twin reproduce [--out DIR] [--params FILE] [--sweep-duration 25]
    stage-twin supervisor fit NOMINAL.csv... --out supervisor.json [--params PARAMS.json]
    stage-twin supervisor detect LOG.csv... --supervisor supervisor.json --events EVENTS.jsonl
    stage-twin --version

Exit codes: 0 success; 1 failure (bad data, a numeric failure, calibration targets missed);
2 usage (a bad argument, a missing file, an output that cannot be written); 130 interrupted
(Ctrl-C). Every expected failure is one line on stderr that names the fix; ``--debug`` shows the
traceback instead. Every argument is checked before any work starts, and outputs are written to
a temporary sibling of the destination and moved into place at the end, so an interrupted or
failed run leaves nothing half-written.

Adding a subcommand from another module: give the module two functions,
``add_parser(subparsers) -> argparse.ArgumentParser`` (build the subcommand with
``subparsers.add_parser(name, help=..., formatter_class=HelpFormatter)`` and call
``set_defaults(handler=run)``) and the handler ``run(args) -> int``; raise
:class:`stages.errors.StageError` (or :class:`UsageError` for a bad argument) on expected
failures. Then add the module's name to :data:`SUBCOMMAND_MODULES`. :func:`main` wraps every
handler in the same error handling and exit codes.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import shutil
import sys
import tempfile
import traceback
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from .errors import StageError

__all__ = ["main", "UsageError", "HelpFormatter", "SUBCOMMAND_MODULES", "atomic_dir",
           "atomic_file", "check_out_dir", "check_out_file", "check_in_file",
           "positive_float", "positive_int", "EXIT_OK", "EXIT_FAILURE", "EXIT_USAGE",
           "EXIT_INTERRUPTED"]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

#: Modules (relative to ``stages``) whose ``add_parser(subparsers)`` adds subcommands; a module
#: that is missing (another branch not merged yet) is skipped.
SUBCOMMAND_MODULES: tuple[str, ...] = ("cli_supervisor", "cli_runtime")

#: Longest Fig. 4 sweep the CLI accepts [s] (the paper's is 25 s).
MAX_SWEEP = 600.0


class UsageError(StageError, ValueError):
    """A command-line argument is wrong (exit code 2)."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Help with the defaults shown and the description kept as written (no "(default:
    None)", and no second default where the help text already states one)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or "default" in text.lower():
            return text
        return super()._get_help_string(action) or text


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line (exit code 2)."""

    def error(self, message: str) -> Any:  # type: ignore[override]
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


# ---------------------------------------------------------------------------- argument checks
def positive_float(text: str, *, upper: float = math.inf, what: str = "value") -> float:
    """A finite number > 0 (and <= ``upper``), else :class:`UsageError`."""
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"{what} must be a number, got {text!r}") from None
    if not (math.isfinite(v) and 0 < v <= upper):
        lim = f" and at most {upper:g}" if math.isfinite(upper) else ""
        raise UsageError(f"{what} must be a finite number above 0{lim}, got {text!r}")
    return v


def positive_int(text: str, *, what: str = "value") -> int:
    """An integer >= 1, else :class:`UsageError`."""
    try:
        v = int(text)
    except ValueError:
        raise UsageError(f"{what} must be a whole number >= 1, got {text!r}") from None
    if v < 1:
        raise UsageError(f"{what} must be a whole number >= 1, got {text!r}")
    return v


def check_in_file(path: str, what: str = "file") -> Path:
    """An existing, readable file."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{what} {path!r} does not exist; check the path")
    if not p.is_file():
        raise UsageError(f"{what} {path!r} is not a file (a folder?); give a file")
    if not os.access(p, os.R_OK):
        raise UsageError(f"{what} {path!r} is not readable; fix its permissions")
    return p


def _can_write_in(folder: Path) -> bool:
    """Try to create (and remove) a file in ``folder``: the only test that also holds for
    root, read-only mounts and pseudo file systems."""
    try:
        fd, name = tempfile.mkstemp(prefix=".stage-twin-probe.", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(name)
    return True


def _writable_parent(p: Path, flag: str) -> None:
    parent = p.parent if str(p.parent) else Path(".")
    anc = parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise UsageError(f"{flag} {str(p)!r}: {str(anc)!r} is a file, not a folder; choose "
                         "another path")
    if not _can_write_in(anc):
        raise UsageError(f"{flag} {str(p)!r}: cannot write in {str(anc)!r} (read-only); "
                         "choose a writable place")


def check_out_dir(path: str, flag: str = "--out") -> Path:
    """A folder that is or can be created and written (not a file, not read-only)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{flag} {path!r} is a file; give a folder (it is created if missing)")
    if p.is_dir() and not _can_write_in(p):
        raise UsageError(f"{flag} {path!r} is read-only; choose a writable folder")
    _writable_parent(p, flag)
    return p


def check_out_file(path: str, flag: str = "--out") -> Path:
    """A file path that can be written (its folder exists or can be created, not a folder)."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{flag} {path!r} is a folder; give a file name (e.g. "
                         f"{str(p / 'calibrated.json')!r})")
    if p.exists() and not os.access(p, os.W_OK):
        raise UsageError(f"{flag} {path!r} is read-only; choose another file")
    _writable_parent(p, flag)
    return p


# ---------------------------------------------------------------------------- atomic output
@contextmanager
def atomic_dir(dest: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``dest``; on success move its files into ``dest``.

    On any exception (Ctrl-C included) the temporary folder is removed and ``dest`` is left as
    it was.
    """
    dest = Path(dest)
    parent = dest.parent if str(dest.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=parent))
    try:
        yield tmp
        dest.mkdir(parents=True, exist_ok=True)
        for f in sorted(tmp.iterdir()):
            os.replace(f, dest / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextmanager
def atomic_file(dest: Path) -> Iterator[Path]:
    """Yield a temporary file path beside ``dest``; on success rename it to ``dest``."""
    dest = Path(dest)
    parent = dest.parent if str(dest.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, dest)
    finally:
        if tmp.exists():
            tmp.unlink()


# ---------------------------------------------------------------------------- subcommands
def _params(path: Path | None) -> Any:
    from .errors import StageParameterError
    from .params import CALIBRATED, load_params
    try:
        return CALIBRATED if path is None else load_params(path)
    except StageParameterError as exc:
        raise UsageError(f"--params: {exc}") from None


def _identify(args: argparse.Namespace) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .identify import Drive, identify_friction
    from .logs import parse_columns, read_log

    from .errors import StageParameterError
    from .logs import LogFormatError

    try:
        columns = parse_columns(args.columns) if args.columns else None
    except LogFormatError as exc:
        raise UsageError(f"--columns: {exc}") from None
    files = [check_in_file(f, "log") for f in args.logs]
    out = check_out_dir(args.out)
    band = positive_float(args.band, what="--band [mm/s]") * 1e-3
    try:
        p = _params(check_in_file(args.params, "--params") if args.params else None)
        logs = [read_log(f, columns=columns) for f in files]
    except (LogFormatError, StageParameterError) as exc:
        raise UsageError(str(exc)) from None
    fid = identify_friction(logs, Drive.from_params(p), band=band)
    with atomic_dir(out) as tmp:
        ax = fid.plot()
        ax.figure.tight_layout()
        ax.figure.savefig(tmp / "friction.png", dpi=150)
        plt.close(ax.figure)
        (tmp / "friction.md").write_text(fid.report(p) + "\n", encoding="utf-8")
    print(fid.report(p))
    print(f"\nfigure and report: {out / 'friction.png'}, {out / 'friction.md'}")
    return EXIT_OK


def _calibrate(args: argparse.Namespace) -> int:
    from .calibrate import BOUNDS, calibrate

    out = check_out_file(args.out)
    free = tuple(n.strip() for n in args.free.split(",") if n.strip())
    bad = [n for n in free if n not in BOUNDS]
    if bad or not free:
        raise UsageError(f"--free: cannot fit {', '.join(bad) or 'nothing'}; choose from "
                         f"{', '.join(BOUNDS)}")
    nfev = positive_int(args.max_nfev, what="--max-nfev")
    gain = positive_float(args.step_gain, what="--step-gain [V/m]")
    start = _params(check_in_file(args.params, "--params") if args.params else None)
    from .model import BridgeMode
    rep = calibrate(start, free=free, max_nfev=nfev, progress=not args.quiet,
                    bridge=BridgeMode(args.bridge), step_gain=gain)
    print(rep.table())
    if not rep.met and not args.allow_miss:
        print(f"stage-twin calibrate: targets missed ({', '.join(rep.missed)}); nothing "
              f"written. Raise --max-nfev, fit more parameters with --free, or pass "
              "--allow-miss to write the set anyway", file=sys.stderr)
        return EXIT_FAILURE
    with atomic_file(out) as tmp:
        rep.params.to_json(tmp)
    print(f"\nwrote {out}")
    return EXIT_OK


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    out = check_out_dir(args.out)
    sweep = positive_float(args.sweep_duration, upper=MAX_SWEEP, what="--sweep-duration [s]")
    gain = positive_float(args.step_gain, what="--step-gain [V/m]")
    from .reproduce import KD_STIFF
    kd = (KD_STIFF if args.stiff_kd is None
          else positive_float(args.stiff_kd, what="--stiff-kd [V*s/m]"))
    p = _params(check_in_file(args.params, "--params") if args.params else None)
    from .model import BridgeMode
    with atomic_dir(out) as tmp:
        rep = reproduce(tmp, p, sweep_duration=sweep, progress=not args.quiet,
                        bridge=BridgeMode(args.bridge), step_gain=gain, stiff_kd=kd)
        from .reproduce_supervisor import reproduce_supervisor
        sup = reproduce_supervisor(tmp, p)
    print(rep.markdown())
    print("\n" + sup.markdown())
    print(f"\nfigures, report.md and report_supervisor.md in {out}")
    return EXIT_OK


def _version() -> str:
    from . import __version__
    return __version__


def build_parser() -> argparse.ArgumentParser:
    """The ``stage-twin`` parser with its own subcommands and those of
    :data:`SUBCOMMAND_MODULES`."""
    ap = _Parser(prog="stage-twin", formatter_class=HelpFormatter,
                                 description="Digital twin of the linear stage: identify "
                                 "friction from logs, calibrate, reproduce the paper.",
                                 epilog="exit codes: 0 ok, 1 failure, 2 usage, 130 interrupted")
    ap.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    ap.add_argument("--debug", action="store_true",
                    help="show the full traceback of a failure")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                            parser_class=_Parser)
    a = sub.add_parser("identify", formatter_class=HelpFormatter,
                       help="friction from constant-voltage logs (Sec. 3.2)",
                       description="Identify the carriage friction (Eq. 5, Fig. 2a) from "
                       "constant-voltage runs: CSV logs with time [s], voltage [V] and "
                       "encoder counts [-].")
    a.add_argument("logs", nargs="+", help="CSV logs (one run each)")
    a.add_argument("--columns", default=None,
                   help="map your column names: time=t,voltage=u,counts=enc[,current=i]")
    a.add_argument("--params", default=None,
                   help="parameter JSON for the motor constants (default: the packaged "
                        "calibrated set)")
    a.add_argument("--band", default="2.5", help="static band [mm/s]")
    a.add_argument("--out", default="out/identify", help="folder for the figure and report")
    a.add_argument("--quiet", action="store_true", help="no progress bars")
    a.set_defaults(handler=_identify)
    c = sub.add_parser("calibrate", formatter_class=HelpFormatter,
                       help="fit the twin to the paper's reported numbers",
                       description="Fit a few parameters of the twin to the numbers of the "
                       "paper's Sections 3-4 and write the set as JSON. Exits 1 (and writes "
                       "nothing) when a target is missed, unless --allow-miss.")
    c.add_argument("--out", required=True,
                   help="JSON file to write (the package's own set, stages/calibrated.json, "
                        "is replaced only if you name it)")
    c.add_argument("--params", default=None,
                   help="starting parameter JSON (default: the packaged calibrated set)")
    c.add_argument("--free", default="Kb,R,Fs_pos,b_pos,Fs_neg,b_neg",
                   help="comma-separated names to fit (Ka follows Kb unless named)")
    c.add_argument("--max-nfev", default="40", help="budget of optimiser steps")
    c.add_argument("--allow-miss", action="store_true",
                   help="write the set even if a target is missed")
    c.add_argument("--bridge", default="averaged", choices=("averaged", "one_quadrant"),
                   help="H-bridge structure of the twin (one_quadrant: the VNH5019's PWM-pin "
                        "drive, see docs/stage.md)")
    c.add_argument("--step-gain", default="1e5", help="Fig. 3 gain K [V/m]")
    c.add_argument("--quiet", action="store_true", help="no progress bars")
    c.set_defaults(handler=_calibrate)
    r = sub.add_parser("reproduce", formatter_class=HelpFormatter,
                       help="figures and tables paper vs twin (Figs. 2-5, 7, 8, Table 3)",
                       description="Run the twin through the paper's experiments, write the "
                       "figures and report.md, print the table paper vs twin.")
    r.add_argument("--out", default="out/reproduce", help="output folder")
    r.add_argument("--params", default=None,
                   help="parameter JSON (default: the packaged calibrated set)")
    r.add_argument("--sweep-duration", default="25",
                   help=f"length of the Fig. 4 sweep [s] (paper: 25; at most {MAX_SWEEP:g})")
    r.add_argument("--bridge", default="averaged", choices=("averaged", "one_quadrant"),
                   help="H-bridge structure of the twin (one_quadrant: the VNH5019's PWM-pin "
                        "drive, see docs/stage.md)")
    r.add_argument("--step-gain", default="1e5", help="Fig. 3 gain K [V/m]")
    r.add_argument("--stiff-kd", default=None,
                   help="stiff PD derivative gain [V*s/m] (default: the stiff PD's, 3800)")
    r.add_argument("--quiet", action="store_true", help="no progress bars")
    r.set_defaults(handler=_reproduce)
    for sp in (a, c, r):   # --debug also after the subcommand
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback of a failure")
    for name in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(f"{__package__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__package__}.{name}":
                raise
            continue
        mod.add_parser(sub)
    return ap


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``stage-twin``; returns the exit status (0, 1, 2 or 130)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:   # one that lands while an error is being reported, say
        print("stage-twin: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(argv: Sequence[str] | None) -> int:
    try:
        ap = build_parser()
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse: --help / --version (0) or a usage error (2)
        return int(exc.code or 0) if isinstance(exc.code, int) else EXIT_USAGE
    except KeyboardInterrupt:
        print("stage-twin: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    handler: Callable[[argparse.Namespace], int] = args.handler
    # the command line as given: a subcommand that re-runs itself under a guard process needs it
    args.argv = list(sys.argv[1:] if argv is None else argv)
    args.debug = bool(getattr(args, "debug", False))
    prefix = f"stage-twin {args.command}: error: "
    try:
        return int(handler(args))
    except KeyboardInterrupt:
        if args.debug:
            traceback.print_exc()
        print(f"stage-twin {args.command}: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except UsageError as exc:
        if args.debug:
            traceback.print_exc()
        print(prefix + _one_line(exc), file=sys.stderr)
        return EXIT_USAGE
    except StageError as exc:
        if args.debug:
            traceback.print_exc()
        print(prefix + _one_line(exc), file=sys.stderr)
        return EXIT_FAILURE
    except (OSError, ArithmeticError, MemoryError, ValueError) as exc:
        if args.debug:
            traceback.print_exc()
        print(prefix + f"{type(exc).__name__}: {_one_line(exc)} (run with --debug for the "
              "traceback and report it if the input looks right)", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
