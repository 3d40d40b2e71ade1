"""The optional 20 kHz PWM model of the H-bridge: its mean over a period is the command, the
current ripple is that of an R-L load switched between +-V_supply, the velocity barely ripples."""

import math

import numpy as np
import pytest

from bondgraph import simulate
from stages import CALIBRATED, StageParameterError, StageSignalError, build_stage
from stages.pwm import PWM, PWMMode, run_pwm


@pytest.mark.parametrize("mode", list(PWMMode))
@pytest.mark.parametrize("v", [-24.0, -13.7, -2.4, 0.0, 0.3, 12.0, 23.9, 24.0])
def test_mean_over_a_pwm_period_is_the_commanded_voltage(mode, v):
    pwm = PWM(20e3, 24.0, mode)
    for k in (0, 7, 1234):                          # any period, not only the first
        t0 = k * pwm.period
        assert pwm.mean(v, t0, t0 + pwm.period) == pytest.approx(v, abs=1e-9)
    # sampled finely, the switched signal takes only the bridge's levels and averages to v
    t = (np.arange(20000) + 0.5) * pwm.period / 20000
    sw = np.array([pwm.voltage(v, tk) for tk in t])
    levels = {24.0, -24.0} if mode is PWMMode.BIPOLAR else {0.0, math.copysign(24.0, v)}
    assert set(np.unique(sw)) <= levels
    assert sw.mean() == pytest.approx(v, abs=24.0 / 10000)
    assert np.mean([pwm.ripple(v, tk) for tk in t]) == pytest.approx(0.0, abs=24.0 / 10000)


def test_pwm_saturates_and_checks_its_arguments():
    pwm = PWM()
    assert pwm.duty(30.0) == 1.0 and pwm.mean(-30.0, 0.0, pwm.period) == pytest.approx(-24.0)
    assert PWM(mode=PWMMode.UNIPOLAR).duty(-6.0) == pytest.approx(0.25)
    with pytest.raises(StageParameterError, match="frequency must be"):
        PWM(frequency=0.0)
    with pytest.raises(StageSignalError, match="must be finite"):
        pwm.duty(math.nan)


def test_switched_bridge_current_ripple_and_small_velocity_ripple():
    p = CALIBRATED
    stage = build_stage(p)
    V, T = 12.0, 0.4
    pwm = PWM(20e3, p.V_supply)                     # bipolar: d = 0.75, on 37.5 us, off 12.5 us
    run = run_pwm(stage, V, T, pwm=pwm, steps_per_period=20)
    per = 20
    last = slice(-10 * per - 1, None)               # the last 10 periods, at steady state
    i, v = run.current[last], run.velocity[last]
    # an R-L load with a constant back-EMF switched between +Vs and -Vs: in periodic steady state
    # the current swings by  2 Vs / R (1 - a)(1 - b) / (1 - a b),  a = exp(-d T/tau),
    # b = exp(-(1 - d) T / tau),  tau = L / R
    tau, d = p.L / p.R, pwm.duty(V)
    a, b = math.exp(-d * pwm.period / tau), math.exp(-(1 - d) * pwm.period / tau)
    ripple = 2 * p.V_supply / p.R * (1 - a) * (1 - b) / (1 - a * b)
    assert np.ptp(i) == pytest.approx(ripple, rel=1e-3)
    assert ripple > 0.3                                # a visible current ripple [A]
    # the averaged bridge gives the same mean motion ...
    avg = simulate(stage.system, (0, T), inputs={stage.voltage_input: V, stage.load_input: 0.0},
                   t_eval=[T], rtol=1e-9, atol=1e-12)
    v_avg = float(avg[stage.velocity_output][-1])
    assert np.mean(v[:-1]) == pytest.approx(v_avg, rel=2e-3)
    assert np.mean(i[:-1]) == pytest.approx(float(avg[stage.current_output][-1]), rel=0.02)
    # ... and the carriage, behind the gear and the rotor inertia, barely ripples
    assert np.ptp(v) < 1e-3 * abs(v_avg)
    assert np.mean(run.voltage[:-1]) == pytest.approx(V, abs=1e-9)
