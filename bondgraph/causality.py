"""Causality assignment (the Sequential Causality Assignment Procedure, SCAP).

Each bond gets a causal stroke: which of its two ends imposes the effort (the other end imposes
the flow). The procedure, after Karnopp and Rosenberg:

1. sources and detectors take their fixed causality, propagated through junctions and two-ports;
   a conflict here means the model is ill-posed (two effort sources on one 0-junction, ...);
2. each storage element still free takes integral causality (C imposes effort, I imposes flow),
   propagated; those forced into the other causality are *dependent storage* (derivative
   causality) and are reduced away when the equations are derived;
3. each resistor still free takes its preferred causality (the form of its law that was given);
   these choices mark algebraic loops, solved when the equations are derived;
4. any bond still free (a loop of junctions) is set arbitrarily and propagated.

Propagation is local (a queue of touched elements), so the whole procedure is linear in the size
of the graph.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import Enum

from .elements import GY, TF, C, De, Df, Element, I, OneJunction, R, Se, Sf, ZeroJunction
from .errors import CausalityError
from .graph import Bond, Topology

__all__ = ["Causality", "StorageCausality", "assign_causality"]

TAIL, HEAD = 0, 1


class StorageCausality(Enum):
    """Causality of a storage element."""

    INTEGRAL = "integral"
    DERIVATIVE = "derivative"


@dataclass(frozen=True)
class Causality:
    """The causal bond graph: the result of :func:`assign_causality`.

    Attributes
    ----------
    topology : Topology
        The bond graph.
    setter : tuple of int
        Per bond, which end imposes the effort: 0 the tail, 1 the head.
    storage : tuple of (Element, StorageCausality)
        Causality of every C and I element, in insertion order.
    chosen : tuple of Element
        Resistors whose causality was a free choice (candidates for algebraic loops).
    """

    topology: Topology
    setter: tuple[int, ...]
    storage: tuple[tuple[Element, StorageCausality], ...]
    chosen: tuple[Element, ...]

    def effort_setter(self, bond: Bond) -> Element:
        """The element that imposes the effort on ``bond`` (the end without the stroke)."""
        return bond.tail.element if self.setter[bond.index] == TAIL else bond.head.element

    def sets_effort(self, bond: Bond, element: Element) -> bool:
        """Whether ``element`` imposes the effort on ``bond``."""
        return self.effort_setter(bond) is element

    def stroke_end(self, bond: Bond) -> Element:
        """The element at the causal-stroke end of ``bond`` (it receives the effort)."""
        return bond.head.element if self.setter[bond.index] == TAIL else bond.tail.element

    @property
    def integral(self) -> tuple[Element, ...]:
        """Storage elements in integral causality: they carry the states."""
        return tuple(e for e, c in self.storage if c is StorageCausality.INTEGRAL)

    @property
    def derivative(self) -> tuple[Element, ...]:
        """Storage elements in derivative causality: dependent storage, reduced away."""
        return tuple(e for e, c in self.storage if c is StorageCausality.DERIVATIVE)

    def table(self) -> str:
        """A printable table: every storage element and its causality, and the free choices."""
        lines = ["storage element          causality"]
        for e, c in self.storage:
            lines.append(f"{type(e).__name__:2s} {e.name:22s} {c.value}")
        if self.chosen:
            lines.append("resistors with a free causality choice: "
                         + ", ".join(e.name for e in self.chosen))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()


class _Conflict(Exception):
    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


def _side(b: Bond, el: Element) -> int:
    return TAIL if b.tail.element is el else HEAD


def _kind(el: Element) -> str:
    if isinstance(el, ZeroJunction):
        return "0-junction"
    if isinstance(el, OneJunction):
        return "1-junction"
    return type(el).__name__


class _Assigner:
    def __init__(self, topo: Topology) -> None:
        self.topo = topo
        self.setter: list[int | None] = [None] * len(topo.bonds)
        self.cause: list[Element | None] = [None] * len(topo.bonds)
        self.trail: list[int] = []

    # -------------------------------------------------------------- primitive
    def _set(self, b: Bond, end: int, cause: Element, queue: deque[Element],
             why: Element) -> None:
        cur = self.setter[b.index]
        if cur is None:
            self.setter[b.index] = end
            self.cause[b.index] = cause
            self.trail.append(b.index)
            queue.append(b.tail.element)
            queue.append(b.head.element)
        elif cur != end:
            want = (b.tail if end == TAIL else b.head).element
            have = (b.tail if cur == TAIL else b.head).element
            first = self.cause[b.index]
            who = (f"{_kind(want)} {want.name!r} must impose" if why is want else
                   f"{_kind(why)} {why.name!r} requires {_kind(want)} {want.name!r} to impose")
            pair = {type(why), type(first)} if first is not None else set()
            both = (" and ".join(sorted(f"{_kind(e)} {e.name!r}" for e in (why, first) if e))
                    if first is not None else "")
            if pair == {Se}:
                what = (f": {both} are two effort sources in parallel. Remove one, or put a "
                        "resistor between them")
            elif pair == {Sf}:
                what = (f": {both} are two flow sources in series. Remove one, or put a "
                        "resistor across them")
            else:
                what = (". Two sources (or a source and a storage element) fight over one effort "
                        "or flow: remove one, or put a resistor or a storage element between them")
            raise _Conflict(
                f"{who} the effort on bond {b.index} ({b.tail.element.name} -> "
                f"{b.head.element.name}), but {_kind(have)} {have.name!r} already imposes it"
                + (f", as forced by {_kind(first)} {first.name!r}" if first is not None else "")
                + what
            )

    def impose(self, el: Element, end_for: dict[int, int], cause: Element) -> None:
        """Set bonds ``{bond index: end}`` and propagate to a fixed point."""
        queue: deque[Element] = deque()
        for bi, end in end_for.items():
            self._set(self.topo.bonds[bi], end, cause, queue, el)
        self._propagate(queue, cause)

    def undo_to(self, mark: int) -> None:
        while len(self.trail) > mark:
            bi = self.trail.pop()
            self.setter[bi] = None
            self.cause[bi] = None

    # -------------------------------------------------------------- rules
    def _propagate(self, queue: deque[Element], cause: Element) -> None:
        while queue:
            el = queue.popleft()
            self._apply_rule(el, queue, cause)

    def _apply_rule(self, el: Element, queue: deque[Element], cause: Element) -> None:
        bonds = self.topo.bonds_of(el)
        if isinstance(el, (Se, Df)):
            self._set(bonds[0], _side(bonds[0], el), cause, queue, el)
        elif isinstance(el, (Sf, De)):
            self._set(bonds[0], 1 - _side(bonds[0], el), cause, queue, el)
        elif isinstance(el, (ZeroJunction, OneJunction)):
            self._junction(el, bonds, queue, cause)
        elif isinstance(el, (TF, GY)):
            b1, b2 = self.topo.bond_at(el, 0), self.topo.bond_at(el, 1)
            s1, s2 = self.setter[b1.index], self.setter[b2.index]
            if s1 is None and s2 is None:
                return
            # "by el": does el impose the effort on the bond?
            by1 = None if s1 is None else s1 == _side(b1, el)
            by2 = None if s2 is None else s2 == _side(b2, el)
            want_same = isinstance(el, GY)
            if by1 is not None and by2 is None:
                by2 = by1 if want_same else not by1
                self._set(b2, _side(b2, el) if by2 else 1 - _side(b2, el), cause, queue, el)
            elif by2 is not None and by1 is None:
                by1 = by2 if want_same else not by2
                self._set(b1, _side(b1, el) if by1 else 1 - _side(b1, el), cause, queue, el)
            elif (by1 == by2) != want_same:
                raise _Conflict(
                    f"{_kind(el)} {el.name!r}: the causality of its two bonds is inconsistent "
                    f"(a {'gyrator imposes both efforts or neither' if want_same else 'transformer imposes exactly one effort'})"
                )

    def _junction(self, el: Element, bonds: tuple[Bond, ...], queue: deque[Element],
                  cause: Element) -> None:
        zero = isinstance(el, ZeroJunction)
        special: list[Bond] = []
        unknown: list[Bond] = []
        for b in bonds:
            s = self.setter[b.index]
            if s is None:
                unknown.append(b)
            else:
                by_junction = s == _side(b, el)
                # 0-junction: the one bond whose far end sets the effort; 1-junction: the one
                # bond on which the junction sets the effort (the far end sets the flow).
                if by_junction != zero:
                    special.append(b)
        if len(special) > 1:
            who = ", ".join(repr(b.other(el).name) for b in special)
            what = "effort" if zero else "flow"
            causes = sorted({c.name for c in (self.cause[b.index] for b in special) if c})
            raise _Conflict(
                f"{_kind(el)} {el.name!r} has its common {what} imposed from more than one side "
                f"({who}; forced by {', '.join(repr(c) for c in causes)}): the model is "
                f"ill-posed, e.g. two {'effort' if zero else 'flow'} sources in "
                f"{'parallel' if zero else 'series'}"
            )
        if len(special) == 1:
            for b in unknown:  # all others: not special
                end = _side(b, el) if zero else 1 - _side(b, el)
                self._set(b, end, cause, queue, el)
        elif not unknown:
            what = "effort" if zero else "flow"
            raise _Conflict(
                f"{_kind(el)} {el.name!r}: nothing imposes its common {what} (all of "
                f"{', '.join(repr(b.other(el).name) for b in bonds)} take it as input); the "
                f"{what} is undetermined, e.g. a floating node or a loop of flow sources"
            )
        elif len(unknown) == 1:
            b = unknown[0]
            end = 1 - _side(b, el) if zero else _side(b, el)
            self._set(b, end, cause, queue, el)


def _preferred_end(el: Element, b: Bond) -> int:
    """Integral causality: C imposes effort, I imposes flow (takes effort)."""
    side = _side(b, el)
    return side if isinstance(el, C) else 1 - side


def assign_causality(topo: Topology) -> Causality:
    """Assign causality to every bond of ``topo`` (SCAP).

    Raises
    ------
    CausalityError
        If sources conflict or a junction variable is undetermined; the message names the
        elements involved.
    """
    a = _Assigner(topo)
    bonds_of = topo.bonds_of
    try:
        for el in topo.elements:
            if isinstance(el, (Se, Sf, De, Df)):
                b = bonds_of(el)[0]
                end = _side(b, el) if isinstance(el, (Se, Df)) else 1 - _side(b, el)
                a.impose(el, {b.index: end}, el)
    except _Conflict as c:
        raise CausalityError(f"ill-posed model: {c.message}") from None

    storage: list[tuple[Element, StorageCausality]] = []
    for el in topo.elements:
        if not isinstance(el, (C, I)):
            continue
        b = bonds_of(el)[0]
        pref = _preferred_end(el, b)
        if a.setter[b.index] is None:
            mark = len(a.trail)
            try:
                a.impose(el, {b.index: pref}, el)
            except _Conflict:
                a.undo_to(mark)
                try:
                    a.impose(el, {b.index: 1 - pref}, el)
                except _Conflict as c:
                    raise CausalityError(f"ill-posed model at {el.name!r}: {c.message}") from None
        got = a.setter[b.index]
        storage.append((el, StorageCausality.INTEGRAL if got == pref
                        else StorageCausality.DERIVATIVE))

    chosen: list[Element] = []
    for el in topo.elements:
        if not isinstance(el, R):
            continue
        b = bonds_of(el)[0]
        if a.setter[b.index] is not None:
            continue
        # resistance form (R imposes effort) if its effort law exists, else conductance form
        pref = _side(b, el) if el.e_of_f is not None else 1 - _side(b, el)
        chosen.append(el)
        mark = len(a.trail)
        try:
            a.impose(el, {b.index: pref}, el)
        except _Conflict:
            a.undo_to(mark)
            try:
                a.impose(el, {b.index: 1 - pref}, el)
            except _Conflict as c:
                raise CausalityError(f"ill-posed model at {el.name!r}: {c.message}") from None

    for b in topo.bonds:
        if a.setter[b.index] is None:
            mark = len(a.trail)
            try:
                a.impose(b.tail.element, {b.index: TAIL}, b.tail.element)
            except _Conflict:
                a.undo_to(mark)
                try:
                    a.impose(b.tail.element, {b.index: HEAD}, b.tail.element)
                except _Conflict as c:
                    raise CausalityError(f"ill-posed model: {c.message}") from None
    # final consistency check of every rule
    try:
        q: deque[Element] = deque(topo.elements)
        a._propagate(q, topo.elements[0] if topo.elements else None)  # type: ignore[arg-type]
    except _Conflict as c:
        raise CausalityError(f"ill-posed model: {c.message}") from None
    setter = tuple(int(s) for s in a.setter)  # type: ignore[arg-type]
    return Causality(topo, setter, tuple(storage), tuple(chosen))
