"""Step metrics by hand on a response written out sample by sample, and the closed-loop result's
defaults (applied voltage = commanded, no contact force or load, stiff mode, no driver fault)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stages import StageSignalError
from stages.results import ClosedLoopResult, step_metrics


def test_step_metrics_by_hand() -> None:
    t = np.arange(8) * 1e-3
    x = np.array([0.0, 0.5, 0.9, 1.1, 1.05, 1.01, 1.0, 1.0] + [1.0] * 4)[:8] * 1e-3
    v = np.array([0.0, 0.5, 0.4, 0.2, -0.05, -0.04, -0.01, 0.0])
    u = np.array([24.0, 24.0, 10.0, 0.0, -3.0, -1.0, 0.0, 0.0])
    m = step_metrics(t, x, v, u, 1e-3, band=0.02)
    assert m.overshoot == pytest.approx(0.1, rel=1e-12)           # 1.1 mm for a 1 mm step
    assert m.peak_velocity == 0.5
    assert m.settling == pytest.approx(5e-3, abs=1e-15)           # inside 2 % from sample 5
    assert m.leaves_saturation == pytest.approx(2e-3, abs=1e-15)  # 24 V until sample 2
    # a negative step, never settled, never saturated
    m = step_metrics(t, -x * 0.5, -v, u * 0.1, -1e-3)
    assert math.isnan(m.settling) and math.isnan(m.leaves_saturation)
    assert m.overshoot == pytest.approx(-0.45, rel=1e-12) and m.peak_velocity == -0.5
    for bad in (0.0, math.nan):
        with pytest.raises(StageSignalError, match=rf"step_metrics: step must be a non-zero "
                                                   rf"number \[m\], got {bad!r}"):
            step_metrics(t, x, v, u, bad)


def test_closed_loop_result_defaults_and_step() -> None:
    t = np.arange(5) * 1e-3
    r = ClosedLoopResult(t, np.full(5, 1e-3), np.array([0.0, 0.4, 0.9, 1.0, 1.0]) * 1e-3,
                         np.zeros(5), np.array([24.0, 12.0, 3.0, 0.0, 0.0]), np.zeros(5),
                         np.array([0.0, 0.4, 0.5, 0.1, 0.0]))
    assert r.applied.tolist() == r.voltage.tolist() and r.applied is not r.voltage
    assert r.contact_force.tolist() == [0.0] * 5 and r.load.tolist() == [0.0] * 5
    assert r.mode.tolist() == ["stiff"] * 5 and not r.driver_fault.any()
    assert r.time_in_mode("stiff") == pytest.approx(5e-3)
    m = r.step_metrics(1e-3)
    assert m.overshoot == pytest.approx(0.0, abs=1e-12) and m.settling == pytest.approx(3e-3)
    with pytest.raises(StageSignalError, match=r"step_metrics: target must be non-zero \[m\]"):
        r.step_metrics(0.0)


def test_closed_loop_result_plots_on_given_axes() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.arange(5) * 1e-3
    r = ClosedLoopResult(t, np.full(5, 1e-3), np.full(5, 1e-3), np.zeros(5), np.zeros(5),
                         np.zeros(5), np.zeros(5))
    fig, axes = plt.subplots(5, 1)
    got = r.plot(axes)
    assert got is axes
    assert axes[0].get_lines()[0].get_ydata().tolist() == [1.0] * 5       # reference [mm]
    plt.close(fig)
