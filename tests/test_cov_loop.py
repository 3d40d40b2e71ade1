"""The control loop's settings and its safe state: each malformed setting or controller map with
its message, the safe state falling back from braking to coasting when the bridge refuses to
brake, and a failure to reach any safe state reported (real backends on a fake sysfs tree)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from stages import PDController
from stages.runtime import LoopConfig, RuntimeConfigError, run_loop
from stages.runtime.backends.beaglebone import BeagleBoneConfig, beaglebone_backend
from stages.runtime.backends.faketree import make_fake_tree
from stages.runtime.backends.sim import SimConfig, sim_backend
from stages.runtime.loop import make_safe
from stages.runtime.safety import SafeAction

from test_cov_beaglebone import StuckHigh  # the same failed INA line (tests/ is on sys.path)

PWM = "sys/class/pwm/pwmchip4/pwm0"


@pytest.mark.parametrize("kw, message", [
    ({"dt": math.nan}, r"LoopConfig: dt must be a positive number \[s\], got nan"),
    ({"duration": "1"}, r"LoopConfig: duration must be a positive number \[s\], got '1'"),
    ({"supervisor_every": 0}, r"LoopConfig: supervisor_every must be a positive integer, got 0"),
    ({"log_chunk": True}, r"LoopConfig: log_chunk must be a positive integer, got True"),
    ({"progress_every": 2.5}, r"LoopConfig: progress_every must be a positive integer, got 2.5"),
    ({"initial_mode": "stop"}, r"LoopConfig: initial_mode must be 'stiff' or 'soft', got 'stop'"),
])
def test_loop_settings_errors(kw: dict, message: str) -> None:
    with pytest.raises(RuntimeConfigError, match=message):
        LoopConfig(**{"duration": 1.0, **kw})


@pytest.mark.parametrize("controllers, message", [
    ({"fast": PDController(kp=1.0, kd=0.0)}, r"run_loop: controllers are keyed 'stiff' and "
                                             r"'soft', got 'fast'"),
    ({"stiff": object()}, r"run_loop: controller 'stiff' does not follow the Controller "
                          r"protocol \(init\(\), step\(state, t, measurement, reference\), dt, "
                          r"v_max\)"),
    ({}, r"run_loop: give at least one controller \('stiff' or 'soft'\)"),
])
def test_controller_map_errors(controllers: dict, message: str) -> None:
    be = sim_backend(SimConfig(realtime=False))
    try:
        with pytest.raises(RuntimeConfigError, match=message):
            run_loop(be, controllers, lambda t: 0.0, LoopConfig(duration=0.01))
    finally:
        be.close()


def test_safe_state_falls_back_to_coasting_then_reports_failure(tmp_path: Path) -> None:
    root = make_fake_tree(tmp_path)
    be = beaglebone_backend(BeagleBoneConfig(root=str(root), gpio="sysfs"))
    duty = root / PWM / "duty_cycle"
    drive = be.drive
    drive.enable()
    drive.set_voltage(12.0)
    assert duty.read_text() == "25000\n"
    real_ina, drive.ina = drive.ina, StuckHigh()                 # type: ignore[attr-defined]
    assert make_safe(be, SafeAction.BRAKE) == ""                 # braking refused: coasting
    assert duty.read_text() == "0\n"
    drive.ina = real_ina                                         # type: ignore[attr-defined]
    assert make_safe(be, SafeAction.BRAKE) == ""                 # a healthy bridge brakes
    assert duty.read_text() == "50000\n"
    drive.pwm.close()                                            # type: ignore[attr-defined]
    assert make_safe(be, SafeAction.COAST) == (f"HardwareError: {duty}: written after close")
    drive.pwm.duty_attr = type(drive.pwm.duty_attr)(duty)        # type: ignore[attr-defined]
    be.close()
    assert duty.read_text() == "0\n"
