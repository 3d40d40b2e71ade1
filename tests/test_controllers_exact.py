"""PD and PID by hand in the corners the nominal tests do not reach: the anti-windup clamp of
the PID at each sign and exactly at the limit, an integral already charged the other way, the
delay line of one and two samples, the derivative across the delay line, the bumpless resume
of the PID (its integral set so the first output repeats the old command), and every argument
error with its full message. Numbers are chosen so the arithmetic is exact in binary floating
point (powers of two, small integers), so each expected value is written by hand."""

from __future__ import annotations

import pytest

from stages import StageSignalError
from stages.control import Handover, Measurement, PDController, PIDController
from stages.control.pid import PIDState


def m(x: float) -> Measurement:
    return Measurement(0.0, 0, x)


def steps(ctl, state, xs, refs):  # type: ignore[no-untyped-def]
    out = []
    for x, r in zip(xs, refs):
        u, state = ctl.step(state, 0.0, m(x), r)
        out.append(u)
    return out, state


# ---------------------------------------------------------------------------- PID anti-windup
def test_pid_integrates_while_unsaturated_at_negative_errors() -> None:
    """kp = 4, ki = 2, dt = 0.5, v_max = 24: e = -1 gives pd = -4 and an integral step of
    ki e dt = -1 per tick; far from -24 V, so nothing is clamped."""
    pid = PIDController(kp=4.0, ki=2.0, dt=0.5, v_max=24.0, delay_samples=0)
    out, s = steps(pid, pid.init(), [1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    assert out == [-5.0, -6.0, -7.0]
    assert s.integral == -3.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pid_exactly_at_the_limit_still_integrates(sign: float) -> None:
    """pd = kp e = 24 * 0.5 = 12 and the new integral ki e dt = 24 * 0.5 * 1 = 12: u = 24 V is
    exactly the limit, not beyond it, so the integral advances (the clamp acts only beyond)."""
    pid = PIDController(kp=24.0, ki=24.0, dt=1.0, v_max=24.0, delay_samples=0)
    u, s = pid.step(pid.init(), 0.0, m(0.0), sign * 0.5)
    assert u == sign * 24.0
    assert s.integral == sign * 12.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pid_integrates_out_of_saturation_when_the_error_pulls_back(sign: float) -> None:
    """An integral charged to sign * 30 V and a small error of the other sign: the output is
    still beyond the limit (30 - 0.5 - 0.25 = 29.25 V), but the error drives the integral back
    towards it, so it is not clamped: 30 - 0.25 = 29.75."""
    pid = PIDController(kp=1.0, ki=1.0, dt=0.5, v_max=24.0, delay_samples=0)
    state = PIDState(None, sign * 30.0, ())
    u, s = pid.step(state, 0.0, m(sign * 0.5), 0.0)
    assert u == sign * 24.0
    assert s.integral == sign * 29.75


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pid_clamped_tick_keeps_the_old_integral_in_the_output(sign: float) -> None:
    """Integral 5 V, pd = 26 V: the candidate 26 + 5 + 1 is beyond 24 V with the error pushing,
    so the integral holds at 5 and u = clip(26 + 5) = 24 (pd - integral would be 21 V)."""
    pid = PIDController(kp=26.0, ki=2.0, dt=0.5, v_max=24.0, delay_samples=0)
    u, s = pid.step(PIDState(None, sign * 5.0, ()), 0.0, m(0.0), sign * 1.0)
    assert (u, s.integral) == (sign * 24.0, sign * 5.0)


# ---------------------------------------------------------------------------- delay lines
def test_pid_delay_line_of_one_and_two_samples_and_the_derivative_across_it() -> None:
    """kp = 2, ki = 1, kd = 1, dt = 0.5, errors 1, 1, 2, 2: computed outputs by hand
    u0 = 2 + 0.5 = 2.5, u1 = 2 + 1 + 0 = 3, u2 = 4 + 2 + (2 - 1)/0.5 = 8, u3 = 4 + 3 + 0 = 7;
    one sample of delay applies 0, 2.5, 3, 8; two samples 0, 0, 2.5, 3."""
    xs, refs = [0.0] * 4, [1.0, 1.0, 2.0, 2.0]
    for delay, applied in ((0, [2.5, 3.0, 8.0, 7.0]), (1, [0.0, 2.5, 3.0, 8.0]),
                           (2, [0.0, 0.0, 2.5, 3.0])):
        pid = PIDController(kp=2.0, ki=1.0, kd=1.0, dt=0.5, delay_samples=delay)
        out, s = steps(pid, pid.init(), xs, refs)
        assert out == applied, delay
        assert s.previous_error == 2.0 and s.integral == 3.0
        assert s.pending == (2.5, 3.0, 8.0, 7.0)[4 - delay:]     # computed, not yet applied


def test_pd_derivative_across_a_two_sample_delay_line() -> None:
    """kp = 2, kd = 1, dt = 0.5, errors 1, 1, 2: computed 2, 2, 4 + 2 = 6; applied two ticks
    later; the derivative needs the previous error kept through the delay line."""
    pd = PDController(kp=2.0, kd=1.0, dt=0.5, delay_samples=2)
    out, s = steps(pd, pd.init(), [0.0] * 5, [1.0, 1.0, 2.0, 2.0, 2.0])
    assert out == [0.0, 0.0, 2.0, 2.0, 6.0]
    assert s.previous_error == 2.0 and s.pending == (4.0, 4.0)


def test_pd_without_delay_hands_over_zero_and_resumes_the_last_command() -> None:
    pd0 = PDController(kp=2.0, delay_samples=0)
    h = pd0.handover(pd0.init())
    assert h.last_command == 0.0 and h.pending == () and h.previous_error is None
    # a one-sample PD that takes over from a controller with no delay line repeats its last
    # command first (the voltage that is on the bridge now)
    pd1 = PDController(kp=2.0, dt=0.5, delay_samples=1)
    s = pd1.resume(Handover(0.25, None, 5.0, ()))
    assert s == (0.25, (5.0,))
    u, s = pd1.step(s, 0.0, m(0.0), 1.0)
    assert u == 5.0 and s.pending == (2.0,)


# ---------------------------------------------------------------------------- PID resume
def test_pid_resume_is_bumpless_and_starts_clean_without_history() -> None:
    """I = u_last - kp e_prev: 10 - 4 * 1.5 = 4 V, so at an unchanged error the first output
    is the old 10 V; no previous error or no integral gain: the integral starts at 0."""
    pid = PIDController(kp=4.0, ki=1.0, dt=0.5, delay_samples=1)
    s = pid.resume(Handover(1.5, None, 10.0, ()))
    assert s == PIDState(1.5, 4.0, (10.0,))
    u, s = pid.step(s, 0.0, m(0.0), 1.5)
    assert u == 10.0
    assert s.pending == (4.0 * 1.5 + 4.0 + 1.5 * 0.5,)     # the new command, computed now
    assert pid.resume(Handover(None, None, 10.0, ())) == PIDState(None, 0.0, (10.0,))
    p0 = PIDController(kp=4.0, ki=0.0, dt=0.5, delay_samples=2)
    assert p0.resume(Handover(1.5, None, 10.0, (3.0,))) == PIDState(1.5, 0.0, (3.0, 3.0))
    p1 = PIDController(kp=4.0, ki=1.0, dt=0.5, delay_samples=0)
    assert p1.resume(Handover(1.5, None, 10.0, ())) == PIDState(1.5, 4.0, ())
    # beyond the supply the integral is limited to +-v_max
    assert pid.resume(Handover(-10.0, None, 0.0, ())).integral == 24.0


def test_pid_init_is_zero_volts_in_the_delay_line() -> None:
    assert PIDController(kp=1.0, ki=1.0, delay_samples=3).init() == PIDState(None, 0.0,
                                                                             (0.0, 0.0, 0.0))
    assert PIDController(kp=1.0, ki=1.0, delay_samples=0).init() == PIDState(None, 0.0, ())


# ---------------------------------------------------------------------------- presets
def test_pd_presets_keep_every_setting() -> None:
    assert PDController.at_stiffness(0.0).kp == 0.0         # zero stiffness is allowed
    for make, kp, kd in ((PDController.stiff, 1e5, 3800.0), (PDController.soft, 5e4, 1900.0),
                         (lambda **k: PDController.at_stiffness(2.0, **k), 2e5, 7600.0)):
        c = make(dt=5e-4, v_max=12.0, delay_samples=2)
        assert (c.kp, c.kd, c.dt, c.v_max, c.delay_samples) == (kp, kd, 5e-4, 12.0, 2)
    for c in (PDController.stiff(), PDController.soft(), PDController.at_stiffness(0.25)):
        assert (c.dt, c.v_max, c.delay_samples) == (1e-3, 24.0, 1)


def test_pd_hands_over_the_voltage_in_flight() -> None:
    pd = PDController(kp=2.0, dt=0.5, delay_samples=1)
    _, s = pd.step(pd.init(), 0.0, m(0.0), 1.5)            # 3 V computed, applied next tick
    h = pd.handover(s)
    assert (h.previous_error, h.last_command, h.pending) == (1.5, 3.0, (3.0,))


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize("make, message", [
    (lambda: PDController(kp=-1.0), r"^PDController: kp must be a finite number >= 0 \[V/m\], "
                                    r"got -1\.0$"),
    (lambda: PDController(kp=float("nan")), r"^PDController: kp must be a finite number >= 0 "
                                            r"\[V/m\], got nan$"),
    (lambda: PDController(kp=1.0, kd=-2.0), r"^PDController: kd must be a finite number >= 0 "
                                            r"\[V\*s/m\], got -2\.0$"),
    (lambda: PIDController(kp=-1.0, ki=0.0), r"^PIDController: kp must be a finite number >= 0 "
                                             r"\[V/m\], got -1\.0$"),
    (lambda: PIDController(kp=1.0, ki=-1.0), r"^PIDController: ki must be a finite number >= 0 "
                                             r"\[V/\(m\*s\)\], got -1\.0$"),
    (lambda: PIDController(kp=1.0, ki=1.0, kd=float("inf")),
     r"^PIDController: kd must be a finite number >= 0 \[V\*s/m\], got inf$"),
    (lambda: PDController(kp=1.0, dt=-1e-3), r"^PDController: dt must be a positive number "
                                             r"\[s\], got -0\.001$"),
    (lambda: PDController(kp=1.0, v_max=0.0), r"^PDController: v_max must be a positive number "
                                              r"\[V\], got 0\.0$"),
    (lambda: PDController(kp=1.0, v_max=True), r"^PDController: v_max must be a positive number "
                                               r"\[V\], got True$"),
    (lambda: PDController(kp=1.0, delay_samples=-1),
     r"^PDController: delay_samples must be an integer >= 0, got -1$"),
    (lambda: PDController(kp=1.0, delay_samples=1.5),
     r"^PDController: delay_samples must be an integer >= 0, got 1\.5$"),
    (lambda: PDController(kp=1.0, delay_samples=True),
     r"^PDController: delay_samples must be an integer >= 0, got True$"),
    (lambda: PIDController(kp=1.0, ki=1.0, delay_samples=-1),
     r"^PIDController: delay_samples must be an integer >= 0, got -1$"),
    (lambda: PIDController(kp=1.0, ki=1.0, dt=float("inf")),
     r"^PIDController: dt must be a positive number \[s\], got inf$"),
    (lambda: PDController.at_stiffness(-0.5),
     r"^PDController.at_stiffness: stiffness must be a finite number >= 0 \[-\] \(1 = stiff, "
     r"0.5 = soft\), got -0.5$"),
])
def test_controller_argument_errors_name_the_argument_its_unit_and_the_value(make, message
                                                                             ) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageSignalError, match=message):
        make()


def test_pd_compute_is_the_saturated_law_before_the_delay_line() -> None:
    """kp = 2, kd = 1, dt = 0.5: e = 1.5 after 0.5 gives 3 + (1.5 - 0.5) / 0.5 = 5 V; clipped to
    +-4 V at v_max = 4; the first sample has no derivative; the delay line is left alone."""
    from stages.control.pd import PDState
    pd = PDController(kp=2.0, kd=1.0, dt=0.5, v_max=24.0)
    assert pd.compute(PDState(0.5, (9.0,)), 1.5, 0.0) == (5.0, PDState(1.5, (9.0,)))
    assert pd.compute(PDState(None, (9.0,)), 1.5, 0.0) == (3.0, PDState(1.5, (9.0,)))
    low = PDController(kp=2.0, kd=1.0, dt=0.5, v_max=4.0)
    assert low.compute(PDState(0.5, ()), 1.5, 0.0) == (4.0, PDState(1.5, ()))
    assert low.compute(PDState(-0.5, ()), -1.5, 0.0) == (-4.0, PDState(-1.5, ()))


def test_pid_handover_gives_its_error_and_the_voltage_in_flight() -> None:
    pid = PIDController(kp=1.0, ki=1.0, delay_samples=2)
    assert pid.handover(PIDState(0.25, 3.0, (7.0, 8.0))) == Handover(0.25, None, 8.0, (7.0, 8.0))
    assert pid.handover(PIDState(None, 0.0, ())) == Handover(None, None, 0.0, ())
