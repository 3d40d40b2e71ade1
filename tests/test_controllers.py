"""The controller family against hand-computed values; bumpless switching."""

from __future__ import annotations

import math

import pytest

from stages import CALIBRATED, StageSignalError
from stages.control import (FeedforwardPD, Handover, Measurement, ModeSwitch, OpenLoop,
                            PDController, PIDController)
from stages.control.base import Controller
from stages.supervisor import Mode


def m(t: float, x: float) -> Measurement:
    return Measurement(t, 0, x)


def run(ctl, xs, refs, dt):  # type: ignore[no-untyped-def]
    s, out = ctl.init(), []
    for k, (x, r) in enumerate(zip(xs, refs)):
        u, s = ctl.step(s, k * dt, m(k * dt, x), r)
        out.append(u)
    return out, s


@pytest.mark.parametrize("kp, kd, dt", [(1e5, 3800.0, 1e-3), (2e4, 500.0, 5e-4),
                                         (3e5, 0.0, 2e-3)])
def test_pd_by_hand_several_gains_and_sample_times(kp: float, kd: float, dt: float) -> None:
    ctl = PDController(kp=kp, kd=kd, dt=dt, v_max=24.0, delay_samples=0)
    xs = [0.0, 2e-6, 5e-6, -1e-6]
    r = 1e-5
    out, _ = run(ctl, xs, [r] * 4, dt)
    e = [r - x for x in xs]
    want = [kp * e[0]] + [kp * e[k] + kd * (e[k] - e[k - 1]) / dt for k in range(1, 4)]
    want = [min(max(w, -24.0), 24.0) for w in want]
    assert out == pytest.approx(want, rel=1e-12)


def test_pd_negative_commands_and_saturation_both_ways() -> None:
    ctl = PDController(kp=1e5, kd=0.0, delay_samples=0)
    assert run(ctl, [0.0], [-1e-4], 1e-3)[0] == [pytest.approx(-10.0)]
    assert run(ctl, [0.0], [-1e-3], 1e-3)[0] == [-24.0]      # -100 V clipped
    assert run(ctl, [0.0], [1e-3], 1e-3)[0] == [24.0]
    low = PDController(kp=1e5, v_max=12.0, delay_samples=0)
    assert run(low, [0.0, 0.0], [1e-3, -1e-3], 1e-3)[0] == [12.0, -12.0]


def test_pd_delay_line_of_two_samples() -> None:
    ctl = PDController(kp=1e5, delay_samples=2)
    out, _ = run(ctl, [0.0] * 4, [1e-5, 2e-5, 3e-5, 4e-5], 1e-3)
    assert out == pytest.approx([0.0, 0.0, 1.0, 2.0])


def test_presets_and_continuous_stiffness() -> None:
    stiff, soft = PDController.stiff(), PDController.soft()
    assert (stiff.kp, stiff.kd) == (1e5, 3800.0) and (soft.kp, soft.kd) == (5e4, 1900.0)
    c = PDController.at_stiffness(0.8, dt=5e-4)
    assert (c.kp, c.kd, c.dt, c.stiffness) == (pytest.approx(8e4), pytest.approx(3040.0), 5e-4,
                                               pytest.approx(0.8))
    with pytest.raises(StageSignalError, match=r"at_stiffness: stiffness must be a finite number"):
        PDController.at_stiffness(-1.0)


def test_open_loop_programmed_voltage() -> None:
    ol = OpenLoop(lambda t: 30.0 * math.sin(2 * math.pi * t))
    out, _ = run(ol, [0.0] * 3, [0.0] * 3, 0.125)           # t = 0, 0.125, 0.25
    assert out == pytest.approx([0.0, 30.0 * math.sqrt(0.5), 24.0])
    assert run(OpenLoop(-30.0, v_max=12.0), [0.0], [0.0], 1e-3)[0] == [-12.0]
    with pytest.raises(StageSignalError, match=r"OpenLoop: voltage must be a finite number"):
        OpenLoop(math.nan)
    with pytest.raises(StageSignalError, match=r"OpenLoop: the programmed voltage is nan"):
        OpenLoop(lambda t: math.nan).step(None, 0.0, m(0.0, 0.0), 0.0)


def test_pid_integral_and_clamping_anti_windup_by_hand() -> None:
    dt = 2e-3
    pid = PIDController(kp=1e5, ki=5e5, kd=1000.0, dt=dt, delay_samples=0)
    out, s = run(pid, [0.0, 1e-5], [5e-5, 5e-5], dt)
    i0 = 5e5 * 5e-5 * dt                                    # 0.05 V
    assert out[0] == pytest.approx(5.0 + i0)
    i1 = i0 + 5e5 * 4e-5 * dt
    assert out[1] == pytest.approx(4.0 + 1000.0 * (-1e-5) / dt + i1)
    assert s.integral == pytest.approx(i1)
    # saturated with the error pushing further: the integral holds, both signs
    for sign in (1.0, -1.0):
        out, s = run(pid, [0.0] * 5, [sign * 1e-3] * 5, dt)
        assert out == [sign * 24.0] * 5
        assert s.integral == 0.0                # 100 V asked from the first tick on
    with pytest.raises(StageSignalError, match=r"PIDController: ki must be a finite number >= 0"):
        PIDController(kp=1.0, ki=-1.0)


def test_feedforward_matches_the_friction_law_and_eq_1_to_4_by_hand() -> None:
    p = CALIBRATED
    ff = FeedforwardPD.from_params(p, kp=0.0, kd=0.0, delay_samples=0)
    law = p.friction_law()
    for v in (-3e-3, -2e-5, 0.0, 1e-4, 4e-3):
        assert ff.friction_force(v) == pytest.approx(law.smooth(v, p.v_reg), rel=1e-12, abs=1e-12)
    pr = p.r_s * math.tan(p.lam)
    v, a = 2e-3, 0.05
    torque = (p.J * p.Kg ** 2 + p.m * pr ** 2 / p.xi) * a / pr + pr * law.smooth(v, p.v_reg) / p.xi
    want = p.R * torque / (p.Ka * p.Kg) + p.Kb * p.Kg * v / pr
    assert ff.steady_voltage(v, a) == pytest.approx(want, rel=1e-12)
    # inside the loop: r = v t + a t^2 / 2 sampled at dt, the differences give v_k, a
    dt = 1e-3
    refs = [v * k * dt + 0.5 * a * (k * dt) ** 2 for k in range(3)]
    out, _ = run(ff, refs, refs, dt)                          # zero error: feed-forward only
    v2 = (refs[2] - refs[1]) / dt
    assert out[0] == 0.0
    assert out[2] == pytest.approx(ff.steady_voltage(v2, a), rel=1e-9)


def _feed(ctl, s, t0, xs, r, dt):  # type: ignore[no-untyped-def]
    out = []
    for k, x in enumerate(xs):
        t = t0 + k * dt
        u, s = ctl.step(s, t, m(t, x), r)
        out.append(u)
    return out, s


@pytest.mark.parametrize("delay", [0, 1])
def test_switch_is_bumpless_the_new_law_continues_the_old_history(delay: int) -> None:
    dt = 1e-3
    stiff = PDController.stiff(delay_samples=delay)
    soft = PDController.soft(delay_samples=delay)
    xs = [0.0, 1e-6, 3e-6, 6e-6, 8e-6, 9e-6]
    r = 2e-5
    sw = ModeSwitch.of({Mode.STIFF: stiff, Mode.SOFT: soft}, schedule=((3 * dt, Mode.SOFT),))
    got, s = _feed(sw, sw.init(), 0.0, xs, r, dt)
    assert s.mode is Mode.SOFT
    # a soft PD that had seen the same measurements: from the switch on its computed voltages
    alone, _ = _feed(PDController.soft(delay_samples=0), PDController.soft(
        delay_samples=0).init(), 0.0, xs, r, dt)
    before, _ = _feed(PDController.stiff(delay_samples=0), PDController.stiff(
        delay_samples=0).init(), 0.0, xs, r, dt)
    if delay == 0:
        assert got[:3] == pytest.approx(before[:3]) and got[3:] == pytest.approx(alone[3:])
    else:   # the stiff voltage computed at the last stiff tick is still applied at the switch
        assert got[1:4] == pytest.approx(before[:3]) and got[4:] == pytest.approx(alone[3:5])
    # a naive switch (the soft PD from init()) loses the derivative: a jump of kd * de/dt
    naive = soft.kp * (r - xs[3])
    assert abs(alone[3] - naive) == pytest.approx(soft.kd * 3e-6 / dt)


def test_switch_to_pid_continues_the_last_command() -> None:
    pd = PDController.stiff(delay_samples=0)
    pid = PIDController(kp=1e5, ki=1e6, kd=0.0, delay_samples=0)
    sw = ModeSwitch.of({Mode.STIFF: pd, Mode.SOFT: pid})
    out, s = _feed(sw, sw.init(), 0.0, [0.0, 1e-6], 5e-5, 1e-3)
    s = sw.request(s, Mode.SOFT)
    u, s = sw.step(s, 2e-3, m(2e-3, 1e-6), 5e-5)             # same error as the last tick
    assert u == pytest.approx(out[-1] + 1e6 * (5e-5 - 1e-6) * 1e-3)   # + one integral step


def test_stop_is_zero_volts_and_latched() -> None:
    sw = ModeSwitch.of({Mode.STIFF: PDController.stiff(delay_samples=0),
                        Mode.SOFT: PDController.soft(delay_samples=0)})
    s = sw.request(sw.init(), Mode.STOP)
    assert sw.step(s, 0.0, m(0.0, 0.0), 1e-3)[0] == 0.0
    s = sw.request(s, Mode.STIFF)
    assert s.mode is Mode.STOP and sw.step(s, 0.0, m(0.0, 0.0), 1e-3)[0] == 0.0
    s = sw.clear_stop(s)
    assert s.mode is Mode.STIFF and sw.step(s, 0.0, m(0.0, 0.0), 1e-4)[0] == pytest.approx(10.0)


def test_handover_pads_the_delay_line() -> None:
    pd2 = PDController(kp=1.0, delay_samples=2)
    st = pd2.resume(Handover(previous_error=1e-6, last_command=3.0, pending=(1.0,)))
    assert st == (1e-6, (1.0, 1.0))


def test_every_controller_follows_the_protocol() -> None:
    for c in (OpenLoop(1.0), PDController.stiff(), PIDController(kp=1.0, ki=1.0),
              FeedforwardPD.from_params(CALIBRATED),
              ModeSwitch.of({Mode.STIFF: PDController.stiff()})):
        assert isinstance(c, Controller)


@pytest.mark.parametrize("make, match", [
    (lambda: ModeSwitch.of({}), r"ModeSwitch: give at least one controller"),
    (lambda: ModeSwitch.of({"stiff": PDController.stiff()}), r"keys must be stages.supervisor"),
    (lambda: ModeSwitch.of({Mode.STOP: PDController.stiff()}), r"Mode.STOP is built in"),
    (lambda: ModeSwitch.of({Mode.STIFF: 3.0}), r"must follow the Controller protocol"),
    (lambda: ModeSwitch.of({Mode.STIFF: PDController.stiff(),
                            Mode.SOFT: PDController.soft(dt=5e-4)}), r"sample times differ"),
    (lambda: ModeSwitch.of({Mode.STIFF: PDController.stiff()}, schedule=((1.0, Mode.SOFT),)),
     r"scheduled mode .* has no controller"),
    (lambda: ModeSwitch.of({Mode.STIFF: PDController.stiff()}).request(
        ModeSwitch.of({Mode.STIFF: PDController.stiff()}).init(), Mode.SOFT),
     r"no controller for mode 'soft'"),
    (lambda: PDController(kp=1.0, dt=0.0), r"PDController: dt must be a positive number"),
    (lambda: FeedforwardPD.from_params(CALIBRATED, kp=-1.0), r"FeedforwardPD: kp must be"),
])
def test_bad_controllers(make, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageSignalError, match=match):
        make()


def test_homing_zeroes_at_the_index_edge_by_hand() -> None:
    from stages.control import Homing
    cpm = 2.1e7
    h = Homing(direction=1, use_index=True, counts_per_rev=2000, backoff=0.0)
    s = h.init()
    for k, c in enumerate((1997, 1998, 1999, 2001)):
        u, s = h.step(s, k * 1e-3, Measurement(k * 1e-3, c, c / cpm), 0.0)
    assert h.homed(s) and s.zero == pytest.approx(2000 / cpm, rel=1e-12)
    assert h.homed_position(s, Measurement(0.0, 2100, 2100 / cpm)) == pytest.approx(100 / cpm)
    # before: a seek at a limited voltage, towards +
    s0 = h.init()
    u, s0 = h.step(s0, 0.0, Measurement(0.0, 0, 0.0), 0.0)
    u, s0 = h.step(s0, 0.5, Measurement(0.5, 0, 0.0), 0.0)      # set-point 0.25 mm ahead
    assert u == h.seek_voltage and not h.homed(s0)
    with pytest.raises(StageSignalError, match=r"Homing.homed_position: not homed yet"):
        h.homed_position(s0, Measurement(0.0, 0, 0.0))
    with pytest.raises(StageSignalError, match=r"Homing: direction must be \+1 or -1"):
        Homing(direction=0)
