"""Simplification of a bond graph without changing its equations.

The across/through translation is systematic, so it leaves scaffolding behind: a reference node
(ground, frame) bonded to every branch that touches it, and two-bond junctions that only pass
power through. Three rules remove them; each keeps every effort and flow of the remaining bonds:

1. **Reference nodes.** A 0-junction held at zero effort by an ``Se(0)`` (a ground) imposes zero
   effort on its bonds: a bond from it to a 1-junction adds nothing to that junction's effort
   sum and is dropped (dually, a 1-junction held at zero flow by an ``Sf(0)``, a frame, and its
   bonds to 0-junctions). A reference node left with nothing else is dropped with its source.
2. **Pass-through junctions.** A junction with exactly two bonds, one in and one out, imposes
   equal efforts and equal flows on them: the two bonds become one.
3. **Same-type neighbours.** Two 0-junctions (or two 1-junctions) bonded to each other are one
   junction: merged, keeping the orientation of every other bond.

The result is what a person would draw, with fewer equations to sort.
"""

from __future__ import annotations

import sympy

from .elements import Element, ElementPort, Junction, OneJunction, Se, Sf, ZeroJunction
from .graph import BondGraph

__all__ = ["simplify"]

_Bond = tuple[ElementPort, ElementPort]


def _is_zero_source(el: Element, for_junction: Junction) -> bool:
    """``Se(0)`` on a 0-junction (a ground) or ``Sf(0)`` on a 1-junction (a frame)."""
    if isinstance(for_junction, ZeroJunction):
        if not isinstance(el, Se):
            return False
    elif not isinstance(el, Sf):
        return False
    ex = el.expr
    return isinstance(ex, sympy.Expr) and ex.is_number is True and ex == 0


class _Graph:
    """Bonds with an incidence index, so every rule is local (linear overall)."""

    def __init__(self, bg: BondGraph) -> None:
        self.bonds: dict[int, _Bond] = {}
        self.inc: dict[int, set[int]] = {id(e): set() for e in bg.elements}
        self.next = 0
        for b in bg.bonds:
            self.add((b.tail, b.head))

    def add(self, bond: _Bond) -> int:
        k = self.next
        self.next += 1
        self.bonds[k] = bond
        self.inc[id(bond[0].element)].add(k)
        self.inc[id(bond[1].element)].add(k)
        return k

    def remove(self, k: int) -> _Bond:
        bond = self.bonds.pop(k)
        self.inc[id(bond[0].element)].discard(k)
        self.inc[id(bond[1].element)].discard(k)
        return bond

    def incident(self, el: Element) -> list[int]:
        return sorted(self.inc[id(el)])


def simplify(bg: BondGraph) -> BondGraph:
    """A new :class:`BondGraph` equivalent to ``bg`` with the scaffolding removed."""
    elements: list[Element] = list(bg.elements)
    g = _Graph(bg)
    junctions = [e for e in elements if isinstance(e, Junction)]
    before = -1
    while len(g.bonds) != before:  # each pass is linear; a pass may enable the next rule
        before = len(g.bonds)
        for j in junctions:
            _drop_reference_bonds(g, j)
        for j in junctions:
            _merge_same_type(g, j)
        for j in junctions:
            _drop_pass_through(g, j)
    out = BondGraph(bg.name)
    for el in elements:
        if g.inc[id(el)]:
            out.add(el)
    for k in sorted(g.bonds):
        t, h = g.bonds[k]
        out.connect(t, h)
    return out


def _other(bond: _Bond, el: Element) -> Element:
    return bond[1].element if bond[0].element is el else bond[0].element


def _drop_reference_bonds(g: _Graph, j: Junction) -> None:
    inc = g.incident(j)
    refs = [k for k in inc if _is_zero_source(_other(g.bonds[k], j), j)]
    if not refs:
        return
    opposite = OneJunction if isinstance(j, ZeroJunction) else ZeroJunction
    for k in inc:
        other = _other(g.bonds[k], j)
        if isinstance(other, opposite) and len(g.inc[id(other)]) > 2:
            g.remove(k)
    rest = g.incident(j)
    if len(rest) == 1 and rest[0] in refs:  # only the reference source is left
        g.remove(rest[0])


def _drop_pass_through(g: _Graph, j: Junction) -> None:
    inc = g.incident(j)
    if len(inc) != 2:
        return
    a, b = (g.bonds[k] for k in inc)
    if a[1].element is j and b[0].element is j:
        new = (a[0], b[1])
    elif b[1].element is j and a[0].element is j:
        new = (b[0], a[1])
    else:
        return
    if new[0].element is new[1].element:
        return
    for k in inc:
        g.remove(k)
    g.add(new)


def _merge_same_type(g: _Graph, j: Junction) -> None:
    """Merge every same-type junction bonded to ``j`` into ``j`` (orientation kept)."""
    if not g.inc[id(j)]:
        return
    stack = [j]
    while stack:
        a = stack.pop()
        for k in g.incident(a):
            if k not in g.bonds:
                continue
            b = _other(g.bonds[k], a)
            if b is a or type(b) is not type(j):
                continue
            g.remove(k)
            for i in g.incident(b):
                tt, hh = g.remove(i)
                g.add((ElementPort(j, 0), hh) if tt.element is b else (tt, ElementPort(j, 0)))
            stack.append(j)
            break
