"""Electrical networks from netlists: resistor grids, ladders and bridges at any size.

A netlist is a tuple of :class:`Branch` values (two-terminal elements between named nodes, node
``"0"`` is ground), so the same description builds the bond-graph model and, in the tests, an
independent nodal analysis. These are the circuits whose algebraic loops grow with the network
(every mesh of resistors is a loop): what :func:`bondgraph.derive.derive` keeps as implicit
linear blocks.

Examples
--------
>>> from bondgraph.networks import resistor_grid, from_netlist
>>> net = resistor_grid(3, capacitors=1)
>>> sum(b.kind == "R" for b in net)
12
>>> from_netlist(net, "grid3").compile().state_names
('C0.v',)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .components import (Capacitor, Ground, Inductor, Model, Resistor, VoltageSensor,
                         VoltageSource)
from .errors import ModelError
from .symbols import Input

__all__ = ["Branch", "from_netlist", "resistor_grid", "resistor_ladder", "wheatstone_bridge"]

_KINDS = ("R", "C", "L", "V")


@dataclass(frozen=True)
class Branch:
    """One two-terminal element of a netlist.

    Parameters
    ----------
    kind : str
        ``"R"`` (resistor [Ohm]), ``"C"`` (capacitor [F]), ``"L"`` (inductor [H]) or ``"V"``
        (voltage source: the input ``V`` [V], ``value`` ignored).
    name : str
        Component name (unique in the netlist).
    p, n : str
        Nodes; ``"0"`` is ground. For ``"V"`` the potential of ``p`` minus ``n`` is the input.
    value : float
        Resistance, capacitance or inductance [Ohm, F or H].
    """

    kind: str
    name: str
    p: str
    n: str
    value: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ModelError(f"branch {self.name!r}: kind must be one of {_KINDS}, "
                             f"got {self.kind!r}")


def _odd(k: int) -> float:
    """Deterministic 'odd' resistor values in [1, 10.7] [Ohm] (no two neighbours equal)."""
    return 1.0 + ((k * 7919 + 13) % 97) / 10.0


def resistor_grid(n: int, *, capacitors: int = 1, C: float = 1e-3) -> tuple[Branch, ...]:
    """An ``n`` x ``n`` grid of nodes joined by ``2 n (n-1)`` resistors of odd values.

    The voltage source ``V`` drives the corner node ``g0_0``, the opposite corner is grounded,
    and ``capacitors`` (1 or 4) capacitors [F] connect interior nodes to ground.
    """
    if n < (4 if capacitors == 4 else 2) or capacitors not in (0, 1, 4):
        raise ModelError(f"resistor_grid: need n >= 2 (4 with four capacitors) and capacitors "
                         f"in (0, 1, 4), got n={n}, capacitors={capacitors}")
    node = [[f"g{i}_{j}" for j in range(n)] for i in range(n)]
    node[n - 1][n - 1] = "0"
    out = [Branch("V", "src", node[0][0], "0")]
    k = 0
    for i in range(n):
        for j in range(n):
            if j + 1 < n:
                out.append(Branch("R", f"Rh{i}_{j}", node[i][j], node[i][j + 1], _odd(k)))
                k += 1
            if i + 1 < n:
                out.append(Branch("R", f"Rv{i}_{j}", node[i][j], node[i + 1][j], _odd(k)))
                k += 1
    m = n // 2
    spots = [(m, m), (1, n - 2), (n - 2, 1), (1, 1)]
    for c, (i, j) in enumerate(spots[:capacitors]):
        out.append(Branch("C", f"C{c}", node[i][j], "0", C * (1.0 + 0.3 * c)))
    return tuple(out)


def resistor_ladder(n: int, *, capacitors: bool = True, inductors: bool = False,
                    C: float = 1e-3, L: float = 1e-2) -> tuple[Branch, ...]:
    """A ladder of ``n`` rungs: series resistors (in series with an inductor [H] each when
    ``inductors``) and shunt resistors to ground (in parallel with a capacitor [F] on every
    other rung when ``capacitors``), driven by the voltage source ``V``."""
    if n < 1:
        raise ModelError(f"resistor_ladder: need n >= 1 rungs, got {n}")
    out = [Branch("V", "src", "a0", "0")]
    for k in range(n):
        a, b = f"a{k}", f"a{k + 1}"
        if inductors:
            out.append(Branch("L", f"L{k}", a, f"m{k}", L * (1.0 + 0.1 * k)))
            out.append(Branch("R", f"Rs{k}", f"m{k}", b, _odd(2 * k)))
        else:
            out.append(Branch("R", f"Rs{k}", a, b, _odd(2 * k)))
        out.append(Branch("R", f"Rp{k}", b, "0", _odd(2 * k + 1)))
        if capacitors and k % 2 == 1:
            out.append(Branch("C", f"C{k}", b, "0", C * (1.0 + 0.2 * k)))
    return tuple(out)


def wheatstone_bridge(*, capacitor: bool = True, C: float = 1e-3) -> tuple[Branch, ...]:
    """The unbalanced Wheatstone bridge: source ``V`` with inner resistance, four arms, the
    bridge resistor between the two middle nodes and (optionally) a capacitor [F] across it."""
    out = [Branch("V", "src", "s", "0"), Branch("R", "Ri", "s", "t", 0.5),
           Branch("R", "R1", "t", "a", 100.0), Branch("R", "R2", "t", "b", 220.0),
           Branch("R", "R3", "a", "0", 330.0), Branch("R", "R4", "b", "0", 150.0),
           Branch("R", "R5", "a", "b", 470.0)]
    if capacitor:
        out.append(Branch("C", "Cb", "a", "b", C))
    return tuple(out)


def from_netlist(netlist: Sequence[Branch], name: str = "network", *,
                 sensors: Sequence[tuple[str, str]] = ()) -> Model:
    """Build the component model of a netlist (one ground, the source's input named ``V``).

    ``sensors`` adds a voltage sensor ``v_<p>_<n>`` per node pair ``(p, n)``.
    """
    m = Model(name)
    gnd = m.add(Ground("gnd"))
    pins: dict[str, list] = {"0": [gnd.p]}
    names: set[str] = set()
    for br in netlist:
        if br.name in names:
            raise ModelError(f"netlist {name!r}: two branches are named {br.name!r}")
        names.add(br.name)
        comp = {"R": lambda: Resistor(br.name, R=br.value),
                "C": lambda: Capacitor(br.name, C=br.value),
                "L": lambda: Inductor(br.name, L=br.value),
                "V": lambda: VoltageSource(br.name, v=Input("V", "V"))}[br.kind]()
        m.add(comp)
        pins.setdefault(br.p, []).append(comp.p)
        pins.setdefault(br.n, []).append(comp.n)
    for a, b in sensors:
        s = m.add(VoltageSensor(f"v_{a}_{b}"))
        pins.setdefault(a, []).append(s.p)
        pins.setdefault(b, []).append(s.n)
    for node, ps in pins.items():
        if len(ps) < 2:
            raise ModelError(f"netlist {name!r}: node {node!r} has only one terminal")
        m.connect(*ps)
    return m
