"""Unit intake of the stage's files: parameter values and log columns in convertible units.

The two hooks that :mod:`stages.params` and :mod:`stages.logs` call where they read a value or a
column header. Units are parsed by pint through :mod:`bondgraph.units` (never evaluated as
code); a unit of the wrong dimension raises the caller's error class, naming the parameter or
column and both units.

Examples
--------
>>> from stages.errors import StageParameterError
>>> round(parameter_value(470, "mOhm", "Ohm", what="R", error=StageParameterError), 12)
0.47
>>> parameter_value("4.61e-6 kg m^2", "kg*m^2", "kg*m^2", what="J", error=StageParameterError)
4.61e-06
>>> round(column_scale("mm/s", "m/s", what="column 2", error=StageParameterError), 12)
0.001
"""

from __future__ import annotations

from typing import Any

from bondgraph.errors import UnitError
from bondgraph.units import Q, conversion_factor, to_unit

__all__ = ["parameter_value", "column_scale"]


def parameter_value(value: Any, unit: str | None, want: str, *, what: str,
                    error: type[Exception]) -> float:
    """``value`` (a number in ``unit``, or text with its own unit) expressed in ``want``.

    Parameters
    ----------
    value : float or str
        A number given in ``unit`` or text such as ``"470 mOhm"`` (then ``unit`` must be
        ``None`` or the same dimension) [``unit``, or the text's own].
    unit : str or None
        The unit the file states for a number; ``None``: the number is already in ``want``.
    want : str
        The unit the stage uses (SI, see :data:`stages.params.PARAM_INFO`).
    what : str
        The parameter, for the message.
    error : type
        The exception class to raise (:class:`~stages.errors.StageParameterError`).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise error(f"{what}: value must be a number or text with a unit such as "
                    f"'470 mOhm', got {value!r}")
    try:
        if unit is not None and unit != want:  # names the file's unit text if it is wrong
            conversion_factor(unit, want, what=f"{what} (its 'unit' entry)")
        if isinstance(value, str):
            return to_unit(value, want, what=what)
        q = Q(float(value), unit) if unit is not None and unit != want else float(value)
        return to_unit(q, want, what=what)
    except UnitError as exc:
        raise error(str(exc)) from None


def column_scale(unit: str, want: str, *, what: str, error: type[Exception]) -> float:
    """Factor turning a column logged in ``unit`` into ``want`` (``mm/s`` -> ``m/s``: 1e-3)."""
    if unit == want:
        return 1.0
    try:
        return conversion_factor(unit, want, what=what)
    except UnitError as exc:
        raise error(f"{exc}; convert the column or fix the header") from None
