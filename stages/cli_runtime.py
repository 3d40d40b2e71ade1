"""``stage-twin run`` / ``demo`` / ``safe-stop``: the runtime on the command line.

::

    stage-twin run --backend sim|beaglebone|serial --trajectory sine:amplitude=1e-3,frequency=0.5
                   --controller stiff|soft|auto --duration 10 [--log out/run/run.csv]
                   [--hardware hw.json] [--port /dev/ttyACM0] [--fault wall:t=3.3,gap=0,...]
    stage-twin demo [--out out/demo] [--fast]
    stage-twin safe-stop --backend beaglebone --hardware hw.json

``run`` prints a live line (time, mode, tracking error, twin residual, voltage), then a summary
(faults, mode switches, supervisor events, timing) and writes the log and a plot. On the
``beaglebone`` and ``serial`` backends the loop runs under the guard
(:mod:`stages.runtime.guard`) unless ``--no-guard`` is given.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from .errors import StageError

__all__ = ["add_parser", "run_command", "demo_command"]

_FAULTS = {
    "wall": {"t": 3.3, "t_off": math.inf, "position": math.nan, "gap": math.nan, "side": 1.0},
    "load": {"t": 1.0, "t_off": math.inf, "force": 200.0},
    "friction": {"t": 1.0, "t_off": math.inf, "scale": 1.5, "ramp": 0.0},
    "supply": {"t": 1.0, "t_off": math.inf, "volts": 12.0},
    "driver": {"t": 1.0, "t_off": math.inf},
    "direction": {"t": 1.0, "t_off": math.inf, "sign": 1.0},
    "lost-counts": {"t": 1.0, "t_off": math.inf, "offset": -500.0},
    "encoder-spike": {"t": 1.0, "counts": 50000.0},
    "encoder-stuck": {"t": 1.0, "t_off": math.inf},
    "estop": {"t": 1.0},
}


def _sim_faults(specs: list[str]) -> tuple[tuple[Any, ...], float | None]:
    """``--fault`` specs -> faults of :mod:`stages.faults` (and the e-stop time)."""
    from . import faults as F
    from .obstruction import Wall
    from .runtime.errors import RuntimeConfigError
    from .runtime.scenario import parse_options
    out: list[Any] = []
    estop = None
    for spec in specs:
        name, _, opts = spec.partition(":")
        if name not in _FAULTS:
            raise RuntimeConfigError(f"--fault {name!r} is unknown; use one of "
                                     f"{', '.join(_FAULTS)}")
        o = parse_options(opts, _FAULTS[name], f"--fault {name}")
        on = {"t_on": o["t"], "t_off": o.get("t_off", math.inf)}
        if name == "wall":
            where = ({"position": o["position"]} if not math.isnan(o["position"]) else
                     {"gap": 0.0 if math.isnan(o["gap"]) else o["gap"]})
            out.append(F.WallFault(Wall(side=int(o["side"]), **where, **on)))
        elif name == "load":
            out.append(F.LoadStep(force=o["force"], **on))
        elif name == "friction":
            out.append(F.FrictionIncrease(scale=o["scale"], ramp=o["ramp"], **on))
        elif name == "supply":
            out.append(F.SupplySag(volts=o["volts"], **on))
        elif name == "driver":
            out.append(F.DriverFault(**on))
        elif name == "direction":
            out.append(F.BridgeDirectionFailure(direction=int(o["sign"]), **on))
        elif name == "lost-counts":
            out.append(F.LostCounts(offset=int(o["offset"]), **on))
        elif name == "encoder-spike":
            out.append(F.EncoderSpike.at(o["t"], jump=int(o["counts"])))
        elif name == "encoder-stuck":
            out.append(F.EncoderStuck(**on))
        else:
            estop = o["t"]
    return tuple(out), estop


def _backend(args: argparse.Namespace) -> Any:
    if args.backend == "sim":
        from .runtime.backends.sim import SimConfig, sim_backend
        faults, estop = _sim_faults(args.fault)
        return sim_backend(SimConfig(realtime=not args.fast, faults=faults, estop=estop))
    if args.fault:
        from .runtime.errors import RuntimeConfigError
        raise RuntimeConfigError("--fault injects faults into the simulated stage only "
                                 "(--backend sim)")
    if args.backend == "beaglebone":
        from .runtime.backends.beaglebone import BeagleBoneConfig, beaglebone_backend
        data = json.loads(Path(args.hardware).read_text()) if args.hardware else {}
        return beaglebone_backend(BeagleBoneConfig.from_mapping(data), homed=args.homed)
    from .runtime.backends.serial import SerialConfig, serial_backend
    data = json.loads(Path(args.hardware).read_text()) if args.hardware else {}
    if args.port:
        data["port"] = args.port
    if "port" not in data:
        from .runtime.errors import RuntimeConfigError
        raise RuntimeConfigError("--backend serial needs --port (or a --hardware file with "
                                 "\"port\")")
    return serial_backend(SerialConfig.from_mapping(data), homed=args.homed)


def _printer(stream: Any) -> Any:
    tty = stream.isatty()
    last = [-1.0]

    def show(p: Any) -> None:
        if not tty and p.t - last[0] < 1.0:
            return
        last[0] = p.t
        line = (f"t {p.t:6.2f}/{p.duration:.2f} s  {p.mode:5s}  error {p.error * 1e3:+7.3f} mm  "
                f"residual {p.residual * 1e3:+7.3f} mm  V {p.voltage:+6.2f}  [{p.state}]")
        stream.write(("\r" + line) if tty else line + "\n")
        stream.flush()
    return show


def _plot(log: Path, cpm: float, out: Path, title: str) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .runtime.scenario import read_columns
    c = read_columns(log)
    t = c["time"]
    x = c["counts"] / cpm
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8, 8))
    ax[0].plot(t, c["reference"] * 1e3, "--", label="reference")
    ax[0].plot(t, x * 1e3, label="measured")
    if "twin_position" in c:
        ax[0].plot(t, c["twin_position"] * 1e3, ":", label="twin")
    ax[0].set_ylabel("x [mm]")
    ax[0].legend(loc="upper right")
    ax[1].plot(t, (c["reference"] - x) * 1e3, label="tracking error")
    if "residual" in c:
        ax[1].plot(t, c["residual"] * 1e3, label="residual x - x_twin")
    ax[1].set_ylabel("[mm]")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, c["voltage"])
    ax[2].set_ylabel("V [V]")
    ax[3].step(t, c["mode"], where="post")
    ax[3].set_yticks([0, 1, 2], ["stiff", "soft", "stop"])
    ax[3].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    ax[0].set_title(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out


def _summary(res: Any) -> str:
    lines = [f"stopped by: {res.stopped_by}; {res.ticks} ticks; lifecycle: "
             f"{res.lifecycle.state.value}"]
    for t, trig, detail in res.faults:
        lines.append(f"FAULT at {t:.3f} s: {trig.value}: {detail}")
    for t, mode in res.switches:
        lines.append(f"switch at {t:.3f} s -> {mode}")
    for e in res.events:
        lines.append(f"event at {e.t:.3f} s: {e.kind.value}"
                     f"{' (' + e.fault.value + ')' if e.fault else ''} {e.detail}")
    lines.append(res.jitter.table())
    return "\n".join(lines)


def _controllers(choice: str) -> tuple[dict[str, Any], bool, str]:
    from .runtime.scenario import presets
    ctl = presets()
    if choice == "auto":
        return ctl, True, "stiff"
    return ctl, False, choice


def _supervisor(path: str | None) -> Any:
    """The twin supervisor: fitted from ``path`` (``stage-twin supervisor fit``), or the default
    thresholds of the calibrated twin when no file is given (a note says so)."""
    from .params import CALIBRATED
    from .supervisor import SupervisorConfig, TwinSupervisor, load_supervisor
    if path:
        return TwinSupervisor(load_supervisor(path))
    print("supervisor: default thresholds of the calibrated twin, not fitted to this stage "
          "(fit one with `stage-twin supervisor fit` and pass --supervisor FILE)", flush=True)
    return TwinSupervisor(SupervisorConfig.from_params(CALIBRATED, fitted=True))


def _fit_on_sim(sc: Any, out: Path) -> Any:
    """Fit the supervisor on ``sc.nominal`` seconds of nominal running of the simulated stage."""
    from .params import CALIBRATED
    from .runtime.backends.sim import SimConfig, sim_backend
    from .runtime.loop import LoopConfig, run_loop
    from .supervisor import TwinSupervisor, fit_supervisor, read_supervisor_log
    be = sim_backend(SimConfig(realtime=False, seed=1))
    log = out / "nominal.csv"
    try:
        run_loop(be, {"stiff": sc.controllers()["stiff"]}, sc.reference(),
                 LoopConfig(duration=sc.nominal, auto=False), log_path=log)
    finally:
        be.close()
    return TwinSupervisor(fit_supervisor([read_supervisor_log(log)], params=CALIBRATED))


def _guarded(args: argparse.Namespace, argv: list[str]) -> int:
    from .runtime.guard import run_guarded, safe_state_for
    hw = args.hardware
    made = None
    if args.backend == "serial" and args.port and not hw:
        import tempfile
        fd, hw = tempfile.mkstemp(prefix="stage-twin-port.", suffix=".json")
        os.close(fd)
        made = Path(hw)
        made.write_text(json.dumps({"port": args.port}))
    cmd = [sys.executable, "-m", "stages.cli"] + argv + ["--no-guard"]
    try:
        return run_guarded(cmd, safe_state_for(args.backend, hw),
                           announce=lambda pid: print(f"guard: loop pid {pid}", flush=True))
    finally:
        if made is not None:               # the port file served the guard's safe state only
            made.unlink()


def run_command(args: argparse.Namespace) -> int:
    """``stage-twin run``: a malformed setting is a usage error (exit 2)."""
    from .cli import UsageError
    from .runtime.errors import RuntimeConfigError
    try:
        return _run_command(args)
    except RuntimeConfigError as exc:
        raise UsageError(str(exc)) from None


def _run_command(args: argparse.Namespace) -> int:
    if args.backend != "sim" and not args.no_guard:
        return _guarded(args, list(args.argv))
    from .runtime.loop import LoopConfig, run_loop
    from .runtime.safety import SafeAction, SafetyLimits
    from .runtime.scenario import parse_trajectory
    from .runtime.twin import Twin
    ref = parse_trajectory(args.trajectory)
    ctls, auto, initial = _controllers(args.controller)
    backend = _backend(args)
    try:
        if args.no_supervisor and args.controller == "auto":
            from .runtime.errors import RuntimeConfigError
            raise RuntimeConfigError("--controller auto needs the supervisor; drop "
                                     "--no-supervisor or choose --controller stiff|soft")
        sup = None if args.no_supervisor else _supervisor(args.supervisor)
        limits = SafetyLimits(max_overruns=args.max_overruns, watchdog=args.watchdog,
                              following_error=args.following_error)
        cfg = LoopConfig(duration=args.duration, auto=auto, initial_mode=initial,
                         supervisor_every=args.supervisor_every, priority=args.priority,
                         limits=limits,
                         lock_memory=args.lock_memory, safe_action=SafeAction(args.safe_action))
        log = Path(args.log)
        print(f"stage-twin run: backend {backend.name}, trajectory {args.trajectory}, "
              f"controller {args.controller}, {args.duration} s; log {log}", flush=True)
        res = run_loop(backend, ctls, ref, cfg, supervisor=sup, twin=Twin(), log_path=log,
                       metadata={"trajectory": args.trajectory, "controller": args.controller},
                       progress=_printer(sys.stderr))
    finally:
        backend.close()
    print(file=sys.stderr)
    print(_summary(res))
    png = _plot(log, backend.counts_per_metre, Path(args.out) / "run.png",
                f"stage-twin run ({backend.name}, {args.controller})")
    print(f"log: {log}\nplot: {png}")
    return 0 if res.stopped_by in ("duration", "SIGINT", "SIGTERM") and not res.faults else 1


def demo_command(args: argparse.Namespace) -> int:
    """``stage-twin demo``: Fig. 8 / Table 3 on the simulated stage in real time."""
    from .runtime.backends.sim import SimConfig, sim_backend
    from .runtime.loop import LoopConfig, run_loop
    from .runtime.safety import SafetyLimits
    from .runtime.scenario import Fig8, read_columns, table3
    from .runtime.twin import Twin
    sc = Fig8()
    ctls = sc.controllers()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"stage-twin demo: fitting the supervisor on {sc.nominal:.0f} s of nominal running of "
          "the simulated stage ...", flush=True)
    sup = _fit_on_sim(sc, out)
    backend = sim_backend(SimConfig(realtime=not args.fast, faults=sc.fault()))
    log = out / "fig8.csv"
    print(f"Fig. 8 on the simulated stage ({'real time' if not args.fast else 'fast'}): "
          f"{sc.amplitude * 1e3:.2f} mm (1 - cos) at {sc.frequency} Hz, stiff P, a wall at the "
          f"carriage from {sc.t_on} s to {sc.t_off} s; supervisor: disturbance observer + CUSUM "
          "at 1 kHz",
          flush=True)
    try:
        # real-time scheduling when permitted; on a loaded machine deadlines are missed (the
        # simulated stage takes the skipped slots with the voltage held), so the demo allows
        # many overruns: they are reported, not a reason to stop a simulation
        cfg = LoopConfig(duration=sc.duration, priority=None if args.fast else 80,
                         lock_memory=not args.fast,
                         limits=SafetyLimits(max_overruns=900, watchdog=0.25))
        res = run_loop(backend, ctls, sc.reference(), cfg,
                       supervisor=sup, twin=Twin(), log_path=log,
                       metadata={"scenario": "Fig. 8"}, progress=_printer(sys.stderr))
    finally:
        backend.close()
    print(file=sys.stderr)
    print(_summary(res))
    tab = table3(read_columns(log), backend.counts_per_metre, sc.t_on)
    print("\n" + tab.markdown())
    png = _plot(log, backend.counts_per_metre, out / "fig8.png",
                "Fig. 8: obstruction at 3.3 s, detection, stiff -> soft, removed at 6 s")
    (out / "table3.md").write_text(tab.markdown() + "\n")
    print(f"\nlog: {log}\nplot: {png}\ntable: {out / 'table3.md'}")
    return 0 if not res.faults else 1


def safe_stop_command(args: argparse.Namespace) -> int:
    """``stage-twin safe-stop``: force the outputs safe (systemd ExecStopPost)."""
    from .runtime.guard import safe_state_for
    problem = safe_state_for(args.backend, args.hardware)()
    if problem:
        print(f"stage-twin safe-stop: {problem}", file=sys.stderr)
        return 1
    print(f"stage-twin safe-stop: {args.backend} outputs at zero duty")
    return 0


def add_parser(sub: Any) -> None:
    """Register ``run``, ``demo`` and ``safe-stop`` on the ``stage-twin`` sub-parsers."""
    r = sub.add_parser("run", help="run the stage at 1 kHz (sim, BeagleBone or serial)")
    r.add_argument("--backend", default="sim", choices=("sim", "beaglebone", "serial"))
    r.add_argument("--trajectory", default="sine:amplitude=1e-3,frequency=0.5",
                   help="hold|step|sine|chirp[:key=value,...] in SI units "
                        "(default sine:amplitude=1e-3,frequency=0.5)")
    r.add_argument("--controller", default="auto", choices=("stiff", "soft", "auto"))
    r.add_argument("--duration", type=float, default=10.0, help="[s] (default 10)")
    r.add_argument("--log", default="out/run/run.csv", help="the stage-twin log v1 CSV")
    r.add_argument("--out", default="out/run", help="folder of the plot")
    r.add_argument("--fault", action="append", default=[],
                   help=f"sim only, repeatable: {'|'.join(_FAULTS)}[:key=value,...]")
    r.add_argument("--fast", action="store_true", help="sim: faster than real time")
    r.add_argument("--hardware", help="JSON: BeagleBoneConfig fields or SerialConfig fields")
    r.add_argument("--port", help="serial port (serial backend)")
    r.add_argument("--homed", action="store_true",
                   help="the encoder zero is the home position (enables soft travel limits)")
    r.add_argument("--supervisor", help="fitted supervisor JSON (stage-twin supervisor fit); "
                                        "default: the calibrated twin's default thresholds")
    r.add_argument("--no-supervisor", action="store_true",
                   help="run without the supervisor (with --controller stiff|soft)")
    r.add_argument("--supervisor-every", type=int, default=1,
                   help="supervisor step every N ticks (default 1: 1 kHz; 20: 50 Hz)")
    r.add_argument("--safe-action", default="coast", choices=("coast", "brake"))
    r.add_argument("--max-overruns", type=int, default=50,
                   help="missed deadlines allowed per 1000 ticks before a fault (default 50)")
    r.add_argument("--watchdog", type=float, default=20e-3,
                   help="longest gap between two commands [s] (default 0.02)")
    r.add_argument("--following-error", type=float, default=3e-3,
                   help="following-error limit [m] (default 3e-3)")
    r.add_argument("--priority", type=int, help="SCHED_FIFO priority 1-99 when permitted")
    r.add_argument("--lock-memory", action="store_true", help="mlockall when permitted")
    r.add_argument("--no-guard", action="store_true",
                   help="run without the guard process (beaglebone/serial)")
    r.set_defaults(handler=run_command)
    d = sub.add_parser("demo", help="Fig. 8 / Table 3 on the simulated stage in real time")
    d.add_argument("--out", default="out/demo", help="folder for the log, plot and table")
    d.add_argument("--fast", action="store_true", help="faster than real time")
    d.set_defaults(handler=demo_command)
    s = sub.add_parser("safe-stop", help="force the hardware outputs to zero duty")
    s.add_argument("--backend", default="beaglebone", choices=("beaglebone", "serial"))
    s.add_argument("--hardware", help="the hardware JSON used by run")
    s.set_defaults(handler=safe_stop_command)
