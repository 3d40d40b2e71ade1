"""The bond-graph builder: add elements, connect them with bonds, compile to an ODE.

This is the only mutable object of the topology layer; :meth:`BondGraph.compile` returns an
immutable :class:`~bondgraph.odesystem.ODESystem`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .elements import Element, ElementPort, Junction
from .errors import ModelError

if TYPE_CHECKING:  # pragma: no cover
    from .causality import Causality
    from .odesystem import ODESystem

__all__ = ["Bond", "BondGraph", "Topology"]


@dataclass(frozen=True)
class Bond:
    """A power bond; positive power flows from ``tail`` to ``head`` (the half-arrow end)."""

    index: int
    tail: ElementPort
    head: ElementPort

    def other(self, element: Element) -> Element:
        """The element at the other end of the bond from ``element``."""
        return self.head.element if self.tail.element is element else self.tail.element

    def points_into(self, element: Element) -> bool:
        """Whether the bond's power arrow points into ``element``."""
        return self.head.element is element

    def __repr__(self) -> str:
        return f"Bond{self.index}({self.tail!r} -> {self.head!r})"


@dataclass(frozen=True)
class Topology:
    """An immutable snapshot of a bond graph: its elements and bonds, in insertion order."""

    name: str
    elements: tuple[Element, ...]
    bonds: tuple[Bond, ...]

    def bonds_of(self, element: Element) -> tuple[Bond, ...]:
        """The bonds attached to ``element``, ordered by its port index then bond index."""
        return self._index().get(id(element), ())

    def bond_at(self, element: Element, port: int) -> Bond:
        """The bond at port ``port`` of a two-port ``element``."""
        for b in self.bonds_of(element):
            if (b.tail.element is element and b.tail.index == port) or (
                    b.head.element is element and b.head.index == port):
                return b
        raise ModelError(f"element {element.name!r}: port {port} is not bonded")

    def _index(self) -> dict[int, tuple[Bond, ...]]:
        cache = self.__dict__.get("_bond_index")
        if cache is None:
            acc: dict[int, list[Bond]] = {id(e): [] for e in self.elements}
            for b in self.bonds:
                acc[id(b.tail.element)].append(b)
                if b.head.element is not b.tail.element:
                    acc[id(b.head.element)].append(b)
            cache = {k: tuple(v) for k, v in acc.items()}
            object.__setattr__(self, "_bond_index", cache)
        return cache


class BondGraph:
    """Builder of a bond graph.

    Examples
    --------
    A series RC circuit driven by a voltage input::

        >>> from bondgraph import BondGraph, Se, R, C, OneJunction, Input
        >>> bg = BondGraph("rc")
        >>> j = bg.add(OneJunction("loop"))
        >>> bg.connect(Se("V", Input("V")), j)
        Bond0(V[0] -> loop[0])
        >>> bg.connect(j, R("R", 1e3))
        Bond1(loop[0] -> R[0])
        >>> bg.connect(j, C("C", 1e-6))
        Bond2(loop[0] -> C[0])
        >>> print(bg.compile())  # doctest: +ELLIPSIS
        ODESystem rc...
    """

    def __init__(self, name: str = "model") -> None:
        self.name = name
        self._elements: list[Element] = []
        self._ids: set[int] = set()
        self._names: dict[str, Element] = {}
        self._bonds: list[Bond] = []
        self._used_ports: set[tuple[int, int]] = set()

    # ------------------------------------------------------------------ building
    def add(self, element: Element, *more: Element) -> Element:
        """Add one or more elements; returns the first, for chaining."""
        for el in (element, *more):
            if not isinstance(el, Element):
                raise ModelError(f"can only add bond-graph elements, got {el!r}")
            if id(el) in self._ids:
                continue
            other = self._names.get(el.name)
            if other is not None:
                raise ModelError(
                    f"two elements are named {el.name!r} ({other!r} and {el!r}); names must be unique"
                )
            self._elements.append(el)
            self._ids.add(id(el))
            self._names[el.name] = el
        return element

    def connect(self, tail: Element | ElementPort, head: Element | ElementPort) -> Bond:
        """Bond ``tail`` to ``head`` with positive power flowing from tail to head.

        A two-port given without a port gets its lowest free port (port 0 first).
        """
        t = self._port(tail)
        h = self._port(head)
        if t.element is h.element:
            raise ModelError(f"cannot bond element {t.element.name!r} to itself")
        bond = Bond(len(self._bonds), t, h)
        self._bonds.append(bond)
        return bond

    def _port(self, x: Element | ElementPort) -> ElementPort:
        if isinstance(x, Element):
            self.add(x)
            if isinstance(x, Junction):
                port = ElementPort(x, 0)
            else:
                n = x.n_ports
                free = [i for i in range(n) if (id(x), i) not in self._used_ports]
                if not free:
                    raise ModelError(
                        f"element {x.name!r} already has all its {n} port(s) bonded; a one-port "
                        "takes one bond: bond it to a junction to share it"
                    )
                port = ElementPort(x, free[0])
        elif isinstance(x, ElementPort):
            self.add(x.element)
            port = x
            if not isinstance(x.element, Junction) and (id(x.element), x.index) in self._used_ports:
                raise ModelError(f"port {x!r} is already bonded")
        else:
            raise ModelError(f"cannot bond {x!r}: expected an element or an element port")
        if not isinstance(port.element, Junction):
            self._used_ports.add((id(port.element), port.index))
        return port

    # ------------------------------------------------------------------ views
    @property
    def elements(self) -> tuple[Element, ...]:
        return tuple(self._elements)

    @property
    def bonds(self) -> tuple[Bond, ...]:
        return tuple(self._bonds)

    def topology(self) -> Topology:
        """An immutable, validated snapshot of the graph."""
        topo = Topology(self.name, tuple(self._elements), tuple(self._bonds))
        validate(topo)
        return topo

    def causality(self) -> "Causality":
        """Assign causality (SCAP) and return the inspectable result."""
        from .causality import assign_causality
        return assign_causality(self.topology())

    def compile(self, *, algebraic: str = "auto", check_units: bool = True) -> "ODESystem":
        """Derive the reduced ODE of this bond graph.

        ``algebraic`` ("auto", "symbolic" or "implicit") chooses how algebraic loops are solved,
        see :func:`bondgraph.derive.derive`. With ``check_units`` (the default) every derived
        equation is checked for dimensional consistency
        (:func:`bondgraph.dimensions.check_dimensions`), which raises a
        :class:`~bondgraph.errors.DimensionError` naming the element and the offending term.
        """
        from .derive import derive
        system = derive(self.causality(), name=self.name,
                        algebraic=algebraic)  # type: ignore[arg-type]
        if check_units:
            from .dimensions import check_dimensions
            check_dimensions(system)
        return system


def validate(topo: Topology) -> None:
    """Check port counts; raise one :class:`ModelError` listing every problem."""
    problems: list[str] = []
    for el in topo.elements:
        bonds = topo.bonds_of(el)
        if isinstance(el, Junction):
            if len(bonds) < 2:
                problems.append(f"junction {el.name!r} has {len(bonds)} bond(s); it needs at least 2")
        elif len(bonds) != el.n_ports:
            problems.append(
                f"element {el.name!r} has {len(bonds)} bond(s) but {el.n_ports} port(s); "
                "bond every port exactly once"
            )
    if problems:
        raise ModelError("invalid bond graph:\n  " + "\n  ".join(problems))


