"""References against their analytic formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stages import StageSignalError
from stages.control import Chirp, Sine, Step, Trapezoid


def test_step_and_sine() -> None:
    t = np.array([0.0, 0.1, 0.2])
    assert np.array_equal(Step(2e-3, t0=0.1)(t), [0.0, 2e-3, 2e-3])
    assert isinstance(Step(1.0)(0.5), float)
    s = Sine(amplitude=1e-3, frequency=2.0, phase=0.3, offset=5e-4)
    tt = np.linspace(0, 2, 2001)
    assert np.allclose(s(tt), 5e-4 + 1e-3 * np.sin(4 * np.pi * tt + 0.3), rtol=0, atol=1e-15)
    assert np.allclose(s.velocity(tt), 1e-3 * 4 * np.pi * np.cos(4 * np.pi * tt + 0.3))


def test_chirp_is_the_papers_sweep_and_its_derivatives_are_consistent() -> None:
    c = Chirp(amplitude=1e-3, f0=0.5, f1=2.0, duration=25.0)
    t = np.linspace(0, 30, 300001)
    k = 1.5 / 25.0
    inside = t <= 25.0
    want = 1e-3 * np.sin(2 * np.pi * (0.5 * t + 0.5 * k * t ** 2))
    assert np.allclose(c(t)[inside], want[inside], atol=1e-15)
    # after the sweep: 2 Hz, phase continuous
    ph25 = 2 * np.pi * (0.5 * 25 + 0.5 * k * 625)
    assert np.allclose(c(t)[~inside], 1e-3 * np.sin(ph25 + 4 * np.pi * (t[~inside] - 25)),
                       atol=1e-12)
    # velocity and acceleration are the derivatives (central differences, h = 1e-4 s)
    dt = t[1] - t[0]
    v_num = np.gradient(c(t), dt)
    assert np.max(np.abs(v_num[1:-1] - c.velocity(t)[1:-1])) < 1e-3 * 1e-3 * 2 * np.pi * 2
    a_num = np.gradient(c.velocity(t), dt)
    sel = np.abs(t - 25.0) > 1e-3
    assert np.max(np.abs((a_num - c.acceleration(t))[sel][1:-1])) < 1e-6


@pytest.mark.parametrize("d, vmax, amax", [(2e-3, 4e-3, 0.02), (-3e-3, 1e-3, 0.01),
                                           (1e-4, 4e-3, 0.02)])   # the last one triangular
def test_trapezoid_area_is_the_distance_and_limits_hold(d: float, vmax: float, amax: float
                                                         ) -> None:
    r = Trapezoid(distance=d, v_max=vmax, a_max=amax, start=1e-3, t0=0.2)
    t = np.linspace(0, 0.2 + r.duration + 0.3, 400001)
    v = r.velocity(t)
    area = np.trapezoid(v, t) if hasattr(np, "trapezoid") else np.trapz(v, t)
    assert area == pytest.approx(d, rel=1e-5)
    assert np.max(np.abs(v)) <= vmax * (1 + 1e-12)
    assert np.max(np.abs(r.acceleration(t))) <= amax * (1 + 1e-12)
    assert r(t[0]) == 1e-3 and r(t[-1]) == pytest.approx(1e-3 + d, abs=1e-15)
    # analytic: position is the integral of the velocity, velocity of the acceleration
    h = t[1] - t[0]
    assert np.max(np.abs(np.gradient(r(t), h) - v)) < amax * h * 2
    v_peak = min(vmax, math.sqrt(abs(d) * amax))
    assert r.v_peak == pytest.approx(v_peak)
    assert r.duration == pytest.approx(abs(d) / v_peak + v_peak / amax)


@pytest.mark.parametrize("make, match", [
    (lambda: Sine(amplitude=1.0, frequency=0.0), r"Sine: frequency must be a positive number"),
    (lambda: Chirp(amplitude=1.0, duration=-1.0), r"Chirp: duration must be a positive"),
    (lambda: Trapezoid(distance=1.0, v_max=0.0, a_max=1.0), r"Trapezoid: v_max must be a posit"),
    (lambda: Step(amplitude="x"), r"Step: amplitude must be a number \[m\]"),  # type: ignore
    (lambda: Step(amplitude=math.inf), r"Step: amplitude must be a finite number"),
])
def test_bad_references(make, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageSignalError, match=match):
        make()
