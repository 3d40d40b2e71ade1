"""The hardware edges of the runtime against real files, FIFOs, devices and processes: the sysfs
attribute's error paths (a FIFO that cannot seek, a write-only file, a folder, a closed
attribute), the GPIO lines on a fake tree, the guard (the child's status, a failed safe state,
a forwarded SIGTERM, the safe-state action of each backend) and the real-time section (refused
without the privileges, restored after)."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import tty
from pathlib import Path
from typing import Any, Iterator

import pytest

from stages.runtime import HardwareError, RuntimeConfigError
from stages.runtime.backends.beaglebone import BeagleBoneConfig
from stages.runtime.backends.faketree import make_fake_tree
from stages.runtime.backends.gpio import (GpiodLine, LineSpec, MemoryLine, SysfsLine,
                                          open_line)
from stages.runtime.backends.protocol import COMMAND, FrameParser, pack_command
from stages.runtime.backends.sysfs import SysfsAttr, kernel_error, write_once
from stages.runtime.guard import main as guard_main
from stages.runtime.guard import run_guarded, safe_state_for
from stages.runtime.realtime import realtime_section

PWM = "sys/class/pwm/pwmchip4/pwm0"
GPIO = "sys/class/gpio"
NOBODY = 65534


@contextlib.contextmanager
def unprivileged() -> Iterator[None]:
    """Run the body as an ordinary user: effective uid ``nobody`` when the tests run as root
    (root's capabilities return afterwards, the saved uid stays 0), unchanged otherwise."""
    if os.geteuid() != 0:
        yield
        return
    os.seteuid(NOBODY)
    try:
        yield
    finally:
        os.seteuid(0)


@pytest.fixture
def public_dir() -> Iterator[Path]:
    """A folder an unprivileged user can enter (pytest's own is private to its owner)."""
    d = Path(tempfile.mkdtemp(prefix="s13-cov-"))
    os.chmod(d, 0o755)
    yield d
    shutil.rmtree(d)


# ---------------------------------------------------------------------------------- sysfs
def test_a_write_only_attribute_is_opened_write_only(public_dir: Path) -> None:
    export = public_dir / "export"                 # the kernel's export files are mode 0200
    export.write_text("")
    os.chmod(export, 0o222)
    with unprivileged():
        a = SysfsAttr(export)                      # O_RDWR refused, O_WRONLY taken
        a.write("17")
        with pytest.raises(HardwareError, match=rf"reading {export}: Bad file descriptor "
                                                r"\(EBADF\)"):
            a.read()
        a.close()
    assert export.read_text() == "17\n"
    os.chmod(export, 0o000)                        # neither: the kernel's EACCES, with the fix
    with unprivileged(), pytest.raises(HardwareError, match=rf"reading {export}: permission "
                                                            r"denied \(EACCES\): run as a member "
                                                            r"of the group owning the file"):
        SysfsAttr(export)


def test_a_closed_attribute_names_itself() -> None:
    a = SysfsAttr("/dev/null")
    a.close()
    a.close()                                      # closing twice is harmless
    with pytest.raises(HardwareError, match=r"/dev/null: written after close"):
        a.write("1")
    with pytest.raises(HardwareError, match=r"/dev/null: read after close"):
        a.read()


def test_a_device_without_a_length_takes_the_write_and_ignores_the_truncation() -> None:
    a = SysfsAttr("/dev/null", trigger="encoder")  # ftruncate fails on a device, like sysfs
    a.write("1")
    assert a.read() == ""
    a.close()


def test_errors_the_kernel_gives_on_a_fifo_and_a_folder(tmp_path: Path) -> None:
    fifo = tmp_path / "count"
    os.mkfifo(fifo)
    a = SysfsAttr(fifo, trigger="encoder")         # O_RDWR on a FIFO does not block on Linux
    with pytest.raises(HardwareError, match=rf"writing '5' to {fifo}: Illegal seek "
                                            r"\(ESPIPE\)") as ei:
        a.write("5")
    assert ei.value.trigger == "encoder"
    with pytest.raises(HardwareError, match=rf"reading {fifo}: Illegal seek \(ESPIPE\)"):
        a.read()
    a.close()
    with pytest.raises(HardwareError, match=rf"reading {tmp_path}: Is a directory \(EISDIR\)"):
        write_once(tmp_path, "1")


@pytest.mark.parametrize("code, name, expect", [
    (errno.EINVAL, "period", r"the PWM cannot produce this period \[ns\]"),
    (errno.EINVAL, "polarity", r"polarity is 'normal' or 'inversed' and can only change while "
                               r"enable is 0"),
    (errno.EINVAL, "enable", r"set period and duty_cycle before enable 1"),
    (errno.EINVAL, "function", r"this counter does not offer the function; see "
                               r"function_available"),
    (errno.EINVAL, "ceiling", r"the ceiling must fit the counter \(4294967295 for 32 bits\)"),
    (errno.EINVAL, "in_voltage0_raw", r"the kernel rejected the value \(EINVAL\): the driver "
                                      r"rejects this value"),
    (errno.EPERM, "enable", r"permission denied \(EPERM\)"),
    (errno.ENODEV, "count", r"no such device \(ENODEV\): the driver went away"),
    (errno.EIO, "count", r"Input/output error \(EIO\)"),
])
def test_each_kernel_errno_gets_its_own_fix(code: int, name: str, expect: str) -> None:
    e = kernel_error(OSError(code, os.strerror(code)), f"/sys/x/{name}", "1", "encoder")
    assert isinstance(e, HardwareError) and e.trigger == "encoder"
    assert str(e).startswith(f"writing '1' to /sys/x/{name}: ")
    assert re.search(expect, str(e)), str(e)


# ---------------------------------------------------------------------------------- gpio
def test_sysfs_lines_on_a_fake_tree(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    ina = open_line(LineSpec("gpiochip1", 16, 48), "sysfs", root, output=True, initial=1)
    assert (root / GPIO / "gpio48/value").read_text() == "1\n" and ina.get() == 1
    ina.set(0)
    assert (root / GPIO / "gpio48/value").read_text() == "0\n" and ina.get() == 0
    diag = open_line(LineSpec("gpiochip1", 28, 60), "sysfs", root, output=False)
    assert diag.get() == 1                               # EN/DIAG high: the driver is healthy
    (root / GPIO / "gpio60/value").write_text("0\n")
    assert diag.get() == 0
    for line in (ina, diag):
        line.close()
    with pytest.raises(HardwareError, match=rf"{root}/sys/class/gpio/gpio77: GPIO 77 is not "
                                            r"exported; echo 77 > /sys/class/gpio/export \(or "
                                            r"use gpio='gpiod'\)"):
        SysfsLine(root, 77, output=True)


def test_memory_lines_and_a_bad_kind() -> None:
    out = open_line(LineSpec("c", 0, 0), "memory", "/", output=True, initial=1)
    assert isinstance(out, MemoryLine) and out.get() == 1
    out.set(5)
    assert out.get() == 1                                # any true value drives the line high
    out.close()
    assert open_line(LineSpec("c", 0, 0), "memory", "/", output=False).get() == 1  # healthy
    with pytest.raises(RuntimeConfigError, match=r"gpio must be 'gpiod', 'sysfs' or 'memory', "
                                                 r"got 'libgpio'"):
        open_line(LineSpec("c", 0, 0), "libgpio", "/", output=True)


def test_gpiod_without_the_package_says_how_to_install_it() -> None:
    try:
        import gpiod  # type: ignore[import-not-found]  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("the gpiod package is installed: the missing-package path cannot run")
    with pytest.raises(RuntimeConfigError, match=r"gpio='gpiod' needs the gpiod package \(pip "
                                                 r"install 'bondgraph-twin\[gpio\]'\); or use "
                                                 r"gpio='sysfs'"):
        GpiodLine("gpiochip1", 16, output=True)
    with pytest.raises(RuntimeConfigError, match=r"gpio='gpiod' needs the gpiod package"):
        open_line(LineSpec("gpiochip1", 16, 48), "gpiod", "/", output=True)


# ---------------------------------------------------------------------------------- guard
def test_the_guard_returns_the_childs_status_and_reports_a_failed_safe_state(
        capsys: Any) -> None:
    calls: list[str] = []
    rc = run_guarded([sys.executable, "-c", "pass"], lambda: calls.append("safe") or "")
    assert (rc, calls) == (0, ["safe"]) and capsys.readouterr().err == ""
    # a clean exit whose outputs could not be made safe is a failure (3) ...
    assert run_guarded([sys.executable, "-c", "pass"], lambda: "PWM: EBUSY") == 3
    assert capsys.readouterr().err == "guard: could not make the outputs safe: PWM: EBUSY\n"
    # ... and a failed child keeps its own status
    assert run_guarded([sys.executable, "-c", "raise SystemExit(5)"], lambda: "INA: gone") == 5
    assert "could not make the outputs safe: INA: gone" in capsys.readouterr().err


def test_the_guard_forwards_sigterm_to_the_child_and_still_makes_it_safe() -> None:
    calls: list[str] = []
    before = signal.getsignal(signal.SIGTERM)
    # the announcement comes once forwarding is in place: a SIGTERM sent at once reaches the
    # child (which sleeps for a minute) and the guard waits for it, then makes the outputs safe
    rc = run_guarded([sys.executable, "-c", "import time; time.sleep(60)"],
                     lambda: calls.append("safe") or "",
                     announce=lambda pid: os.kill(os.getpid(), signal.SIGTERM))
    assert rc == -signal.SIGTERM and calls == ["safe"]
    assert signal.getsignal(signal.SIGTERM) == before     # the guard's handler is gone


def test_safe_state_actions_per_backend(tmp_path: Path) -> None:
    assert safe_state_for("sim", None)() == ""
    with pytest.raises(RuntimeConfigError, match=r"guard: the serial backend needs --hardware "
                                                 r"with the port"):
        safe_state_for("serial", None)
    with pytest.raises(RuntimeConfigError, match=r"guard: backend must be sim, beaglebone or "
                                                 r"serial, got 'arduino'"):
        safe_state_for("arduino", None)
    assert callable(safe_state_for("beaglebone", None))    # the board's defaults, not run here
    # the beaglebone action on a fake tree left running: duty 0 and both pins low
    root = make_fake_tree(tmp_path / "root")
    (root / PWM / "duty_cycle").write_text("40000\n")
    (root / PWM / "period").write_text("50000\n")
    (root / GPIO / "gpio48/value").write_text("1\n")
    hw = tmp_path / "hw.json"
    hw.write_text(json.dumps({"root": str(root), "gpio": "sysfs"}))
    assert safe_state_for("beaglebone", str(hw))() == ""
    assert (root / PWM / "duty_cycle").read_text() == "0\n"
    assert [(root / GPIO / f"gpio{n}/value").read_text() for n in (48, 49)] == ["0\n", "0\n"]
    # on a tree without the board's files every step is tried and reported
    hw.write_text(json.dumps({"root": str(tmp_path / "empty"), "gpio": "sysfs"}))
    problem = safe_state_for("beaglebone", str(hw))()
    assert problem.startswith("PWM: no PWM chip with device '48302200.pwm'")
    assert "; INA: " in problem and "; INB: " in problem and "GPIO 49 is not exported" in problem
    # the serial action sends disabled zero commands to the port of the hardware file
    master, slave = os.openpty()
    tty.setraw(master)
    try:
        hw.write_text(json.dumps({"port": os.ttyname(slave)}))
        assert safe_state_for("serial", str(hw))() == ""
        frames = FrameParser().feed(os.read(master, 4096))
        assert frames and frames[0].kind == COMMAND
        assert frames[0].payload == pack_command(0.0, enable=False)
    finally:
        os.close(master)
        os.close(slave)


def test_guard_command_line(capsys: Any) -> None:
    assert guard_main(["--backend", "sim", "--", sys.executable, "-c",
                       "raise SystemExit(4)"]) == 4
    out = capsys.readouterr().out
    assert out.startswith("guard: loop pid ") and out.split()[-1].isdigit()
    with pytest.raises(SystemExit) as ei:
        guard_main(["--backend", "sim", "--"])
    assert ei.value.code == 2
    assert "give the loop command after --" in capsys.readouterr().err


# ---------------------------------------------------------------------------------- realtime
def test_realtime_refused_without_privileges_and_everything_restored() -> None:
    import gc
    policy = os.sched_getscheduler(0)
    limit = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (0, limit[1]))   # nothing may be locked
    try:
        with unprivileged(), realtime_section(priority=10, lock_memory=True) as rt:
            assert not gc.isenabled() and os.sched_getscheduler(0) == policy
    finally:
        resource.setrlimit(resource.RLIMIT_MEMLOCK, limit)
    assert (rt.fifo, rt.locked, rt.gc_disabled) == (False, False, True)
    assert rt.detail.startswith("SCHED_FIFO refused: Operation not permitted; mlockall refused: ")
    assert rt.describe() == f"gc off ({rt.detail})"
    assert gc.isenabled()


def test_an_invalid_priority_is_refused_by_the_kernel() -> None:
    with realtime_section(priority=1000) as rt:                 # SCHED_FIFO is 1-99
        assert not rt.fifo
    assert rt.detail == "SCHED_FIFO refused: Invalid argument"


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO and mlockall need root (or "
                                              "CAP_SYS_NICE and CAP_IPC_LOCK)")
def test_realtime_granted_to_root_and_restored_after() -> None:
    # in a small child process: mlockall locks every page of the process it runs in
    code = ("import os\n"
            "from stages.runtime.realtime import realtime_section\n"
            "before = os.sched_getscheduler(0)\n"
            "with realtime_section(priority=1, lock_memory=True) as rt:\n"
            "    inside = os.sched_getscheduler(0), os.sched_getparam(0).sched_priority\n"
            "print(rt.fifo, rt.locked, inside == (os.SCHED_FIFO, 1), \n"
            "      os.sched_getscheduler(0) == before, rt.describe())\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    fifo, locked, inside_ok, restored, *desc = r.stdout.split()
    if fifo == "False":                           # a container without CAP_SYS_NICE
        pytest.skip(f"SCHED_FIFO refused here: {' '.join(desc)}")
    assert (inside_ok, restored) == ("True", "True")
    assert " ".join(desc).startswith("SCHED_FIFO" + (", mlockall" if locked == "True" else ""))
