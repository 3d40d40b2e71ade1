"""Thread efficiencies of a sliding screw by hand and the lead screw's argument errors.

eta_drive = tan(lam) / tan(lam + rho), eta_back = tan(lam - rho) / tan(lam) with the friction
angle rho = atan(mu / cos(alpha)) (Shigley, power screws). For a square thread (alpha = 0) with
mu = tan(rho) the closed forms below are exact: at lam = 45 deg and rho = 15 deg,
eta_drive = 1 / tan(60 deg) = 1 / sqrt(3) and eta_back = tan(30 deg) = 1 / sqrt(3).
"""

from __future__ import annotations

import math

import pytest

from bondgraph.components.leadscrew import LossyLeadScrew
from bondgraph.components.leadscrew import thread_efficiencies
from bondgraph.errors import ParameterError
from bondgraph.symbols import Parameter


def test_square_thread_at_45_degrees_by_hand() -> None:
    d, b = thread_efficiencies(math.radians(45.0), math.tan(math.radians(15.0)), 0.0)
    assert d == pytest.approx(1 / math.sqrt(3), rel=1e-12)
    assert b == pytest.approx(1 / math.sqrt(3), rel=1e-12)


def test_trapezoidal_thread_friction_angle_and_self_locking() -> None:
    """alpha = 15 deg raises the friction angle to atan(mu / cos 15 deg); a 2 mm lead on a
    4 mm radius (lam = atan(p / r) = 4.55 deg) with mu = 0.1 (rho = 5.91 deg) self-locks."""
    lam, mu, alpha = 0.3, 0.2, math.radians(15.0)
    rho = math.atan(mu / math.cos(alpha))
    d, b = thread_efficiencies(lam, mu)
    assert d == pytest.approx(math.tan(lam) / math.tan(lam + rho), rel=1e-12)
    assert b == pytest.approx(math.tan(lam - rho) / math.tan(lam), rel=1e-12)
    lam2 = math.atan(2e-3 / (2 * math.pi) / 4e-3)
    assert thread_efficiencies(lam2, 0.1)[1] < 0 < thread_efficiencies(lam2, 0.1)[0] < 1
    assert thread_efficiencies(lam, 0.0) == pytest.approx((1.0, 1.0), rel=1e-12)


@pytest.mark.parametrize("args, message", [
    ((0.0, 0.1), r"thread_efficiencies: lead_angle must be in \(0, pi/2\) \[rad\], got 0\.0"),
    ((math.pi / 2, 0.1), r"lead_angle must be in \(0, pi/2\) \[rad\], got 1\.57"),
    ((0.3, -0.1), r"thread_efficiencies: mu must be >= 0 \[-\], got -0\.1"),
    ((0.3, float("inf")), r"thread_efficiencies: mu must be >= 0 \[-\], got inf"),
    ((0.3, 0.1, -0.1), r"thread_efficiencies: thread_half_angle must be in \[0, pi/2\) \[rad\], "
                       r"got -0\.1"),
])
def test_thread_efficiency_arguments(args: tuple[float, ...], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        thread_efficiencies(*args)


@pytest.mark.parametrize("kwargs, message", [
    ({"lead": 2e-3, "eta_drive": 1.2},
     r"LossyLeadScrew 'screw': eta_drive must be in \(0, 1\], got 1\.2"),
    ({"lead": 2e-3, "eta_drive": Parameter("ed", 1.5)},
     r"LossyLeadScrew 'screw': eta_drive must be in \(0, 1\], got 1\.5"),
    ({"lead": 2e-3, "eta_back": 1.1},
     r"LossyLeadScrew 'screw': eta_back must be <= 1 \(<= 0 means self-locking\), got 1\.1"),
    ({"lead": 2e-3, "r_s": 4e-3},
     r"LossyLeadScrew 'screw': give either lead \[m\] or both r_s \[m\] and lead_angle \[rad\]"),
])
def test_lead_screw_arguments(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        LossyLeadScrew("screw", **kwargs)


def test_self_locking_flag_follows_the_back_efficiency() -> None:
    assert LossyLeadScrew("s", lead=2e-3, eta_back=0.0).self_locking
    assert not LossyLeadScrew("s", lead=2e-3, eta_back=0.3).self_locking
