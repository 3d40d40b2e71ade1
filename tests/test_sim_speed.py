"""The closed loop's fast path for a plain PD (stages.sim_kernels) is the general loop to the
last bit: the same run through a controller the runner does not recognise must agree exactly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from stages import CALIBRATED, build_stage, run_closed_loop
from stages.control import Chirp, PDController


@dataclass(frozen=True)
class _Wrapped:
    """A PD the runner does not know: it takes the general path (Measurement, step())."""

    inner: PDController

    @property
    def dt(self) -> float:
        return self.inner.dt

    @property
    def v_max(self) -> float:
        return self.inner.v_max

    def init(self):  # type: ignore[no-untyped-def]
        return self.inner.init()

    def step(self, state, t, measurement, reference):  # type: ignore[no-untyped-def]
        return self.inner.step(state, t, measurement, reference)


@pytest.mark.parametrize("ctl", [PDController.stiff(),
                                 PDController(kp=1e5, kd=0.0, delay_samples=0),
                                 PDController(kp=1e5, kd=3800.0, v_max=30.0)])
def test_fast_pd_path_equals_the_general_loop(ctl: PDController) -> None:
    stage = build_stage(CALIBRATED)
    ref = Chirp(1e-3, 0.5, 2.0, 1.0)
    fast = run_closed_loop(stage, ref, 0.6, ctl, load=5.0)
    slow = run_closed_loop(stage, ref, 0.6, _Wrapped(ctl), load=5.0)
    for name in ("position", "counts", "voltage", "applied", "current", "velocity", "load"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert list(fast.mode) == list(slow.mode) == ["stiff"] * fast.t.size
    # the bridge clips a controller that may ask for more than the supply
    assert np.max(np.abs(fast.applied)) <= CALIBRATED.V_supply
    assert np.max(np.abs(fast.error[300:])) < 0.3e-3     # and it tracks (a real run)


@pytest.mark.parametrize("wrap", [False, True])
def test_a_diverging_plant_is_a_named_error_on_both_paths(wrap: bool) -> None:
    from stages.errors import StageSimulationError
    from bondgraph.stepper import Method
    # one RK4 step per 1 ms tick against L/R = 0.093 ms: the current diverges
    ctl = PDController.stiff()
    with pytest.raises(StageSimulationError, match="non-finite at t = .* raise substeps"):
        run_closed_loop(build_stage(CALIBRATED), 1e-3, 0.5, _Wrapped(ctl) if wrap else ctl,
                        substeps=1, method=Method.RK4)
