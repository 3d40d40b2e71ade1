"""The physical plausibility bound of the calibration (stages.plausible), against hand
derivations: Eq. (1) at steady state, the rejected fit's 30 A / 712 W, Ka = Kb."""

from __future__ import annotations

import pytest

from stages import CALIBRATED
from stages.calibrate import PAPER_TARGETS, calibrate, open_loop_runs, twin_features
from stages.plausible import PHYSICAL_BOUND, PhysicalBound

#: The fit rejected in session 2 (docs/stage.md history): R 0.724 Ohm, Ka = Kb 3.12e-3 V s/rad.
REJECTED = CALIBRATED.replace(R=0.724, Kb=3.12e-3, Ka=3.12e-3)


@pytest.fixture(scope="module")
def stage():  # type: ignore[no-untyped-def]
    from stages.model import build_stage
    return build_stage(CALIBRATED)


def test_bound_numbers_from_the_rating() -> None:
    b = PhysicalBound()
    assert b.max_power == pytest.approx(30.0)          # 2 x 15 W
    assert b.max_current == pytest.approx(1.25)        # 30 W / 24 V
    assert PHYSICAL_BOUND == b


def test_steady_current_is_the_current_the_twin_settles_to(stage) -> None:  # type: ignore[no-untyped-def]
    from stages.sim import make_plant_stepper
    p = CALIBRATED
    k_i = stage.system.state_names.index("motor.L.i")
    k_w = stage.system.state_names.index("motor.rotor.w")
    for V in (24.0, -24.0):
        st = make_plant_stepper(stage, 1e-3, 8, p)
        x = list(stage.initial_state(0.0, p))
        for _ in range(800):
            x = st.step_list(x, [V, 0.0])
        v = x[k_w] * p.screw_ratio / p.Kg
        assert x[k_i] == pytest.approx(PhysicalBound.steady_current(p, V, v), rel=1e-4)


def test_rejected_fit_draws_30_amps(stage) -> None:  # type: ignore[no-untyped-def]
    # hand: back-EMF at 12.2 mm/s = 3.12e-3 * 21 * 12.2e-3 / 3.1826e-4 = 2.512 V,
    # i = (24 - 2.512) / 0.724 = 29.68 A, P = 24 * i = 712 W; stall 24 / 0.724 = 33.1 A
    f = PHYSICAL_BOUND.features(REJECTED, {24.0: 12.2e-3})
    assert f["p_el_max"] == pytest.approx(712.3, rel=2e-3)
    assert f["i_stall"] == pytest.approx(33.15, rel=1e-3)
    why = PHYSICAL_BOUND.violations(REJECTED, {24.0: 12.2e-3})
    assert len(why) == 2 and "W at full speed" in why[0] and "stall current" in why[1]


def test_shipped_set_is_plausible_and_ka_kb_enforced(stage) -> None:  # type: ignore[no-untyped-def]
    runs = open_loop_runs(stage, CALIBRATED, voltages=(24.0, -24.0))
    term = {r.voltage: r.terminal for r in runs}
    # hand: (24 - 0.024924 * 21 * 0.0122 / 3.1826e-4) / 5.990 = 0.659 A at +24 V (15.8 W)
    assert PhysicalBound.steady_current(CALIBRATED, 24.0, term[24.0]) == pytest.approx(
        0.659, rel=0.01)
    assert PHYSICAL_BOUND.violations(CALIBRATED, term) == ()
    odd = CALIBRATED.replace(Ka=0.03)
    assert any("Ka" in w for w in PHYSICAL_BOUND.violations(odd, term))
    assert PhysicalBound(ka_equals_kb=False).violations(odd, term) == ()


def test_calibrate_ties_ka_to_kb_and_reports_the_bound(stage) -> None:  # type: ignore[no-untyped-def]
    rep = calibrate(REJECTED.replace(Ka=0.02), free=("Kb",), targets=PAPER_TARGETS[:1],
                    max_nfev=1, progress=False)
    assert rep.params.Ka == rep.params.Kb
    names = [t.name for t in rep.targets]
    assert names[1:] == ["p_el_max", "i_stall", "ka_kb_mismatch"]
    assert "p_el_max" in rep.missed                   # 0.72 Ohm: hundreds of watts
    feats = twin_features(stage, REJECTED)
    assert feats["p_el_max"] > 10 * PHYSICAL_BOUND.max_power
    assert "physical bound" in rep.table()
