"""The named variables of every component, computed from the states and inputs (no sensors).

After a :class:`~bondgraph.components.base.Model` is compiled, every leaf component contributes
the quantities a Modelica user names, as expressions of states, inputs and parameters, read off
the bond its element sits on (``ODESystem.bond_values``):

=========================================  ================================================
component                                  variables (``<component>.<name>``)
=========================================  ================================================
two-pin electrical (R, C, L, sources)      ``v`` = v(p) - v(n) [V], ``i`` = current into ``p``
                                           [A]; resistors also ``LossPower`` [W]
two-flange mechanical (spring, damper,     ``f`` (translational) / ``tau`` (rotational, with
friction, spring-damper, stops)            the alias ``f``) on ``flange_b`` [N or N*m],
                                           ``v_rel`` / ``w_rel`` = flange_b - flange_a;
                                           dissipative ones also ``lossPower`` [W]
gears (two flanges on a transformer)       ``tau_a``, ``tau_b`` (into each flange), ``w_a``,
                                           ``w_b``, ``lossPower`` (mesh loss) [W]
inertia, mass                              ``w`` / ``v`` (the state), ``a`` its derivative,
                                           ``phi`` / ``s`` only with ``phi0`` / ``s0`` given
one-flange sources                         ``w`` / ``v`` of the flange
=========================================  ================================================

Signs follow :mod:`bondgraph.components.base`: a through variable is positive into the
component. A component can define its own with a ``result_variables(system, q, e, f, into)``
method.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Sequence

import sympy

from ..elements import De, Df, Junction, R
from ..symbols import Output
from .base import Component, Domain

if TYPE_CHECKING:  # pragma: no cover
    from ..graph import Bond
    from ..odesystem import ODESystem

__all__ = ["component_variables"]


def component_variables(system: "ODESystem", leaves: Sequence[Component],
                        qual: dict[int, str]) -> tuple[Output, ...]:
    """The named variables of ``leaves`` in ``system`` (compiled from their model)."""
    caus = system.causality
    if caus is None or not system.bond_values:
        return ()
    topo = caus.topology
    by_name = {el.name: el for el in topo.elements if not isinstance(el, Junction)}
    taken = set(system.state_names) | set(system.output_names) | set(system.input_names) | set(
        system.parameter_names)
    out: dict[str, sympy.Expr] = {}
    for comp in leaves:
        q = qual[id(comp)]
        el = by_name.get(q)
        if el is None or isinstance(el, (De, Df)):
            continue  # sensors already have their outputs
        if el.n_ports == 2:
            out.update({k: v for k, v in _two_port(comp, system, el, q).items() if k not in taken})
            continue
        bonds = topo.bonds_of(el)
        if len(bonds) != 1:
            continue
        bond = bonds[0]
        e, f = system.bond_values[bond.index]
        custom = getattr(comp, "result_variables", None)
        found = custom(system, q, e, f, bond.points_into(el)) if custom is not None else _generic(
            comp, system, q, e, f, bond, isinstance(el, R))
        for name, ex in found.items():
            full = f"{q}.{name}"
            if full not in taken and full not in out:
                out[full] = ex  # as derived: no simplify() at compile time (it is slow)
    return tuple(Output(n, ex) for n, ex in out.items())


def _two_port(comp: Component, system: "ODESystem", el: Any, q: str) -> dict[str, Any]:
    """A gear between ``flange_a`` (port 1) and ``flange_b`` (port 2) of a transformer."""
    if [n for n, _ in comp.port_specs()] != ["flange_a", "flange_b"]:
        return {}
    topo = system.causality.topology  # type: ignore[union-attr]
    b0, b1 = topo.bond_at(el, 0), topo.bond_at(el, 1)
    (e0, f0), (e1, f1) = system.bond_values[b0.index], system.bond_values[b1.index]
    s0 = 1 if b0.points_into(el) else -1
    s1 = 1 if b1.points_into(el) else -1
    return {f"{q}.tau_a": s0 * e0, f"{q}.tau_b": s1 * e1, f"{q}.w_a": f0, f"{q}.w_b": f1,
            f"{q}.lossPower": s0 * e0 * f0 + s1 * e1 * f1}


def _generic(comp: Component, system: "ODESystem", q: str, e: sympy.Expr, f: sympy.Expr,
             bond: "Bond", dissipative: bool) -> dict[str, Any]:
    ports = comp.port_specs()
    into = bond.head.element.name == q
    sign = 1 if into else -1  # the through variable is positive into the component
    names = [n for n, _ in ports]
    if names == ["p", "n"] and ports[0][1] is Domain.ELECTRICAL:
        got: dict[str, Any] = {"v": e, "i": sign * f}
        if dissipative:
            got["LossPower"] = sympy.Mul(e, f, evaluate=False)  # no expansion of a sum squared
        return got
    if len(ports) == 2 and names == ["flange_a", "flange_b"]:
        dom = ports[0][1]
        force = sign * e
        if dom is Domain.ROTATIONAL:
            got = {"tau": force, "f": force, "w_rel": f}
        else:
            got = {"f": force, "v_rel": f}
        if dissipative:
            got["lossPower"] = sympy.Mul(e, f, evaluate=False)
        return got
    if len(ports) == 1 and names == ["flange"]:
        vel = "w" if ports[0][1] is Domain.ROTATIONAL else "v"
        got = {vel: f}
        sname = f"{q}.{vel}"
        if sname in system.state_names:
            got["a"] = system.rhs[system.state_names.index(sname)]
        return got
    return {}
