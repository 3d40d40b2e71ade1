"""Units by hand: conversions (470 mOhm, g*cm^2, rpm), dimensions of named units, the factor
between two units, the SI text of a dimension, and every unit error naming who asked and the
fix."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("pint")

from bondgraph import UnitError                                          # noqa: E402
from bondgraph.library import rc_circuit                                 # noqa: E402
from bondgraph.units import (Q, axis_label, conversion_factor, dimensionality,  # noqa: E402
                             format_dimension, parse_quantity, parse_unit, same_dimension,
                             to_unit, unit_of)


def test_conversions_by_hand() -> None:
    assert to_unit("470 mOhm", "Ohm", what="R") == pytest.approx(0.47, rel=1e-15)
    assert to_unit(Q(4.61e-6, "kg*m^2"), "g*cm^2", what="J") == pytest.approx(46.1, rel=1e-12)
    assert to_unit(Q(60, "rpm"), "rad/s", what="w") == pytest.approx(2 * math.pi, rel=1e-12)
    assert to_unit(Q(2, "mm"), "", what="lead") == pytest.approx(2e-3, rel=1e-15)  # SI base
    assert to_unit(3.5, "Ohm", what="R") == 3.5                # a plain number is in the unit
    assert conversion_factor("mm/s", "m/s", what="v") == pytest.approx(1e-3, rel=1e-15)
    assert conversion_factor("N*m", "mN*m", what="T") == pytest.approx(1e3, rel=1e-15)
    assert Q("2.5e-3 H").to("mH").magnitude == pytest.approx(2.5, rel=1e-15)
    assert parse_quantity(".5 V").magnitude == 0.5
    assert str(parse_unit("-")) == "dimensionless" and str(parse_unit("1")) == "dimensionless"


def test_dimensions_of_named_units() -> None:
    assert dimensionality("") is None
    assert same_dimension("V", "kg*m^2/(s^3*A)") and same_dimension("N*m", "J")
    assert not same_dimension("N", "N*m")
    assert dimensionality("mOhm") == dimensionality("Ohm")
    assert format_dimension(dimensionality("V")) == "kg*m^2*s^-3*A^-1 (V)"
    assert format_dimension(dimensionality("m")) == "m"             # no name beside itself
    assert format_dimension(dimensionality("kg*m^2")) == "kg*m^2"
    assert format_dimension(dimensionality("K")) == "K"             # temperature: not named
    assert format_dimension(None) == "undeclared"
    assert format_dimension(dimensionality("rad")) == "1"


@pytest.mark.parametrize("call, message", [
    (lambda: Q(3.0), r"Q\(3.0\): give a unit, e.g. Q\(3.0, 'mOhm'\)"),
    (lambda: Q("3", "V"), r"Q\('3', 'V'\): the magnitude must be a number"),
    (lambda: Q(True, "V"), r"Q\(True, 'V'\): the magnitude must be a number"),
    (lambda: Q("fast"), r"Q\('fast'\): 'fast' is not a number with a unit, e.g. '470 mOhm'"),
    (lambda: parse_unit(3, what="R"), r"R: the unit must be a string such as 'Ohm', got 3"),
    (lambda: parse_unit("__import__('os')", what="R"),
     r"R: \"__import__\('os'\)\" is not a unit expression \(names such as mOhm, kg\*m\^2 or "
     r"mm/s, with \* / \^ and parentheses\)"),
    (lambda: parse_unit("m" * 500, what="R"), r"R: 'mmmm.*' is not a unit expression"),
    (lambda: parse_unit("Newtonz", what="F"),
     r"F: unknown unit 'Newtonz' \(.*\); write it as e.g. 'mOhm', 'kg\*m\^2', 'mm/s' or "
     r"'N\*m\*s/rad'"),
    (lambda: to_unit(Q(2, "s"), "m", what="lead"),
     r"lead: got 2 \[second\] \(dimension s\) where \[m\] \(dimension m\) is expected; give the "
     r"value in m or a unit convertible to it"),
    (lambda: to_unit(Q(math.inf, "m"), "m", what="x0"), r"x0: .* is not finite"),
    (lambda: conversion_factor("V", "A", what="gain"),
     r"gain: \[V\] cannot be converted to \[A\] \(dimension kg\*m\^2\*s\^-3\*A\^-1 \(V\) vs A\)"),
])
def test_unit_errors_name_who_asked(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(UnitError, match=message):
        call()


def test_units_of_a_system_and_axis_labels() -> None:
    system = rc_circuit().compile()
    assert unit_of(system, "C.v") == "V"
    assert axis_label(system, "C.v") == "C.v [V]"
    with pytest.raises(UnitError, match=r"system 'rc' has no variable 'C.q'; known: C.v"):
        unit_of(system, "C.q")
