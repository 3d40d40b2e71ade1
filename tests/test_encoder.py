"""The 500 PPR x4 encoder through the 21:1 gear and the 2 mm screw, against hand arithmetic.

counts per metre = ppr * quadrature * Kg / lead: 500 * 4 * 21 / 0.002 = 2.1e7 (one count is
47.62 nm of carriage travel); counts are the floor of the position in counts (an up/down counter
changes its value when an edge is crossed).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stages import CALIBRATED, Encoder, StageParameterError


@pytest.mark.parametrize(("ppr", "quad", "kg", "lead"), [
    (500, 4, 21.0, 0.002), (500, 2, 21.0, 0.002), (100, 1, 5.0, 0.004), (1024, 4, 1.0, 0.01)])
def test_scaling_by_hand(ppr: int, quad: int, kg: float, lead: float) -> None:
    enc = Encoder(ppr=ppr, quadrature=quad, gear_ratio=kg, lead=lead)
    assert enc.counts_per_rev == ppr * quad
    assert enc.counts_per_metre == pytest.approx(ppr * quad * kg / lead, rel=1e-15)
    assert enc.resolution == pytest.approx(lead / (ppr * quad * kg), rel=1e-15)


def test_the_papers_stage_is_about_21000_counts_per_mm() -> None:
    # the lead of Table 2 is 2 pi r_s tan(lambda) = 2 pi 4 mm tan(0.0794) = 1.99974 mm, not
    # exactly the nominal 2 mm: 2000 * 21 / 1.99974e-3 = 2.10027e7 counts/m
    lead = 2 * math.pi * CALIBRATED.r_s * math.tan(CALIBRATED.lam)
    assert lead == pytest.approx(2e-3, rel=2e-4)
    enc = Encoder.for_params(CALIBRATED)
    assert enc.counts_per_metre == pytest.approx(2000 * 21 / lead, rel=1e-12)
    assert enc.counts(1e-3) == math.floor(2000 * 21 / lead * 1e-3)
    assert Encoder(gear_ratio=21.0, lead=2e-3).counts(1e-3) == 21000
    assert Encoder(ppr=100, quadrature=2, gear_ratio=21.0, lead=2e-3).counts(1e-3) == 2100


def test_counts_are_the_floor_both_ways() -> None:
    enc = Encoder()
    one = enc.resolution
    assert enc.counts(0.0) == 0
    assert enc.counts(0.999 * one) == 0
    assert enc.counts(1.001 * one) == 1
    assert enc.counts(-0.001 * one) == -1            # just below the zero edge
    assert enc.counts(-1.001 * one) == -2
    assert enc.counts(5 * one) == 5                  # on an edge: round-off absorbed
    assert enc.counts(-5 * one) == -5
    c = enc.counts(2e-3)
    assert type(c) is int and c == 42000


def test_counts_of_arrays_are_int64() -> None:
    enc = Encoder()
    x = np.array([-1.5, -1.0, 0.0, 0.5, 1.0, 2.5]) * enc.resolution
    c = enc.counts(x)
    assert c.dtype == np.int64
    assert c.tolist() == [-2, -1, 0, 0, 1, 2]
    assert enc.counts([0.0, 1e-3]).tolist() == [0, 21000]


def test_position_of_counts() -> None:
    enc = Encoder()
    p = enc.position(21000)
    assert type(p) is float and p == pytest.approx(1e-3, rel=1e-15)
    assert enc.position(-1) == pytest.approx(-enc.resolution, rel=1e-15)
    arr = enc.position(np.array([0, 21000, -42000]))
    assert arr.dtype == float
    assert arr == pytest.approx([0.0, 1e-3, -2e-3], rel=1e-15)
    # round trip: the position of a count is its edge, which counts back to the same count
    k = np.arange(-50, 50)
    assert np.array_equal(enc.counts(enc.position(k)), k)


def test_ppr_is_stored_as_an_int() -> None:
    enc = Encoder(ppr=500.0)  # type: ignore[arg-type]
    assert type(enc.ppr) is int and enc.ppr == 500
    assert type(enc.counts_per_rev) is int


@pytest.mark.parametrize("ppr", [0, -3, 1.5, True, 2.000001])
def test_bad_ppr(ppr: object) -> None:
    with pytest.raises(StageParameterError, match=r"Encoder: ppr must be a positive integer \[1/rev\]"):
        Encoder(ppr=ppr)  # type: ignore[arg-type]


@pytest.mark.parametrize("quad", [0, 3, 8])
def test_bad_quadrature(quad: int) -> None:
    with pytest.raises(StageParameterError, match="Encoder: quadrature must be 1, 2 or 4"):
        Encoder(quadrature=quad)


@pytest.mark.parametrize(("field", "unit"), [("gear_ratio", "1"), ("lead", "m")])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, "2"])
def test_bad_gear_ratio_and_lead(field: str, unit: str, value: object) -> None:
    with pytest.raises(StageParameterError,
                       match=rf"Encoder: {field} must be a positive number \[{unit}\]"):
        Encoder(**{field: value})  # type: ignore[arg-type]


def test_one_is_a_valid_minimum() -> None:
    enc = Encoder(ppr=1, quadrature=1, gear_ratio=1.0, lead=1.0)
    assert enc.counts_per_metre == 1.0
    assert enc.counts(0.5) == 0 and enc.counts(1.0) == 1
