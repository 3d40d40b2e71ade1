"""The ``beaglebone`` backend: a VNH5019 H-bridge and a quadrature encoder through Linux sysfs.

Every path is under a configurable ``root`` (``/`` on the board, a temp dir in the tests):

* PWM: ``sys/class/pwm/pwmchipN``, found by its *device path* (e.g. ``48302200.pwm`` for
  EHRPWM1 on the AM335x), not by its number (which changes with the boot order). Set-up order:
  ``export`` (when the channel is not there yet), ``duty_cycle`` 0 (never above any period),
  ``enable`` 0 if it was on (polarity only changes while disabled), ``period`` 50000 ns (20 kHz),
  ``polarity`` ``normal``, ``enable`` 1 *last*. At run time only ``duty_cycle`` is written
  (``0 <= duty_cycle <= period``).
* encoder: the Linux counter subsystem, ``sys/bus/counter/devices/counterX/count0``:
  ``function`` = ``quadrature x4`` and ``ceiling`` = 4294967295, both read back, ``enable`` 1;
  ``count`` is unsigned 32-bit and wraps: modular differences are accumulated into an unbounded
  position (:class:`~stages.runtime.interfaces.WrapCounter`), and a per-tick move larger than
  the machine can make is flagged as an encoder fault.
* VNH5019 direction pins (libgpiod, or sysfs files): INA/INB = 1/0 forward, 0/1 reverse, 0/0
  brake to ground (PWM low: coast), 1/1 brake to supply; the duty goes to 0 before the
  direction pins change; EN/DIAG is read as the fault input (the chip pulls it low on
  over-temperature, short or under-voltage).
* current sense (optional): IIO ``sys/bus/iio/devices/iio:deviceN/in_voltageM_raw``, the
  VNH5019's CS output (about 0.14 V/A) through a divider into the 1.8 V ADC.

Examples
--------
>>> import tempfile
>>> from stages.runtime.backends.faketree import make_fake_tree
>>> root = make_fake_tree(tempfile.mkdtemp())
>>> be = beaglebone_backend(BeagleBoneConfig(root=str(root), gpio="sysfs"))
>>> be.drive.enable(); be.drive.set_voltage(12.0)
>>> (root / "sys/class/pwm/pwmchip4/pwm0/duty_cycle").read_text()
'25000\\n'
>>> be.close()
>>> (root / "sys/class/pwm/pwmchip4/pwm0/duty_cycle").read_text()
'0\\n'
"""

from __future__ import annotations

import glob
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ...params import CALIBRATED
from ..errors import HardwareError, RuntimeConfigError
from ..interfaces import Backend, EncoderReading, MonotonicClock, WrapCounter, WrapState
from ..safety import SafeAction
from .gpio import LineSpec, open_line
from .sysfs import SysfsAttr, write_once

__all__ = ["BeagleBoneConfig", "PWMChannel", "Counter", "VNH5019", "IIOCurrent",
           "beaglebone_backend", "beaglebone_safe_state", "find_pwm_chip"]

CEILING = 4294967295


@dataclass(frozen=True)
class BeagleBoneConfig:
    """Where the stage is wired on the board (defaults: docs/runtime.md's wiring).

    Parameters
    ----------
    root : str
        Prefix of every path (``"/"`` on the board).
    pwm_device : str
        Device path component of the PWM chip (``48302200.pwm``: EHRPWM1, P9_14).
    pwm_channel : int
        Channel on the chip (0: ``A`` output).
    period_ns : int
        PWM period [ns] (50000: 20 kHz).
    counter : str
        Counter device: ``counterX`` or a device-path component (``48304180.counter``).
    counts_per_metre : float
        Encoder scaling [counts/m] (2.1e7: 21,000 counts per mm).
    max_jump : int
        Largest plausible move per tick [counts] (2000 = 95 mm/s at 1 kHz).
    gpio : str
        ``"gpiod"`` (libgpiod), ``"sysfs"`` (legacy files under ``root``) or ``"memory"``.
    ina, inb, en_diag : LineSpec
        VNH5019 INA, INB and EN/DIAG.
    estop : LineSpec or None
        An active-low e-stop input (a broken wire reads as pressed).
    iio_device, iio_channel : int or None
        IIO ADC of the current sense (``None``: no current sense).
    sense_volts_per_amp : float
        VNH5019 CS scale [V/A] (0.14).
    divider : float
        ADC volts per CS volt of the divider [-] (0.4: 4.2 V at 30 A -> 1.68 V).
    adc_volts_per_lsb : float
        Used when the IIO device has no ``in_voltage_scale`` [V] (1.8 V / 4095).
    v_supply : float
        Bridge supply [V].
    safe_action : str
        ``"coast"`` or ``"brake"``.
    """

    root: str = "/"
    pwm_device: str = "48302200.pwm"
    pwm_channel: int = 0
    period_ns: int = 50000
    counter: str = "counter0"
    counts_per_metre: float = 2.1e7
    max_jump: int = 2000
    gpio: str = "gpiod"
    ina: LineSpec = LineSpec("gpiochip1", 16, 48)      # P9_15, GPIO1_16
    inb: LineSpec = LineSpec("gpiochip1", 17, 49)      # P9_23, GPIO1_17
    en_diag: LineSpec = LineSpec("gpiochip1", 28, 60)  # P9_12, GPIO1_28
    estop: LineSpec | None = None
    iio_device: int | None = None
    iio_channel: int = 0
    sense_volts_per_amp: float = 0.14
    divider: float = 0.4
    adc_volts_per_lsb: float = 1.8 / 4095
    v_supply: float = field(default_factory=lambda: float(CALIBRATED.V_supply))
    safe_action: str = "coast"

    def __post_init__(self) -> None:
        if isinstance(self.period_ns, bool) or not isinstance(self.period_ns, int) \
                or self.period_ns <= 0:
            raise RuntimeConfigError(f"BeagleBoneConfig: period_ns must be a positive integer "
                                     f"[ns] (50000 for 20 kHz), got {self.period_ns!r}")
        if self.gpio not in ("gpiod", "sysfs", "memory"):
            raise RuntimeConfigError(f"BeagleBoneConfig: gpio must be 'gpiod', 'sysfs' or "
                                     f"'memory', got {self.gpio!r}")
        if self.safe_action not in ("coast", "brake"):
            raise RuntimeConfigError(f"BeagleBoneConfig: safe_action must be 'coast' or "
                                     f"'brake', got {self.safe_action!r}")
        if not (self.counts_per_metre > 0 and self.v_supply > 0 and self.divider > 0
                and self.sense_volts_per_amp > 0):
            raise RuntimeConfigError("BeagleBoneConfig: counts_per_metre [counts/m], v_supply "
                                     "[V], divider [-] and sense_volts_per_amp [V/A] must be "
                                     "positive")

    def path(self, *parts: str) -> Path:
        return Path(self.root).joinpath(*parts)

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "BeagleBoneConfig":
        """From a JSON-style mapping (line specs as ``{"chip", "offset", "number"}``)."""
        known = set(cls.__dataclass_fields__)
        bad = sorted(set(data) - known)
        if bad:
            raise RuntimeConfigError(f"BeagleBoneConfig: unknown setting(s) {', '.join(bad)}; "
                                     f"known: {', '.join(sorted(known))}")
        kw = dict(data)
        for k in ("ina", "inb", "en_diag", "estop"):
            if isinstance(kw.get(k), Mapping):
                kw[k] = LineSpec(**kw[k])
        return cls(**kw)


def find_pwm_chip(root: Path, device: str) -> Path:
    """The ``pwmchipN`` folder whose device path contains ``device``."""
    found = []
    for chip in sorted(glob.glob(str(root / "sys/class/pwm/pwmchip*"))):
        real = os.path.realpath(chip)
        found.append(real)
        if device in Path(real).parts or any(device in part for part in Path(real).parts):
            return Path(chip)
    raise HardwareError(f"no PWM chip with device {device!r} under {root}/sys/class/pwm (found: "
                        f"{', '.join(found) or 'none'}); load the PWM overlay (config-pin "
                        f"P9_14 pwm) or set pwm_device to one of the paths found")


class PWMChannel:
    """One sysfs PWM channel, set up in the safe order; ``set(ns)`` writes the duty only."""

    def __init__(self, config: BeagleBoneConfig, *, setup: bool = True) -> None:
        self.config = config
        self.chip = find_pwm_chip(Path(config.root), config.pwm_device)
        self.period = config.period_ns
        ch = config.pwm_channel
        base = self._channel_dir()
        if base is None:
            write_once(self.chip / "export", str(ch))
            deadline = time.monotonic() + 5.0           # udev creates the folder
            while (base := self._channel_dir()) is None and time.monotonic() < deadline:
                time.sleep(0.005)
            if base is None:
                raise HardwareError(f"{self.chip}/export: channel {ch} did not appear after the "
                                    "export; check the chip's npwm")
            # the folder can show up before its attributes are usable (udev still creating or
            # chmod-ing them): wait for them too, within the same deadline
            attrs = [base / a for a in ("period", "duty_cycle", "enable")]
            while not all(a.exists() for a in attrs) and time.monotonic() < deadline:
                time.sleep(0.005)
        self.dir = base
        self.duty_attr = SysfsAttr(base / "duty_cycle")
        self.duty = -1
        if setup:
            self._setup()
        else:
            self.period = int(SysfsAttr(base / "period", writable=False).read() or 0) \
                or config.period_ns

    def _channel_dir(self) -> Path | None:
        ch = self.config.pwm_channel
        n = self.chip.name[len("pwmchip"):]
        for name in (f"pwm{ch}", f"pwm-{n}:{ch}"):
            if (self.chip / name).is_dir():
                return self.chip / name
        return None

    def _setup(self) -> None:
        enable = SysfsAttr(self.dir / "enable")
        try:
            self.set(0)
            if enable.read() == "1":
                enable.write("0")
            period = SysfsAttr(self.dir / "period")
            period.write(str(self.period))
            if period.read() != str(self.period):
                raise HardwareError(f"{self.dir / 'period'}: reads back {period.read()!r} after "
                                    f"writing {self.period}; the PWM cannot make this period")
            period.close()
            pol = self.dir / "polarity"
            if pol.exists():
                write_once(pol, "normal")
            enable.write("1")
        finally:
            enable.close()

    def set(self, duty_ns: int) -> None:
        """Write ``duty_cycle`` [ns] (clipped to ``0..period``; unchanged values not rewritten)."""
        d = min(max(int(duty_ns), 0), self.period)
        if d != self.duty:
            self.duty_attr.write(str(d))
            self.duty = d

    def close(self) -> None:
        self.duty_attr.close()


class Counter:
    """The quadrature counter (``count0``), set to x4 with the full 32-bit ceiling."""

    def __init__(self, config: BeagleBoneConfig, clock: MonotonicClock) -> None:
        self.config = config
        self.clock = clock
        self.dir = self._find() / "count0"
        for name, value in (("function", "quadrature x4"), ("ceiling", str(CEILING))):
            a = SysfsAttr(self.dir / name, trigger="encoder")
            try:
                a.write(value)
                back = a.read()
            finally:
                a.close()
            if back != value:
                raise HardwareError(f"{self.dir / name}: reads back {back!r} after writing "
                                    f"{value!r}; the counter driver does not support it",
                                    "encoder")
        en = self.dir / "enable"
        if en.exists():
            write_once(en, "1", trigger="encoder")
        self.count_attr = SysfsAttr(self.dir / "count", writable=False, trigger="encoder")
        self.wrap = WrapCounter(32, config.max_jump)
        self.state: WrapState | None = None
        self.t_last = 0.0

    def _find(self) -> Path:
        base = self.config.path("sys/bus/counter/devices")
        direct = base / self.config.counter
        if direct.is_dir():
            return direct
        for dev in sorted(glob.glob(str(base / "counter*"))):
            if self.config.counter in os.path.realpath(dev):
                return Path(dev)
        raise HardwareError(f"no counter {self.config.counter!r} under {base}; load the eQEP "
                            "overlay (config-pin P8_11 qep, P8_12 qep) or set counter",
                            "encoder")

    def raw(self) -> int:
        text = self.count_attr.read()
        try:
            return int(text.split()[0])
        except (ValueError, IndexError):
            raise HardwareError(f"{self.dir / 'count'}: {text!r} is not a count", "encoder") \
                from None

    def read(self) -> EncoderReading:
        t = self.clock.now()
        raw = self.raw()
        if self.state is None:
            self.state, self.t_last = self.wrap.start(raw), t
            return EncoderReading(t, 0)
        ticks = max(1, int(round((t - self.t_last) / 1e-3)))
        before = self.state.counts
        counts, jump, self.state = self.wrap.update(self.state, raw, ticks)
        self.t_last = t
        return EncoderReading(t, counts, f"encoder jumped {counts - before:+d} counts in "
                              f"{ticks} tick(s) (limit {self.wrap.max_jump} per tick)"
                              if jump else None)

    def close(self) -> None:
        self.count_attr.close()


class VNH5019:
    """The H-bridge: PWM duty plus the INA/INB direction pins and the EN/DIAG fault input."""

    def __init__(self, config: BeagleBoneConfig, pwm: PWMChannel) -> None:
        self.config = config
        self.v_supply = config.v_supply
        self.pwm = pwm
        root = config.root
        self.ina = open_line(config.ina, config.gpio, root, output=True, initial=0)
        self.inb = open_line(config.inb, config.gpio, root, output=True, initial=0)
        self.diag = open_line(config.en_diag, config.gpio, root, output=False)
        self.direction = 0          # +1 forward, -1 reverse, 0 brake/coast pins (0/0)
        self.enabled = False

    def _pins(self, a: int, b: int) -> None:
        self.ina.set(a)
        self.inb.set(b)

    def enable(self) -> None:
        self.enabled = True

    def set_duty(self, duty: float) -> None:
        if not math.isfinite(duty):
            raise HardwareError(f"VNH5019: duty {duty!r} is not finite", "exception")
        d = min(max(duty, -1.0), 1.0) if self.enabled else 0.0
        want = (d > 0) - (d < 0)
        if want != self.direction and want != 0:
            self.pwm.set(0)                         # zero duty before reversing
            self._pins(1, 0) if want > 0 else self._pins(0, 1)
            self.direction = want
        self.pwm.set(int(round(abs(d) * self.pwm.period)))

    def set_voltage(self, volts: float) -> None:
        self.set_duty(volts / self.v_supply)

    def coast(self) -> None:
        self.pwm.set(0)
        self._pins(0, 0)
        self.direction = 0

    def brake(self) -> None:
        self.coast()                                # pins 0/0 first, read back ...
        if self.ina.get() or self.inb.get():
            raise HardwareError("VNH5019: INA/INB do not read back 0/0; not braking", "io_error")
        self.pwm.set(self.pwm.period)               # ... then PWM high: low sides short the motor

    def fault(self) -> str | None:
        if self.diag.get() == 0:
            return ("VNH5019 EN/DIAG pulled low (over-temperature, short or under-voltage); "
                    "find the cause, then power-cycle or re-enable the driver")
        return None

    def close(self) -> None:
        try:
            self.coast()
        finally:
            for line in (self.ina, self.inb, self.diag):
                line.close()
            self.pwm.close()


class IIOCurrent:
    """The VNH5019 CS output through a divider into an IIO ADC channel [A]."""

    def __init__(self, config: BeagleBoneConfig) -> None:
        assert config.iio_device is not None
        base = config.path("sys/bus/iio/devices", f"iio:device{config.iio_device}")
        self.raw_attr = SysfsAttr(base / f"in_voltage{config.iio_channel}_raw", writable=False)
        scale = base / "in_voltage_scale"
        lsb = config.adc_volts_per_lsb
        if scale.exists():
            lsb = float(SysfsAttr(scale, writable=False).read()) * 1e-3   # mV per LSB
        self.amps_per_lsb = lsb / config.divider / config.sense_volts_per_amp

    def read(self) -> float:
        text = self.raw_attr.read()
        try:
            return int(text.split()[0]) * self.amps_per_lsb
        except (ValueError, IndexError):
            raise HardwareError(f"{self.raw_attr.path}: {text!r} is not an ADC reading") \
                from None


class _EStop:
    def __init__(self, line: Any) -> None:
        self.line = line

    def pressed(self) -> bool:
        return self.line.get() == 0


def beaglebone_backend(config: BeagleBoneConfig | None = None, *, homed: bool = False,
                       spin: float = 100e-6) -> Backend:
    """Open the board's PWM, counter, GPIO and (optional) IIO current sense.

    Parameters
    ----------
    config : BeagleBoneConfig
    homed : bool
        True when the encoder's zero is the machine's home (soft limits apply).
    spin : float
        Busy-wait before each deadline [s].

    Raises
    ------
    HardwareError
        A file is missing or the kernel refuses a value; the message names the file and the fix.
    """
    config = BeagleBoneConfig() if config is None else config
    clock = MonotonicClock(spin)
    pwm = PWMChannel(config)
    drive = VNH5019(config, pwm)
    enc = Counter(config, clock)
    cur = IIOCurrent(config) if config.iio_device is not None else None
    estop = _EStop(open_line(config.estop, config.gpio, config.root, output=False)) \
        if config.estop is not None else None

    def close() -> None:
        try:
            if config.safe_action == SafeAction.BRAKE.value:
                drive.brake()
        finally:
            drive.close()
            enc.close()

    return Backend("beaglebone", drive, enc, clock, config.counts_per_metre, cur, estop, homed,
                   close)


def beaglebone_safe_state(config: BeagleBoneConfig) -> str:
    """Force the outputs safe from a fresh process (the guard): duty 0, INA = INB = 0.

    Returns ``""`` on success, else what failed (each step is tried).
    """
    problems = []
    try:
        pwm = PWMChannel(config, setup=False)
        pwm.set(0)
        pwm.duty_attr.write("0")
        pwm.close()
    except Exception as exc:         # noqa: BLE001 - try the pins anyway
        problems.append(f"PWM: {exc}")
    for name in ("ina", "inb"):
        try:
            line = open_line(getattr(config, name), config.gpio, config.root, output=True,
                             initial=0)
            line.set(0)
            line.close()
        except Exception as exc:     # noqa: BLE001
            problems.append(f"{name.upper()}: {exc}")
    return "; ".join(problems)
