"""The runtime against separate plant-emulator processes, in real time (timing not asserted):
the beaglebone backend on a fake sysfs tree driven by the emulator, killed with SIGKILL under the
guard; the serial backend over a pseudo-terminal with corrupted and lost frames, the device's
dead-man timeout and a silent (hung) peer."""

from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import sys
import time
import threading
import tty
from pathlib import Path

import numpy as np
import pytest

from bondgraph.codegen import compiler_available
from stages import PDController
from stages.logs import read_log
from stages.runtime import LoopConfig, SafetyLimits, Trigger, run_loop
from stages.runtime.backends.faketree import make_fake_tree
from stages.runtime.backends.protocol import COMMAND, FLAG_DEADMAN, encode, pack_command
from stages.runtime.backends.serial import SerialConfig, serial_backend
from stages.runtime.scenario import parse_trajectory, read_columns

ROOT = Path(__file__).resolve().parent.parent
# the emulators simulate the stage in real time: without the compiled plant (the 'codegen' extra
# and a C compiler) the pure-Python stepper is about 100x too slow to keep up with 1 kHz
pytestmark = pytest.mark.skipif(not compiler_available(), reason="the real-time plant emulator "
                                "needs the compiled stepper (pip install -e '.[codegen]' and gcc)")
CPM = 2.1e7
# the CI machine is shared: deadlines will be missed; these runs test behaviour, not timing
RELAXED = SafetyLimits(max_overruns=10 ** 6, watchdog=1.0)


def emulator(*args: str) -> tuple[subprocess.Popen[str], str]:
    # never under coverage (make coverage): a traced plant falls behind real time, and it is
    # killed at the end anyway; its code is measured in tests/test_cov_runtime_emulator.py
    env = {k: v for k, v in os.environ.items() if not k.startswith("COVERAGE_")}
    proc = subprocess.Popen([sys.executable, "-m", "stages.runtime.emulator", *args],
                            cwd=ROOT, stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    return proc, line


def stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def sine(a: float = 1e-3, f: float = 1.0):  # type: ignore[no-untyped-def]
    return lambda t: a * math.sin(2 * math.pi * f * t)


def tracking_ok(cols: dict[str, np.ndarray], t_from: float = 0.5) -> None:
    t = cols["time"]
    x = cols["counts"] / CPM
    r = cols["reference"]
    keep = t > t_from
    assert keep.sum() > 200
    # The stage follows the sine (on a quiet machine: correlation > 0.99, RMS error < 0.1 mm).
    # A loaded machine starves the emulator, whose plant then holds for the time it lost (it
    # never leaps, see stages.runtime.emulator): the motion lags the wall-clock reference, so
    # the bounds are those of a slowed, not a broken, loop (a dead loop, a sign error or a
    # runaway fails them).
    assert np.corrcoef(x[keep], r[keep])[0, 1] > 0.6
    assert 0.5 < np.ptp(x[keep]) / np.ptp(r[keep]) < 1.5


def test_sysfs_emulator_loop_and_guard_after_sigkill(tmp_path: Path) -> None:
    raw0 = 2 ** 32 - 2000                                        # crosses the wrap at once
    root = make_fake_tree(tmp_path / "root", count=raw0)
    hw = tmp_path / "hw.json"
    # the emulator is a process on a shared machine: starved for a while, it catches up in one
    # burst and the counter leaps (a real counter never does); the loop's encoder-jump fault is
    # tested on its own (test_runtime_beaglebone), here it would only measure the machine's load
    hw.write_text(json.dumps({"root": str(root), "gpio": "sysfs", "max_jump": 10 ** 6}))
    log = tmp_path / "run.csv"
    emu, ready = emulator("sysfs", "--root", str(root), "--count0", str(raw0),
                          "--duration", "120")
    assert ready == "ready"
    guard = subprocess.Popen(
        [sys.executable, "-m", "stages.cli", "run", "--backend", "beaglebone", "--hardware",
         str(hw), "--trajectory", "sine:amplitude=1e-3,frequency=1", "--controller", "stiff",
         "--no-supervisor", "--duration", "60", "--log", str(log), "--out", str(tmp_path),
         "--max-overruns", "1000000", "--watchdog", "10"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert guard.stdout is not None
        line = guard.stdout.readline()
        assert line.startswith("guard: loop pid ")
        pid = int(line.split()[-1])
        duty = root / "sys/class/pwm/pwmchip4/pwm0/duty_cycle"
        # liveness: generous (a loaded machine starts Python slowly and skips slots); the
        # loop must still be running with 3 s of log, not stopped by a fault on the way
        deadline = time.monotonic() + 300
        t_log = 0.0
        while time.monotonic() < deadline and guard.poll() is None:  # about 3 s of the loop
            time.sleep(0.2)
            if log.exists():
                lines = [ln for ln in log.read_text().splitlines() if ln[:1].isdigit()]
                t_log = float(lines[-1].split(",")[0]) if lines else 0.0
                if t_log >= 3.0:
                    break
        assert guard.poll() is None, (f"the loop stopped at t = {t_log} s", log.read_text()[-2000:]
                                      if log.exists() else "no log")
        assert t_log >= 3.0
        duties = set()
        for _ in range(20):
            duties.add(duty.read_text())
            time.sleep(0.01)
        assert duties != {"0\n"}                           # the loop is driving the bridge
        os.kill(pid, signal.SIGKILL)
        rc = guard.wait(timeout=60)
    finally:
        if guard.poll() is None:
            guard.kill()
        stop(emu)
    assert rc != 0
    assert duty.read_text() == "0\n"                        # the guard forced zero duty
    gpio = root / "sys/class/gpio"
    assert (gpio / "gpio48/value").read_text() == (gpio / "gpio49/value").read_text() == "0\n"
    # the log survived SIGKILL up to the last chunk and is readable by the project's reader
    # ticks, less the slots a loaded machine skipped (their times are missing, never repeated)
    assert read_log(log).n >= 300
    cols = read_columns(log)
    assert cols["time"][-1] >= 3.0
    t = cols["time"]
    np.testing.assert_allclose(np.round(t * 1e3), t * 1e3, atol=1e-6)   # on the 1 kHz grid
    # every logged row holds the reference of its own tick (to the log's 10 digits)
    ref = parse_trajectory("sine:amplitude=1e-3,frequency=1")
    np.testing.assert_allclose(cols["reference"], ref(t), rtol=0, atol=1e-12)
    tracking_ok(cols)
    assert cols["counts"].max() > 15000                     # raw went past 2**32 and back to 0
    assert not cols["faults"].any()


def test_serial_over_a_pty_corrupted_lost_frames_and_a_silent_peer(tmp_path: Path) -> None:
    emu, line = emulator("serial", "--corrupt-every", "7", "--drop-every", "13",
                         "--deadman", "1.5", "--duration", "300")
    try:
        assert line.startswith("pty: /dev/")
        port = line.split()[1]
        be = serial_backend(SerialConfig(port=port, link_timeout=10.0))  # alive, on a busy machine
        link = be.drive
        link.port.write(b"\xa5\x5a\x01\x05\x03noise\xa5\x5a")      # type: ignore[attr-defined]
        log = tmp_path / "serial.csv"
        res = run_loop(be, {"stiff": PDController(kp=1e5, kd=3800.0)}, sine(),
                       LoopConfig(duration=2.0, limits=RELAXED), log_path=log)
        assert not res.faults, res.faults
        assert link.parser.bad_frames > 0                    # type: ignore[attr-defined]
        assert link.lost > 0                                 # type: ignore[attr-defined]
        tracking_ok(read_columns(log))
        # the device's dead-man (1.5 s: a loaded machine may starve the host loop for a good
        # fraction of a second, and the noisy run above must not trip it): enable at half duty,
        # then go quiet for 4 s: it trips and latches (every status says so, commands are
        # ignored) until a disabled command
        link.enabled = True                                  # type: ignore[attr-defined]
        link.set_duty(0.5)
        link.read_encoder()
        time.sleep(4.0)
        flags = []
        until = time.monotonic() + 10.0        # liveness: a starved emulator answers late
        while sum(map(bool, flags)) < 3 and time.monotonic() < until:
            link.set_duty(0.5)                               # some statuses are dropped
            link.read_encoder()
            flags.append(link.status.flags & FLAG_DEADMAN)   # type: ignore[attr-defined]
            time.sleep(2e-3)
        # frames are dropped at random and an answer may come late (a stale status): the latch
        # shows as several of the statuses carrying the dead-man flag
        assert sum(map(bool, flags)) >= 3, flags
        link.enabled = False                                 # type: ignore[attr-defined]
        for _ in range(6):
            link.send(0.0)
            link.read_encoder()
        assert not link.status.flags & FLAG_DEADMAN          # type: ignore[attr-defined]
        be.close()
        # a frame with a bad CRC gets no answer; the next good one does
        fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(fd)
        while select.select([fd], [], [], 0.2)[0]:           # answers still in the pty
            os.read(fd, 4096)
        good = encode(COMMAND, 1, pack_command(0.0, enable=False))
        bad = bytearray(good)
        bad[6] ^= 0x01
        os.write(fd, bytes(bad))
        r, _, _ = select.select([fd], [], [], 0.3)
        assert not r
        os.write(fd, good)
        r, _, _ = select.select([fd], [], [], 60.0)          # liveness: generous
        assert r and os.read(fd, 64)[:2] == b"\xa5\x5a"
        os.close(fd)
        # a silent peer: the device hangs (SIGSTOP) 0.8 s into a run -> watchdog fault, safe
        be = serial_backend(SerialConfig(port=port, link_timeout=0.05))
        hang = threading.Timer(0.8, os.kill, (emu.pid, signal.SIGSTOP))
        log = tmp_path / "silent.csv"
        hang.start()
        try:
            res = run_loop(be, {"stiff": PDController(kp=1e5, kd=3800.0)}, sine(),
                           LoopConfig(duration=3.0, limits=RELAXED, stop_on_fault=False),
                           log_path=log)
        finally:
            hang.cancel()
            os.kill(emu.pid, signal.SIGCONT)
            be.close()
    finally:
        stop(emu)
    assert res.faults and res.faults[0][1] is Trigger.WATCHDOG
    assert "no valid status from the device" in res.faults[0][2]
    cols = read_columns(log)
    after = cols["time"] >= res.faults[0][0]
    assert after.any() and (cols["voltage"][after] == 0).all() and (cols["mode"][after] == 2).all()
    assert read_log(log).n == res.ticks
