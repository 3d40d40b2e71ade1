"""The closed-loop runner's plant integrator (issue 9): the exponential RK4, 2 steps per tick,
against a Radau reference of the same ODE at rtol 1e-10, on the nominal and on off-nominal
electrical parameters where the 8-step RK4 of earlier versions diverges."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bondgraph import BoundModel
from bondgraph.stepper import Method
from stages import CALIBRATED, PDController, build_stage, run_closed_loop
from stages.control import Chirp
from stages.errors import StageSignalError
from stages.sim import make_plant_stepper, plant_substeps

TICKS = 60          # 60 ms: the 12 V step from rest, breakaway and the first acceleration


def _applied(stage, p):  # type: ignore[no-untyped-def]
    ctl = PDController(kp=1e5, kd=3800.0, dt=1e-3, v_max=p.V_supply, delay_samples=1)
    res = run_closed_loop(stage, Chirp(1e-3, 0.5, 2.0, 2.0), TICKS * 1e-3, ctl, params=p,
                          substeps=8)
    return np.stack([res.applied[:-1], res.load[:-1]], axis=1)


def _replay(stage, p, U, method, substeps):  # type: ignore[no-untyped-def]
    st = make_plant_stepper(stage, 1e-3, substeps, p, method=method)
    x = stage.initial_state(0.0).tolist()
    X = [x]
    for u in U.tolist():
        x = st.step_list(x, u)
        X.append(x)
    return np.array(X)


def _radau(stage, p, U):  # type: ignore[no-untyped-def]
    m = BoundModel(stage.system, stage.parameter_values(p))
    x = stage.initial_state(0.0)
    X = [x]
    for u in U:          # restarted at every tick: the voltage is held (zero-order hold)
        sol = solve_ivp(lambda t, y: m.rhs(y, u), (0.0, 1e-3), x, method="Radau",
                        rtol=1e-10, atol=1e-14, jac=lambda t, y: m.jacobian(y, u))
        x = sol.y[:, -1]
        X.append(x)
    return np.array(X)


@pytest.mark.parametrize("scale", [{}, {"L": 0.25}, {"L": 0.1, "R": 2.0}],
                         ids=["calibrated", "L/4", "L/10,Rx2"])
def test_exponential_step_tracks_radau_where_rk4_may_diverge(scale) -> None:  # type: ignore[no-untyped-def]
    p = CALIBRATED.with_values({k: getattr(CALIBRATED, k) * v for k, v in scale.items()}) \
        if scale else CALIBRATED
    stage = build_stage(p)
    ix = stage.system.state_index(stage.position_state)
    count = 1.0 / stage.encoder.counts_per_metre                # 47.6 nm
    U = _applied(stage, p)
    ref = _radau(stage, p, U)
    assert plant_substeps(stage, p, 1e-3) == 2
    new = _replay(stage, p, U, Method.EXP_RK4, 2)
    assert np.max(np.abs(new[:, ix] - ref[:, ix])) < 0.1 * count       # 4.8 nm
    assert np.max(np.abs(new[:, 0] - ref[:, 0])) < 1e-3          # current [A]
    if not scale:        # nominal: RK4 x 8 is accurate too (0.002 counts here)
        old = _replay(stage, p, U, Method.RK4, 8)
        assert np.max(np.abs(old[:, ix] - ref[:, ix])) < 0.05 * count
    else:                # h = 0.125 ms against L/R <= 23 us: RK4's current blows up
        try:             # the compiled ticker runs into inf; the pure-Python stepper (no C
            old = _replay(stage, p, U, Method.RK4, 8)   # compiler) overflows in math
        except OverflowError:
            return
        assert not np.all(np.isfinite(old)) or np.max(np.abs(old[:, 0])) > 1e3


def test_method_rk4_is_the_old_integrator() -> None:
    stage = build_stage(CALIBRATED)
    ctl = PDController.stiff()
    a = run_closed_loop(stage, 1e-3, 0.05, ctl, method=Method.RK4)
    b = run_closed_loop(stage, 1e-3, 0.05, ctl, stepper_factory=lambda m, dt, n, p:
                        make_plant_stepper(m, dt, 8, p, method=Method.RK4))
    np.testing.assert_array_equal(a.position, b.position)
    with pytest.raises(StageSignalError, match="method must be a bondgraph.Method"):
        make_plant_stepper(stage, 1e-3, 2, CALIBRATED, method="rk4")  # type: ignore[arg-type]
