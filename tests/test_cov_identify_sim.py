"""Friction identification's refusals (no logs, a bad band or steady fraction, a carriage that
moves before its step, a voltage that is neither one level nor a ramp), and the simulated
stage's settings and faults (a friction increase slows the carriage at the same voltage, encoder
noise is seeded, closing twice is harmless)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stages.faults import FrictionIncrease
from stages.identify import Drive, IdentificationError, analyse_run, identify_friction
from stages.logs import StageLog
from stages.params import CALIBRATED
from stages.runtime import RuntimeConfigError
from stages.runtime.backends.sim import SimConfig, sim_backend

DRIVE = Drive.from_params(CALIBRATED)
T = np.arange(0, 0.3, 1e-3)


def _run(volts: np.ndarray, counts: np.ndarray, name: str = "run") -> StageLog:
    return StageLog(T, volts, counts, name=name)


def test_identification_refusals() -> None:
    log = _run(np.full(T.size, 12.0), np.floor(np.linspace(0, 3000, T.size)))
    with pytest.raises(IdentificationError, match=r"identify_friction: no logs given"):
        identify_friction([], DRIVE)
    for band in (-1e-3, math.nan, "2"):
        with pytest.raises(IdentificationError, match=rf"band must be a finite number >= 0 "
                                                      rf"\[m/s\], got {band!r}"):
            identify_friction([log], DRIVE, band=band)         # type: ignore[arg-type]
    for frac in (0.0, 1.0):
        with pytest.raises(IdentificationError, match=r"steady_fraction must be in \(0, 1\)"):
            analyse_run(log, DRIVE, steady_fraction=frac)


def test_a_carriage_moving_before_its_step_is_refused() -> None:
    v = np.where(T < 0.1, 0.0, 12.0)
    counts = np.floor(np.linspace(0, 5000, T.size))      # moving all along, from t = 0
    with pytest.raises(IdentificationError, match=r"run 'early': the carriage moves during the "
                                                  r"lead-in before the step at t = 0.1 s; start "
                                                  r"each constant-voltage run from rest"):
        analyse_run(_run(v, counts, "early"), DRIVE)


def test_a_voltage_that_is_neither_a_level_nor_a_ramp_is_refused() -> None:
    v = np.where((T * 1e3).astype(int) % 40 < 20, 6.0, 12.0)     # a square wave
    with pytest.raises(IdentificationError, match=r"run 'square': the voltage is not constant "
                                                  r"after its step \(it takes 2 levels between "
                                                  r"\+6 and \+12 V"):
        analyse_run(_run(v, np.zeros(T.size), "square"), DRIVE)


@pytest.mark.parametrize("kw, message", [
    ({"dt": 0.0}, r"SimConfig: dt must be a positive number \[s\], got 0.0"),
    ({"dt": math.inf}, r"SimConfig: dt must be a positive number \[s\], got inf"),
    ({"count_noise": -1.0}, r"SimConfig: count_noise \[counts\] and current_noise \[A\] must be "
                            r">= 0"),
])
def test_simulated_stage_settings(kw: dict, message: str) -> None:
    with pytest.raises(RuntimeConfigError, match=message):
        SimConfig(**kw)


def test_sim_backend_needs_its_config() -> None:
    with pytest.raises(RuntimeConfigError, match=r"sim_backend: config must be a SimConfig, got "
                                                 r"\{'realtime': False\}"):
        sim_backend({"realtime": False})                       # type: ignore[arg-type]


def _travel(config: SimConfig, volts: float = 24.0, t: float = 0.3) -> float:
    be = sim_backend(config)
    be.drive.enable()
    be.drive.set_voltage(volts)
    be.clock.sleep_until(t)
    x = be.encoder.read().counts / be.counts_per_metre
    be.close()
    be.close()                                                 # idempotent
    return x


def test_more_friction_less_travel_at_the_same_voltage() -> None:
    nominal = _travel(SimConfig(realtime=False))
    doubled = _travel(SimConfig(realtime=False, faults=FrictionIncrease(scale=2.0, t_on=0.0)))
    assert nominal > doubled > 0


def test_encoder_noise_is_seeded() -> None:
    a = [_travel(SimConfig(realtime=False, count_noise=5.0, seed=s), t=0.05) for s in (1, 1, 2)]
    assert a[0] == a[1] != a[2]
