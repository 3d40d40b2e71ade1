"""Dimensions of common SI unit texts without pint (the first compile of a small model).

Checking a model's dimensions needs the base-dimension exponents of each declared unit
(``"V*s/rad"``, ``"kg*m^2"``). Building pint's registry costs a few tenths of a second, most of
a small model's first compile, so the units written with the SI symbols (and SI prefixes) are
read here by a small recursive-descent parser over a fixed table: no text is ever evaluated.
Anything else (unit names, plurals, offsets, other systems) returns ``None`` and is left to
pint, which stays the reference: ``tests/test_unitdims.py`` checks this table against it.

Examples
--------
>>> fast_dimensionality("V*s/rad")
(2.0, 1.0, -2.0, -1.0, 0.0, 0.0, 0.0)
>>> fast_dimensionality("kg m^2") == fast_dimensionality("J*s^2")
True
>>> fast_dimensionality("furlong/fortnight") is None   # pint's business
True
"""

from __future__ import annotations

import re

__all__ = ["fast_dimensionality"]

Dim = tuple[float, ...]

# exponents of (length, mass, time, current, temperature, substance, luminosity)
_TABLE: dict[str, Dim] = {
    "m": (1, 0, 0, 0, 0, 0, 0), "g": (0, 1, 0, 0, 0, 0, 0), "s": (0, 0, 1, 0, 0, 0, 0),
    "A": (0, 0, 0, 1, 0, 0, 0), "K": (0, 0, 0, 0, 1, 0, 0), "mol": (0, 0, 0, 0, 0, 1, 0),
    "cd": (0, 0, 0, 0, 0, 0, 1),
    "rad": (0, 0, 0, 0, 0, 0, 0), "sr": (0, 0, 0, 0, 0, 0, 0),
    "N": (1, 1, -2, 0, 0, 0, 0), "J": (2, 1, -2, 0, 0, 0, 0), "W": (2, 1, -3, 0, 0, 0, 0),
    "V": (2, 1, -3, -1, 0, 0, 0), "Ohm": (2, 1, -3, -2, 0, 0, 0), "ohm": (2, 1, -3, -2, 0, 0, 0),
    "\u03a9": (2, 1, -3, -2, 0, 0, 0), "\u2126": (2, 1, -3, -2, 0, 0, 0),
    "S": (-2, -1, 3, 2, 0, 0, 0), "F": (-2, -1, 4, 2, 0, 0, 0), "H": (2, 1, -2, -2, 0, 0, 0),
    "C": (0, 0, 1, 1, 0, 0, 0), "Wb": (2, 1, -2, -1, 0, 0, 0), "T": (0, 1, -2, -1, 0, 0, 0),
    "Hz": (0, 0, -1, 0, 0, 0, 0), "Pa": (-1, 1, -2, 0, 0, 0, 0),
}
# SI prefixes (pint's spellings); a token is first looked up whole, so "Pa", "cd" and "T" are
# units, not prefixed ones
_PREFIXES = ("da", "Y", "Z", "E", "P", "T", "G", "M", "k", "h", "d", "c", "m", "u",
             "\u00b5", "\u03bc", "n", "p", "f", "a", "z", "y")
_TOKEN = re.compile(r"\s*(?:(\*\*|[*/^()])|([^\W\d]\w*)|(\d+(?:\.\d*)?(?:[eE][-+]?\d+)?))")
_ZERO: Dim = (0.0,) * 7
_DIMENSIONLESS = frozenset({"1", "-"})


class _Unknown(Exception):
    """The text is not in the fast grammar or table: defer to pint."""


def _unit(name: str) -> Dim:
    got = _TABLE.get(name)
    if got is not None:
        return got
    for p in _PREFIXES:
        if name.startswith(p) and name[len(p):] in _TABLE:
            return _TABLE[name[len(p):]]
    raise _Unknown(name)


def _tokens(text: str) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    pos = 0
    text = text.rstrip()
    implicit = False
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise _Unknown(text)
        if m.start(0) != m.start(m.lastindex or 0) and out and out[-1][0] in ("name", "num",
                                                                             ")"):
            out.append(("op", "*"))  # whitespace between two operands multiplies
            implicit = True
        op, name, num = m.groups()
        out.append(("op", op) if op else ("name", name) if name else ("num", num))
        pos = m.end()
    if implicit and ("op", "/") in out:  # "m / s kg": precedence is pint's to decide
        raise _Unknown(text)
    return out


class _Parser:
    def __init__(self, toks: list[tuple[str, str]]) -> None:
        self.toks = toks
        self.k = 0

    def peek(self) -> tuple[str, str] | None:
        return self.toks[self.k] if self.k < len(self.toks) else None

    def take(self) -> tuple[str, str]:
        tok = self.peek()
        if tok is None:
            raise _Unknown("end")
        self.k += 1
        return tok

    def expr(self) -> Dim:
        d = self.power()
        while (tok := self.peek()) is not None and tok in (("op", "*"), ("op", "/")):
            self.k += 1
            e = self.power()
            sign = 1.0 if tok[1] == "*" else -1.0
            d = tuple(a + sign * b for a, b in zip(d, e))
        return d

    def power(self) -> Dim:
        d = self.atom()
        if (tok := self.peek()) is not None and tok in (("op", "^"), ("op", "**")):
            self.k += 1
            kind, val = self.take()
            if kind == "op" and val == "(":  # ^(-1) or ^(1/2): leave it to pint
                raise _Unknown("exponent")
            if kind != "num":
                raise _Unknown("exponent")
            d = tuple(a * float(val) for a in d)
        return d

    def atom(self) -> Dim:
        kind, val = self.take()
        if kind == "name":
            return _unit(val)
        if kind == "num" and float(val) == 1.0:  # "1/s"; pint rejects other factors
            return _ZERO
        if val == "(":
            d = self.expr()
            if self.take() != ("op", ")"):
                raise _Unknown(")")
            return d
        raise _Unknown(val)


def fast_dimensionality(text: str) -> Dim | None:
    """Base-dimension exponents of ``text`` if it is written in SI symbols, else ``None``.

    Parameters
    ----------
    text : str
        Unit text such as ``"N*m*s/rad"``, ``"kg m^2"``, ``"mOhm"``, ``"1/s"``.

    Returns
    -------
    tuple of float or None
        The exponents of :data:`bondgraph.units.BASE_DIMENSIONS`; ``None`` when the text uses
        anything outside the fast table (then ask pint).

    Examples
    --------
    >>> fast_dimensionality("1/s")
    (0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0)
    """
    t = text.strip()
    if t in _DIMENSIONLESS:
        return _ZERO
    if not t or "-" in t or "+" in t:  # signed exponents (s^-1) and "-": pint
        return None
    try:
        p = _Parser(_tokens(t))
        d = p.expr()
        if p.peek() is not None:
            return None
    except _Unknown:
        return None
    return tuple(float(a) for a in d)
