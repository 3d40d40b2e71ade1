"""Every rejected model raises our own exception, with a message naming the culprit and the fix.

Each case checks the exception type, the message (``match=``), that it derives from
``BondGraphError`` (never a bare sympy/networkx/numpy exception), and that it was raised without
a chained library traceback (``raise ... from None``).
"""

from __future__ import annotations

import math
import re
from contextlib import contextmanager
from typing import Iterator

import pytest
import sympy

from bondgraph import (C, I, AlgebraicLoopError, BondGraph, BondGraphError, CausalityError,
                       DerivativeCausalityError, Input, InputError, ModelError, OneJunction,
                       Parameter, ParameterError, PortConnectionError, R, Se, ZeroJunction,
                       simulate)
from bondgraph.components import (Capacitor, CurrentSource, DCMotor, Ground, Inductor, Model,
                                  Resistor, VoltageSource)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr


@contextmanager
def raises(kind: type[BondGraphError], match: str) -> Iterator[pytest.ExceptionInfo]:
    with pytest.raises(kind, match=match) as info:
        yield info
    exc = info.value
    assert isinstance(exc, BondGraphError), type(exc).__mro__
    assert type(exc).__module__ == "bondgraph.errors"
    # no sympy/networkx traceback chained behind ours
    assert exc.__cause__ is None
    assert exc.__context__ is None or exc.__suppress_context__, repr(exc.__context__)


def _rc() -> Model:
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(Resistor("R", R=1e3))
    cap = m.add(Capacitor("C", C=1e-6))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, r.p)
    m.connect(r.n, cap.p)
    m.connect(cap.n, src.n, gnd.p)
    return m


@pytest.fixture(scope="module")
def rc():  # type: ignore[no-untyped-def]
    return _rc().compile()


# ------------------------------------------------------------------------------ causality
def test_two_effort_sources_on_one_zero_junction() -> None:
    bg = BondGraph("bad")
    node = bg.add(ZeroJunction("node"))
    bg.connect(Se("s1", 1.0), node)
    bg.connect(Se("s2", 2.0), node)
    bg.connect(node, R("load", 1.0))
    with raises(CausalityError, match=r"(?s)ill-posed.*'s2'.*0-junction 'node'.*'s1'"):
        bg.compile()


def test_two_voltage_sources_in_parallel() -> None:
    m = Model("bad")
    v1 = m.add(VoltageSource("v1", v=1.0))
    v2 = m.add(VoltageSource("v2", v=2.0))
    gnd = m.add(Ground("gnd"))
    m.connect(v1.p, v2.p)
    m.connect(v1.n, v2.n, gnd.p)
    with raises(CausalityError, match=r"(?s)v1.*v2.*two effort sources in parallel"):
        m.compile()


def test_current_source_in_series_with_inductor() -> None:
    m = Model("bad")
    src = m.add(CurrentSource("isrc", i=Input("I")))
    ind = m.add(Inductor("L", L=1e-3))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, ind.p)
    m.connect(src.n, ind.n, gnd.p)
    with raises(DerivativeCausalityError,
                match=r"(?s)'L'.*derivative causality.*input I.*add a resistance or compliance"):
        m.compile()


def test_velocity_source_driving_a_mass() -> None:
    m = Model("bad")
    vs = m.add(tr.VelocitySource("drive", v=Input("v")))
    mass = m.add(tr.Mass("mass", m=1.0))
    m.connect(vs.flange, mass.flange)
    with raises(DerivativeCausalityError, match=r"(?s)'mass'.*input v.*velocity source on a mass"):
        m.compile()


def test_nonlinear_algebraic_loop() -> None:
    """V - R1 in series with the parallel R2 (effort law only) || R3 (flow law only): the node
    voltage solves e = phi2((V - e)/R1 - g3(e)), which has no closed form (the default
    algebraic='auto' solves it by Newton: tests/test_algebraic_loops.py)."""
    r2 = R("R2", effort_law=lambda f: f + f**3)
    r3 = R("R3", flow_law=lambda e: sympy.sinh(e))
    r1 = R("R1", 1.0)
    bg = BondGraph("loop")
    bg.add(r2, r3, r1)  # R2 first: its free causality choice closes the loop
    series, node = OneJunction("series"), ZeroJunction("node")
    bg.connect(Se("V", Input("V")), series)
    bg.connect(series, r1)
    bg.connect(series, node)
    bg.connect(node, r2)
    bg.connect(node, r3)
    with raises(AlgebraicLoopError,
                match=r"(?s)algebraic loop through 'R1', 'R2', 'R3'.*nonlinear.*"
                      r"algebraic='auto' or 'implicit'.*storage element"):
        bg.compile(algebraic="symbolic")


# ------------------------------------------------------------------------------ connections
def test_circuit_without_ground_names_its_pins() -> None:
    m = Model("floating")
    r = m.add(Resistor("R", R=1.0))
    c = m.add(Capacitor("C", C=1.0))
    m.connect(r.p, c.p)
    m.connect(r.n, c.n)
    with raises(PortConnectionError, match=r"C\.n, C\.p, R\.n, R\.p has no Ground.*add a Ground"):
        m.compile()


def test_floating_island_beside_a_grounded_circuit() -> None:
    m = Model("island")
    v = m.add(VoltageSource("V", v=1.0))
    r = m.add(Resistor("R", R=1.0))
    gnd = m.add(Ground("gnd"))
    r2 = m.add(Resistor("R2", R=1.0))
    c = m.add(Capacitor("C", C=1.0))
    m.connect(v.p, r.p)
    m.connect(v.n, r.n, gnd.p)
    m.connect(r2.p, c.p)
    m.connect(r2.n, c.n)
    with raises(PortConnectionError, match=r"C\.n, C\.p, R2\.n, R2\.p has no Ground"):
        m.compile()


def test_connecting_ports_of_different_domains() -> None:
    m = Model("mixed")
    r = m.add(Resistor("R", R=1.0))
    j = m.add(rot.Inertia("J", J=1.0))
    with raises(PortConnectionError,
                match=r"different domains: R\.p \(electrical\), J\.flange \(rotational\).*motor"):
        m.connect(r.p, j.flange)


def test_unconnected_port() -> None:
    m = Model("open")
    v = m.add(VoltageSource("V", v=1.0))
    r = m.add(Resistor("R", R=1.0))
    gnd = m.add(Ground("gnd"))
    m.connect(v.p, r.p)
    m.connect(v.n, gnd.p)
    with raises(PortConnectionError, match=r"port\(s\) R\.n are not connected"):
        m.compile()


def test_unbonded_bond_graph_element() -> None:
    bg = BondGraph("open")
    loop = bg.add(OneJunction("loop"))
    bg.connect(Se("src", 1.0), loop)
    bg.connect(loop, R("r", 1.0))
    bg.add(C("c", 1.0))
    with raises(ModelError, match=r"element 'c' has 0 bond\(s\) but 1 port\(s\)"):
        bg.compile()


# ------------------------------------------------------------------------------ names
def test_duplicate_component_names() -> None:
    m = Model("dup")
    m.add(Resistor("R", R=1.0))
    with raises(ModelError, match=r"two components are named 'R'.*unique"):
        m.add(Resistor("R", R=2.0))


def test_duplicate_element_names() -> None:
    bg = BondGraph("dup")
    bg.add(R("x", 1.0))
    with raises(ModelError, match=r"two elements are named 'x'.*unique"):
        bg.add(C("x", 1.0))


# ------------------------------------------------------------------------------ parameters
@pytest.mark.parametrize("make, match", [
    (lambda: Resistor("R", R="1e3"), r"Resistor 'R': R = '1e3' is a string, not a number \[Ohm\]"),
    (lambda: Capacitor("C", C="1e-6"), r"Capacitor 'C': C = '1e-6' is a string, not a number"),
    (lambda: DCMotor("motor", R=0.4, L="1e-3", k=0.03, J=1e-6),
     r"DCMotor 'motor': L = '1e-3' is a string, not a number \[H\]"),
], ids=["Resistor.R", "Capacitor.C", "DCMotor.L"])
def test_string_as_component_parameter(make, match: str) -> None:  # type: ignore[no-untyped-def]
    with raises(ParameterError, match=match):
        make()


def test_string_as_parameter_value() -> None:
    with raises(ParameterError, match=r"parameter 'screw\.lead': .*string.*not a number"):
        Parameter("screw.lead", "0.002", "m")


def test_string_as_element_value() -> None:
    with raises(ModelError, match=r"got the string '1e3'.*never from text"):
        R("r", "1e3")


def test_string_as_parameter_override(rc) -> None:  # type: ignore[no-untyped-def]
    with raises(ParameterError, match=r"parameter 'C\.C': .*string.*not a number"):
        rc.parameter_vector({"C.C": "1e-6"})
    with raises(ParameterError, match=r"parameter 'C\.C': .*string.*not a number"):
        simulate(rc, (0.0, 1e-3), inputs={"V": 1.0}, params={"C.C": "1e-6"})


def test_string_as_input_value(rc) -> None:  # type: ignore[no-untyped-def]
    with raises(InputError, match=r"input 'V'"):
        simulate(rc, (0.0, 1e-3), inputs={"V": "1.0"})


def test_unknown_parameter_key_has_did_you_mean(rc) -> None:  # type: ignore[no-untyped-def]
    with raises(ParameterError, match=re.escape("unknown parameter 'R.r'; did you mean 'R.R'?")):
        rc.parameter_vector({"R.r": 1.0})
    with raises(ParameterError, match=re.escape("unknown parameter 'C.c'; did you mean 'C.C'?")):
        simulate(rc, (0.0, 1e-3), inputs={"V": 1.0}, params={"C.c": 1e-6})


def test_missing_input(rc) -> None:  # type: ignore[no-untyped-def]
    with raises(InputError, match=r"no value given for input\(s\) 'V'; pass inputs="):
        simulate(rc, (0.0, 1e-3))


def test_unknown_input(rc) -> None:  # type: ignore[no-untyped-def]
    with raises(InputError, match=r"unknown input 'W'"):
        simulate(rc, (0.0, 1e-3), inputs={"V": 1.0, "W": 2.0})


@pytest.mark.parametrize("make, match", [
    (lambda: Resistor("R", R=-1.0), r"Resistor 'R': R must be >= 0 \[Ohm\], got -1\.0"),
    (lambda: Capacitor("C", C=0.0), r"Capacitor 'C': C must be > 0 \[F\], got 0\.0"),
    (lambda: Capacitor("C", C=-1e-6), r"Capacitor 'C': C must be > 0 \[F\], got -1e-06"),
    (lambda: Inductor("L", L=0.0), r"Inductor 'L': L must be > 0 \[H\]"),
    (lambda: DCMotor("motor", R=-0.4), r"DCMotor 'motor': R must be >= 0"),
    (lambda: tr.Mass("cart", m=0.0), r"Mass 'cart': m must be > 0 \[kg\]"),
    (lambda: Resistor("R", R=math.inf), r"Resistor 'R': R = inf \[Ohm\] is not finite"),
], ids=["R<0", "C=0", "C<0", "L=0", "motor.R<0", "m=0", "R=inf"])
def test_bad_component_parameter_values(make, match: str) -> None:  # type: ignore[no-untyped-def]
    with raises(ParameterError, match=match):
        make()


# ------------------------------------------------------------------------------ laws
def test_law_using_math_tanh() -> None:
    with raises(ModelError, match=r"element 'friction'.*sympy\.tanh, not math\.tanh"):
        R("friction", effort_law=lambda v, Fc: Fc * math.tanh(v / 1e-3), params={"Fc": 2.0})


def test_storage_law_using_math_tanh() -> None:
    with raises(ModelError, match=r"element 'spring'.*sympy\.tanh, not math\.tanh"):
        C("spring", law=lambda q: math.tanh(q))


def test_inertance_nonlinear_coenergy_state_is_rejected() -> None:
    from bondgraph import StorageState
    with raises(ModelError, match=r"I 'm'.*nonlinear law needs the energy state"):
        I("m", law=lambda p: p + p**3, state=StorageState.COENERGY)


def test_constant_current_source_in_series_with_inductor_is_rejected() -> None:
    from bondgraph.components import CurrentSource, Ground, Inductor, Model, Resistor
    m = Model("isrc_L")
    src = m.add(CurrentSource("I1", i=1.0))
    ind = m.add(Inductor("L", L=1e-3, i0=0.5))
    r = m.add(Resistor("R", R=1.0))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, ind.p)
    m.connect(ind.n, r.p)
    m.connect(r.n, src.n, gnd.p)
    with pytest.raises(DerivativeCausalityError, match=r"I 'L' has its flow fixed by a source"):
        m.compile()


def test_storage_elements_need_positive_values() -> None:
    from bondgraph import C, I
    with pytest.raises(ParameterError, match=r"C 'c': c must be > 0"):
        C("c", 0.0)
    with pytest.raises(ParameterError, match=r"I 'm': i must be > 0"):
        I("m", -1.0)


def test_overrides_are_checked_against_the_parameter_range() -> None:
    from bondgraph import simulate
    from bondgraph.library import rc_circuit, series_rlc
    rc = rc_circuit().compile()
    with pytest.raises(ParameterError, match=r"parameter 'C\.C': value 0\.0 \[F\] must be > 0"):
        simulate(rc, (0, 1e-3), inputs={"V": 1.0}, params={"C.C": 0.0})
    with pytest.raises(ParameterError, match=r"parameter 'R\.R': value -5\.0 \[Ohm\] must be >= 0"):
        rc.parameter_vector({"R.R": -5.0})
    # the range travels with with_parameters, and valid overrides still work
    assert series_rlc().compile().with_parameters({"R.R": 0.0}).parameter("R.R").value == 0.0


def test_an_input_function_returning_nonsense_gives_an_input_error() -> None:
    from bondgraph import InputError, simulate
    from bondgraph.library import rc_circuit
    rc = rc_circuit().compile()
    with pytest.raises(InputError, match=r"input 'V': the function returned 'high'"):
        simulate(rc, (0, 1e-3), inputs={"V": lambda t: "high"})
