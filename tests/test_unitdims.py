"""The pint-free dimension table (bondgraph.unitdims) against pint, the reference."""

import pytest

from bondgraph.units import BASE_DIMENSIONS, registry
from bondgraph.unitdims import fast_dimensionality

UNITS = ["1", "-", "A", "H", "N", "N*s/m", "Ohm", "ohm", "V", "V*s/rad", "W", "kg", "kg*m^2",
         "m", "m/s", "rad", "rad/s", "N*m", "N*m*s/rad", "kg m^2", "kg*m**2", "1/s", "mOhm",
         "kOhm", "mm", "mm/s", "um", "\u00b5m", "uF", "nF", "mH", "kHz", "Hz", "Pa", "kPa",
         "MPa", "cd", "mol", "K", "mA", "ms", "C", "S", "Wb", "T", "J", "kJ", "GW", "dam",
         "kg*m^2/(s^3*A)", "(kg*m)/(s^2)", "m/s/s", "N*m/(rad/s)", "V/(rad/s)", "m^0.5",
         "\u03a9", "mrad", "W*s"]


def _pint(text: str) -> tuple[float, ...]:
    ureg = registry()
    u = ureg.dimensionless if text in ("1", "-") else ureg.parse_units(text)
    d = u.dimensionality
    return tuple(float(d.get(k, 0)) for k in BASE_DIMENSIONS)


@pytest.mark.parametrize("text", UNITS)
def test_fast_table_agrees_with_pint(text: str) -> None:
    got = fast_dimensionality(text)
    assert got is not None, text
    assert got == pytest.approx(_pint(text))


@pytest.mark.parametrize("text", ["s^-1", "meter", "furlong", "degC", "m / s kg", "min",
                                  "kg^(1/2)", "m)", "(m", "m^", "*m", "m//s", "2*m", "kg m/s^2", ""])
def test_outside_the_table_is_left_to_pint(text: str) -> None:
    assert fast_dimensionality(text) is None
