"""Physical units: quantities with units where numbers are accepted, converted to SI at build.

Every parameter, input, state and output of a model carries a unit string (``"Ohm"``,
``"kg*m^2"``, ``"rad/s"``; ``"1"`` for a dimensionless value, ``""`` for "not declared").
Wherever a number is accepted as a parameter value, a quantity with a unit is accepted too, and
is converted to the parameter's declared unit (the model's SI base) when the model is built::

    Resistor("R1", R=Q(470, "mohm"))       # 0.47 Ohm in the model
    Capacitor("C1", C=Q(470, "ohm"))       # UnitError: C1, C, ohm is not F

Unit text (``"470 mOhm"``, ``"4.61e-6 kg m^2"``, ``"mm/s"``) is parsed by `pint
<https://pint.readthedocs.io>`_'s unit grammar, never evaluated as Python. pint is imported on
first use, so a model without quantities does not pay for it at import time.

The registry is pint's default one with two spellings added: ``Ohm`` (and so ``mOhm``, ``kOhm``)
for ``ohm``, and ``-`` for a dimensionless column or parameter.

Examples
--------
>>> from bondgraph.units import Q, to_unit, conversion_factor
>>> round(to_unit(Q(470, "mohm"), "Ohm", what="R1.R"), 12)
0.47
>>> to_unit("4.61e-6 kg m^2", "kg*m^2", what="motor.J")
4.61e-06
>>> round(conversion_factor("mm/s", "m/s", what="velocity column"), 12)
0.001
"""

from __future__ import annotations

import functools
import math
import re
import sys
from typing import Any

from .errors import UnitError

__all__ = ["Q", "registry", "is_quantity", "to_unit", "parse_quantity", "parse_unit",
           "conversion_factor", "dimensionality", "same_dimension", "BASE_DIMENSIONS",
           "format_dimension", "unit_of", "axis_label"]

#: the base dimensions of the SI, in the order :func:`dimensionality` uses
BASE_DIMENSIONS: tuple[str, ...] = ("[length]", "[mass]", "[time]", "[current]",
                                    "[temperature]", "[substance]", "[luminosity]")
_SI_SYMBOL = ("m", "kg", "s", "A", "K", "mol", "cd")
_DIMENSIONLESS_SPELLINGS = frozenset({"", "1", "-"})
_MAX_TEXT = 120
# a unit expression: numbers, names (letters, digits, _, the micro and ohm signs), spaces and the
# operators * / ^ ** ( ); nothing else reaches pint's parser
_UNIT_TEXT = re.compile(r"^[\w\s.*/^()+\-\u00b5\u03bc\u03a9\u2126]*$")


@functools.cache
def registry() -> Any:
    """The unit registry (pint's default definitions plus ``Ohm`` and ``-``), made once."""
    try:
        import pint
    except ImportError:  # pragma: no cover - pint is a base dependency
        raise UnitError("quantities with units need pint: pip install pint") from None
    ureg: Any = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    ureg.define("Ohm = ohm")
    return ureg


def Q(value: Any, unit: str | None = None) -> Any:
    """A quantity ``value`` [``unit``] (a ``pint.Quantity`` of :func:`registry`).

    Parameters
    ----------
    value : float or str
        Magnitude [unit], or (without ``unit``) text such as ``"4.61e-6 kg m^2"``.
    unit : str, optional
        Unit text, e.g. ``"mohm"``, ``"kg*m^2"``, ``"mm/s"``.

    Examples
    --------
    >>> Q(470, "mohm").to("ohm")
    <Quantity(0.47, 'ohm')>
    >>> round(Q("4.61e-6 kg m^2").to("g*cm^2").magnitude, 9)
    46.1
    """
    if unit is None:
        if not isinstance(value, str):
            raise UnitError(f"Q({value!r}): give a unit, e.g. Q({value!r}, 'mOhm')")
        return parse_quantity(value, what=f"Q({value!r})")
    if isinstance(value, (str, bytes)) or isinstance(value, bool):
        raise UnitError(f"Q({value!r}, {unit!r}): the magnitude must be a number")
    return registry().Quantity(value, parse_unit(unit, what=f"Q({value!r}, {unit!r})"))


def is_quantity(value: Any) -> bool:
    """Whether ``value`` is a pint quantity (without importing pint when nobody did)."""
    pint = sys.modules.get("pint")
    return pint is not None and isinstance(value, pint.Quantity)


def _check_text(text: str, what: str) -> str:
    if len(text) > _MAX_TEXT or not _UNIT_TEXT.match(text):
        raise UnitError(f"{what}: {text!r} is not a unit expression (names such as mOhm, "
                        "kg*m^2 or mm/s, with * / ^ and parentheses)")
    return text.strip()


def parse_unit(text: str, *, what: str = "unit") -> Any:
    """The pint unit for ``text`` (``""``, ``"1"`` and ``"-"`` are dimensionless).

    Raises
    ------
    UnitError
        Naming ``what`` and the text, if pint does not know the unit.
    """
    if not isinstance(text, str):
        raise UnitError(f"{what}: the unit must be a string such as 'Ohm', got {text!r}")
    t = _check_text(text, what)
    ureg = registry()
    if t in _DIMENSIONLESS_SPELLINGS:
        return ureg.dimensionless
    try:
        return ureg.parse_units(t)
    except Exception as exc:  # pint raises several unrelated classes for bad text
        raise UnitError(f"{what}: unknown unit {text!r} ({type(exc).__name__}: {exc}); write "
                        "it as e.g. 'mOhm', 'kg*m^2', 'mm/s' or 'N*m*s/rad'") from None


def parse_quantity(text: str, *, what: str = "value") -> Any:
    """The quantity written in ``text``, a number followed by a unit: ``"470 mOhm"``."""
    t = _check_text(text, what)
    m = re.match(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*)$", t)
    if m is None:
        raise UnitError(f"{what}: {text!r} is not a number with a unit, e.g. '470 mOhm'")
    return registry().Quantity(float(m.group(1)), parse_unit(m.group(2), what=what))


def _describe(unit: Any) -> str:
    return str(unit) or "1"


def to_unit(value: Any, unit: str, *, what: str) -> float:
    """``value`` expressed in ``unit`` as a float.

    Parameters
    ----------
    value : float, pint.Quantity or str
        A plain number (taken to be in ``unit`` already), a quantity, or text such as
        ``"470 mOhm"`` (parsed by pint, never evaluated) [``unit``, or the quantity's own].
    unit : str
        The unit the model expects, e.g. ``"Ohm"``; ``""`` (undeclared) converts a quantity to
        SI base units.
    what : str
        Who is asking, for the error message (``"Resistor 'R1': parameter R"``).

    Raises
    ------
    UnitError
        If the dimensions differ (naming ``what`` and both units) or the text is not a quantity.

    Examples
    --------
    >>> to_unit(Q(2, "mm"), "m", what="screw.lead")
    0.002
    """
    if isinstance(value, str):
        value = parse_quantity(value, what=what)
    if not is_quantity(value):
        return float(value)
    if unit == "":
        mag = value.to_base_units().magnitude
    else:
        target = parse_unit(unit, what=what)
        if value.dimensionality != target.dimensionality:
            raise UnitError(
                f"{what}: got {value.magnitude:g} [{_describe(value.units)}] (dimension "
                f"{format_dimension(dimensionality_of(value.units))}) where [{unit}] (dimension "
                f"{format_dimension(dimensionality_of(target))}) is expected; give the value in "
                f"{unit} or a unit convertible to it")
        mag = value.to(target).magnitude
    try:
        out = float(mag)
    except (TypeError, ValueError):
        raise UnitError(f"{what}: the magnitude of {value!r} is not a number") from None
    if not math.isfinite(out):
        raise UnitError(f"{what}: {value!r} is not finite")
    return out


def conversion_factor(from_unit: str, to_unit_: str, *, what: str) -> float:
    """The factor ``k`` with ``value [to_unit_] = k * value [from_unit]``.

    Raises :class:`UnitError` naming ``what`` and both units when they are not convertible.
    """
    a = parse_unit(from_unit, what=what)
    b = parse_unit(to_unit_, what=what)
    if a.dimensionality != b.dimensionality:
        raise UnitError(f"{what}: [{from_unit}] cannot be converted to [{to_unit_}] (dimension "
                        f"{format_dimension(dimensionality_of(a))} vs "
                        f"{format_dimension(dimensionality_of(b))})")
    return float(registry().Quantity(1.0, a).to(b).magnitude)


def dimensionality_of(unit: Any) -> tuple[float, ...]:
    """Exponents of the base dimensions (:data:`BASE_DIMENSIONS`) of a pint unit."""
    d = unit.dimensionality
    return tuple(float(d.get(k, 0)) for k in BASE_DIMENSIONS)


@functools.lru_cache(maxsize=512)
def dimensionality(unit: str) -> tuple[float, ...] | None:
    """Exponents of the base dimensions of the unit text ``unit``; ``None`` if undeclared (``""``).

    Examples
    --------
    >>> dimensionality("V") == dimensionality("kg*m^2/(s^3*A)")
    True
    >>> dimensionality("rad/s")      # the radian is dimensionless
    (0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0)
    """
    if unit == "":
        return None
    if isinstance(unit, str) and len(unit) <= _MAX_TEXT:
        from .unitdims import fast_dimensionality  # SI symbols without building pint's registry
        fast = fast_dimensionality(unit)
        if fast is not None:
            return fast
    return dimensionality_of(parse_unit(unit, what="unit"))


def same_dimension(a: str, b: str) -> bool:
    """Whether the unit texts ``a`` and ``b`` measure the same dimension."""
    return dimensionality(a) == dimensionality(b)


_NAMED: dict[tuple[float, ...], str] = {(2.0, 1.0, -3.0, -1.0): "V", (0.0, 0.0, 0.0, 1.0): "A", (1.0, 1.0, -2.0, 0.0): "N",
          (2.0, 1.0, -2.0, 0.0): "N*m = J", (2.0, 1.0, -3.0, 0.0): "W",
          (2.0, 1.0, -3.0, -2.0): "Ohm", (-2.0, -1.0, 4.0, 2.0): "F",
          (2.0, 1.0, -2.0, -2.0): "H", (1.0, 0.0, -1.0, 0.0): "m/s",
          (0.0, 0.0, -1.0, 0.0): "1/s = rad/s", (1.0, 0.0, 0.0, 0.0): "m",
          (0.0, 0.0, 0.0, 0.0): "1", (2.0, 1.0, -1.0, 0.0): "N*m*s"}


def format_dimension(dim: tuple[float, ...] | None) -> str:
    """SI text of a dimension tuple, e.g. ``"kg*m^2*s^-3*A^-1 (V)"``."""
    if dim is None:
        return "undeclared"
    parts = []
    for i in (1, 0, 2, 3, 4, 5, 6):  # kg before m, as usually written
        sym, e = _SI_SYMBOL[i], dim[i]
        if e:
            parts.append(sym if e == 1 else f"{sym}^{e:g}")
    text = "*".join(parts) or "1"
    named = _NAMED.get(tuple(dim[:4])) if not any(dim[4:]) else None
    return f"{text} ({named})" if named and named != text else text


def unit_of(system: Any, name: str) -> str:
    """The declared unit of the state, output, input or parameter ``name`` of ``system``.

    Raises :class:`UnitError` if ``system`` has no such variable; ``""`` if it has no unit.

    Examples
    --------
    >>> from bondgraph.library import rc_circuit
    >>> unit_of(rc_circuit().compile(), "C.v")
    'V'
    """
    for group in (system.states, system.outputs, system.inputs, system.parameters):
        for v in group:
            if v.name == name:
                return str(v.unit)
    known = [v.name for g in (system.states, system.outputs, system.inputs) for v in g]
    raise UnitError(f"system {system.name!r} has no variable {name!r}; known: "
                    f"{', '.join(known[:12])}{' ...' if len(known) > 12 else ''}")


def axis_label(system: Any, name: str, label: str | None = None) -> str:
    """A plot axis label with the unit in brackets: ``"C1.v [V]"`` (``[-]`` if dimensionless).

    Examples
    --------
    >>> from bondgraph.library import rc_circuit
    >>> axis_label(rc_circuit().compile(), "C.v", "capacitor voltage")
    'capacitor voltage [V]'
    """
    unit = unit_of(system, name)
    text = label or name
    if unit in ("1", "-"):
        return f"{text} [-]"
    return f"{text} [{unit}]" if unit else text
