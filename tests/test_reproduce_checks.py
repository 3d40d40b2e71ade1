"""Every check of the reproduction table can fail: each is given numbers that meet the paper's
description and numbers that do not (the values are the paper's, or plainly outside it)."""

from __future__ import annotations

import math

from stages.reproduce_checks import (asymmetric_slopes, band_edges_ok, barely_move, inside,
                                     mark, roots_trend, soft_stiff_tradeoff, within, zones_grow)


def test_within_ten_percent_of_the_paper() -> None:
    assert within(0.26, 0.24) and within(-10.0e-3, -10.3e-3)
    assert not within(0.214, 0.24)           # -10.8 %: the figure the issue reports as a miss
    assert not within(math.nan, 0.24)
    assert mark(within(0.1, 0.08)) == "no" and mark(within(0.085, 0.08)) == "yes"


def test_band_checks_need_every_value_inside() -> None:
    assert inside([0.06, 0.149], 0.05, 0.15)
    assert not inside([0.06, 0.158], 0.05, 0.15)
    assert not inside([], 0.05, 0.15) and not inside([math.nan], 0.0, 1.0)


def test_fig2a_band_edges_and_slopes() -> None:
    assert band_edges_ok((2.56e-3, 2.57e-3))
    assert not band_edges_ok((2.5e-3, 3.5e-3))        # one edge 40 % off
    assert not band_edges_ok((math.nan, 2.5e-3))
    assert asymmetric_slopes((156.0, 176.0))
    assert not asymmetric_slopes((156.0, 157.0))       # symmetric
    assert not asymmetric_slopes((-1.0, 176.0))        # not a viscous (positive) slope


def test_low_voltage_runs_barely_move() -> None:
    assert barely_move([0.2e-3, -0.9e-3])
    assert not barely_move([0.2e-3, -1.54e-3])         # the +4.8 V creep the issue reports


def test_fig4_fig5_trends() -> None:
    assert zones_grow([0.1, 0.2, 0.4], [15.0, 22.0, 24.0])
    assert not zones_grow([0.1, 0.3, 0.2], [15.0, 22.0, 24.0])
    assert not zones_grow([0.1, 0.2, 0.4], [24.0, 24.0, 24.0])
    assert soft_stiff_tradeoff(0.08e-3, 0.2e-3) and not soft_stiff_tradeoff(0.2e-3, 0.1e-3)
    assert roots_trend([-48.0, -31.0], [-27.0 + 6j, -27.0 - 6j], True)
    assert not roots_trend([-48.0 + 5j, -48.0 - 5j], [-27.0], True)   # stiff not real
    assert not roots_trend([-27.0, -48.0], [-31.0], True)             # softer not to the right
    assert not roots_trend([-48.0, -31.0], [-27.0], False)            # never complex
