"""Sympy expressions as plain JSON data, rebuilt node for node (no string becomes code).

:func:`encode` writes a list of expressions as a table of nodes shared between them (a DAG):
numbers, symbols with their assumptions, named constants, and applications of a **fixed table**
of sympy classes (``Add``, ``Mul``, ``Pow``, ``Min``, ``tanh`` ...). :func:`decode` rebuilds
each node with ``evaluate=False`` from exactly the stored arguments, so the result is
structurally identical to what was encoded (same ``args``, same hash, same printed code), and
it never evaluates, parses or imports anything named in the data: a name that is not in the
table is an :class:`ExprFormatError`.

Examples
--------
>>> import sympy
>>> x = sympy.Symbol("x", real=True)
>>> e = sympy.Max(-x, 0) + sympy.tanh(x / sympy.Float("1e-4"))
>>> doc = encode([e])
>>> decode(doc) == [e]
True
"""

from __future__ import annotations

from typing import Any, Sequence, cast

import sympy

from .errors import BondGraphError

__all__ = ["ExprFormatError", "encode", "decode"]


class ExprFormatError(BondGraphError, ValueError):
    """An expression cannot be written as data, or the data is not a valid expression table."""


# the classes an expression may apply, by name (the only names decode() ever looks up)
_CLASSES: dict[str, type] = {c.__name__: c for c in (
    sympy.Add, sympy.Mul, sympy.Pow, sympy.Min, sympy.Max, sympy.Abs, sympy.sign,
    sympy.Heaviside, sympy.exp, sympy.log, sympy.sin, sympy.cos, sympy.tan, sympy.sinh,
    sympy.cosh, sympy.tanh, sympy.asin, sympy.acos, sympy.atan, sympy.atan2, sympy.asinh,
    sympy.acosh, sympy.atanh, sympy.erf, sympy.floor, sympy.ceiling)}

# named singletons (constants) by name
_CONSTANTS: dict[str, sympy.Basic] = {
    "pi": sympy.pi, "E": sympy.E, "oo": sympy.oo, "-oo": -sympy.oo, "zoo": sympy.zoo,
    "nan": sympy.nan}


def _encode_node(e: sympy.Basic, ref: dict[sympy.Basic, int], nodes: list[Any]) -> int:
    got = ref.get(e)
    if got is not None:
        return got
    if isinstance(e, sympy.Dummy):
        raise ExprFormatError(f"dummy symbol {e} cannot be stored (its identity is per process)")
    if isinstance(e, sympy.Symbol):
        given = e._assumptions_orig  # the assumptions it was created with (not the derived)
        node: list[Any] = ["S", e.name, {k: bool(v) for k, v in sorted(given.items())}]
    elif isinstance(e, sympy.Integer):
        node = ["I", int(e)]
    elif isinstance(e, sympy.Rational):
        node = ["Q", int(e.p), int(e.q)]
    elif isinstance(e, sympy.Float):
        sign, man, exp, bc = e._mpf_
        node = ["F", [int(sign), int(man), int(exp), int(bc)], int(e._prec)]
    else:
        name = next((n for n, c in _CONSTANTS.items() if e is c), None)
        if name is not None:
            node = ["C", name]
        else:
            cls = _CLASSES.get(type(e).__name__)
            if cls is not type(e):
                raise ExprFormatError(f"{type(e).__name__} ({e}) is not in the table of "
                                      "storable expression classes")
            args: tuple[sympy.Basic, ...] = cast(sympy.Basic, e).args
            node = ["A", type(e).__name__, [_encode_node(a, ref, nodes) for a in args]]
    nodes.append(node)
    ref[e] = len(nodes) - 1
    return len(nodes) - 1


def encode(exprs: Sequence[sympy.Basic]) -> dict[str, Any]:
    """``{"nodes": [...], "roots": [...]}``: the expressions as JSON-ready data.

    Raises :class:`ExprFormatError` for a class outside the table (or a dummy symbol).
    """
    ref: dict[sympy.Basic, int] = {}
    nodes: list[Any] = []
    roots = [_encode_node(sympy.sympify(e, strict=True), ref, nodes) for e in exprs]
    return {"nodes": nodes, "roots": roots}


def _decode_node(node: Any, built: list[sympy.Basic]) -> sympy.Basic:
    kind = node[0]
    if kind == "S":
        if not (isinstance(node[1], str) and isinstance(node[2], dict)
                and all(isinstance(v, bool) for v in node[2].values())):
            raise ExprFormatError(f"bad symbol node {node!r}")
        return sympy.Symbol(node[1], **node[2])
    if kind == "I":
        return sympy.Integer(_int(node[1]))
    if kind == "Q":
        return sympy.Rational(_int(node[1]), _int(node[2]))
    if kind == "F":
        sign, man, exp, bc = (_int(v) for v in node[1])
        return sympy.Float._new((sign, man, exp, bc), _int(node[2]))
    if kind == "C":
        c = _CONSTANTS.get(node[1])
        if c is None:
            raise ExprFormatError(f"unknown constant {node[1]!r}")
        return c
    if kind == "A":
        cls = _CLASSES.get(node[1])
        if cls is None:
            raise ExprFormatError(f"class {node[1]!r} is not in the table of expression classes")
        args = [built[_index(i, len(built))] for i in node[2]]
        return cls(*args, evaluate=False)  # type: ignore[call-arg]
    raise ExprFormatError(f"unknown node kind {kind!r}")


def _int(v: Any) -> int:
    if type(v) is not int:
        raise ExprFormatError(f"expected an integer, got {v!r}")
    return v


def _index(v: Any, n: int) -> int:
    i = _int(v)
    if not 0 <= i < n:  # only earlier nodes: the table is a DAG in topological order
        raise ExprFormatError(f"node reference {i} out of range 0..{n - 1}")
    return i


def decode(doc: dict[str, Any]) -> list[sympy.Basic]:
    """The expressions of :func:`encode`'s ``doc``, structurally identical to the originals.

    Raises :class:`ExprFormatError` for data that is not a valid expression table.
    """
    try:
        built: list[sympy.Basic] = []
        for node in doc["nodes"]:
            built.append(_decode_node(node, built))
        return [built[_index(i, len(built))] for i in doc["roots"]]
    except ExprFormatError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        raise ExprFormatError(f"invalid expression table: {type(exc).__name__}: {exc}") from None
