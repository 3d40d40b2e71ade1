"""Closed-loop studies (stages.study): each case equals a direct run, any executor gives the same
result, and the varied names are checked before anything runs."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from bondgraph.batch import Normal, grid, monte_carlo
from stages import CALIBRATED, PDController, StageParameterError, build_stage, run_closed_loop
from stages.study import METRICS, SIGNALS, closed_loop_study


@pytest.fixture(scope="module")
def stage():  # type: ignore[no-untyped-def]
    return build_stage(CALIBRATED)


def test_grid_over_gain_and_resistance_equals_direct_runs(stage) -> None:  # type: ignore[no-untyped-def]
    ctl = PDController(kp=1e5, kd=3800.0)
    cases = grid({"kp": [5e4, 1e5], "R": [CALIBRATED.R, 1.2 * CALIBRATED.R]})
    study = closed_loop_study(stage, cases, 1e-3, 0.2, ctl, progress=False)
    assert study.trajectories.dims == ("kp", "R", "signal", "time")
    assert study.trajectories.shape[:3] == (2, 2, len(SIGNALS))
    for kp in (5e4, 1e5):
        for R in (CALIBRATED.R, 1.2 * CALIBRATED.R):
            direct = run_closed_loop(stage, 1e-3, 0.2, PDController(kp=kp, kd=3800.0),
                                     params=CALIBRATED.replace(R=R))
            got = study.signal("position").sel({"kp": kp, "R": R}).data
            np.testing.assert_array_equal(got, direct.position)
            err = direct.reference - direct.position
            m = study.metrics.sel({"kp": kp, "R": R}).data
            np.testing.assert_allclose(m[list(METRICS).index("max_abs_error")],
                                       np.max(np.abs(err)))
    # physics: a stiffer loop leaves less error at the end of a 0.2 s step
    late = study.metric("rms_error").data
    assert np.all(late[1] < late[0])


def test_an_executor_gives_the_same_monte_carlo(stage) -> None:  # type: ignore[no-untyped-def]
    ctl = PDController(kp=1e5, kd=3800.0)
    mc = monte_carlo({"m": Normal(CALIBRATED.m, 0.1 * CALIBRATED.m)}, 3, seed=2)
    here = closed_loop_study(stage, mc, 5e-4, 0.1, ctl, progress=False)
    with ThreadPoolExecutor(2) as ex:
        there = closed_loop_study(stage, mc, 5e-4, 0.1, ctl, executor=ex, progress=False)
    np.testing.assert_array_equal(here.trajectories.data, there.trajectories.data)
    assert here.metrics.dims == ("sample", "metric")


def test_unknown_names_are_rejected_before_any_run(stage) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageParameterError, match=r"closed_loop_study: .*'Rr'.*controller field"):
        closed_loop_study(stage, grid({"Rr": [1.0]}), 1e-3, 0.1, PDController(kp=1e5),
                          progress=False)


def test_a_process_pool_gives_the_same_result(stage) -> None:  # type: ignore[no-untyped-def]
    ctl = PDController(kp=1e5, kd=3800.0)
    cases = grid({"kd": [2000.0, 3800.0]})
    here = closed_loop_study(stage, cases, 5e-4, 0.05, ctl, progress=False)
    pool = closed_loop_study(stage, cases, 5e-4, 0.05, ctl, workers=2, progress=False)
    np.testing.assert_array_equal(here.trajectories.data, pool.trajectories.data)
