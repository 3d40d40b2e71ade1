"""The plant emulator: the simulated stage behind a serial link or behind a fake sysfs tree.

A separate program (process) standing in for the hardware, for tests and demos:

* ``serial``: opens a pseudo-terminal (``os.openpty``), prints ``pty: /dev/pts/N`` and speaks
  the protocol of :mod:`.backends.protocol` as the microcontroller would: one ``STATUS`` per
  valid ``COMMAND``, a dead-man timeout that zeroes the duty and latches (reported in every
  status until a command with ``enable`` off clears it), and optional faults of the link:
  ``--corrupt-every N`` (flip a byte of every N-th status), ``--drop-every N`` (do not send
  every N-th status), ``--silent-after T`` (stop answering T seconds after the first command);
* ``sysfs``: every millisecond reads the fake PWM files (``duty_cycle``, ``period``,
  ``enable``) and the INA/INB GPIO files under ``--root`` and writes the raw 32-bit count to the
  fake counter (starting at ``--count0``, e.g. just below 2**32 to cross the wrap).

The stage is :class:`~stages.runtime.backends.sim.SimStage` (true parameters, real time).
Its time follows the wall clock but never leaps: when the emulator itself is starved of CPU
(a loaded machine), the plant is held for the time it lost instead of catching up in one burst
(at most :data:`CATCH_UP` of plant time per step). A real counter never leaps either; a burst
would read as an impossible encoder jump or overspeed to the loop's safety checks.

Usage::

    python -m stages.runtime.emulator serial [--deadman 0.05] [--duration 60]
    python -m stages.runtime.emulator sysfs --root DIR [--count0 N] [--duration 60]
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import time
import tty
from pathlib import Path
from typing import Sequence

from .backends.protocol import (COMMAND, FLAG_DEADMAN, FLAG_DRIVER_FAULT, STATUS, FrameParser,
                                encode, pack_status, unpack_command)
from .backends.sim import SimConfig, SimStage
from .backends.sysfs import SysfsAttr
from .interfaces import MonotonicClock, VirtualClock

#: The most plant time one emulator step adds [s] (the sysfs mode adds exactly one tick).
CATCH_UP = 2e-3


class _Paced:
    """Plant time that follows ``wall`` by at most :data:`CATCH_UP` per :meth:`step`."""

    def __init__(self, wall: MonotonicClock) -> None:
        self.wall = wall
        self.plant = VirtualClock()
        self._last = wall.now()

    def step(self) -> None:
        now = self.wall.now()
        self.plant.advance(min(max(now - self._last, 0.0), CATCH_UP))
        self._last = now

__all__ = ["serve_serial", "serve_sysfs", "main"]


def _first_int(text: str) -> int:
    try:
        return int(text.split()[0])
    except (ValueError, IndexError):
        return 0


def serve_serial(master: int, stage: SimStage, *, duration: float, deadman: float = 0.05,
                 corrupt_every: int = 0, drop_every: int = 0, silent_after: float | None = None,
                 paced: _Paced | None = None) -> None:
    """Answer commands on the pty ``master`` until ``duration`` [s] has passed (the dead-man on
    the wall clock; with ``paced``, the plant's clock is stepped before each command)."""
    clock = stage.clock if paced is None else paced.wall
    parser = FrameParser()
    t0 = clock.now()
    last_cmd = t0
    tripped = False
    n_status = 0
    seq = 0
    t_first: float | None = None
    while clock.now() - t0 < duration:
        r, _, _ = select.select([master], [], [], 1e-3)
        now = clock.now()
        if now - last_cmd > deadman and stage.enabled:
            stage.coast()
            stage.enabled = False
            tripped = True
        if not r:
            continue
        try:
            data = os.read(master, 4096)
        except OSError:               # the host closed the pty
            return
        for fr in parser.feed(data):
            if fr.kind != COMMAND or len(fr.payload) != 3:
                continue
            duty, enable, brake = unpack_command(fr.payload)
            last_cmd = now
            if paced is not None:
                paced.step()
            if not enable:
                tripped = False                # a disabled command clears the latched dead-man
            if not enable or tripped or stage.fault() is not None:
                stage.coast()
                stage.enabled = bool(enable) and not tripped
            elif brake:
                stage.enabled = True
                stage.brake()
            else:
                stage.enabled = True
                stage.set_duty(duty)
            reading = stage.read_encoder()
            t_first = now if t_first is None else t_first
            if silent_after is not None and now - t_first >= silent_after:
                continue
            n_status += 1
            if drop_every and n_status % drop_every == 0:
                continue
            flags = (FLAG_DRIVER_FAULT if stage.fault() else 0) | (FLAG_DEADMAN if tripped
                                                                    else 0)
            seq = (seq + 1) & 0xFF
            frame = bytearray(encode(STATUS, seq, pack_status(
                reading.counts, stage.read_current(), flags, fr.seq, now - t0)))
            if corrupt_every and n_status % corrupt_every == 0:
                frame[7] ^= 0x40
            os.write(master, bytes(frame))


def serve_sysfs(root: Path, stage: SimStage, *, duration: float, count0: int = 0,
                pwm_dir: Path | None = None, gpios: tuple[int, int] = (48, 49),
                paced: _Paced | None = None) -> None:
    """Couple the fake tree under ``root`` to the stage at 1 kHz for ``duration`` [s] (with
    ``paced``: one plant tick per step, and a step missed by more than 5 ms is skipped, never
    caught up)."""
    clock = stage.clock if paced is None else paced.wall
    if pwm_dir is None:
        chips = sorted((root / "sys/class/pwm").glob("pwmchip*/pwm0"))
        if not chips:
            raise SystemExit(f"emulator: no pwmchip*/pwm0 under {root}/sys/class/pwm")
        pwm_dir = chips[0]
    duty_a = SysfsAttr(pwm_dir / "duty_cycle", writable=False)
    period_a = SysfsAttr(pwm_dir / "period", writable=False)
    enable_a = SysfsAttr(pwm_dir / "enable", writable=False)
    ina = SysfsAttr(root / f"sys/class/gpio/gpio{gpios[0]}/value", writable=False)
    inb = SysfsAttr(root / f"sys/class/gpio/gpio{gpios[1]}/value", writable=False)
    count = SysfsAttr(root / "sys/bus/counter/devices/counter0/count0/count")
    stage.enabled = True
    t0 = clock.now()
    k = 0
    while clock.now() - t0 < duration:
        clock.sleep_until(t0 + k * 1e-3)
        if paced is not None:
            late = clock.now() - (t0 + k * 1e-3)
            if late > 5e-3:
                t0 += late                # skip the missed steps
            paced.plant.advance(1e-3)
        k += 1
        period = _first_int(period_a.read())
        duty = _first_int(duty_a.read())
        on = _first_int(enable_a.read()) == 1 and period > 0
        a, b = _first_int(ina.read()), _first_int(inb.read())
        d = min(duty / period, 1.0) if on else 0.0
        if (a, b) == (1, 0):
            stage.set_duty(d)
        elif (a, b) == (0, 1):
            stage.set_duty(-d)
        elif d > 0:                       # 0/0 or 1/1 with PWM high: motor shorted
            stage.brake()
        else:
            stage.coast()
        reading = stage.read_encoder()
        count.write(str((reading.counts + count0) % (1 << 32)))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="stages.runtime.emulator",
                                 description="the simulated stage behind a pty or a fake sysfs")
    sub = ap.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("serial")
    s.add_argument("--deadman", type=float, default=0.05)
    s.add_argument("--corrupt-every", type=int, default=0)
    s.add_argument("--drop-every", type=int, default=0)
    s.add_argument("--silent-after", type=float, default=None)
    f = sub.add_parser("sysfs")
    f.add_argument("--root", required=True)
    f.add_argument("--count0", type=int, default=0)
    for p in (s, f):
        p.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args(argv)
    paced = _Paced(MonotonicClock(0.0))
    stage = SimStage(SimConfig(realtime=True, current_noise=0.0), paced.plant)
    if args.mode == "serial":
        master, slave = os.openpty()
        tty.setraw(master)
        print(f"pty: {os.ttyname(slave)}", flush=True)
        serve_serial(master, stage, duration=args.duration, deadman=args.deadman,
                     corrupt_every=args.corrupt_every, drop_every=args.drop_every,
                     silent_after=args.silent_after, paced=paced)
        os.close(slave)
    else:
        print("ready", flush=True)
        serve_sysfs(Path(args.root), stage, duration=args.duration, count0=args.count0,
                    paced=paced)
    time.sleep(0)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
