"""A fake BeagleBone sysfs tree in a folder: the files the ``beaglebone`` backend touches.

For tests and demos without the board (real files, real I/O). The layout follows the kernel's:
the PWM chip's class entry is a symlink into ``sys/devices``, so it is found by device path::

    sys/devices/platform/ocp/48302000.epwmss/48302200.pwm/pwm/pwmchip4/{export,unexport,npwm}
    sys/class/pwm/pwmchip4 -> ../../devices/platform/ocp/48302000.epwmss/48302200.pwm/pwm/pwmchip4
    sys/bus/counter/devices/counter0/count0/{count,ceiling,function,enable}
    sys/class/gpio/gpio{48,49,60}/{value,direction}
    sys/bus/iio/devices/iio:device0/{in_voltage0_raw,in_voltage_scale}

Examples
--------
>>> import tempfile
>>> root = make_fake_tree(tempfile.mkdtemp(), exported=False)
>>> (root / "sys/class/pwm/pwmchip4/npwm").read_text()
'2\\n'
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["make_fake_tree", "PWM_DEVICE_DIR"]

#: Device path of EHRPWM1 on the AM335x.
PWM_DEVICE_DIR = "sys/devices/platform/ocp/48302000.epwmss/48302200.pwm/pwm"


def _put(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def make_pwm_channel(chip_dir: Path, channel: int) -> Path:
    """Create ``pwmX`` as the kernel does after ``export`` (period 0, disabled)."""
    ch = chip_dir / f"pwm{channel}"
    for name, value in (("period", "0"), ("duty_cycle", "0"), ("polarity", "normal"),
                        ("enable", "0")):
        _put(ch / name, value + "\n")
    return ch


def make_fake_tree(root: str | os.PathLike[str], *, chip: int = 4, exported: bool = True,
                   count: int = 0, iio: bool = True, gpios: tuple[int, ...] = (48, 49, 60)
                   ) -> Path:
    """Create the tree under ``root`` and return ``root`` as a Path.

    Parameters
    ----------
    chip : int
        Number of the PWM chip (the backend must not depend on it).
    exported : bool
        Whether ``pwm0`` already exists.
    count : int
        Initial raw counter value.
    iio : bool
        Add the ADC of the current sense.
    gpios : tuple of int
        Legacy GPIO numbers to create (INA 48, INB 49, EN/DIAG 60 read 1 = healthy).
    """
    r = Path(root)
    chip_dir = r / PWM_DEVICE_DIR / f"pwmchip{chip}"
    for name, value in (("export", ""), ("unexport", ""), ("npwm", "2\n")):
        _put(chip_dir / name, value)
    if exported:
        make_pwm_channel(chip_dir, 0)
    cls = r / "sys/class/pwm"
    cls.mkdir(parents=True, exist_ok=True)
    link = cls / f"pwmchip{chip}"
    if not link.exists():
        os.symlink(os.path.relpath(chip_dir, cls), link)
    cnt = r / "sys/bus/counter/devices/counter0/count0"
    for name, value in (("count", str(count)), ("ceiling", "65535"), ("function", "increase"),
                        ("enable", "0"),
                        ("function_available", "increase\ndecrease\npulse-direction\n"
                                               "quadrature x1 a\nquadrature x2 a\n"
                                               "quadrature x4")):
        _put(cnt / name, value + "\n")
    for g in gpios:
        _put(r / f"sys/class/gpio/gpio{g}/value", "1\n" if g == 60 else "0\n")
        _put(r / f"sys/class/gpio/gpio{g}/direction", "in\n" if g == 60 else "out\n")
    if iio:
        dev = r / "sys/bus/iio/devices/iio:device0"
        _put(dev / "in_voltage0_raw", "0\n")
        _put(dev / "in_voltage_scale", "0.439453125\n")
    return r
