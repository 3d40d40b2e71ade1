"""The opt-in one-quadrant H-bridge (``BridgeMode.ONE_QUADRANT``) against hand calculations.

The VNH5019 driven on its PWM pin conducts only in the direction of the command's sign
(datasheet Sec. 2.4: a 0 on PWM turns off both low sides, the current freewheels through a
high-side body diode). Hand results used here, with ``p = lead / 2 pi``, ``ke = Kb Kg / p``
(back-EMF per carriage velocity), ``kt = Ka Kg xi / p`` (thrust per ampere) and the reflected
mass ``M = J Kg^2 xi / p^2 + m`` (Eq. (4), energy-consistent):

* coasting (command below the back-EMF, same sign): ``i = 0`` and, beyond the static band,
  ``M dv/dt = -(Fc + b v)``, so ``v(t) = (v0 + Fc/b) exp(-b t / M) - Fc / b``;
* the averaged bridge from the same state brakes with the regenerative current
  ``i = (u - ke v) / R`` (quasi-static: L/R = 0.09 ms against the 1 ms tick);
* a reversed command plugs: ``i = (u - ke v) / R < 0`` in both bridges;
* from rest the bridge drives (E < u throughout), so the two bridges give the same run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph.stepper import Method
from stages import CALIBRATED
from stages.errors import StageModelError
from stages.model import BridgeMode, bridge_voltage, build_stage
from stages.sim import make_plant_stepper

P = CALIBRATED
p_lead = P.lead / (2 * math.pi)
KE = P.Kb * P.Kg / p_lead
KT = P.Ka * P.Kg * P.xi / p_lead
M = P.J * P.Kg ** 2 * P.xi / p_lead ** 2 + P.m


@pytest.fixture(scope="module")
def stages_():  # type: ignore[no-untyped-def]
    return build_stage(P), build_stage(P, bridge=BridgeMode.ONE_QUADRANT)


def _run(stage, u: float, v0: float, n: int):  # type: ignore[no-untyped-def]
    # classic RK4 on both: the exponential step's linear part differs between the bridges,
    # which would make equal equations differ by the integrator's error (~1e-7 relative)
    st = make_plant_stepper(stage, 1e-3, 8, P, method=Method.RK4)
    x = list(stage.system.state_vector({"motor.rotor.w": v0 * P.Kg / p_lead}))
    iw = stage.system.state_names.index("motor.rotor.w")
    ii = stage.system.state_names.index("motor.L.i")
    v, i = [], []
    for _ in range(n):
        x = st.step_list(x, [u, 0.0])
        v.append(x[iw] * p_lead / P.Kg)
        i.append(x[ii])
    return np.array(v), np.array(i)


def test_bridge_voltage_law() -> None:
    u = np.array([10.0, 10.0, 0.0, 0.0, -5.0, -5.0])
    e = np.array([18.0, 4.0, 3.0, -3.0, 18.0, -9.0])
    # drives / coasts at E / coasts forward / brakes a backward motion / plugs / coasts at E
    np.testing.assert_array_equal(bridge_voltage(u, e, BridgeMode.ONE_QUADRANT),
                                  [18.0, 10.0, 3.0, 0.0, -5.0, -9.0])
    np.testing.assert_array_equal(bridge_voltage(u, e), u)


def test_coasting_decelerates_by_friction_alone(stages_) -> None:  # type: ignore[no-untyped-def]
    _, oq = stages_
    v0, n = 10e-3, 30                      # 10 mm/s, E = 16.4 V > the 5 V command
    v, i = _run(oq, 5.0, v0, n)
    assert np.max(np.abs(i)) < 1e-9        # no current: the bridge is open
    t = np.arange(1, n + 1) * 1e-3
    fc, b = P.Fc_pos, P.b_pos
    hand = (v0 + fc / b) * np.exp(-b * t / M) - fc / b
    assert np.all(v > P.vs_pos)            # still beyond the static band: the law is linear
    np.testing.assert_allclose(v, hand, rtol=2e-5)


def test_averaged_bridge_brakes_with_the_regenerative_current(stages_) -> None:  # type: ignore[no-untyped-def]
    avg, _ = stages_
    v, i = _run(avg, 5.0, 10e-3, 5)
    hand = (5.0 - KE * v) / P.R
    # quasi-static: the current lags its quasi-static value by L/R (93 us) times its rate of
    # change (about 53 A/s), 0.3 %
    np.testing.assert_allclose(i[1:], hand[1:], rtol=5e-3)
    assert i[-1] < -1.0                    # about -1.8 A: electrical braking


def test_reversed_command_plugs_in_both_bridges(stages_) -> None:  # type: ignore[no-untyped-def]
    for stage in stages_:
        v, i = _run(stage, -5.0, 10e-3, 3)
        np.testing.assert_allclose(i, (-5.0 - KE * v) / P.R, rtol=5e-3)


def test_from_rest_the_bridges_agree(stages_) -> None:  # type: ignore[no-untyped-def]
    avg, oq = stages_
    for u in (24.0, -9.6):
        va, ia = _run(avg, u, 0.0, 200)
        vo, io = _run(oq, u, 0.0, 200)
        np.testing.assert_allclose(vo, va, rtol=0, atol=1e-12)
        np.testing.assert_allclose(io, ia, rtol=0, atol=1e-9)


def test_default_is_the_averaged_bridge_and_bad_modes_are_refused() -> None:
    st = build_stage(P)
    assert st.bridge is BridgeMode.AVERAGED
    assert st.system.input_names == ("V", "P")
    with pytest.raises(StageModelError, match="bridge must be a BridgeMode"):
        build_stage(P, bridge="one_quadrant")  # type: ignore[arg-type]


def test_proposed_set_meets_every_target_on_the_twin() -> None:
    """The proposal (stages/data/calibrated_proposed.json, one-quadrant bridge, its Fig. 3 gain)
    against the targets as the calibration states them (read, not restated): every point
    target within 10 % of the paper, every band (open-loop settling, low-voltage speed, the
    physical bound) met."""
    from stages.calibrate import (PAPER_TARGETS, PHYSICAL_BOUND, PROPOSED_STEP_GAIN,
                                  load_proposed, twin_features)

    p = load_proposed()
    f = twin_features(build_stage(p, bridge=BridgeMode.ONE_QUADRANT), p, kp=PROPOSED_STEP_GAIN)
    missed = [(t.name, f[t.name]) for t in tuple(PAPER_TARGETS) + PHYSICAL_BOUND.targets()
              if not t.met(f[t.name])]
    assert not missed
    # and the averaged bridge with the same set does not: the mechanism carries the result
    g = twin_features(build_stage(p), p, kp=PROPOSED_STEP_GAIN)
    assert not all(t.met(g[t.name]) for t in PAPER_TARGETS)


def test_calibrate_and_reproduce_refuse_a_bad_bridge(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from stages.calibrate import CalibrationError, calibrate
    from stages.reproduce import ReproductionError, reproduce

    with pytest.raises(CalibrationError, match="bridge must be a stages.model.BridgeMode"):
        calibrate(P, free=("R",), bridge="one_quadrant", progress=False)
    with pytest.raises(CalibrationError, match="step_gain must be a positive number"):
        calibrate(P, free=("R",), step_gain=0.0, progress=False)
    with pytest.raises(ReproductionError, match="stiff_kd must be a number >= 0"):
        reproduce(tmp_path / "r", P, stiff_kd=float("nan"), progress=False)
    assert not (tmp_path / "r").exists()


def test_stick_slip_stage_builds_with_the_one_quadrant_bridge() -> None:
    from stages.model import FrictionModel

    st = build_stage(P, friction=FrictionModel.STICK_SLIP, bridge=BridgeMode.ONE_QUADRANT)
    assert st.bridge is BridgeMode.ONE_QUADRANT
    assert "hbridge.emf" not in st.system.input_names      # closed onto Kb * w
