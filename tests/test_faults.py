"""Faults injected during a run: each one's effect on one tick, by hand."""

from __future__ import annotations

import math

import pytest

from stages import StageParameterError
from stages.faults import (BridgeDirectionFailure, DriverFault, EncoderSpike, EncoderStuck,
                           FaultSet, FrictionIncrease, LoadStep, LostCounts, SupplySag,
                           WallFault, as_fault_set)
from stages.obstruction import Wall


def test_supply_sag_saturates_the_bridge_at_the_sagged_voltage() -> None:
    sag = SupplySag(volts=12.0, t_on=1.0, t_off=2.0)
    assert sag.voltage(0.999, 24.0, 24.0) == 24.0          # before: the full supply
    assert sag.voltage(1.0, 24.0, 24.0) == 12.0            # at the onset tick
    assert sag.voltage(1.5, -30.0, 24.0) == -12.0          # both directions
    assert sag.voltage(1.5, 7.5, 24.0) == 7.5              # below the sag: unchanged
    assert sag.voltage(2.0, 24.0, 24.0) == 24.0            # recovered at t_off
    # a sag above the supply changes nothing: the bridge's own limit is lower
    assert SupplySag(volts=30.0).voltage(0.0, 26.0, 24.0) == 24.0


def test_bridge_direction_failure_zeroes_one_sign_only() -> None:
    pos = BridgeDirectionFailure(direction=1, t_on=0.5)
    neg = BridgeDirectionFailure(direction=-1, t_on=0.5)
    assert (pos.voltage(0.6, 3.0, 24.0), pos.voltage(0.6, -3.0, 24.0)) == (0.0, -3.0)
    assert (neg.voltage(0.6, 3.0, 24.0), neg.voltage(0.6, -3.0, 24.0)) == (3.0, 0.0)
    assert pos.voltage(0.4, 3.0, 24.0) == 3.0
    with pytest.raises(StageParameterError, match="BridgeDirectionFailure: direction must be"):
        BridgeDirectionFailure(direction=0)


def test_driver_fault_disables_the_bridge_and_raises_the_pin() -> None:
    f = DriverFault(t_on=0.2, t_off=0.3)
    assert f.voltage(0.25, -24.0, 24.0) == 0.0 and f.driver_fault(0.25)
    assert f.voltage(0.35, -24.0, 24.0) == -24.0 and not f.driver_fault(0.35)


def test_encoder_faults_by_hand() -> None:
    lost = LostCounts(offset=-40, t_on=1.0)
    assert lost.counts(0.5, 1234) == 1234 and lost.counts(1.0, 1234) == 1194
    spike = EncoderSpike.at(0.5, jump=1000, ticks=2, dt=1e-3)
    ticks = [k * 1e-3 for k in range(498, 504)]
    assert [spike.counts(t, 7) for t in ticks] == [7, 7, 1007, 1007, 7, 7]
    stuck = FaultSet((EncoderStuck(t_on=1.0, t_off=1.5),))
    assert stuck.read_counts(0.999, 500, 499) == 500
    assert stuck.read_counts(1.0, 500, 499) == 499        # the last reading repeats
    assert stuck.read_counts(1.5, 600, 499) == 600        # counting again after t_off


def test_a_stuck_counter_repeats_exactly_its_last_reading_whatever_the_order() -> None:
    for order in ((LostCounts(offset=5, t_on=0.0), EncoderStuck(t_on=1.0)),
                  (EncoderStuck(t_on=1.0), LostCounts(offset=5, t_on=0.0))):
        fs = FaultSet(order)
        prev = fs.read_counts(0.999, 100, 0)
        assert prev == 105
        for t in (1.0, 1.001, 1.002):
            prev = fs.read_counts(t, 200, prev)
        assert prev == 105


def test_load_and_friction_drift() -> None:
    assert LoadStep(force=40.0, t_on=1.0).load(0.9) == 0.0
    assert LoadStep(force=40.0, t_on=1.0).load(1.0) == 40.0
    drift = FrictionIncrease(scale=1.5, t_on=2.0, ramp=4.0)
    assert drift.friction_scale(1.0) == 1.0
    assert drift.friction_scale(3.0) == pytest.approx(1.125)        # a quarter of the way
    assert drift.friction_scale(10.0) == 1.5
    assert FrictionIncrease(scale=2.0, t_on=1.0).friction_scale(1.0) == 2.0   # sudden


def test_fault_set_combines() -> None:
    fs = as_fault_set([SupplySag(volts=18.0, t_on=0.0), BridgeDirectionFailure(direction=-1),
                       LoadStep(force=10.0), LoadStep(force=5.0, t_on=1.0),
                       FrictionIncrease(scale=1.5), FrictionIncrease(scale=2.0, t_on=1.0)])
    assert fs.voltage(0.5, 24.0, 24.0) == 18.0 and fs.voltage(0.5, -24.0, 24.0) == 0.0
    assert fs.load(0.5) == 10.0 and fs.load(1.5) == 15.0
    assert fs.friction_scale(1.5) == 3.0 and fs.changes_friction
    assert not FaultSet((LoadStep(force=1.0),)).changes_friction
    assert fs.wall is None and not fs.driver_fault(1.0)
    assert as_fault_set(None).faults == () and as_fault_set(fs) is fs


def test_wall_fault_fixed_and_gap() -> None:
    fixed = WallFault(Wall(position=1e-3, t_on=0.5, t_off=1.0))
    assert (fixed.t_on, fixed.t_off) == (0.5, 1.0) and fixed.active(0.7) and not fixed.active(1.0)
    assert fixed.wall.placed(5.0) is fixed.wall
    gap = Wall(gap=0.2e-3, side=-1, t_on=2.0)
    assert gap.placed(1.0e-3).position == pytest.approx(0.8e-3)
    assert gap.placed(1.0e-3).gap is None
    assert gap.parameter_values()["wall.position"] == -1e3     # unplaced: far away on its side
    assert FaultSet((fixed,)).wall is fixed.wall


@pytest.mark.parametrize("make, match", [
    (lambda: SupplySag(volts=0.0), r"SupplySag: volts must be > 0 \[V\]"),
    (lambda: SupplySag(volts=12.0, t_on=2.0, t_off=1.0), r"SupplySag: t_off = 1.0 s must be after"),
    (lambda: LostCounts(offset=1.5), r"LostCounts: offset must be an integer"),
    (lambda: EncoderSpike.at(0.0, jump=3, ticks=0), r"EncoderSpike: ticks must be a positive"),
    (lambda: EncoderSpike(jump=2.5), r"EncoderSpike: jump must be an integer"),  # type: ignore
    (lambda: LoadStep(force=math.nan), r"LoadStep: force must be a finite number \[N\]"),
    (lambda: FrictionIncrease(scale=-1.0), r"FrictionIncrease: scale must be > 0"),
    (lambda: FrictionIncrease(scale=1.5, ramp=-1.0), r"FrictionIncrease: ramp must be >= 0 \[s\]"),
    (lambda: WallFault("wall"), r"WallFault: wall must be a stages.obstruction.Wall"),  # type: ignore
    (lambda: FaultSet((WallFault(Wall(position=0.0)), WallFault(Wall(gap=0.0)))),
     r"FaultSet: 2 walls given"),
    (lambda: FaultSet(("sag",)), r"FaultSet: every fault must be"),  # type: ignore
    (lambda: as_fault_set(3.0), r"faults must be a Fault, an iterable"),  # type: ignore
    (lambda: Wall(), r"Wall: give exactly one of position"),
    (lambda: Wall(position=0.0, gap=1e-3), r"Wall: give exactly one of position"),
    (lambda: Wall(gap=-1e-3), r"Wall: gap must be >= 0 \[m\]"),
])
def test_bad_faults(make, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(StageParameterError, match=match):
        make()
