"""The reference trajectories by hand where the nominal tests do not look (the survivors of the
mutation run of ``stages/control/references.py``): every argument error with its whole message
(owner, role, unit, value), a scalar time giving a Python float, a single-precision time grid
read as the double-precision numbers it holds, the sine's start time, the chirp before and at
the ends of its sweep, the trapezoid's acceleration on each phase with the phases half-open at
their exact boundaries, and the move ending exactly on its target (no rounding residue that a
position loop would hold as a steady error)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from stages import StageSignalError
from stages.control import Chirp, Sine, Step, Trapezoid

# (class, valid keyword arguments, role, unit, must be positive)
ROLES = [
    (Step, {"amplitude": 1.0}, "amplitude", "m", False),
    (Step, {"amplitude": 1.0}, "t0", "s", False),
    (Step, {"amplitude": 1.0}, "initial", "m", False),
    (Sine, {"amplitude": 1.0, "frequency": 1.0}, "amplitude", "m", False),
    (Sine, {"amplitude": 1.0, "frequency": 1.0}, "frequency", "Hz", True),
    (Sine, {"amplitude": 1.0, "frequency": 1.0}, "phase", "rad", False),
    (Sine, {"amplitude": 1.0, "frequency": 1.0}, "offset", "m", False),
    (Sine, {"amplitude": 1.0, "frequency": 1.0}, "t0", "s", False),
    (Chirp, {"amplitude": 1.0}, "amplitude", "m", False),
    (Chirp, {"amplitude": 1.0}, "f0", "Hz", True),
    (Chirp, {"amplitude": 1.0}, "f1", "Hz", True),
    (Chirp, {"amplitude": 1.0}, "duration", "s", True),
    (Trapezoid, {"distance": 1.0, "v_max": 1.0, "a_max": 1.0}, "distance", "m", False),
    (Trapezoid, {"distance": 1.0, "v_max": 1.0, "a_max": 1.0}, "v_max", "m/s", True),
    (Trapezoid, {"distance": 1.0, "v_max": 1.0, "a_max": 1.0}, "a_max", "m/s^2", True),
    (Trapezoid, {"distance": 1.0, "v_max": 1.0, "a_max": 1.0}, "start", "m", False),
    (Trapezoid, {"distance": 1.0, "v_max": 1.0, "a_max": 1.0}, "t0", "s", False),
]
IDS = [f"{c.__name__}.{role}" for c, _, role, _, _ in ROLES]


def _full(text: str) -> str:
    return "^" + re.escape(text) + "$"


@pytest.mark.parametrize("cls, kw, role, unit, positive", ROLES, ids=IDS)
def test_every_argument_error_names_the_reference_the_role_and_the_unit(
        cls, kw, role, unit, positive) -> None:  # type: ignore[no-untyped-def]
    name = cls.__name__
    for bad in ("abc", None):
        with pytest.raises(StageSignalError,
                           match=_full(f"{name}: {role} must be a number [{unit}], got {bad!r}")):
            cls(**{**kw, role: bad})
    kind = "positive" if positive else "finite"
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(StageSignalError,
                           match=_full(f"{name}: {role} must be a {kind} number [{unit}], "
                                       f"got {bad!r}")):
            cls(**{**kw, role: bad})
    if positive:
        for bad in (0.0, -1e-3):
            with pytest.raises(StageSignalError,
                               match=_full(f"{name}: {role} must be a positive number [{unit}], "
                                           f"got {bad!r}")):
                cls(**{**kw, role: bad})
        cls(**{**kw, role: 0.5})            # a positive value below one is fine
    else:
        cls(**{**kw, role: -0.5})           # a finite negative value is fine


# a start time just above a single-precision number, so that rounding it to single
# precision would move it below that time sample
T32 = float(np.float32(0.1))
REFS = [
    Step(amplitude=1e-3, t0=T32 + 1e-9, initial=2e-4),
    Sine(amplitude=2e-3, frequency=1.7, phase=0.3, offset=1e-4, t0=T32 + 1e-9),
    Chirp(amplitude=1e-3, f0=0.5, f1=3.0, duration=float(np.float32(0.3)) - 1e-9),
    Trapezoid(distance=-1e-3, v_max=4e-3, a_max=0.05, start=1e-4, t0=T32 + 1e-9),
]


def _methods(r):  # type: ignore[no-untyped-def]
    out = [r, r.velocity, r.acceleration]
    if isinstance(r, Chirp):
        out.append(r.frequency)
    return out


@pytest.mark.parametrize("r", REFS, ids=lambda r: type(r).__name__)
def test_a_scalar_time_gives_a_python_float_and_an_array_an_array(r) -> None:  # type: ignore[no-untyped-def]
    grid = np.array([0.0, 0.05, 0.1, 0.2, 0.35, 0.8])
    for f in _methods(r):
        ys = f(grid)
        assert isinstance(ys, np.ndarray) and ys.shape == grid.shape
        for t, y in zip(grid, ys):
            v = f(float(t))
            assert type(v) is float and v == y


@pytest.mark.parametrize("r", REFS, ids=lambda r: type(r).__name__)
def test_a_single_precision_time_grid_is_read_in_double_precision(r) -> None:  # type: ignore[no-untyped-def]
    """The references compute in float64 whatever the grid's dtype: a float32 grid gives
    exactly the values of the same numbers as float64 (also at the sample next to the start
    time, which rounding the start to single precision would move)."""
    g32 = np.array([0.0, 0.05, 0.1, 0.15, 0.3, 0.45, 0.7], dtype=np.float32)
    g64 = g32.astype(np.float64)
    for f in _methods(r):
        y32, y64 = f(g32), f(g64)
        assert y32.dtype == np.float64
        assert np.array_equal(y32, y64)


def test_the_step_at_its_start_time_and_the_sample_just_before() -> None:
    s = REFS[0]
    assert s(T32) == 2e-4                      # t = 0.10000000149 < t0 = 0.10000000249
    assert s(T32 + 1e-9) == 2e-4 + 1e-3


def test_the_sine_starts_at_its_start_time() -> None:
    """offset + A sin(2 pi f (t - t0) + phase), held at offset + A sin(phase) before t0:
    f = 0.25 Hz, t0 = 1 s: a quarter period after the start the sine is at its crest."""
    s = Sine(amplitude=2.0, frequency=0.25, phase=0.0, offset=0.5, t0=1.0)
    assert s(0.0) == 0.5 and s(1.0) == 0.5
    assert s(2.0) == pytest.approx(2.5, abs=1e-15)
    assert s(3.0) == pytest.approx(0.5, abs=1e-15)
    w = 2 * math.pi * 0.25
    assert s.velocity(0.5) == 0.0 and s.velocity(1.0) == pytest.approx(2.0 * w, rel=1e-15)
    assert s.acceleration(0.5) == 0.0 and s.acceleration(2.0) == pytest.approx(-2.0 * w * w,
                                                                                rel=1e-15)


def test_the_chirp_before_and_at_both_ends_of_its_sweep() -> None:
    """Before t = 0 the chirp is at rest and its frequency is f0; on 0 <= t <= T (closed, as
    the frequency is clipped) the acceleration carries the sweep term A dw/dt cos(phi), with
    dw/dt = 2 pi (f1 - f0) / T; after T the frequency is f1 and dw/dt = 0."""
    a, f0, f1, T = 1e-3, 0.5, 2.0, 4.0
    c = Chirp(amplitude=a, f0=f0, f1=f1, duration=T)
    assert c.frequency(-1.0) == f0 and c.frequency(T + 1.0) == f1
    assert c(-1.0) == 0.0 and c.velocity(-1.0) == 0.0 and c.acceleration(-1.0) == 0.0
    dw = 2 * math.pi * (f1 - f0) / T
    assert c(0.0) == 0.0
    assert c.velocity(0.0) == pytest.approx(a * 2 * math.pi * f0, rel=1e-15)
    assert c.acceleration(0.0) == pytest.approx(a * dw, rel=1e-15)      # phi = 0: cos = 1
    phi = 2 * math.pi * (f0 * T + 0.5 * (f1 - f0) * T)                  # = 2 pi * 5
    w = 2 * math.pi * f1
    assert c.acceleration(T) == pytest.approx(a * (dw * math.cos(phi) - w * w * math.sin(phi)),
                                              rel=1e-12)
    assert c.acceleration(T) == pytest.approx(a * dw, rel=1e-9)
    t = T + 0.1
    assert c.acceleration(t) == pytest.approx(-a * w * w * math.sin(phi + w * 0.1), rel=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_trapezoid_acceleration_on_each_half_open_phase(sign: float) -> None:
    """distance 3, v_max 1, a_max 1: accelerate on [0, 1), cruise on [1, 3), decelerate on
    [3, 4), at rest from 4 (all boundaries exact in binary); times from t0 = 2."""
    r = Trapezoid(distance=3.0 * sign, v_max=1.0, a_max=1.0, start=0.5, t0=2.0)
    assert (r.t_acc, r.t_cruise, r.duration) == (1.0, 2.0, 4.0)
    taus = [-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 3.5, 4.0, 5.0]
    acc = [0.0, 1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0]
    vel = [0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.0, 0.0]
    pos = [0.0, 0.0, 0.125, 0.5, 1.5, 2.5, 2.875, 3.0, 3.0]
    for tau, a, v, s in zip(taus, acc, vel, pos):
        t = 2.0 + tau
        assert r.acceleration(t) == sign * a, tau
        assert r.velocity(t) == sign * v, tau
        assert r(t) == 0.5 + sign * s, tau


def test_trapezoid_acceleration_of_a_triangular_move() -> None:
    """A move too short for v_max: peak sqrt(d a) = sqrt(0.25 * 4) = 1 at t = 0.5 s, no
    cruise; the acceleration is +4 on [0, 0.5), -4 on [0.5, 1), 0 after."""
    r = Trapezoid(distance=0.25, v_max=10.0, a_max=4.0)
    assert (r.v_peak, r.t_acc, r.t_cruise) == (1.0, 0.25, 0.0)
    assert [r.acceleration(t) for t in (0.0, 0.2, 0.25, 0.4, 0.5, 0.7)] == \
        [4.0, 4.0, -4.0, -4.0, 0.0, 0.0]


@pytest.mark.parametrize("d, vmax, amax, start", [
    (1e-3, 3e-3, 0.07, 0.0), (-2.3e-3, 4.1e-3, 0.013, 1e-4), (0.7e-3, 9e-3, 0.11, -3e-4),
    (1.1e-2, 2.9e-3, 0.037, 0.0)])
def test_the_move_ends_exactly_on_its_target(d: float, vmax: float, amax: float,
                                             start: float) -> None:
    """From the end of the move on the reference is exactly start + distance (not the sum of
    the three phases, which rounds), also at the exact end time."""
    r = Trapezoid(distance=d, v_max=vmax, a_max=amax, start=start)
    end = r.duration
    for t in (end, end + 1e-3, end + 0.5 * r.t_acc, end + 0.5, end + 20.0):
        assert r(t) == start + d, t
        assert r.acceleration(t) == 0.0
        assert r.velocity(t) == pytest.approx(0.0, abs=1e-15)    # (v_peak - a t_acc rounds)


def test_the_sine_with_a_phase_from_its_start_time_on() -> None:
    """With phase phi the sine's velocity and acceleration are on from t0 inclusive:
    at t0, v = A w cos(phi) and a = -A w^2 sin(phi); a quarter period later a = -A w^2
    cos(phi) (sin(pi/2 + phi))."""
    A, f, phi, t0 = 2.0, 0.25, 0.5, 1.0
    s = Sine(amplitude=A, frequency=f, phase=phi, t0=t0)
    w = 2 * math.pi * f
    assert s(0.0) == A * math.sin(phi)
    assert s.velocity(t0) == pytest.approx(A * w * math.cos(phi), rel=1e-15)
    assert s.acceleration(t0) == pytest.approx(-A * w * w * math.sin(phi), rel=1e-15)
    assert s.acceleration(t0 + 1.0) == pytest.approx(-A * w * w * math.cos(phi), rel=1e-14)
    assert s(t0 + 1.0) == pytest.approx(A * math.cos(phi), rel=1e-15)
