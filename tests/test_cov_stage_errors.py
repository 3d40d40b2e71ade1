"""The stage's building blocks refuse what they cannot use, each naming the setting, its unit and
the value: the serial protocol's framing (an oversized payload, resynchronisation on a lone
sync byte, a frame cut short), the PWM, walls and obstructions, the H-bridge and
``build_stage``, the mode switch and the homing sequence."""

from __future__ import annotations

import math

import pytest

from bondgraph import Input
from stages import CALIBRATED, HBridge, StageModelError, StageParameterError, StageSignalError
from stages.control import ModeSwitch, PDController
from stages.supervisor import Mode
from stages.control.homing import Homing
from stages.model import build_stage
from stages.obstruction import Obstruction, Wall
from stages.pwm import PWM, run_pwm
from stages.runtime.backends.protocol import (COMMAND, MAX_PAYLOAD, SYNC, FrameParser, encode,
                                              pack_command)


def test_protocol_framing_edges() -> None:
    with pytest.raises(ValueError, match=rf"payload of 33 bytes exceeds {MAX_PAYLOAD}"):
        encode(COMMAND, 1, b"x" * 33)
    frame = encode(COMMAND, 9, pack_command(-0.25, enable=True))
    p = FrameParser()
    assert p.feed(b"noise" + SYNC[:1]) == [] and bytes(p.buf) == SYNC[:1]   # kept: may be sync
    assert p.feed(frame[1:4]) == []                                 # header cut short: waits
    assert [f.seq for f in p.feed(frame[4:])] == [9] and p.bad_frames == 0
    # a length byte above the largest payload is a bad frame: one byte dropped, scan on
    assert p.feed(SYNC + bytes((COMMAND, 1, MAX_PAYLOAD + 1)) + frame) != []
    assert p.bad_frames == 1 and p.frames == 2
    assert p.feed(frame[:-3]) == [] and p.feed(frame[-3:])[0].seq == 9   # payload cut short


@pytest.mark.parametrize("make, message", [
    (lambda: PWM(frequency=0.0), r"PWM: frequency must be a positive number \[Hz\], got 0.0"),
    (lambda: PWM(v_supply=math.inf), r"PWM: v_supply must be a positive number \[V\], got inf"),
    (lambda: PWM(mode="bipolar"), r"PWM: mode must be a PWMMode \(BIPOLAR or UNIPOLAR\), got "
                                  r"'bipolar'"),
    (lambda: Wall(position=math.nan), r"Wall: position must be a finite number \[m\], got nan"),
    (lambda: Wall(position="near"), r"Wall: position must be a finite number \[m\], got 'near'"),
    (lambda: Wall(position=0.0, side=0), r"Wall: side must be \+1 \(blocks positive motion\) "
                                         r"or -1, got 0"),
    (lambda: Wall(position=0.0, t_on=2.0, t_off=1.0), r"Wall: t_off = 1.0 s must be after "
                                                      r"t_on = 2.0 s"),
])
def test_parameter_errors(make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageParameterError, match=message):
        make()


def test_pwm_signal_errors_and_the_mean_by_hand() -> None:
    pwm = PWM()
    with pytest.raises(StageSignalError, match=r"PWM.mean: t1 = 0.0 s must be after t0 = 0.0 s"):
        pwm.mean(6.0, 0.0, 0.0)
    assert pwm.mean(6.0, 0.0, 10 / pwm.frequency) == pytest.approx(6.0, rel=1e-12)
    assert pwm.mean(30.0, 0.0, 1 / pwm.frequency) == pytest.approx(24.0, rel=1e-12)  # saturated
    model = build_stage()
    with pytest.raises(StageSignalError, match=r"run_pwm: steps_per_period must be an integer "
                                               r">= 2, got 1"):
        run_pwm(model, 6.0, 1e-3, steps_per_period=1)
    with pytest.raises(StageSignalError, match=r"run_pwm: duration must be positive \[s\], got "
                                               r"-0.001"):
        run_pwm(model, 6.0, -1e-3)


def test_an_obstruction_load_constant_function_or_none() -> None:
    assert Obstruction().load_at(1.0) == 0.0
    assert Obstruction(load=12).load_at(1.0) == 12.0
    assert Obstruction(load=lambda t: 3.0 * t).load_at(2.0) == 6.0


@pytest.mark.parametrize("call, message", [
    (lambda: build_stage(params={"R": 1.0}), r"build_stage: params must be a StageParams \(e.g. "
                                             r"stages.CALIBRATED\), got dict"),
    (lambda: build_stage(friction="smooth"), r"build_stage: friction must be a FrictionModel "
                                             r"\(SMOOTH or STICK_SLIP\), got 'smooth'"),
    (lambda: build_stage(obstruction=Wall(position=0.0)),
     r"build_stage: obstruction must be an Obstruction, got Wall\("),
    (lambda: HBridge("bridge", command=3.0).check(), r"HBridge 'bridge': command must be an "
                                                     r"Input \(the commanded voltage\), got 3.0"),
    (lambda: HBridge("bridge", command=Input("V"), V_supply=0).check(),
     r"HBridge 'bridge': V_supply must be > 0 \[V\], got 0"),
])
def test_model_errors(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageModelError, match=message):
        call()


def test_mode_switch_errors_and_clearing_a_stop() -> None:
    stiff, soft = PDController.stiff(), PDController.soft()
    with pytest.raises(StageSignalError, match=r"ModeSwitch: initial mode <Mode.SOFT: 'soft'> "
                                               r"has no controller; modes: stiff"):
        ModeSwitch(((Mode.STIFF, stiff),), initial=Mode.SOFT)
    with pytest.raises(StageSignalError, match=r"ModeSwitch: the schedule must be in time order"):
        ModeSwitch(((Mode.STIFF, stiff), (Mode.SOFT, soft)),
                   schedule=((2.0, Mode.SOFT), (1.0, Mode.STIFF)))
    with pytest.raises(StageSignalError, match=r"ModeSwitch.of: controllers must be a mapping "
                                               r"\{Mode: controller\}, got list"):
        ModeSwitch.of([stiff])                                   # type: ignore[arg-type]
    sw = ModeSwitch.of({Mode.STIFF: stiff, Mode.SOFT: soft})
    st = sw.init()
    assert sw.clear_stop(st) is st                              # not stopped: unchanged
    stopped = sw.request(st, Mode.STOP)
    assert stopped.mode is Mode.STOP
    back = sw.clear_stop(stopped, Mode.SOFT)
    assert back.mode is Mode.SOFT and sw.clear_stop(stopped).mode is Mode.STIFF


@pytest.mark.parametrize("kw, message", [
    ({"speed": 0.0}, r"Homing: speed must be a positive number \[m/s\], got 0.0"),
    ({"stall_time": math.nan}, r"Homing: stall_time must be a positive number \[s\], got nan"),
    ({"stall_distance": -1e-3}, r"Homing: stall_distance must be a positive number \[m\], got "
                                r"-0.001"),
    ({"backoff": -1e-4}, r"Homing: backoff must be >= 0 \[m\], got -0.0001"),
    ({"counts_per_rev": 2000.0}, r"Homing: counts_per_rev must be a positive integer, got "
                                 r"2000.0"),
    ({"counts_per_rev": True}, r"Homing: counts_per_rev must be a positive integer, got True"),
])
def test_homing_errors(kw: dict, message: str) -> None:
    with pytest.raises(StageSignalError, match=message):
        Homing(**kw)


def test_the_calibrated_set_is_what_build_stage_takes_by_default() -> None:
    assert build_stage().params == CALIBRATED


def test_runtime_value_errors_and_lifecycle_misuse() -> None:
    from stages.runtime import Lifecycle, LifecycleError, RuntimeConfigError, WrapCounter
    from stages.runtime.interfaces import MonotonicClock
    with pytest.raises(RuntimeConfigError, match=r"MonotonicClock: spin must be >= 0 \[s\], got "
                                                 r"-1e-06"):
        MonotonicClock(-1e-6)
    for bits in (1, 65, True, 32.0):
        with pytest.raises(RuntimeConfigError, match=rf"WrapCounter: bits must be an integer in "
                                                     rf"2..64, got {bits!r}"):
            WrapCounter(bits, 10)                                # type: ignore[arg-type]
    life = Lifecycle().configure()
    with pytest.raises(LifecycleError, match=r"configure: the axis is configured, not "
                                             r"unconfigured"):
        life.configure()
    armed = life.arm()
    assert armed.armed and armed.disarm().state.value == "configured"


def test_feedforward_and_response_refusals() -> None:
    import dataclasses

    import numpy as np

    from stages.control.feedforward import FeedforwardPD
    from stages.response import rise_and_settling
    ff = FeedforwardPD.from_params(CALIBRATED)
    with pytest.raises(StageSignalError, match=r"FeedforwardPD: friction must be the 10 numbers "
                                               r"\(Fc\+, Fs\+, vs\+, b\+, Fc-, Fs-, vs-, b-, d, "
                                               r"band\); build it with from_params"):
        dataclasses.replace(ff, friction=ff.friction[:9])
    with pytest.raises(StageSignalError, match=r"FeedforwardPD: v_reg must be > 0 \[m/s\], got "
                                               r"0.0"):
        dataclasses.replace(ff, v_reg=0.0)
    t = np.linspace(0.0, 0.1, 11)
    assert all(math.isnan(x) for x in rise_and_settling(t, np.zeros(11), 0.0))  # no final value
