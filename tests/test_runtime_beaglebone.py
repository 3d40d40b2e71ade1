"""The beaglebone backend against a fake sysfs tree in a temp dir (real files, real I/O): exact
file contents, the order of the writes (watched with the kernel's inotify), the counter's wrap
across 2**32, the stale-byte regression, and the kernel's errors mapped to faults."""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import os
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from stages.runtime import HardwareError
from stages.runtime.backends.beaglebone import BeagleBoneConfig, beaglebone_backend
from stages.runtime.backends.faketree import make_fake_tree, make_pwm_channel
from stages.runtime.backends.sysfs import SysfsAttr, kernel_error

PWM = "sys/class/pwm/pwmchip4/pwm0"
COUNT = "sys/bus/counter/devices/counter0/count0"


class Inotify:
    """The order in which files of some folders were modified (IN_MODIFY), from the kernel."""

    IN_MODIFY = 0x2

    def __init__(self, *dirs: Path) -> None:
        self.libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        self.fd = self.libc.inotify_init1(os.O_NONBLOCK)
        assert self.fd >= 0
        self.wd = {}
        for d in dirs:
            wd = self.libc.inotify_add_watch(self.fd, str(d).encode(), self.IN_MODIFY)
            assert wd >= 0
            self.wd[wd] = d

    def names(self) -> list[str]:
        out: list[str] = []
        try:
            data = os.read(self.fd, 65536)
        except BlockingIOError:
            return out
        i = 0
        while i < len(data):
            wd, mask, cookie, n = struct.unpack_from("iIII", data, i)
            name = data[i + 16:i + 16 + n].rstrip(b"\0").decode()
            i += 16 + n
            item = f"{self.wd[wd].name}/{name}"
            if not out or out[-1] != item:          # pwrite + ftruncate: one write, two events
                out.append(item)
        return out

    def close(self) -> None:
        os.close(self.fd)


def cfg(root: Path, **kw) -> BeagleBoneConfig:  # type: ignore[no-untyped-def]
    return BeagleBoneConfig(root=str(root), gpio="sysfs", **kw)


def test_setup_contents_and_write_order(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    pwm = root / PWM
    # a previous run left the channel enabled at another period and a high duty
    (pwm / "period").write_text("100000\n")
    (pwm / "duty_cycle").write_text("80000\n")
    (pwm / "enable").write_text("1\n")
    (pwm / "polarity").write_text("inversed\n")
    ino = Inotify(pwm, root / COUNT)
    be = beaglebone_backend(cfg(root))
    order = ino.names()
    ino.close()
    pwm_order = [n for n in order if n.startswith("pwm0/")]
    assert pwm_order == ["pwm0/duty_cycle", "pwm0/enable", "pwm0/period", "pwm0/polarity",
                         "pwm0/enable"]        # duty 0 first, enable last
    assert [n for n in order if n.startswith("count0/")] == [
        "count0/function", "count0/ceiling", "count0/enable"]
    assert (pwm / "period").read_text() == "50000\n"     # 20 kHz
    assert (pwm / "duty_cycle").read_text() == "0\n"
    assert (pwm / "polarity").read_text() == "normal\n"
    assert (pwm / "enable").read_text() == "1\n"
    assert (root / COUNT / "function").read_text() == "quadrature x4\n"
    assert (root / COUNT / "ceiling").read_text() == "4294967295\n"
    assert (root / COUNT / "enable").read_text() == "1\n"
    # direction pins and duty: forward, then reverse with the duty at zero in between
    gpio = root / "sys/class/gpio"
    ino = Inotify(pwm, gpio / "gpio48", gpio / "gpio49")
    be.drive.enable()
    be.drive.set_voltage(12.0)
    assert (pwm / "duty_cycle").read_text() == "25000\n"
    assert ((gpio / "gpio48/value").read_text(), (gpio / "gpio49/value").read_text()) == \
        ("1\n", "0\n")
    assert ino.names() == ["gpio48/value", "gpio49/value", "pwm0/duty_cycle"]   # pins first
    be.drive.set_voltage(-6.0)
    assert (pwm / "duty_cycle").read_text() == "12500\n"
    assert ((gpio / "gpio48/value").read_text(), (gpio / "gpio49/value").read_text()) == \
        ("0\n", "1\n")
    # reversing: the duty is written (to 0) before the pins change, then the new duty
    assert ino.names() == ["pwm0/duty_cycle", "gpio48/value", "gpio49/value",
                           "pwm0/duty_cycle"]
    be.drive.set_voltage(-100.0)                          # clipped: never above the period
    assert (pwm / "duty_cycle").read_text() == "50000\n"
    assert ino.names() == ["pwm0/duty_cycle"]
    ino.close()
    be.close()
    assert (pwm / "duty_cycle").read_text() == "0\n"
    assert ((gpio / "gpio48/value").read_text(), (gpio / "gpio49/value").read_text()) == \
        ("0\n", "0\n")


def test_chip_found_by_device_path_not_number(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path, chip=7)
    be = beaglebone_backend(cfg(root))
    assert be.drive.pwm.chip.name == "pwmchip7"           # type: ignore[attr-defined]
    be.close()
    with pytest.raises(HardwareError, match=r"no PWM chip with device '48300200.pwm'.*found: "
                                            r".*48302200.pwm/pwm/pwmchip7"):
        beaglebone_backend(cfg(root, pwm_device="48300200.pwm"))


def test_export_when_the_channel_is_missing(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path, exported=False)
    chip = (root / "sys/class/pwm/pwmchip4").resolve()

    def kernel() -> None:                                 # creates pwm0 once export is written
        for _ in range(2000):
            if (chip / "export").read_text().strip() == "0":
                make_pwm_channel(chip, 0)
                return
            time.sleep(0.005)

    th = threading.Thread(target=kernel)
    th.start()
    be = beaglebone_backend(cfg(root))
    th.join()
    assert (chip / "export").read_text() == "0\n"
    assert (chip / "pwm0/period").read_text() == "50000\n"
    be.close()


def test_counter_wraps_across_2_pow_32(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path, count=2 ** 32 - 700)
    be = beaglebone_backend(cfg(root))
    count = root / COUNT / "count"
    seen = []
    # the carriage moves +300 counts per tick, across the wrap, then back again
    raws = [(2 ** 32 - 700 + 300 * k) % 2 ** 32 for k in range(6)] + \
        [(2 ** 32 - 700 + 300 * (5 - k)) % 2 ** 32 for k in range(1, 6)]
    for raw in raws:
        count.write_text(f"{raw}\n")
        seen.append(be.encoder.read())
        time.sleep(1e-3)
    assert [r.counts for r in seen] == [0, 300, 600, 900, 1200, 1500, 1200, 900, 600, 300, 0]
    assert all(r.fault is None for r in seen)
    assert raws[3] < 2 ** 31 < raws[2]                      # the wrap happened in between
    # a jump the stage cannot make in one tick is flagged
    count.write_text(f"{(raws[-1] + 10 ** 6) % 2 ** 32}\n")
    r = be.encoder.read()
    assert r.fault is not None and "jumped +1000000 counts" in r.fault
    be.close()


def test_whole_value_writes_leave_no_stale_bytes(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    be = beaglebone_backend(cfg(root))
    duty = root / PWM / "duty_cycle"
    be.drive.enable()
    be.drive.set_duty(0.9)
    assert duty.read_text() == "45000\n"
    be.drive.set_duty(0.1)
    assert duty.read_text() == "5000\n"                     # not "5000\n\n" or "50000"
    be.drive.set_duty(0.0)
    assert duty.read_bytes() == b"0\n"
    be.close()


def test_driver_fault_pin_and_current_sense(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    be = beaglebone_backend(cfg(root, iio_device=0))
    assert be.drive.fault() is None
    (root / "sys/class/gpio/gpio60/value").write_text("0\n")
    assert "EN/DIAG pulled low" in (be.drive.fault() or "")
    # 2 A -> 0.28 V at CS -> 0.112 V after the 0.4 divider -> 254.9 LSB of 0.439453125 mV
    (root / "sys/bus/iio/devices/iio:device0/in_voltage0_raw").write_text("255\n")
    assert be.current is not None
    assert be.current.read() == pytest.approx(255 * 0.439453125e-3 / 0.4 / 0.14)
    be.close()


def test_kernel_errors_name_the_file_and_the_fix(tmp_path: Path) -> None:
    p = tmp_path / "duty_cycle"
    e = kernel_error(OSError(errno.EINVAL, "Invalid argument"), p, "60000")
    assert isinstance(e, HardwareError) and e.trigger == "io_error"
    assert f"writing '60000' to {p}" in str(e) and "duty_cycle must not exceed period" in str(e)
    e = kernel_error(OSError(errno.EBUSY, "busy"), tmp_path / "export", "0")
    assert "EBUSY" in str(e) and "unexport" in str(e)
    e = kernel_error(OSError(errno.EACCES, "denied"), p, "0")
    assert "permission denied (EACCES)" in str(e) and "udev rule" in str(e)
    # a missing file is a real ENOENT from the kernel
    with pytest.raises(HardwareError, match=r"no such file \(ENOENT\).*overlay"):
        SysfsAttr(tmp_path / "nope")


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to drop to an unprivileged user")
def test_permission_denied_from_the_kernel(tmp_path: Path) -> None:
    import shutil
    import tempfile
    top = Path(tempfile.mkdtemp(prefix="fake-sysfs-"))     # reachable by an unprivileged user
    request = top
    root = make_fake_tree(top)
    os.chmod(top, 0o755)
    for d, _, files in os.walk(root):
        os.chmod(d, 0o755)
        for f in files:
            os.chmod(os.path.join(d, f), 0o644)              # root-owned, read-only to others
    code = ("import os, sys\n"
            "from stages.runtime.backends.beaglebone import BeagleBoneConfig, "
            "beaglebone_backend\n"
            "from stages.runtime import HardwareError\n"
            "os.setgid(65534); os.setuid(65534)\n"
            f"try:\n    beaglebone_backend(BeagleBoneConfig(root={str(root)!r}, gpio='sysfs'))\n"
            "except HardwareError as e:\n    print(e); sys.exit(7)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    shutil.rmtree(request)
    assert proc.returncode == 7, proc.stderr
    assert "permission denied (EACCES)" in proc.stdout and "duty_cycle" in proc.stdout


def test_bad_configuration() -> None:
    from stages.runtime import RuntimeConfigError
    with pytest.raises(RuntimeConfigError, match="period_ns must be a positive integer"):
        BeagleBoneConfig(period_ns=0)
    with pytest.raises(RuntimeConfigError, match="unknown setting.*pwm_chip"):
        BeagleBoneConfig.from_mapping({"pwm_chip": 3})
