"""Calibration targets by hand (a value within tolerance, a band, a non-finite value) and the
calibration's argument errors, raised before any simulation."""

from __future__ import annotations

import math

import pytest

from stages.calibrate import BOUNDS, CalibrationError, Target, calibrate


def test_targets_met_and_residuals_by_hand() -> None:
    point = Target("v", 10.0, "m/s", 0.5, "here")
    assert point.met(10.9) and not point.met(11.1)                # 10 % by default
    assert point.met(10.4, tol=0.05) and not point.met(10.6, tol=0.05)
    assert point.residual(11.0) == pytest.approx(2.0)             # (11 - 10) / 0.5
    band = Target("t", 0.1, "s", 0.01, "there", band=(0.05, 0.15))
    assert band.met(0.05) and band.met(0.15) and not band.met(0.16)
    assert band.residual(0.12) == 0.0                             # inside: no residual
    assert band.residual(0.17) == pytest.approx(2.0)              # 0.02 s beyond, sigma 0.01
    assert band.residual(0.03) == pytest.approx(-2.0)
    for t in (point, band):
        assert not t.met(math.nan) and t.residual(math.inf) == 1e3


@pytest.mark.parametrize("kw, message", [
    ({"max_nfev": 0}, r"calibrate: max_nfev must be a positive integer, got 0"),
    ({"max_nfev": True}, r"calibrate: max_nfev must be a positive integer, got True"),
    ({"free": ("Kb", "mass")}, r"calibrate: cannot fit 'mass'; choose from "),
    ({"free": ()}, r"calibrate: cannot fit nothing; choose from " + ", ".join(BOUNDS)),
])
def test_calibration_argument_errors(kw: dict, message: str) -> None:
    with pytest.raises(CalibrationError, match=message):
        calibrate(progress=False, **kw)
