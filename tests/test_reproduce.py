"""Reproduction building blocks on short runs: step metrics on an analytic response, the Fig. 3
step of the calibrated twin, the root locus trend of Fig. 5b, calibration targets, the CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stages import CALIBRATED
from stages.calibrate import PAPER_TARGETS, Target, step_metrics, step_response
from stages.cli import main


@pytest.fixture(scope="module")
def stage():  # type: ignore[no-untyped-def]
    from stages.model import build_stage
    return build_stage(CALIBRATED)


def test_step_metrics_of_a_second_order_response() -> None:
    zeta, wn = 0.5, 40.0
    t = np.arange(0, 1.0, 1e-4)
    wd = wn * math.sqrt(1 - zeta ** 2)
    x = 1e-3 * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                               * np.sin(wd * t)))
    v = np.gradient(x, t)
    m = step_metrics(t, x, v, np.zeros_like(t), 1e-3)
    assert m.overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)),
                                        rel=1e-3)
    assert m.settling == pytest.approx(0.19, abs=0.03)  # ~ 4 / (zeta wn) for 2 %
    assert abs(m.steady_state_error) < 1e-8


def test_calibrated_step_reproduces_fig3_within_tolerances(stage) -> None:  # type: ignore[no-untyped-def]
    r = step_response(stage, CALIBRATED, duration=0.5)
    m = step_metrics(r.t, r.x, r.v, r.u, 1e-3)
    assert m.peak_velocity == pytest.approx(11e-3, rel=0.1)
    assert m.overshoot == pytest.approx(0.1625, rel=0.1)
    assert 0.18 < m.settling < 0.3
    assert abs(m.steady_state_error) < 1e-5  # < 1 % of the step
    assert 0.06 < m.leaves_saturation < 0.12
    assert np.max(np.abs(r.u)) == pytest.approx(24.0)  # saturates at the supply
    assert r.counts.dtype == np.int64


def test_dominant_roots_real_when_stiff_complex_when_softer(stage) -> None:  # type: ignore[no-untyped-def]
    from stages.reproduce import KD_STIFF, _dominant, closed_loop_roots
    _, stiff = closed_loop_roots(stage, CALIBRATED, 1e5, KD_STIFF)
    _, soft = closed_loop_roots(stage, CALIBRATED, 0.5e5, 0.5 * KD_STIFF)
    ds, dw = _dominant(stiff), _dominant(soft)
    assert np.all(np.abs(ds.imag) < 1e-6) and np.all(ds.real < 0)
    assert np.any(np.abs(dw.imag) > 1e-3) and np.max(dw.real) > np.max(ds.real)


def test_band_targets_have_zero_residual_inside() -> None:
    tg = Target("x", 0.1, "s", 0.01, "here", band=(0.05, 0.15))
    assert tg.residual(0.07) == 0.0 and tg.residual(0.16) == pytest.approx(1.0)
    assert {t.name for t in PAPER_TARGETS} >= {"v_term_+24", "step_overshoot"}
    # the calibrated set records what it was fitted to
    assert "PAPER_TARGETS" in CALIBRATED.info["R"].fitted_to


def test_cli_identify_on_logs_and_errors(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from stages.logs import StageLog, write_log
    t = np.arange(0, 0.3, 1e-3)
    paths = []
    for V, v in ((12.0, 6e-3), (24.0, 12e-3), (-12.0, -5e-3), (-24.0, -10e-3)):
        x = v * (t - 0.03 * (1 - np.exp(-t / 0.03)))
        paths.append(str(write_log(tmp_path / f"{V}.csv", StageLog(
            t, np.full(t.size, V), np.floor(x * 2.1e7)))))
    assert main(["identify", *paths, "--out", str(tmp_path / "id")]) == 0
    assert (tmp_path / "id" / "friction.png").exists()
    assert "| positive |" in capsys.readouterr().out
    bad = tmp_path / "bad.csv"
    bad.write_text("time [s],voltage [V]\n0,1\n")
    assert main(["identify", str(bad)]) == 2
    assert "missing column(s) counts [-]" in capsys.readouterr().err
