"""The Stribeck friction law, every parameter and both directions, against the formula by hand.

F(v) = sign(v) (Fc + (Fs - Fc) exp(-(|v| / vs)^d)) + b v, branch (Fc, Fs, vs, d, b) chosen by the
sign of v; the smooth realisation replaces sign by tanh(v / v_reg) and must equal the law for
|v| >> v_reg; numeric and sympy forms of the smooth law are the same formula.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from bondgraph.friction import FrictionBranch, FrictionLaw

POS = dict(coulomb=2.0, static=3.5, stribeck_velocity=0.02, viscous=10.0)
NEG = dict(coulomb=2.6, static=4.1, stribeck_velocity=0.05, viscous=13.0)


def by_hand(v: float, br: dict[str, float], d: float) -> float:
    s = 1.0 if v > 0 else -1.0
    mag = br["coulomb"] + (br["static"] - br["coulomb"]) * math.exp(
        -(abs(v) / br["stribeck_velocity"]) ** d)
    return s * mag + br["viscous"] * v


@pytest.mark.parametrize("d", [0.5, 1.0, 2.0, 3.0])
@pytest.mark.parametrize("v", [1e-4, 0.01, 0.02, 0.049, 0.3, -1e-4, -0.01, -0.05, -0.2])
def test_sliding_law_is_the_formula(d: float, v: float) -> None:
    law = FrictionLaw(FrictionBranch(**POS, exponent=d), FrictionBranch(**NEG, exponent=d))
    br = POS if v > 0 else NEG
    assert law.sliding(v) == pytest.approx(by_hand(v, br, d), rel=1e-14)
    # the array path gives the same numbers
    assert law.sliding(np.array([v, v]))[1] == pytest.approx(by_hand(v, br, d), rel=1e-14)


def test_exponent_changes_the_dip() -> None:
    """At v = 2 vs the exponent decides how much of Fs - Fc is left: exp(-2^d)."""
    for d in (1.0, 2.0, 3.0):
        br = FrictionBranch(coulomb=1.0, static=2.0, stribeck_velocity=0.01, exponent=d)
        assert br.magnitude(0.02) == pytest.approx(1.0 + math.exp(-(2.0 ** d)), rel=1e-14)


def test_breakaway_and_zero_velocity() -> None:
    law = FrictionLaw(FrictionBranch(**POS), FrictionBranch(**NEG))
    assert law.breakaway(+1) == 3.5 and law.breakaway(-1) == 4.1
    assert law.sliding(0.0) == 0.0
    assert law.sliding(0.0, direction=+1) == pytest.approx(3.5, rel=1e-15)   # breaking away
    assert law.sliding(0.0, direction=-1) == pytest.approx(-4.1, rel=1e-15)
    assert law.sliding(0.01, direction=-1) == pytest.approx(
        -(2.6 + 1.5 * math.exp(-(0.01 / 0.05) ** 2)) + 13.0 * 0.01, rel=1e-14)


@pytest.mark.parametrize("v", [0.5, -0.5, 2.0, -3.0])
def test_smooth_law_equals_the_law_far_from_rest(v: float) -> None:
    law = FrictionLaw(FrictionBranch(**POS), FrictionBranch(**NEG))
    assert law.smooth(v, v_reg=1e-4) == pytest.approx(law.sliding(v), rel=1e-12)


@pytest.mark.parametrize("d", [1.0, 2.0, 3.0])
@pytest.mark.parametrize("v", [-0.07, -0.003, 0.0, 0.001, 0.04])
def test_smooth_numeric_and_symbolic_are_one_formula(d: float, v: float) -> None:
    law = FrictionLaw(FrictionBranch(**POS, exponent=d), FrictionBranch(**NEG, exponent=d))
    vs = sympy.Symbol("v", real=True)
    syms = {k: sympy.Float(x) for k, x in law.values().items()}
    expr = law.smooth_expr(vs, syms, sympy.Float(0.002))
    got = float(expr.subs(vs, v))
    assert got == pytest.approx(law.smooth(v, v_reg=0.002), rel=1e-12, abs=1e-15)
    # and by hand: s (w+ g+ + w- g-) + v (w+ b+ + w- b-)
    s = math.tanh(v / 0.002)
    wp, wn = (1 + s) / 2, (1 - s) / 2

    def g(br: dict[str, float]) -> float:
        return br["coulomb"] + (br["static"] - br["coulomb"]) * math.exp(
            -(abs(v) / br["stribeck_velocity"]) ** d)
    hand = s * (wp * g(POS) + wn * g(NEG)) + v * (wp * POS["viscous"] + wn * NEG["viscous"])
    assert got == pytest.approx(hand, rel=1e-12, abs=1e-15)


def test_friction_opposes_motion() -> None:
    law = FrictionLaw(FrictionBranch(**POS), FrictionBranch(**NEG))
    v = np.linspace(-1, 1, 401)
    assert np.all(law.sliding(v) * v >= 0)
    assert np.all(law.smooth(v, v_reg=1e-3) * v >= 0)
