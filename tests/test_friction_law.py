"""The friction law's construction against the formula by hand: defaults, the flat static band,
the breakaway branch at v = 0, copies with new values, and errors that name their owner.

``FrictionBranch``: ``F(v) = Fc + (Fs - Fc) g(|v| / vs) + b |v|`` with ``g(s) = exp(-s^d)``
(STRIBECK) or ``max(1 - s, 0)`` (BAND). ``FrictionBranch.flat_band(level, band, b)`` is the BAND
branch with ``Fc = level - b band`` and ``Fs = level``: flat at ``level`` for ``|v| < band`` and
``level + b (|v| - band)`` beyond.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph import ParameterError
from bondgraph.friction import FrictionBranch, FrictionLaw, FrictionShape


def test_symmetric_law_defaults_are_a_gaussian_dip_over_one_mm_per_s() -> None:
    law = FrictionLaw.symmetric(2.0, static=3.0)
    br = law.positive
    assert (br.coulomb, br.static, br.stribeck_velocity, br.viscous, br.exponent) == \
        (2.0, 3.0, 1e-3, 0.0, 2.0)
    assert law.negative.values() == br.values() and law.breakaway(-1) == 3.0
    for v in (1e-3, 2e-3):                 # exp(-(v/vs)^2): exp(-1), exp(-4)
        assert law.sliding(v) == pytest.approx(2.0 + math.exp(-(v / 1e-3) ** 2), rel=1e-15)
        assert law.sliding(-v) == pytest.approx(-(2.0 + math.exp(-(v / 1e-3) ** 2)), rel=1e-15)


@pytest.mark.parametrize("d", [1.0, 2.0, 3.5])
def test_stribeck_exponent_shapes_the_dip(d: float) -> None:
    law = FrictionLaw.symmetric(1.0, static=1.5, stribeck_velocity=0.01, viscous=4.0,
                                exponent=d)
    v = 0.02
    assert law.sliding(v) == pytest.approx(1.0 + 0.5 * math.exp(-2.0 ** d) + 4.0 * v,
                                           rel=1e-15)


def test_a_law_with_one_branch_uses_it_both_ways() -> None:
    br = FrictionBranch(2.0, 3.0, 0.01, 10.0)
    law = FrictionLaw(br)
    assert law.negative is br
    v = np.array([0.005, 0.03])
    assert np.allclose(law.sliding(-v), -law.sliding(v), rtol=1e-15, atol=0)
    assert law.breakaway(-1) == 3.0


def test_breaking_away_takes_the_branch_and_the_sign_of_the_direction() -> None:
    law = FrictionLaw(FrictionBranch(2.0, 3.0, 0.01), FrictionBranch(1.0, 1.5, 0.02))
    # direction 0 is the positive direction, for the branch and for the sign alike
    assert law.sliding(0.0, direction=0) == law.breakaway(0) == 3.0
    assert law.sliding(0.0, direction=1) == 3.0
    assert law.sliding(0.0, direction=-1) == -1.5
    assert isinstance(law.sliding(0.01), float) and isinstance(law.sliding(0), float)
    assert law.sliding(0) == 0.0 and law.sliding(np.zeros(3)).shape == (3,)


@pytest.mark.parametrize("level, band, b", [(500.0, 2.5e-3, 4e4), (2.0, 0.1, 0.0)])
def test_flat_band_branch_by_hand(level: float, band: float, b: float) -> None:
    br = FrictionBranch.flat_band(level=level, band=band, viscous=b)
    assert br.shape is FrictionShape.BAND
    assert br.coulomb == pytest.approx(level - b * band, rel=1e-15)
    assert br.static == level and br.band_level() == level and br.stribeck_velocity == band
    assert br.is_flat()
    inside = np.array([0.0, 0.3 * band, 0.999 * band])
    assert np.allclose(br.force(inside), level, rtol=1e-12, atol=0)
    beyond = np.array([1.5 * band, 4.0 * band])
    assert np.allclose(br.force(beyond), level + b * (beyond - band), rtol=1e-12, atol=0)
    assert np.allclose(br.force(-beyond), br.force(beyond), rtol=1e-15, atol=0)  # |v|


def test_a_band_that_is_not_flat_is_told_apart() -> None:
    br = FrictionBranch(1.0, 2.0, 0.1, 3.0, shape=FrictionShape.BAND)   # Fs > Fc + b vs = 1.3
    assert not br.is_flat()
    assert br.force(0.05) == pytest.approx(1.0 + 1.0 * 0.5 + 3.0 * 0.05, rel=1e-15)
    assert not FrictionBranch(1.0, 1.3, 0.1, 3.0).is_flat()              # STRIBECK
    assert FrictionBranch(1.0, 1.3 * (1 + 1e-11), 0.1, 3.0, shape=FrictionShape.BAND).is_flat()
    assert not FrictionBranch(1.0, 1.3 * (1 + 1e-6), 0.1, 3.0,
                              shape=FrictionShape.BAND).is_flat()


def test_flat_band_law_per_direction() -> None:
    law = FrictionLaw.flat_band(500.0, 4e4, 700.0, 1e5, 2.5e-3)
    assert law.sliding(1e-3) == pytest.approx(500.0, rel=1e-15)
    assert law.sliding(-1e-3) == pytest.approx(-700.0, rel=1e-15)
    assert law.sliding(5e-3) == pytest.approx(500.0 + 4e4 * 2.5e-3, rel=1e-12)
    assert law.sliding(-5e-3) == pytest.approx(-(700.0 + 1e5 * 2.5e-3), rel=1e-12)
    assert law.breakaway(1) == 500.0 and law.breakaway(-1) == 700.0


def test_flat_band_rejects_a_negative_coulomb_intercept() -> None:
    with pytest.raises(ParameterError, match=r"FrictionBranch\.flat_band: level = 1\.0 is below "
                                             r"viscous \* band = 2\.0; the Coulomb intercept "
                                             r"level - viscous \* band would be negative \(raise "
                                             r"the level or lower the slope\)"):
        FrictionBranch.flat_band(level=1.0, band=0.1, viscous=20.0)
    # at the limit the intercept is zero: purely viscous beyond the band, still flat inside
    edge = FrictionBranch.flat_band(level=2.0, band=0.1, viscous=20.0)
    assert edge.coulomb == 0.0 and edge.force(0.05) == pytest.approx(2.0, rel=1e-15)
    assert edge.force(0.3) == pytest.approx(20.0 * 0.3, rel=1e-15)
    with pytest.raises(ParameterError, match=r"FrictionBranch.flat_band: band must be > 0"):
        FrictionBranch.flat_band(level=1.0, band=0.0, viscous=1.0)
    with pytest.raises(ParameterError, match=r"FrictionBranch.flat_band: viscous must be >= 0"):
        FrictionBranch.flat_band(level=1.0, band=0.1, viscous=-1.0)
    with pytest.raises(ParameterError, match=r"FrictionBranch.flat_band: level must be a number"):
        FrictionBranch.flat_band(level="high", band=0.1, viscous=1.0)  # type: ignore[arg-type]


def test_with_values_keeps_the_shape_and_the_exponent() -> None:
    law = FrictionLaw.flat_band(500.0, 4e4, 700.0, 1e5, 2.5e-3)
    new = law.with_values({"b_pos": 5e4, "Fc_pos": 375.0})     # Fs = 375 + 5e4 * 2.5e-3: flat
    assert new.positive.shape is FrictionShape.BAND and new.positive.is_flat()
    assert new.sliding(1e-3) == pytest.approx(500.0, rel=1e-15)
    assert new.sliding(5e-3) == pytest.approx(375.0 + 5e4 * 5e-3, rel=1e-12)
    assert new.negative.values() == law.negative.values()
    st = FrictionLaw.symmetric(1.0, static=2.0, exponent=1.0).with_values({"Fc_neg": 1.5})
    assert st.negative.exponent == 1.0 and st.negative.coulomb == 1.5
    with pytest.raises(ParameterError, match=r"unknown role\(s\) \['mu'\]; known: Fc_pos, "
                                             r"Fs_pos, vs_pos, b_pos, Fc_neg"):
        law.with_values({"mu": 0.1})


@pytest.mark.parametrize("kw, msg", [
    ({"coulomb": "x"}, r"FrictionBranch: coulomb must be a number, got 'x'"),
    ({"coulomb": math.nan}, r"FrictionBranch: coulomb = nan is not finite"),
    ({"coulomb": 1.0, "static": 0.5}, r"FrictionBranch: static = 0.5 is below coulomb = 1.0; "
                                      r"the breakaway force must be >= the Coulomb force "
                                      r"\(swap them\?\)"),
    ({"coulomb": 1.0, "static": "x"}, r"FrictionBranch: static must be a number, got 'x'"),
    ({"coulomb": 1.0, "stribeck_velocity": 0.0},
     r"FrictionBranch: stribeck_velocity must be > 0, got 0.0"),
    ({"coulomb": 1.0, "viscous": -2.0}, r"FrictionBranch: viscous must be >= 0, got -2.0"),
    ({"coulomb": 1.0, "exponent": 0.0}, r"FrictionBranch: exponent must be > 0, got 0.0"),
    ({"coulomb": 1.0, "shape": "band"}, r"FrictionBranch: shape must be a FrictionShape"),
])
def test_branch_errors_name_the_role(kw: dict, msg: str) -> None:
    with pytest.raises(ParameterError, match=msg):
        FrictionBranch(**kw)


def test_law_errors_name_the_direction() -> None:
    br = FrictionBranch(1.0)
    with pytest.raises(ParameterError, match=r"FrictionLaw: positive must be a FrictionBranch, "
                                             r"got 1.0"):
        FrictionLaw(1.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"FrictionLaw: negative must be a FrictionBranch, "
                                             r"got 'x'"):
        FrictionLaw(br, "x")  # type: ignore[arg-type]


def test_flatness_tolerances() -> None:
    def band(fs: float, line: float) -> FrictionBranch:   # Fc + b vs = line, Fs = fs
        return FrictionBranch(line, fs, 0.1, 0.0, shape=FrictionShape.BAND)
    off = band(1.0 + 1e-6, 1.0)                               # 1e-6 relative off the line
    assert not off.is_flat() and off.is_flat(rel_tol=1e-5)
    tiny = band(1e-13, 0.0)                                   # absolute floor 1e-12 [N]
    assert tiny.is_flat() and not band(1e-11, 0.0).is_flat()
    # with rel_tol = 0 only the absolute floor 1e-12 * max(Fs, 1) is left: 1.5e-12 at Fs = 1.5
    assert band(1.5, 1.5 - 1.2e-12).is_flat(rel_tol=0.0)
    assert not band(1.5, 1.5 - 1.8e-12).is_flat(rel_tol=0.0)


def test_smooth_band_law_by_hand_and_as_an_expression() -> None:
    """The SMOOTH realisation of a BAND law: ``s (w+ g+ + w- g-) + v (w+ b+ + w- b-)`` with
    ``s = tanh(v / v_reg)``, ``w+- = (1 +- s) / 2`` and the corner of ``max(1 - |v|/vs, 0)``
    rounded to ``(a + sqrt(a^2 + 0.02^2)) / 2``."""
    import sympy
    law = FrictionLaw.flat_band(500.0, 4e4, 700.0, 1e5, 2.5e-3)
    p, n, v_reg = law.positive, law.negative, 1e-4

    def g(br: FrictionBranch, v: float) -> float:
        a = 1.0 - abs(v) / br.stribeck_velocity
        return br.coulomb + (br.static - br.coulomb) * (a + math.sqrt(a * a + 0.02 ** 2)) / 2

    vs = [1e-3, 2.5e-3, 4e-3, -1e-3, -4e-3, 5e-5]
    for v in vs:
        s = math.tanh(v / v_reg)
        wp, wn = (1 + s) / 2, (1 - s) / 2
        hand = s * (wp * g(p, v) + wn * g(n, v)) + v * (wp * p.viscous + wn * n.viscous)
        got = law.smooth(v, v_reg)
        assert type(got) is float and got == pytest.approx(hand, rel=1e-12)   # not np.float64
    sym = sympy.Symbol("v", real=True)
    roles = {k: sympy.Float(x) for k, x in law.values().items()}
    f = sympy.lambdify(sym, law.smooth_expr(sym, roles, sympy.Float(v_reg)), "math")
    for v in vs:
        assert f(v) == pytest.approx(law.smooth(v, v_reg), rel=1e-12)


def test_branch_values_are_stored_as_floats() -> None:
    """Integers (or numeric strings from a file) become floats once, at construction."""
    br = FrictionBranch(2, 3, 1, 4, 2)           # type: ignore[arg-type]
    vals = (br.coulomb, br.static, br.stribeck_velocity, br.viscous, br.exponent)
    assert vals == (2.0, 3.0, 1.0, 4.0, 2.0) and all(type(x) is float for x in vals)
    assert FrictionBranch("2.5").coulomb == 2.5   # type: ignore[arg-type]
