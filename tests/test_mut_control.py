"""The feed-forward PD, homing, open loop and the mode switch by hand (the survivors of the
mutation run of ``stages/control/``): the feed-forward's step with its backward differences of
the reference, its delay line and saturation both ways, the Stribeck friction of a parameter set
with an exponent, the gear efficiency and every preset; homing's creeping set-point, stall
detector (stuck, creeping below and above the stall distance, exactly at it), index at count
zero, the homed state and the back-off; the switch's handover from and to controllers without
``handover``/``resume``, its schedule bookkeeping and a latched stop; every argument error with
its whole message. Numbers are chosen so the arithmetic is exact in binary floating point."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from bondgraph.friction import FrictionBranch, FrictionLaw, FrictionShape
from stages import CALIBRATED, StageSignalError
from stages.control import (FeedforwardPD, FeedforwardState, Homing, HomingState, Measurement,
                            ModeSwitch, OpenLoop, PDController, PDState, SwitchState)
from stages.supervisor import Mode


def _full(text: str) -> str:
    return "^" + re.escape(text) + "$"


def mx(x: float, c: int = 0, t: float = 0.0) -> Measurement:
    return Measurement(t, c, x)


# ------------------------------------------------------------------------- feed-forward PD
NOFRICTION = (1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 2.0, 0.0)


def _ff(**kw):  # type: ignore[no-untyped-def]
    base = dict(kp=2.0, kd=0.5, k_force=0.0, k_emf=0.25, k_accel=0.125, friction=NOFRICTION,
                v_reg=1.0, dt=0.5, v_max=24.0, delay_samples=0)
    return FeedforwardPD(**{**base, **kw})


def _run(ctl, xs, rs, state=None):  # type: ignore[no-untyped-def]
    s = ctl.init() if state is None else state
    out = []
    for x, r in zip(xs, rs):
        u, s = ctl.step(s, 0.0, mx(x), r)
        out.append(u)
    return out, s


XS, RS = [0.0, 0.5, 1.0], [1.0, 2.0, 4.0]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_feedforward_step_by_hand(sign: float) -> None:
    """kp 2, kd 0.5, dt 0.5; V_ff = 0.25 v_r + 0.125 a_r (no friction):
    tick 1: e = 1, no history: u = 2;
    tick 2: e = 1.5, de/dt = 1: 3 + 0.5; v_r = (2 - 1)/0.5 = 2, a_r = 0 (one reference only):
    + 0.5 -> 4;
    tick 3: e = 3, de/dt = 3: 6 + 1.5; v_r = 4, a_r = (4 - 4 + 1)/0.25 = 4: + 1 + 0.5 -> 9.
    Mirrored commands give mirrored voltages."""
    ff = _ff()
    out, s = _run(ff, [sign * x for x in XS], [sign * r for r in RS])
    assert out == [sign * 2.0, sign * 4.0, sign * 9.0]
    assert s == FeedforwardState(sign * 3.0, sign * 4.0, sign * 2.0, ())


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_feedforward_saturates_both_ways(sign: float) -> None:
    ff = _ff(v_max=5.0)
    out, _ = _run(ff, [sign * x for x in XS], [sign * r for r in RS])
    assert out == [sign * 2.0, sign * 4.0, sign * 5.0]


def test_feedforward_delay_lines_of_one_and_two_samples() -> None:
    ff1, ff2 = _ff(delay_samples=1), _ff(delay_samples=2)
    assert ff1.init() == FeedforwardState(None, None, None, (0.0,))
    assert ff2.init() == FeedforwardState(None, None, None, (0.0, 0.0))
    assert _ff().init() == FeedforwardState(None, None, None, ())
    out1, s1 = _run(ff1, XS, RS)
    assert out1 == [0.0, 2.0, 4.0] and s1 == FeedforwardState(3.0, 4.0, 2.0, (9.0,))
    out2, s2 = _run(ff2, XS, RS)
    assert out2 == [0.0, 0.0, 2.0] and s2 == FeedforwardState(3.0, 4.0, 2.0, (4.0, 9.0))


def test_feedforward_without_the_inertia_term() -> None:
    ff = _ff(acceleration=False)
    assert ff.steady_voltage(2.0, 4.0) == 0.5          # 0.25 * 2, no 0.125 * 4
    out, _ = _run(ff, XS, RS)
    assert out == [2.0, 4.0, 8.5]


def test_feedforward_stribeck_friction_by_hand_per_direction() -> None:
    """The Stribeck branch (band = 0): F(v) = s (Fc + (Fs - Fc) exp(-(|v|/vs)^d)) + b v with s
    = tanh(v / v_reg) = +-1 here (v_reg tiny), per direction; d = 2 at |v| = vs/2 and 2 vs."""
    fr = (10.0, 30.0, 0.01, 100.0, 20.0, 50.0, 0.02, 400.0, 2.0, 0.0)
    ff = _ff(friction=fr, v_reg=1e-12)
    for v in (0.005, 0.02):
        want = 10.0 + 20.0 * math.exp(-(v / 0.01) ** 2) + 100.0 * v
        assert ff.friction_force(v) == pytest.approx(want, rel=1e-14)
    for v in (-0.01, -0.04):
        want = -(20.0 + 30.0 * math.exp(-(abs(v) / 0.02) ** 2)) + 400.0 * v
        assert ff.friction_force(v) == pytest.approx(want, rel=1e-14)
    # and the same as the bond-graph library's law (an independent implementation)
    law = FrictionLaw(FrictionBranch(10.0, 30.0, 0.01, 100.0, 2.0, FrictionShape.STRIBECK),
                      FrictionBranch(20.0, 50.0, 0.02, 400.0, 2.0, FrictionShape.STRIBECK))
    for v in (-0.03, -1e-3, 1e-3, 0.004, 0.05):
        assert ff.friction_force(v) == pytest.approx(law.smooth(v, 1e-12), rel=1e-12)


def test_feedforward_from_a_stribeck_parameter_set() -> None:
    p = dataclasses.replace(CALIBRATED, friction_exponent=1.5)
    law = p.friction_law()
    assert law.positive.shape is FrictionShape.STRIBECK
    ff = FeedforwardPD.from_params(p)
    assert ff.friction[8:] == (1.5, 0.0)
    for v in (-3e-3, -2e-5, 1e-4, 4e-3):
        assert ff.friction_force(v) == pytest.approx(law.smooth(v, p.v_reg), rel=1e-12)
    band = FeedforwardPD.from_params(CALIBRATED)
    assert band.friction[9] == 1.0


def test_feedforward_presets_and_the_gear_efficiency() -> None:
    p = CALIBRATED
    ff = FeedforwardPD.from_params(p)
    assert (ff.kp, ff.kd, ff.delay_samples, ff.dt, ff.v_max, ff.acceleration) == \
        (1e5, 3800.0, 1, 1e-3, p.V_supply, True)
    other = FeedforwardPD.from_params(p, kp=3.0, kd=4.0, acceleration=False, dt=5e-4,
                                      v_max=12.0, delay_samples=2)
    assert (other.kp, other.kd, other.delay_samples, other.dt, other.v_max,
            other.acceleration) == (3.0, 4.0, 2, 5e-4, 12.0, False)
    lossy = dataclasses.replace(p, eta_g=0.8)
    pr = p.screw_ratio
    k = FeedforwardPD.from_params(lossy).k_force
    assert k == pytest.approx(p.R * pr / (p.Ka * p.Kg * 0.8 * p.xi), rel=1e-14)

    class NoGearEfficiency:
        """A parameter object without eta_g (an ideal gear is assumed)."""

        def __getattr__(self, name):  # type: ignore[no-untyped-def]
            if name == "eta_g":
                raise AttributeError(name)
            return getattr(p, name)

    assert FeedforwardPD.from_params(NoGearEfficiency()) == ff


@pytest.mark.parametrize("role", ["kp", "kd", "k_force", "k_emf", "k_accel"])
def test_feedforward_gain_errors(role: str) -> None:
    with pytest.raises(StageSignalError,
                       match=_full(f"FeedforwardPD: {role} must be a finite number >= 0, got "
                                   "-1.0")):
        _ff(**{role: -1.0})


def test_feedforward_other_errors() -> None:
    with pytest.raises(StageSignalError, match=_full(
            "FeedforwardPD: friction must be the 10 numbers (Fc+, Fs+, vs+, b+, Fc-, Fs-, vs-, "
            "b-, d, band); build it with from_params")):
        _ff(friction=(1.0,) * 9)
    with pytest.raises(StageSignalError,
                       match=_full("FeedforwardPD: v_reg must be > 0 [m/s], got 0.0")):
        _ff(v_reg=0.0)
    with pytest.raises(StageSignalError,
                       match=_full("FeedforwardPD: dt must be a positive number [s], got 0.0")):
        _ff(dt=0.0)
    with pytest.raises(StageSignalError,
                       match=_full("FeedforwardPD: delay_samples must be an integer >= 0, got "
                                   "-1")):
        _ff(delay_samples=-1)


# ------------------------------------------------------------------------------------ homing
def test_homing_seek_follows_a_creeping_set_point_with_the_pd_by_hand() -> None:
    """Seek from x0 = 0.25 at t0 = 1 s at 0.5 m/s (+): set-point 0.25 + 0.5 (t - 1); the PD
    (kp 2, kd 0.5, dt 0.5, no delay): t = 1: e = 0 -> 0; t = 1.5, x = 0.375: e = 0.125,
    de/dt = 0.25 -> 0.25 + 0.125 = 0.375."""
    h = Homing(direction=1, speed=0.5, kp=2.0, kd=0.5, dt=0.5, seek_voltage=100.0,
               v_max=100.0, stall_time=4.0)
    u, s = h.step(h.init(), 1.0, mx(0.25), 0.0)
    assert u == 0.0 and s == HomingState("seek", 1.0, 0.25, 0, 0.25, 1.0, None, PDState(0.0))
    u, s = h.step(s, 1.5, mx(0.375, 1), 0.0)
    assert u == 0.375 and not h.homed(s)      # 0.125 < the stall distance 0.2 * 0.5 * 4 = 0.4
    assert s == HomingState("seek", 1.0, 0.25, 1, 0.25, 1.0, None, PDState(0.125))


def _seek(h, xs, t0=1.0, dt=0.0625):  # type: ignore[no-untyped-def]
    s = h.init()
    for k, x in enumerate(xs):
        u, s = h.step(s, t0 + k * dt, mx(x, k), 0.0)
        if h.homed(s):
            return k, s
    return None, s


def test_homing_on_a_stuck_carriage_exactly_after_the_stall_time() -> None:
    """Stuck at x = 0.3 (dt 1/16 s, stall time 1/4 s): home at the 4th tick after the start,
    the zero there; the back-off PD pushes away from the stop from that tick (direction -1:
    target zero + backoff)."""
    h = Homing(direction=-1, speed=1e-3, stall_time=0.25, dt=0.0625, kp=2.0, kd=0.5,
               backoff=0.125, v_max=100.0)
    k, s = _seek(h, [0.3] * 8)
    assert k == 4
    assert s.zero == 0.3 and h.homed_position(s, mx(0.55)) == pytest.approx(0.25, abs=1e-15)
    assert s[:7] == ("backoff", 1.0, 0.3, 4, 0.3, 1.25, 0.3)
    assert s.pd == PDState(0.3 + 0.125 - 0.3)
    u, s2 = h.step(s, 1.3125, mx(0.3625), 0.0)        # e = 0.0625: 0.125 + 0.5*(-1) = -0.375
    assert u == pytest.approx(2.0 * 0.0625 + 0.5 * (0.0625 - 0.125) / 0.0625, rel=1e-15)
    assert s2.phase == "backoff" and s2.pd == PDState(pytest.approx(0.0625))


def test_homing_back_off_voltage_on_the_homing_tick() -> None:
    h = Homing(direction=1, speed=1e-3, stall_time=0.25, dt=0.0625, kp=2.0, kd=0.5,
               backoff=0.125, v_max=100.0)
    s = h.init()
    for k in range(5):
        u, s = h.step(s, 1.0 + k * 0.0625, mx(0.5), 0.0)
    assert h.homed(s) and u == 2.0 * (0.5 - 0.125 - 0.5)        # target zero - backoff


def test_homing_stall_distance_default_is_a_fifth_of_the_creep() -> None:
    """speed 1e-3 m/s, stall time 1/4 s: stall distance 0.2 * 1e-3 * 0.25 = 5e-5 m. Creeping
    0.8 of it per tick moves the reference point every second tick: never home; creeping
    0.2 of it per tick for 4 ticks stays within it: home."""
    h = Homing(direction=1, speed=1e-3, stall_time=0.25, dt=0.0625)
    tol = 5e-5
    k, _ = _seek(h, [0.1 + 0.8 * tol * i for i in range(12)])
    assert k is None
    k, _ = _seek(h, [0.1 + 0.2 * tol * i for i in range(12)])
    assert k == 4
    k, _ = _seek(h, [0.1 + 1.1 * tol * i for i in range(12)])
    assert k is None


def test_homing_given_stall_distance() -> None:
    """stall_distance 2**-12 m: one step of exactly that is not a move (> only), so home comes
    a stall time after the start; creeping 2**-11 per tick keeps moving; the default
    (0.2 * 0.1 * 0.25 = 5e-3 m) would call that creep a stall."""
    h = Homing(direction=1, speed=0.1, stall_time=0.25, dt=0.0625, stall_distance=2.0 ** -12)
    k, _ = _seek(h, [0.5] + [0.5 + 2.0 ** -12] * 11)
    assert k == 4
    k, _ = _seek(h, [0.5 + i * 2.0 ** -11 for i in range(12)])
    assert k is None


def test_homing_on_the_index_at_count_zero() -> None:
    """Seeking + from count -1 to 0: the index at count 0 is home, the zero at 0 m."""
    h = Homing(direction=1, use_index=True, counts_per_rev=2000, backoff=0.0)
    s = h.init()
    u, s = h.step(s, 0.0, mx(-1e-6, -1), 0.0)
    assert not h.homed(s)
    u, s = h.step(s, 1e-3, mx(0.0, 0), 0.0)
    assert h.homed(s) and s.zero == 0.0


def test_homing_errors() -> None:
    for d in (0, 2, -2, True):
        with pytest.raises(StageSignalError,
                           match=_full(f"Homing: direction must be +1 or -1, got {d!r}")):
            Homing(direction=d)
    assert Homing().direction == -1 and Homing(direction=1).direction == 1
    for role, unit in (("speed", "m/s"), ("seek_voltage", "V"), ("stall_time", "s")):
        for bad in (0.0, -1.0, math.inf, "x"):
            with pytest.raises(StageSignalError,
                               match=_full(f"Homing: {role} must be a positive number [{unit}], "
                                           f"got {bad!r}")):
                Homing(**{role: bad})
    for bad in (0.0, -1e-5, math.inf):
        with pytest.raises(StageSignalError,
                           match=_full(f"Homing: stall_distance must be a positive number [m], "
                                       f"got {bad!r}")):
            Homing(stall_distance=bad)
    assert Homing(stall_distance=1e-5).stall_distance == 1e-5
    for bad in (-1e-3, math.inf, math.nan):
        with pytest.raises(StageSignalError,
                           match=_full(f"Homing: backoff must be >= 0 [m], got {bad!r}")):
            Homing(backoff=bad)
    for bad in (0, True, 2.5):
        with pytest.raises(StageSignalError,
                           match=_full(f"Homing: counts_per_rev must be a positive integer, got "
                                       f"{bad!r}")):
            Homing(counts_per_rev=bad)
    assert Homing(counts_per_rev=1).counts_per_rev == 1
    with pytest.raises(StageSignalError,
                       match=_full("Homing: dt must be a positive number [s], got 0.0")):
        Homing(dt=0.0)
    with pytest.raises(StageSignalError, match=_full(
            "Homing.homed_position: not homed yet; run the homing sequence until "
            "Homing.homed(state) is True")):
        Homing().homed_position(Homing().init(), mx(0.0))


# ------------------------------------------------------------------------------- open loop
def test_open_loop_errors_and_a_non_finite_programme() -> None:
    with pytest.raises(StageSignalError, match=_full(
            "OpenLoop: voltage must be a finite number [V] or a function of time, got 'abc'")):
        OpenLoop("abc")  # type: ignore[arg-type]
    with pytest.raises(StageSignalError,
                       match=_full("OpenLoop: dt must be a positive number [s], got 0.0")):
        OpenLoop(1.0, dt=0.0)
    ol = OpenLoop(lambda t: math.nan if t > 0.25 else 1.0)
    assert ol.step(None, 0.0, mx(0.0), 0.0) == (1.0, None)
    with pytest.raises(StageSignalError, match=_full(
            "OpenLoop: the programmed voltage is nan at t = 0.5 s; give a finite voltage [V]")):
        ol.step(None, 0.5, mx(0.0), 0.0)


# -------------------------------------------------------------------------------- the switch
def test_switch_from_a_controller_without_handover_and_to_one_without_resume() -> None:
    """OpenLoop (no handover) -> PD with one sample of delay: the PD's line starts with the
    voltage applied last (5 V in flight). PD -> Homing (no resume): Homing starts fresh."""
    pd = PDController(kp=2.0, kd=0.0, dt=1e-3, delay_samples=1)
    sw = ModeSwitch.of({Mode.STIFF: OpenLoop(5.0), Mode.SOFT: pd})
    u, s = sw.step(sw.init(), 0.0, mx(0.0), 0.0)
    assert u == 5.0
    s = sw.request(s, Mode.SOFT)
    assert s == SwitchState(Mode.SOFT, PDState(None, (5.0,)), 5.0, 0)
    u, s = sw.step(s, 1e-3, mx(0.0), 1.0)
    assert u == 5.0 and s == SwitchState(Mode.SOFT, PDState(1.0, (2.0,)), 5.0, 0)
    h = Homing()
    sw2 = ModeSwitch.of({Mode.STIFF: pd, Mode.SOFT: h})
    s2 = sw2.request(sw2.step(sw2.init(), 0.0, mx(0.0), 1.0)[1], Mode.SOFT)
    assert s2 == SwitchState(Mode.SOFT, HomingState(), 0.0, 0)
    s3 = sw2.request(s2, Mode.STIFF)                  # Homing (no handover) -> PD
    assert s3 == SwitchState(Mode.STIFF, PDState(None, (0.0,)), 0.0, 0)


def test_switch_passes_the_time_to_the_controller() -> None:
    sw = ModeSwitch.of({Mode.STIFF: OpenLoop(lambda t: 4.0 * t)})
    assert sw.step(sw.init(), 0.5, mx(0.0), 0.0)[0] == 2.0


def test_switch_schedule_bookkeeping_and_a_scheduled_stop() -> None:
    ol_a, ol_b = OpenLoop(1.0), OpenLoop(-2.0)
    sw = ModeSwitch.of({Mode.STIFF: ol_a, Mode.SOFT: ol_b},
                       schedule=((1.0, Mode.SOFT), (2.0, Mode.STIFF), (3.0, Mode.STOP)))
    assert sw.init() == SwitchState(Mode.STIFF, None, 0.0, 0)
    got = []
    s = sw.init()
    for t in (0.0, 1.0, 1.5, 2.0, 3.0, 4.0):
        u, s = sw.step(s, t, mx(0.0), 0.0)
        got.append((u, s.mode, s.next_event))
    assert got == [(1.0, Mode.STIFF, 0), (-2.0, Mode.SOFT, 1), (-2.0, Mode.SOFT, 1),
                   (1.0, Mode.STIFF, 2), (0.0, Mode.STOP, 3), (0.0, Mode.STOP, 3)]
    assert s == SwitchState(Mode.STOP, None, 0.0, 3)
    assert sw.clear_stop(s, Mode.SOFT) == SwitchState(Mode.SOFT, None, 0.0, 3)
    assert sw.clear_stop(s) == SwitchState(Mode.STIFF, None, 0.0, 3)
    # two switches due at one tick are both taken
    sw2 = ModeSwitch.of({Mode.STIFF: ol_a, Mode.SOFT: ol_b},
                        schedule=((1.0, Mode.SOFT), (1.0, Mode.STIFF)))
    u, s = sw2.step(sw2.init(), 1.0, mx(0.0), 0.0)
    assert (u, s.mode, s.next_event) == (1.0, Mode.STIFF, 2)


def test_switch_normalises_its_fields_and_takes_the_initial_mode() -> None:
    pd, soft = PDController.stiff(), PDController.soft(v_max=12.0)
    sw = ModeSwitch(controllers=[(Mode.STIFF, pd), (Mode.SOFT, soft)],  # type: ignore[arg-type]
                    schedule=[(1, Mode.SOFT)])  # type: ignore[arg-type]
    assert sw.controllers == ((Mode.STIFF, pd), (Mode.SOFT, soft))
    assert isinstance(sw.controllers, tuple) and isinstance(sw.schedule, tuple)
    assert sw.schedule == ((1.0, Mode.SOFT),) and type(sw.schedule[0][0]) is float
    assert (sw.dt, sw.v_max) == (1e-3, 24.0) and hash(sw) == hash(sw)
    sw2 = ModeSwitch.of({Mode.STIFF: soft, Mode.SOFT: soft}, initial=Mode.SOFT)
    assert sw2.initial is Mode.SOFT and sw2.v_max == 12.0
    assert sw2.init().mode is Mode.SOFT


def test_switch_errors_with_their_messages() -> None:
    pd = PDController.stiff()
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch: give at least one controller, e.g. {Mode.STIFF: "
            "PDController.stiff(), Mode.SOFT: PDController.soft()}")):
        ModeSwitch.of({})
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch: Mode.STOP is built in (zero volts, latched); give controllers for the "
            "other modes only")):
        ModeSwitch.of({Mode.STOP: pd})
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch: the controller of 'stiff' must follow the Controller protocol (dt, "
            "v_max, init, step), got float")):
        ModeSwitch.of({Mode.STIFF: 3.0})  # type: ignore[dict-item]
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch: initial mode <Mode.STOP: 'stop'> has no controller; modes: stiff, "
            "soft")):
        ModeSwitch.of({Mode.STIFF: pd, Mode.SOFT: pd}, initial=Mode.STOP)
    with pytest.raises(StageSignalError,
                       match=_full("ModeSwitch: the schedule must be in time order")):
        ModeSwitch.of({Mode.STIFF: pd}, schedule=((2.0, Mode.STIFF), (1.0, Mode.STIFF)))
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch.of: controllers must be a mapping {Mode: controller}, got list")):
        ModeSwitch.of([(Mode.STIFF, pd)])  # type: ignore[arg-type]
    sw = ModeSwitch.of({Mode.STIFF: pd, Mode.SOFT: pd})
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch: no controller for mode 'stop'; modes: stiff, soft (add one, e.g. "
            "Mode.SOFT: PDController.soft())")):
        sw.controller(Mode.STOP)
    with pytest.raises(StageSignalError, match=_full(
            "ModeSwitch: no controller for mode 'bogus'; modes: stiff, soft (add one, e.g. "
            "Mode.SOFT: PDController.soft())")):
        sw.controller("bogus")  # type: ignore[arg-type]


def test_feedforward_hands_over_and_resumes_by_hand() -> None:
    """handover: the previous error, the previous reference, the last voltage in the line and
    the line; resume: the error and reference continue, the acceleration estimate restarts (no
    second reference), the line is carried over and padded with the most recent voltage."""
    from stages.control import Handover
    ff2 = _ff(delay_samples=2)
    _, s = _run(ff2, XS, RS)
    assert ff2.handover(s) == Handover(3.0, 4.0, 9.0, (4.0, 9.0))
    ff3 = _ff(delay_samples=3)
    out3, s3 = _run(ff3, XS, RS)
    assert out3 == [0.0, 0.0, 0.0]
    assert ff3.handover(s3) == Handover(3.0, 4.0, 9.0, (2.0, 4.0, 9.0))   # the newest in flight
    assert _ff().handover(FeedforwardState(1.0, 2.0, 3.0, ())) == Handover(1.0, 2.0, 0.0, ())
    got = ff2.resume(Handover(0.5, 1.5, 7.0, (3.0,)))
    assert got == FeedforwardState(0.5, 1.5, None, (3.0, 3.0))
    assert _ff(delay_samples=1).resume(Handover(None, None, 7.0, ())) == \
        FeedforwardState(None, None, None, (7.0,))
    # resumed: the derivative continues on the handed-over error, v_r on the reference
    ff0 = _ff()
    u, s = ff0.step(ff0.resume(Handover(1.0, 1.0, 0.0, ())), 0.0, mx(0.5), 2.0)
    assert u == 2.0 * 1.5 + 0.5 * 0.5 / 0.5 + 0.25 * 2.0      # a_r = 0: no second reference
    assert s == FeedforwardState(1.5, 2.0, 1.0, ())


def test_switch_requests_keep_the_schedule_position() -> None:
    """A switch requested (or a stop cleared) after a scheduled switch has passed does not
    replay that switch at the next tick."""
    sw = ModeSwitch.of({Mode.STIFF: OpenLoop(1.0), Mode.SOFT: OpenLoop(-2.0)},
                       schedule=((1.0, Mode.SOFT),))
    assert type(sw.init().last) is float
    _, s = sw.step(sw.init(), 1.0, mx(0.0), 0.0)
    assert (s.mode, s.next_event) == (Mode.SOFT, 1)
    s = sw.request(s, Mode.STIFF)
    assert s.next_event == 1
    u, s = sw.step(s, 2.0, mx(0.0), 0.0)
    assert (u, s.mode) == (1.0, Mode.STIFF)
    s = sw.request(s, Mode.STOP)
    assert s == SwitchState(Mode.STOP, None, 0.0, 1)
    s = sw.clear_stop(s)
    u, s = sw.step(s, 3.0, mx(0.0), 0.0)
    assert (u, s.mode, s.next_event) == (1.0, Mode.STIFF, 1)
