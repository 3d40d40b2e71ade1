"""Simplifying the translated bond graph removes scaffolding but never changes the equations."""

from __future__ import annotations

import pytest
import sympy

from bondgraph import Input, OneJunction, ZeroJunction
from bondgraph.components import (Capacitor, Ground, Model, PotentialSensor, Resistor,
                                  VoltageSource)
from bondgraph.library import (dc_motor, mass_spring_damper_chain, motor_gear_screw_carriage,
                               rc_circuit, series_rlc)


def _same_equations(m: Model) -> tuple[int, int]:
    raw, simple = m.compile(simplify=False), m.compile()
    assert raw.state_names == simple.state_names
    assert raw.output_names == simple.output_names
    for a, b in zip(raw.rhs, simple.rhs):
        assert sympy.simplify(a - b) == 0
    for a, b in zip(raw.outputs, simple.outputs):
        assert sympy.simplify(a.expr - b.expr) == 0
    return len(raw.causality.topology.bonds), len(simple.causality.topology.bonds)


@pytest.mark.parametrize("make", [rc_circuit, series_rlc, dc_motor, motor_gear_screw_carriage,
                                  lambda: mass_spring_damper_chain(4)])
def test_simplified_graph_has_the_same_equations_and_fewer_bonds(make) -> None:  # type: ignore[no-untyped-def]
    n_raw, n_simple = _same_equations(make())
    assert n_simple < n_raw


def test_series_rlc_becomes_the_textbook_graph() -> None:
    # Se -> 1 -> {R, L, C}: the loop current's 1-junction and four bonds (+ the source's own)
    topo = series_rlc().bond_graph().topology()
    ones = [e for e in topo.elements if isinstance(e, OneJunction)]
    zeros = [e for e in topo.elements if isinstance(e, ZeroJunction)]
    assert len(ones) == 1 and not zeros
    assert len(topo.bonds_of(ones[0])) == 4


def test_ground_with_a_sensor_and_a_resistor_shorted_to_ground() -> None:
    """Edge cases: a sensor on the ground node keeps it; a resistor with both pins grounded
    keeps its branch junction (it would otherwise be left with one bond)."""
    m = Model("edges")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(Resistor("R", R=2.0))
    c = m.add(Capacitor("C", C=0.5))
    shorted = m.add(Resistor("Rs", R=3.0))
    gnd = m.add(Ground("gnd"))
    probe = m.add(PotentialSensor("probe"))
    m.connect(src.p, r.p)
    m.connect(r.n, c.p)
    m.connect(c.n, src.n, gnd.p, probe.p, shorted.p, shorted.n)
    _same_equations(m)
    y = m.compile().outputs[0].expr
    assert y == 0
