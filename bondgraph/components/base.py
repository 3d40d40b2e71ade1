"""Across/through components and the model builder that maps them onto bond graphs.

Sign convention (written once, used everywhere): the through variable (current, torque, force)
is positive when it flows *into* a component at a port. A relative across variable of a
two-terminal component is ``across(b) - across(a)`` in mechanics (Modelica's ``phi_rel``) and
``v(p) - v(n)`` in electrics.

Mapping onto bonds:

* electrical: effort = voltage, flow = current. A node (common potential, currents sum to zero)
  is a 0-junction; a two-terminal component sits on a 1-junction (common current) bonded
  ``node_p -> 1 -> node_n`` whose third bond carries ``v_p - v_n`` and the current.
* mechanical (rotational, translational): effort = torque/force, flow = angular velocity/velocity.
  A node (common velocity, forces sum to zero) is a 1-junction; a two-flange component sits on a
  0-junction (common force) bonded ``node_b -> 0 -> node_a`` whose third bond carries
  ``v_b - v_a`` and the force. Inertias, masses and sources with one flange act against the
  inertial frame and bond directly to their node.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, ClassVar, Mapping, Sequence

from ..elements import Junction, OneJunction, ZeroJunction
from ..errors import ModelError, ParameterError, PortConnectionError
from ..graph import BondGraph
from ..symbols import Input, Parameter, as_expr
from ..units import is_quantity, to_unit

__all__ = ["Domain", "Port", "Component", "Subsystem", "Model", "BuildContext", "POSITIVE",
           "NONNEGATIVE", "EFFICIENCY"]

#: admissible ranges for :meth:`BuildContext.param`
POSITIVE: dict[str, Any] = {"minimum": 0.0, "exclusive_minimum": True}
NONNEGATIVE: dict[str, Any] = {"minimum": 0.0}
EFFICIENCY: dict[str, Any] = {"minimum": 0.0, "exclusive_minimum": True, "maximum": 1.0}


class Domain(Enum):
    """Physical domain of a port: names and units of its across and through variables."""

    ELECTRICAL = ("electrical", "voltage", "V", "current", "A", True)
    ROTATIONAL = ("rotational", "angular velocity", "rad/s", "torque", "N*m", False)
    TRANSLATIONAL = ("translational", "velocity", "m/s", "force", "N", False)

    def __init__(self, label: str, across: str, across_unit: str, through: str,
                 through_unit: str, across_is_effort: bool) -> None:
        self.label = label
        self.across = across
        self.across_unit = across_unit
        self.through = through
        self.through_unit = through_unit
        self.across_is_effort = across_is_effort


@dataclass(frozen=True, eq=False)
class Port:
    """A connection point of a component (a pin or a flange)."""

    component: "Component"
    name: str
    domain: Domain

    @property
    def path(self) -> str:
        return f"{self.component.name}.{self.name}"

    def __repr__(self) -> str:
        return f"Port({self.path}, {self.domain.label})"


class Component:
    """Base of all across/through components.

    Subclasses are frozen dataclasses with a ``name`` field, declare ``PORTS`` as
    ``((name, Domain), ...)`` and implement :meth:`build`, which emits bond-graph elements through
    a :class:`BuildContext`. Ports are attributes: ``resistor.p``, ``inertia.flange``.
    """

    name: str
    PORTS: ClassVar[tuple[tuple[str, Domain], ...]] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "." in self.name:
            raise ModelError(f"{type(self).__name__}: name must be a non-empty string without "
                             f"dots, got {self.name!r}")
        object.__setattr__(self, "_ports", {n: Port(self, n, d) for n, d in self.port_specs()})
        self.check()

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return self.PORTS

    def check(self) -> None:
        """Validate parameters at construction (override to add checks)."""

    @property
    def ports(self) -> dict[str, Port]:
        return dict(self.__dict__["_ports"])

    def __getattr__(self, item: str) -> Port:
        ports = self.__dict__.get("_ports")
        if ports is not None and item in ports:
            return ports[item]
        raise AttributeError(
            f"{type(self).__name__} {self.__dict__.get('name', '?')!r} has no attribute or port "
            f"{item!r}" + (f"; its ports are {', '.join(ports)}" if ports else ""))

    def build(self, ctx: "BuildContext") -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def check_value(owner: Component, role: str, value: Any, unit: str, *, positive: bool = False,
                nonnegative: bool = False, allow_input: bool = False) -> None:
    """Check a component parameter at construction; raise :class:`ParameterError` if bad."""
    if isinstance(value, Parameter):
        v = value.value
    elif is_quantity(value):
        v = to_unit(value, unit, what=f"{type(owner).__name__} {owner.name!r}: parameter {role}")
    elif isinstance(value, Input):
        if not allow_input:
            raise ParameterError(f"{type(owner).__name__} {owner.name!r}: {role} cannot be an "
                                 "Input; only sources take inputs")
        return
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        v = float(value)
    elif isinstance(value, (str, bytes)):
        raise ParameterError(f"{type(owner).__name__} {owner.name!r}: {role} = {value!r} is a "
                             f"string, not a number [{unit}]; give a float or a Parameter")
    else:
        as_expr(value)  # refuses strings with a clear message
        return
    import math
    if not math.isfinite(v):
        raise ParameterError(f"{type(owner).__name__} {owner.name!r}: {role} = {v} [{unit}] is "
                             "not finite")
    if positive and not v > 0:
        raise ParameterError(f"{type(owner).__name__} {owner.name!r}: {role} must be > 0 "
                             f"[{unit}], got {v}")
    if nonnegative and v < 0:
        raise ParameterError(f"{type(owner).__name__} {owner.name!r}: {role} must be >= 0 "
                             f"[{unit}], got {v}")


class Subsystem(Component):
    """A group of components with exposed ports, itself usable as a component.

    Subclasses implement :meth:`contents`, returning the inner :class:`Model` and a mapping from
    exposed port names to inner ports. :meth:`Model.as_subsystem` wraps an existing model.
    """

    def contents(self) -> tuple["Model", Mapping[str, Port]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def build(self, ctx: "BuildContext") -> None:  # pragma: no cover - flattened instead
        raise ModelError("subsystems are flattened, not built")


@dataclass(frozen=True, eq=False, repr=False)
class _WrappedModel(Subsystem):
    name: str
    model: "Model" = field(repr=False, default=None)  # type: ignore[assignment]
    exposed: Mapping[str, Port] = field(default_factory=dict)

    def port_specs(self) -> tuple[tuple[str, Domain], ...]:
        return tuple((n, p.domain) for n, p in self.exposed.items())

    def contents(self) -> tuple["Model", Mapping[str, Port]]:
        return self.model, self.exposed


class _UnionFind:
    def __init__(self) -> None:
        self.parent: dict[Port, Port] = {}

    def find(self, a: Port) -> Port:
        self.parent.setdefault(a, a)
        root = a
        while self.parent[root] is not root:
            root = self.parent[root]
        while self.parent[a] is not root:
            self.parent[a], a = root, self.parent[a]
        return root

    def union(self, a: Port, b: Port) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra is not rb:
            self.parent[rb] = ra


class BuildContext:
    """What a component sees while it emits its bond-graph elements."""

    def __init__(self, bg: BondGraph, qual: dict[int, str], uf: _UnionFind,
                 members: dict[Port, list[Port]]) -> None:
        self.bg = bg
        self._qual = qual
        self._uf = uf
        self._members = members
        self._nodes: dict[Port, Junction] = {}
        self._count = 0
        self.bindings: dict[Any, Any] = {}
        self.hard_stops: list[Any] = []

    def bind(self, placeholder: Input, expr: Any) -> None:
        """Replace the input ``placeholder`` by ``expr`` (of states and parameters) after the
        derivation: for a law that needs another element's state, e.g. the bound of an elastic
        gap's damper force, which is its spring force."""
        self.bindings[placeholder.symbol] = as_expr(expr)

    def hard_stop(self, spec: Any) -> None:
        """Register a hard stop (a :class:`~bondgraph.components.stops.HardStopSpec`) that
        :func:`bondgraph.simulate.simulate` enforces with events."""
        self.hard_stops.append(spec)

    def qual(self, comp: Component) -> str:
        """Qualified name of a component (``"stage.motor.R"``)."""
        return self._qual[id(comp)]

    def param(self, comp: Component, role: str, value: Any, unit: str = "",
              description: str = "", *, minimum: float | None = None,
              maximum: float | None = None, exclusive_minimum: bool = False) -> Any:
        """The parameter ``<component>.<role>`` for ``value`` (a number becomes a Parameter).

        A quantity with a unit (:func:`bondgraph.units.Q`) is converted to ``unit``; one whose
        dimension differs raises :class:`~bondgraph.errors.UnitError` naming the component,
        the parameter and both units.

        ``minimum``, ``maximum`` and ``exclusive_minimum`` give its admissible range, which is
        checked again for every override at simulate time.
        """
        if isinstance(value, (Parameter, Input)):
            return value
        if is_quantity(value):  # converted to the declared (SI) unit of the parameter
            value = to_unit(value, unit, what=f"{type(comp).__name__} {comp.name!r}: "
                                              f"parameter {role}")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return Parameter(f"{self.qual(comp)}.{role}", float(value), unit, description,
                             minimum, maximum, exclusive_minimum)
        return as_expr(value)

    def node(self, port: Port) -> Junction:
        """The junction of the node ``port`` belongs to."""
        root = self._uf.find(port)
        j = self._nodes.get(root)
        if j is None:
            members = sorted(p_path(self, p) for p in self._members[root])
            name = f"node({members[0]}{', ...' if len(members) > 1 else ''})"
            if name in self.bg._names:  # pragma: no cover - defensive
                name = f"{name}#{len(self._nodes)}"
            j = ZeroJunction(name) if port.domain.across_is_effort else OneJunction(name)
            self.bg.add(j)
            self._nodes[root] = j
        return j

    def branch(self, comp: Component, a: Port, b: Port) -> Junction:
        """A junction carrying ``across(a) - across(b)`` and the through variable from a to b.

        Bond its third port to the element: ``ctx.bg.connect(ctx.branch(c, p, n), element)``.
        """
        kind = OneJunction if a.domain.across_is_effort else ZeroJunction
        j = kind(f"{self.qual(comp)}#{self._next()}")
        self.bg.connect(self.node(a), j)
        self.bg.connect(j, self.node(b))
        return j

    def _next(self) -> int:
        self._count += 1
        return self._count


def p_path(ctx: BuildContext, port: Port) -> str:
    return f"{ctx.qual(port.component)}.{port.name}"


class Model:
    """Builder of a component model: add components, connect ports, compile.

    Examples
    --------
    >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
    >>> from bondgraph import Input
    >>> m = Model("rc")
    >>> src = m.add(VoltageSource("src", v=Input("V")))
    >>> r = m.add(Resistor("R", R=1e3))
    >>> c = m.add(Capacitor("C", C=1e-6))
    >>> gnd = m.add(Ground("gnd"))
    >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    >>> m.compile().state_names
    ('C.v',)
    """

    def __init__(self, name: str = "model") -> None:
        self.name = name
        self._components: list[Component] = []
        self._ids: set[int] = set()
        self._names: dict[str, Component] = {}
        self._connections: list[tuple[Port, ...]] = []

    def add(self, component: Component, *more: Component) -> Any:
        """Add components; returns the first."""
        for c in (component, *more):
            if not isinstance(c, Component):
                raise ModelError(f"model {self.name!r}: can only add components, got {c!r}")
            if id(c) in self._ids:
                continue
            other = self._names.get(c.name)
            if other is not None:
                raise ModelError(f"model {self.name!r}: two components are named {c.name!r} "
                                 f"({other!r} and {c!r}); names must be unique")
            self._components.append(c)
            self._ids.add(id(c))
            self._names[c.name] = c
        return component

    def connect(self, *ports: Port) -> None:
        """Connect ports into one node (same across variable, through variables summing to 0)."""
        if len(ports) < 2:
            raise PortConnectionError(f"model {self.name!r}: connect() needs at least two ports")
        for p in ports:
            if not isinstance(p, Port):
                raise PortConnectionError(f"model {self.name!r}: connect() takes ports such as "
                                          f"resistor.p, got {p!r}")
        doms = {p.domain for p in ports}
        if len(doms) > 1:
            desc = ", ".join(f"{p.path} ({p.domain.label})" for p in ports)
            raise PortConnectionError(f"model {self.name!r}: cannot connect ports of different "
                                      f"domains: {desc}; use a motor, gear or lead screw to "
                                      "couple domains")
        for p in ports:
            self.add(p.component)
        self._connections.append(tuple(ports))

    @property
    def components(self) -> tuple[Component, ...]:
        return tuple(self._components)

    @property
    def connections(self) -> tuple[tuple[Port, ...], ...]:
        return tuple(self._connections)

    def as_subsystem(self, name: str, ports: Mapping[str, Port]) -> Subsystem:
        """Wrap this model as a component whose ports are the given inner ports."""
        for n, p in ports.items():
            if id(p.component) not in self._ids:
                raise PortConnectionError(f"subsystem {name!r}: exposed port {n!r} ({p.path}) "
                                          f"belongs to no component of model {self.name!r}")
        return _WrappedModel(name, self, dict(ports))

    def bond_graph(self, *, simplify: bool = True) -> BondGraph:
        """Translate the model into a bond graph (flattening subsystems).

        With ``simplify`` (the default) the scaffolding of the translation (reference-node bonds,
        pass-through junctions) is removed, see :mod:`bondgraph.simplify`; the equations are the
        same either way.
        """
        bg = _translate(self)[0][0]
        if simplify:
            from ..simplify import simplify as _simplify
            bg = _simplify(bg)
        return bg

    def compile(self, *, simplify: bool = True, algebraic: str = "auto",
                check_units: bool = True) -> Any:
        """Translate, assign causality and derive the reduced ODE (an ``ODESystem``).

        ``algebraic`` ("auto", "symbolic" or "implicit") chooses how algebraic loops are solved:
        see :func:`bondgraph.derive.derive`; ``ODESystem.loops`` reports the choice. With
        ``check_units`` (the default) the derived equations are checked for dimensional
        consistency (see :mod:`bondgraph.dimensions`).

        The system carries every component's named variables (``"R1.i"``, ``"damper.f"``,
        ``"inertia.w"``; see :mod:`bondgraph.components.variables`) as expressions of its
        states and inputs: results return them by name, ``system.with_variable_outputs``
        turns them into outputs for the steppers, ``linearize``, batch runs and the FMU.
        """
        from dataclasses import replace as _replace
        from .variables import component_variables
        (bg, leaves, qual), ctx = _translate(self)
        if simplify:
            from ..simplify import simplify as _simplify
            bg = _simplify(bg)
        system = _bind_inputs(bg.compile(algebraic=algebraic, check_units=check_units),
                              ctx.bindings)
        return _replace(system, variables=component_variables(system, leaves, qual),
                        hard_stops=tuple(ctx.hard_stops))


def _bind_inputs(system: Any, bindings: Mapping[Any, Any]) -> Any:
    """``system`` with the placeholder inputs of ``bindings`` replaced by their expressions."""
    if not bindings:
        return system
    from dataclasses import replace as _replace
    from ..symbols import Output

    def sub(ex: Any) -> Any:
        return ex.xreplace(bindings) if ex.free_symbols & bindings.keys() else ex
    for b in system.blocks:
        if any(r.free_symbols & bindings.keys() for r in b.residuals):
            raise ModelError(f"model {system.name!r}: an implicit algebraic block uses the "
                             "bound of an elastic gap; compile with algebraic='symbolic'")
    return _replace(system, inputs=tuple(u for u in system.inputs if u.symbol not in bindings),
                    rhs=tuple(sub(r) for r in system.rhs),
                    outputs=tuple(Output(o.name, sub(o.expr), o.unit) for o in system.outputs),
                    bond_values=tuple((sub(e), sub(f)) for e, f in system.bond_values))


def _flatten(model: Model, prefix: str, qual: dict[int, str], leaves: list[Component],
             uf: _UnionFind, inner_ports: set[Port], seen: set[int]) -> None:
    for comp in model.components:
        q = prefix + comp.name
        qual[id(comp)] = q
        if isinstance(comp, Subsystem):
            if id(comp) in seen:
                raise ModelError(f"subsystem {q!r} contains itself")
            inner, exposed = comp.contents()
            _flatten(inner, q + ".", qual, leaves, uf, inner_ports, seen | {id(comp)})
            for pname, port in comp.ports.items():
                if pname not in exposed:
                    raise PortConnectionError(f"subsystem {q!r}: port {pname!r} is not mapped "
                                              "to an inner port")
                uf.union(port, exposed[pname])
                inner_ports.add(port)
        else:
            leaves.append(comp)
            for port in comp.ports.values():
                uf.find(port)
    for conn in model.connections:
        for p in conn:
            if id(p.component) not in qual:  # pragma: no cover - connect() adds components
                raise PortConnectionError(f"port {p.path} belongs to no component of the model")
        for a, b in zip(conn[:-1], conn[1:]):
            uf.union(a, b)


def _translate(model: Model) -> tuple[tuple[BondGraph, list[Component], dict[int, str]],
                                      "BuildContext"]:
    qual: dict[int, str] = {}
    leaves: list[Component] = []
    uf = _UnionFind()
    outer: set[Port] = set()
    _flatten(model, "", qual, leaves, uf, outer, set())
    members: dict[Port, list[Port]] = {}
    for comp in leaves:
        for port in comp.ports.values():
            members.setdefault(uf.find(port), []).append(port)
    path = {id(p): f"{qual[id(p.component)]}.{p.name}" for ps in members.values() for p in ps}
    lonely = sorted(path[id(ps[0])] for ps in members.values() if len(ps) == 1)
    if lonely:
        raise PortConnectionError(
            f"model {model.name!r}: port(s) {', '.join(lonely)} are not connected; connect each "
            "port to another one (or to a Ground/Fixed reference)")
    _check_references(model.name, leaves, uf, members, path)
    bg = BondGraph(model.name)
    ctx = BuildContext(bg, qual, uf, members)
    for comp in leaves:
        comp.build(ctx)
    return (bg, leaves, qual), ctx


def _check_references(name: str, leaves: Sequence[Component], uf: _UnionFind,
                      members: dict[Port, list[Port]], path: dict[int, str]) -> None:
    """Every electrical network needs a Ground: otherwise its potentials float."""
    from .electrical import Ground
    nets = _UnionFind()  # nodes joined through components (no networkx import: first use)
    order: dict[Port, None] = {}
    grounded: set[Port] = set()
    for comp in leaves:
        pins = [p for p in comp.ports.values() if p.domain is Domain.ELECTRICAL]
        roots = [uf.find(p) for p in pins]
        order.update(dict.fromkeys(roots))
        for r in roots[1:]:
            nets.union(roots[0], r)
        if isinstance(comp, Ground):
            grounded.update(roots)
    comps: dict[Port, set[Port]] = {}
    for r in order:
        comps.setdefault(nets.find(r), set()).add(r)
    for cc in comps.values():
        if not cc & grounded:
            ports = sorted(path[id(p)] for r in cc for p in members[r])
            raise PortConnectionError(
                f"model {name!r}: the electrical network of {', '.join(ports)} has no Ground, "
                "so its potentials are undetermined (a floating node); add a Ground and connect "
                "it to one of these pins")


