"""The guard: a parent process that forces the outputs safe after the loop process exits.

A killed process leaves a real PWM running at its last duty (the kernel keeps the registers).
The guard runs the loop as a child process, forwards SIGINT/SIGTERM to it, and when the child
exits *for any reason* (normal end, exception, SIGKILL, out-of-memory kill) it opens the
hardware afresh and writes the safe state (duty 0, INA = INB = 0). For the case that the guard
itself is killed, ``docs/runtime.md`` has a systemd unit whose ``ExecStopPost`` runs
``stage-twin safe-stop`` with the same hardware file.

Usage (what ``stage-twin run --backend beaglebone`` does by itself)::

    python -m stages.runtime.guard --hardware hw.json -- stage-twin run ... --no-guard

Examples
--------
>>> import sys
>>> calls = []
>>> rc = run_guarded([sys.executable, "-c", "raise SystemExit(3)"],
...                  lambda: calls.append("safe") or "")
>>> rc, calls
(3, ['safe'])
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
from pathlib import Path
from typing import Callable, Sequence

from .errors import RuntimeConfigError

__all__ = ["run_guarded", "safe_state_for", "main"]


def run_guarded(argv: Sequence[str], safe: Callable[[], str], *,
                announce: Callable[[int], None] | None = None) -> int:
    """Run ``argv`` as a child; after it exits, call ``safe()``; return the child's status.

    ``announce(pid)`` is called once the child runs. SIGINT and SIGTERM received by the guard
    are forwarded to the child (which then stops itself safely); the guard waits for it either
    way. A negative status is the signal that killed the child.
    """
    child = subprocess.Popen(list(argv))

    def forward(signum: int, frame: object) -> None:
        try:
            child.send_signal(signum)
        except ProcessLookupError:       # pragma: no cover - exited between poll() and kill()
            pass

    # forwarding is in place before the child is announced: whoever acts on the announcement
    # (systemd, a test) may signal the guard at once
    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    if announce is not None:
        announce(child.pid)
    try:
        while True:
            try:
                rc = child.wait()
                break
            except KeyboardInterrupt:        # pragma: no cover - forwarded above
                continue
    finally:
        problem = safe()
        for s, h in old.items():
            signal.signal(s, h)
    if problem:
        print(f"guard: could not make the outputs safe: {problem}", file=sys.stderr)
        return rc if rc else 3
    return rc


def safe_state_for(backend: str, hardware: str | None) -> Callable[[], str]:
    """The safe-state action of a backend from its hardware file (JSON)."""
    if backend == "beaglebone":
        from .backends.beaglebone import BeagleBoneConfig, beaglebone_safe_state
        cfg = BeagleBoneConfig.from_mapping(json.loads(Path(hardware).read_text())) \
            if hardware else BeagleBoneConfig()
        return lambda: beaglebone_safe_state(cfg)
    if backend == "serial":
        from .backends.serial import serial_safe_state
        if not hardware:
            raise RuntimeConfigError("guard: the serial backend needs --hardware with the port")
        return lambda: serial_safe_state(json.loads(Path(hardware).read_text()))
    if backend == "sim":
        return lambda: ""
    raise RuntimeConfigError(f"guard: backend must be sim, beaglebone or serial, got "
                             f"{backend!r}")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m stages.runtime.guard [--backend B] [--hardware FILE] -- COMMAND...``."""
    ap = argparse.ArgumentParser(prog="stages.runtime.guard", description=__doc__.split("\n")[0])
    ap.add_argument("--backend", default="beaglebone", choices=("sim", "beaglebone", "serial"))
    ap.add_argument("--hardware", help="hardware JSON (BeagleBoneConfig fields, or serial port)")
    ap.add_argument("command", nargs=argparse.REMAINDER, help="-- the loop command")
    args = ap.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not cmd:
        ap.error("give the loop command after --")
    safe = safe_state_for(args.backend, args.hardware)
    return run_guarded(cmd, safe, announce=lambda pid: print(f"guard: loop pid {pid}",
                                                             flush=True))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
