"""Closed loop: the discrete PD controller and the 1 mm step of Fig. 3 (K = 0.1 V/um = 1e5 V/m),
an obstruction during a sine, both friction realisations."""

import math

import numpy as np
import pytest

from bondgraph.codegen import Backend, CodegenWarning, compiler_available
from stages.control import Measurement
from stages import (CALIBRATED, PAPER_K, FrictionChange, FrictionModel, Obstruction,
                    PDController, StageParameterError, StageSignalError, Wall, build_stage,
                    make_plant_stepper, run_closed_loop)


@pytest.fixture(scope="module")
def smooth():
    return build_stage(CALIBRATED)


def test_pd_controller_by_hand():
    c = PDController(kp=1e5, kd=10.0, dt=1e-3, v_max=24.0, delay_samples=1)
    s = c.init()

    def m(x):
        return Measurement(0.0, 0, x)

    u0, s = c.step(s, 0.0, m(0.0), 1e-4)          # computes 10 V (no derivative on the first sample)
    assert u0 == 0.0                       # ... applied one sample later
    u1, s = c.step(s, 1e-3, m(0.5e-4), 1e-4)       # e = 5e-5: 5 V + 10 * (5e-5 - 1e-4) / 1e-3 = 4.5 V
    assert u1 == pytest.approx(10.0)
    u2, s = c.step(s, 2e-3, m(-1.0), 0.0)
    assert u2 == pytest.approx(4.5)
    u3, _ = c.step(s, 3e-3, m(0.0), 0.0)
    assert u3 == 24.0                      # saturated
    with pytest.raises(StageSignalError, match="kp must be"):
        PDController(kp=-1.0)
    with pytest.raises(StageSignalError, match="delay_samples"):
        PDController(kp=1.0, delay_samples=1.5)


@pytest.fixture(scope="module")
def step(smooth):
    return run_closed_loop(smooth, 1e-3, 0.6, PDController(kp=PAPER_K))


def test_one_mm_step_saturates_and_settles_plausibly(step, smooth):
    m = step.step_metrics(1e-3)
    assert step.voltage.max() == 24.0                          # effort saturates (Fig. 3a)
    sat = step.t[step.voltage >= 24.0]
    assert sat[0] <= 2e-3 and 0.03 < sat[-1] < 0.15             # leaves saturation ~0.1 s
    assert 0.05 < m.overshoot < 0.30                            # paper: 16.25 %
    assert 0.1 < m.settling < 0.4                               # paper: 0.24 s
    assert 8e-3 < m.peak_velocity < 13e-3                       # paper: 11 mm/s
    assert abs(m.steady_state_error) < 10e-6                    # near zero
    assert step.counts.dtype == np.int64
    assert np.array_equal(step.counts, smooth.counts(step.position))


def test_stick_slip_realisation_agrees_with_smooth_on_the_step(step):
    ks = build_stage(CALIBRATED, friction=FrictionModel.STICK_SLIP)
    r = run_closed_loop(ks, 1e-3, 0.6, PDController(kp=PAPER_K))
    a, b = r.step_metrics(1e-3), step.step_metrics(1e-3)
    assert a.peak_velocity == pytest.approx(b.peak_velocity, rel=0.01)
    assert a.overshoot == pytest.approx(b.overshoot, rel=0.05)
    # at rest the stuck carriage no longer moves
    assert np.ptp(r.position[-100:]) < 1e-9


def test_wall_during_a_sine_raises_the_error_until_it_is_removed():
    wall = Wall(position=0.5e-3, t_on=0.0, t_off=1.0)
    st = build_stage(CALIBRATED, obstruction=Obstruction(wall=wall))
    ref = lambda t: 1e-3 * math.sin(2 * math.pi * 0.5 * t)  # noqa: E731
    r = run_closed_loop(st, ref, 3.0, PDController(kp=PAPER_K))
    err = np.abs(r.error)
    on = (r.t > 0.3) & (r.t < 1.0)
    during, after = err[on], err[r.t > 1.6]     # the same positive half-wave, with / without
    assert during.max() > 3 * after.max()       # reference to 1 mm, wall at 0.5 mm
    assert r.position[r.t > 2.0].max() > 0.8e-3  # back to normal once removed
    assert r.voltage[on].max() == 24.0
    assert r.position[on].max() < 0.5e-3 + 0.2e-3


def test_runner_argument_errors(smooth):
    with pytest.raises(StageSignalError, match="one value per tick"):
        run_closed_loop(smooth, np.zeros(5), 0.1, PDController(kp=1.0))
    # a wall on a model built without one: the runner adds the contact (compiled once)
    r = run_closed_loop(smooth, 1e-3, 0.1, PDController(kp=PAPER_K),
                        obstruction=Obstruction(wall=Wall(position=0.2e-3)))
    assert r.position.max() < 0.2e-3 + 0.2e-3 and r.contact_force.max() > 0   # no wall: 1 mm


# ----------------------------------------------------------- compiled default vs Python stepper
needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")


@needs_cc
@pytest.mark.parametrize("case", ["step", "sine"])
def test_compiled_default_stepper_agrees_with_the_python_stepper(smooth, case):
    # the same RK4 formula in C and in Python: the runs must agree to rounding, including the
    # integer counts the controller saw (a count that flipped would show as 47.6 nm)
    from bondgraph.codegen.backends import CTicker
    assert isinstance(make_plant_stepper(smooth, 1e-3, 8, CALIBRATED), CTicker)
    if case == "step":
        ref, T, ctl = 1e-3, 0.4, PDController(kp=PAPER_K)
    else:
        ref, T = (lambda t: 0.5e-3 * math.sin(2 * math.pi * 2.0 * t)), 0.6  # noqa: E731
        ctl = PDController(kp=PAPER_K, kd=3800.0)
    a = run_closed_loop(smooth, ref, T, ctl)
    b = run_closed_loop(smooth, ref, T, ctl, backend=Backend.NUMPY)
    assert np.array_equal(a.counts, b.counts)
    assert np.max(np.abs(a.position - b.position)) < 1e-9 * 1e-3   # 1e-9 of the 1 mm scale
    assert np.max(np.abs(a.voltage - b.voltage)) < 1e-9 * 24.0
    assert np.max(np.abs(a.velocity - b.velocity)) < 1e-9 * 12e-3
    assert np.max(np.abs(a.current - b.current)) < 1e-9 * 4.0
    # quantisation is on: the measurement moves in whole counts of 47.6 nm
    assert np.ptp(a.counts) > 1000 and a.counts.dtype == np.int64


def test_without_a_compiler_the_runner_warns_and_uses_the_python_stepper(smooth, monkeypatch):
    import stages.plant
    from bondgraph.stepper import Stepper
    monkeypatch.setattr(stages.plant, "compiler_available", lambda: False)
    with pytest.warns(CodegenWarning, match="no C compiler"):
        st = make_plant_stepper(smooth, 1e-3, 8, CALIBRATED)
    assert isinstance(st, Stepper)
    with pytest.warns(CodegenWarning):
        r = run_closed_loop(smooth, 1e-4, 0.02, PDController(kp=PAPER_K))
    assert r.voltage[1] == pytest.approx(10.0)   # 1e5 V/m * 0.1 mm, one sample late
    with pytest.raises(StageSignalError, match="backend must be"):
        make_plant_stepper(smooth, 1e-3, 8, CALIBRATED, backend="c")


# ------------------------------------------------------------------------------ friction change
def _terminal_velocity(p, V):
    """Steady state of Eq. (1)-(4) by hand: di/dt = 0 and dw/dt = 0 with the driving efficiency
    give  V = R i + Kb Kg v / pitch  and  Ka Kg i = pitch F(v) / xi,  F = the smooth law."""
    from scipy.optimize import brentq
    pitch, law = p.screw_ratio, p.friction_law()

    def g(v):
        i = pitch * float(law.smooth(v, p.v_reg)) / (p.xi * p.Ka * p.Kg)
        return V - p.R * i - p.Kb * p.Kg * v / pitch
    return brentq(g, 1e-5, 24.0 * pitch / (p.Kb * p.Kg))


def test_friction_change_at_a_time_gives_the_new_terminal_velocity(smooth):
    # reference 1 m away: the PD saturates at +24 V for the whole run, an open-loop 24 V run
    change = FrictionChange(t=0.5, scale=1.5, values={"b_neg": 1.0})
    assert change.apply(CALIBRATED).b_pos == pytest.approx(1.5 * CALIBRATED.b_pos)
    assert change.apply(CALIBRATED).Fc_pos == pytest.approx(1.5 * CALIBRATED.Fc_pos)
    assert change.apply(CALIBRATED).b_neg == 1.0        # explicit values after the scale
    obs = Obstruction(friction_change=FrictionChange(t=0.5, scale=2.0))
    r = run_closed_loop(smooth, 1.0, 1.0, PDController(kp=PAPER_K), obstruction=obs)
    assert np.all(r.voltage[1:] == 24.0)
    v_before = _terminal_velocity(CALIBRATED, 24.0)
    v_after = _terminal_velocity(obs.friction_change.apply(CALIBRATED), 24.0)
    assert v_before == pytest.approx(12.2e-3, rel=0.02)           # Fig. 2b
    assert r.velocity[r.t < 0.5][-1] == pytest.approx(v_before, rel=2e-3)
    assert r.velocity[-1] == pytest.approx(v_after, rel=2e-3)
    assert v_after < 0.9 * v_before                                  # a visible change
    k = int(np.searchsorted(r.t, 0.5))
    assert r.velocity[k] == pytest.approx(v_before, rel=2e-3)       # not before t = 0.5 s
    with pytest.raises(StageParameterError, match="scale must be"):
        FrictionChange(t=0.0, scale=-1.0)
