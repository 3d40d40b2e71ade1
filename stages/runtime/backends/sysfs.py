"""Attribute files of Linux sysfs: whole-value writes from offset 0, kernel errors as faults.

Every write replaces the whole value: ``pwrite`` at offset 0, then ``ftruncate`` to the value's
length, so a shorter value written over a longer one never leaves stale bytes behind (on a
regular file, as in a test tree; on sysfs the truncation is what ``echo`` does too, and is
ignored). Reads are ``pread`` from offset 0. The descriptor stays open, so a 1 kHz loop costs
one system call per write.

The kernel's refusals become :class:`~stages.runtime.errors.HardwareError` with a message that
names the file, the value and the fix (:func:`kernel_error`).

Examples
--------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "duty_cycle"
>>> _ = p.write_text("0\\n")
>>> a = SysfsAttr(p)
>>> a.write("25000"); a.write("0"); p.read_text()     # no stale "5000" left behind
'0\\n'
>>> a.read()
'0'
>>> a.close()
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from ..errors import HardwareError

__all__ = ["SysfsAttr", "kernel_error"]

_HINTS = {
    "duty_cycle": "duty_cycle must not exceed period [ns]; write duty_cycle 0 before lowering "
                  "period",
    "period": "the PWM cannot produce this period [ns] (or duty_cycle is above it: write "
              "duty_cycle 0 first)",
    "polarity": "polarity is 'normal' or 'inversed' and can only change while enable is 0",
    "enable": "set period and duty_cycle before enable 1",
    "export": "the channel number is out of range for this pwmchip (see its npwm file)",
    "function": "this counter does not offer the function; see function_available",
    "ceiling": "the ceiling must fit the counter (4294967295 for 32 bits)",
}


def kernel_error(exc: OSError, path: str | os.PathLike[str], value: str | None = None,
                 trigger: str = "io_error") -> HardwareError:
    """The :class:`HardwareError` of an ``OSError`` on a sysfs file, with the fix.

    Examples
    --------
    >>> e = kernel_error(OSError(errno.EBUSY, "Device or resource busy"), "/sys/x/export", "0")
    >>> "EBUSY" in str(e) and "unexport" in str(e)
    True
    """
    p = str(path)
    name = Path(p).name
    what = f"writing {value!r} to {p}" if value is not None else f"reading {p}"
    code = exc.errno
    if code == errno.EINVAL:
        fix = _HINTS.get(name, "the driver rejects this value")
        return HardwareError(f"{what}: the kernel rejected the value (EINVAL): {fix}", trigger)
    if code == errno.EBUSY:
        return HardwareError(f"{what}: device or resource busy (EBUSY): the channel is already "
                             "exported or used by another driver or process; unexport it "
                             "(echo N > .../unexport) or free the pin in the device tree",
                             trigger)
    if code in (errno.EACCES, errno.EPERM):
        return HardwareError(f"{what}: permission denied ({errno.errorcode[code]}): run as a "
                             "member of the group owning the file (the udev rule in "
                             "docs/runtime.md) or as root", trigger)
    if code == errno.ENOENT:
        return HardwareError(f"{what}: no such file (ENOENT): wrong chip or channel, or the "
                             "device-tree overlay is not loaded (config-pin, "
                             "docs/runtime.md)", trigger)
    if code == errno.ENODEV:
        return HardwareError(f"{what}: no such device (ENODEV): the driver went away", trigger)
    name_err = errno.errorcode.get(code or 0, str(code))
    return HardwareError(f"{what}: {exc.strerror or exc} ({name_err})", trigger)


class SysfsAttr:
    """One sysfs attribute kept open for reading and writing.

    Parameters
    ----------
    path : path-like
    writable : bool
        Open read-write (default) or read-only.
    trigger : str
        Safety trigger of its errors (``"io_error"``, ``"encoder"``, ...).
    """

    def __init__(self, path: str | os.PathLike[str], writable: bool = True,
                 trigger: str = "io_error") -> None:
        self.path = Path(path)
        self.trigger = trigger
        try:
            self._fd: int | None = os.open(self.path, os.O_RDWR if writable else os.O_RDONLY)
        except OSError as exc:
            if writable and exc.errno in (errno.EACCES, errno.EPERM):
                try:               # some attributes are write-only
                    self._fd = os.open(self.path, os.O_WRONLY)
                    return
                except OSError as exc2:
                    raise kernel_error(exc2, self.path, None, trigger) from None
            raise kernel_error(exc, self.path, None, trigger) from None

    def write(self, value: str) -> None:
        """Replace the whole value with ``value`` (a newline is appended, as ``echo`` does)."""
        if self._fd is None:
            raise HardwareError(f"{self.path}: written after close", self.trigger)
        data = (value + "\n").encode()
        try:
            os.pwrite(self._fd, data, 0)
        except OSError as exc:
            raise kernel_error(exc, self.path, value, self.trigger) from None
        try:
            os.ftruncate(self._fd, len(data))
        except OSError:
            pass                       # sysfs attributes have no length to truncate

    def read(self) -> str:
        """The current value, stripped."""
        if self._fd is None:
            raise HardwareError(f"{self.path}: read after close", self.trigger)
        try:
            return os.pread(self._fd, 4096, 0).decode(errors="replace").strip()
        except OSError as exc:
            raise kernel_error(exc, self.path, None, self.trigger) from None

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def write_once(path: str | os.PathLike[str], value: str, trigger: str = "io_error") -> None:
    """Open, write the whole value, close (for one-off writes such as ``export``)."""
    a = SysfsAttr(path, trigger=trigger)
    try:
        a.write(value)
    finally:
        a.close()
