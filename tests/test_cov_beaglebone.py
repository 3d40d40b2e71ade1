"""The beaglebone backend's remaining failure paths, on fake sysfs trees in temp dirs (real
files): a PWM or counter driver that does not take the value written (read back differs), a
channel that never appears after its export, a counter found by its device path or not at all,
an unparsable count or ADC reading, a non-finite duty, braking with a pin that does not read
back, the ADC scale when the driver gives none, the e-stop line, and the braking safe action."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from stages.runtime import HardwareError, RuntimeConfigError
from stages.runtime.backends.beaglebone import (BeagleBoneConfig, Counter, IIOCurrent,
                                                PWMChannel, beaglebone_backend)
from stages.runtime.backends.faketree import make_fake_tree
from stages.runtime.backends.gpio import LineSpec
from stages.runtime.interfaces import MonotonicClock

PWM = "sys/class/pwm/pwmchip4/pwm0"
CNT = "sys/bus/counter/devices/counter0"
GPIO = "sys/class/gpio"


def cfg(root: Path, **kw) -> BeagleBoneConfig:  # type: ignore[no-untyped-def]
    return BeagleBoneConfig(root=str(root), gpio="sysfs", **kw)


@pytest.mark.parametrize("kw, message", [
    ({"gpio": "wiringpi"}, r"BeagleBoneConfig: gpio must be 'gpiod', 'sysfs' or 'memory', got "
                           r"'wiringpi'"),
    ({"safe_action": "reverse"}, r"BeagleBoneConfig: safe_action must be 'coast' or 'brake', "
                                 r"got 'reverse'"),
    ({"period_ns": True}, r"period_ns must be a positive integer \[ns\] \(50000 for 20 kHz\), "
                          r"got True"),
    ({"v_supply": 0.0}, r"counts_per_metre \[counts/m\], v_supply \[V\], divider \[-\] and "
                        r"sense_volts_per_amp \[V/A\] must be positive"),
    ({"divider": -0.4}, r"must be positive"),
])
def test_configuration_errors(kw: dict, message: str) -> None:
    with pytest.raises(RuntimeConfigError, match=message):
        BeagleBoneConfig(**kw)


def test_configuration_from_json_style_mapping() -> None:
    c = BeagleBoneConfig.from_mapping({"root": "/x", "gpio": "memory",
                                       "estop": {"chip": "gpiochip0", "offset": 7, "number": 7}})
    assert c.estop == LineSpec("gpiochip0", 7, 7) and c.path("sys", "a") == Path("/x/sys/a")
    assert BeagleBoneConfig.from_mapping(json.loads(c.to_json())) == c


def test_a_pwm_that_does_not_take_the_period(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    period = root / PWM / "period"
    os.unlink(period)
    os.symlink("/dev/null", period)          # takes every write, reads back nothing
    with pytest.raises(HardwareError, match=rf"{period}: reads back '' after writing 50000; "
                                            r"the PWM cannot make this period"):
        PWMChannel(cfg(root))


def test_a_channel_without_polarity_is_set_up_and_pwm_dash_names_are_found(
        tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path, exported=False)
    chip = (root / "sys/class/pwm/pwmchip4").resolve()
    ch = chip / "pwm-4:0"                    # the newer kernels' channel folder name
    for name, value in (("period", "0"), ("duty_cycle", "0"), ("enable", "0")):
        ch.mkdir(exist_ok=True)
        (ch / name).write_text(value + "\n")
    pwm = PWMChannel(cfg(root))
    assert pwm.dir.name == "pwm-4:0" and (ch / "period").read_text() == "50000\n"
    assert (ch / "enable").read_text() == "1\n" and not (ch / "polarity").exists()
    pwm.set(70000)                           # clipped to the period
    assert (ch / "duty_cycle").read_text() == "50000\n"
    pwm.close()
    # the guard's view: no set-up, the period read from the channel
    (ch / "period").write_text("40000\n")
    assert PWMChannel(cfg(root), setup=False).period == 40000


def test_counter_found_by_device_path_or_named_in_the_error(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    real = root / "sys/devices/platform/ocp/48304000.epwmss/48304180.counter/counter0"
    real.parent.mkdir(parents=True)
    os.rename(root / CNT, real)
    os.symlink(os.path.relpath(real, root / CNT.rsplit("/", 1)[0]), root / CNT)
    c = Counter(cfg(root, counter="48304180.counter"), MonotonicClock(0.0))
    assert c.dir == root / CNT / "count0" and c.read().counts == 0
    c.close()
    with pytest.raises(HardwareError, match=rf"no counter '48300180.counter' under "
                                            rf"{root}/sys/bus/counter/devices; load the eQEP "
                                            r"overlay \(config-pin P8_11 qep, P8_12 qep\) or set "
                                            r"counter") as ei:
        Counter(cfg(root, counter="48300180.counter"), MonotonicClock(0.0))
    assert ei.value.trigger == "encoder"


def test_a_counter_that_refuses_x4_or_gives_garbage(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    function = root / CNT / "count0/function"
    os.unlink(function)
    os.symlink("/dev/null", function)
    with pytest.raises(HardwareError, match=rf"{function}: reads back '' after writing "
                                            r"'quadrature x4'; the counter driver does not "
                                            r"support it"):
        Counter(cfg(root), MonotonicClock(0.0))
    root = make_fake_tree(tmp_path / "b")
    os.unlink(root / CNT / "count0/enable")  # older drivers have no enable: counting anyway
    c = Counter(cfg(root), MonotonicClock(0.0))
    (root / CNT / "count0/count").write_text("garbage\n")
    with pytest.raises(HardwareError, match=r"count: 'garbage' is not a count") as ei:
        c.read()
    assert ei.value.trigger == "encoder"
    c.close()


def test_current_sense_without_a_scale_and_with_a_bad_reading(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    dev = root / "sys/bus/iio/devices/iio:device0"
    os.unlink(dev / "in_voltage_scale")      # the configured 1.8 V / 4095 per LSB
    cur = IIOCurrent(cfg(root, iio_device=0))
    (dev / "in_voltage0_raw").write_text("4095\n")
    assert cur.read() == pytest.approx(1.8 / 0.4 / 0.14, rel=1e-12)   # full scale: 32.1 A
    (dev / "in_voltage0_raw").write_text("\n")
    with pytest.raises(HardwareError, match=r"in_voltage0_raw: '' is not an ADC reading"):
        cur.read()


class StuckHigh:
    """An INA line whose driver transistor failed: it reads 1 whatever is written."""

    def get(self) -> int:
        return 1

    def set(self, value: int) -> None:
        pass

    def close(self) -> None:
        pass


def test_non_finite_duty_brake_readback_estop_and_braking_close(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path, gpios=(48, 49, 60, 7))
    (root / GPIO / "gpio7/value").write_text("1\n")           # e-stop released (active low)
    be = beaglebone_backend(cfg(root, estop=LineSpec("gpiochip0", 7, 7), safe_action="brake"))
    assert be.estop is not None and not be.estop.pressed()
    (root / GPIO / "gpio7/value").write_text("0\n")           # pressed, or a broken wire
    assert be.estop.pressed()
    be.drive.enable()
    with pytest.raises(HardwareError, match=r"VNH5019: duty nan is not finite") as ei:
        be.drive.set_duty(math.nan)
    assert ei.value.trigger == "exception"
    be.drive.set_duty(0.0)                                    # zero: pins untouched
    assert (root / GPIO / "gpio48/value").read_text() == "0\n"
    be.drive.brake()                                          # pins 0/0, then PWM high
    assert (root / PWM / "duty_cycle").read_text() == "50000\n"
    drive = be.drive
    real_ina, drive.ina = drive.ina, StuckHigh()              # type: ignore[attr-defined]
    with pytest.raises(HardwareError, match=r"VNH5019: INA/INB do not read back 0/0; not "
                                            r"braking"):
        drive.brake()
    assert (root / PWM / "duty_cycle").read_text() == "0\n"   # left coasting, not shorted
    drive.ina = real_ina                                      # type: ignore[attr-defined]
    be.close()                                                # safe action: brake
    assert (root / PWM / "duty_cycle").read_text() == "0\n"   # then closed: coast
