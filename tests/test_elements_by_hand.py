"""The primitive elements' constitutive laws and arguments by hand: nonlinear storage laws,
co-energy states, units of values and starts, the detectors' outputs, the real argument of
every law and the message of every rejected argument (naming the element and the role)."""

from __future__ import annotations

import math

import pytest
import sympy

from bondgraph import C, I, Input, R, Se, Sf, StorageState
from bondgraph.elements import De, Df
from bondgraph.errors import BondGraphError, ModelError, ParameterError
from bondgraph.symbols import Parameter


def test_detectors_output_their_own_name_unless_told() -> None:
    for kind in (De, Df):
        assert kind("probe").output == "probe"
        assert kind("probe", output="y").output == "y"


@pytest.mark.parametrize("kind, role, energy, coenergy", [(C, "c", "q", "e"), (I, "i", "p", "f")])
def test_storage_state_names_and_linear_law(kind, role, energy, coenergy) -> None:  # type: ignore[no-untyped-def]
    """Linear: co-energy = state / value (e = q / c, f = p / i); the state is named after the
    energy or co-energy variable."""
    el = kind("s", **{role: 2.0})
    assert el.state_name == f"s.{energy}"
    (p,) = el.parameters
    assert (p.name, p.value) == (f"s.{role}", 2.0)
    assert sympy.simplify(el.e_of_q - el.arg / p.symbol) == 0
    assert el.linear_c == p.symbol and el.arg.is_real is True
    co = kind("s", **{role: 2.0}, state=StorageState.COENERGY)
    assert co.state_name == f"s.{coenergy}"
    assert kind("s", **{role: 2.0}, state_name="mine").state_name == "mine"


@pytest.mark.parametrize("kind, energy", [(C, "q"), (I, "p")])
def test_nonlinear_storage_law_is_the_callable_of_the_state(kind, energy) -> None:  # type: ignore[no-untyped-def]
    """A hardening spring e = k3 q^3 (or f = p^3 / m3 for I): the law receives the real state
    symbol and the parameter symbols by keyword, named after the element."""
    el = kind("s", law=lambda x, k3: k3 * x ** 3, params={"k3": 5.0})
    (p,) = el.parameters
    assert (p.name, p.value) == ("s.k3", 5.0)
    assert el.linear_c is None and el.arg.is_real is True
    assert sympy.expand(el.e_of_q - p.symbol * el.arg ** 3) == 0
    assert el.state_name == f"s.{energy}"
    with pytest.raises(ModelError, match=rf"^{kind.__name__} 's': a nonlinear law needs the "
                       rf"energy state \({energy}\); use state=StorageState.ENERGY$"):
        kind("s", law=lambda x, k3: k3 * x ** 3, params={"k3": 5.0},
             state=StorageState.COENERGY)
    with pytest.raises(ModelError, match=r"element 's': the constitutive law raised TypeError"):
        kind("s", law=lambda x, k3: math.tanh(x), params={"k3": 5.0})


@pytest.mark.parametrize("kind, role", [(C, "c"), (I, "i")])
def test_storage_argument_errors(kind, role) -> None:  # type: ignore[no-untyped-def]
    name = kind.__name__
    with pytest.raises(ModelError, match=rf"^{name} 's': give either a linear {role} or a law$"):
        kind("s")
    with pytest.raises(ModelError, match=rf"^{name} 's': give either a linear {role} or a law$"):
        kind("s", **{role: 1.0}, law=lambda x: x)
    with pytest.raises(ModelError, match=rf"^{name} 's': state must be a StorageState$"):
        kind("s", **{role: 1.0}, state="energy")
    for bad in (0.0, -1.0, Parameter("v", -2.0)):
        with pytest.raises(ParameterError, match=rf"^{name} 's': {role} must be > 0 \(a passive "
                           r"storage element\), got -?\d"):
            kind("s", **{role: bad})
    with pytest.raises(ModelError, match=rf"element 's': '{role}' cannot be an Input"):
        kind("s", **{role: Input("u")})


def test_storage_start_in_its_unit() -> None:
    assert C("c", c=1e-6, start="2 mC", state_unit="C").start == pytest.approx(2e-3, rel=1e-12)
    assert I("m", i=1.0, start=3.0, state_unit="N*s").start == 3.0
    with pytest.raises(BondGraphError, match=r"^C 'c': start: got 2 \[second\] \(dimension s\) "
                       r"where \[C\] \(dimension s\*A\) is expected"):
        C("c", c=1e-6, start="2 s", state_unit="C")


def test_sources_take_their_unit_and_name_their_parameter() -> None:
    (p,) = Se("battery", 1.5, unit="V").parameters
    assert (p.name, p.value, p.unit) == ("battery.e", 1.5, "V")
    (q,) = Sf("pump", 2e-3, unit="m/s").parameters
    assert (q.name, q.value, q.unit) == ("pump.f", 2e-3, "m/s")
    with pytest.raises(ModelError, match=r"element 'pump', f: "):
        Sf("pump", "not a number")
    with pytest.raises(ModelError, match=r"element 'battery', e: "):
        Se("battery", "not a number")


def test_resistor_laws_and_errors() -> None:
    r = R("r", r=4.0)
    (p,) = r.parameters
    assert r.arg.is_real is True
    assert sympy.simplify(r.e_of_f - p.symbol * r.arg) == 0
    assert sympy.simplify(r.f_of_e - r.arg / p.symbol) == 0
    u = Input("u")
    assert R("r", r=u).inputs == (u,)                       # a modulated resistance
    nl = R("d", flow_law=lambda e, i0: i0 * sympy.sinh(e), effort_law=lambda f, i0: sympy.asinh(f / i0),
           params={"i0": 2.0})
    (i0,) = nl.parameters
    assert i0.name == "d.i0" and nl.arg.is_real is True
    assert sympy.simplify(nl.f_of_e - i0.symbol * sympy.sinh(nl.arg)) == 0
    assert sympy.simplify(nl.e_of_f - sympy.asinh(nl.arg / i0.symbol)) == 0
    for kw, what in (("effort_law", "effort"), ("flow_law", "flow")):
        with pytest.raises(ModelError, match=rf"^element 'd': the {what} law raised TypeError"):
            R("d", **{kw: lambda x, i0: math.sinh(x)}, params={"i0": 2.0})
    with pytest.raises(ModelError, match=r"^R 'x': give either a linear r or a nonlinear "
                       r"effort_law/flow_law$"):
        R("x", r=1.0, effort_law=lambda f: f)
    with pytest.raises(ModelError, match=r"element 'd': law parameter name '1a' is not an "
                       r"identifier"):
        R("d", effort_law=lambda f, **k: f, params={"1a": 1.0})


@pytest.mark.parametrize("kind, role", [(C, "c"), (I, "i")])
def test_a_storage_value_bound_later_must_stay_positive(kind, role) -> None:  # type: ignore[no-untyped-def]
    """The parameter made from a number keeps the passivity bound (> 0, zero excluded), so a
    value bound at simulation time is checked as the constructor checks it."""
    (p,) = kind("s", **{role: 2.0}).parameters
    assert p.check(0.5) == 0.5
    for bad in (0.0, -1.0):
        with pytest.raises(ParameterError, match=rf"s\.{role}.*> 0"):
            p.check(bad)


def test_laws_modulated_by_an_input_and_owner_named_in_value_errors() -> None:
    g = Input("g")
    r = R("brake", effort_law=lambda f, n: n * sympy.tanh(f), params={"n": g})
    assert r.inputs == (g,) and sympy.simplify(r.e_of_f - g.symbol * sympy.tanh(r.arg)) == 0
    c = C("s", law=lambda q, k: k * q, params={"k": g})
    assert c.inputs == (g,)
    with pytest.raises(ModelError, match=r"^element 'r', r: got the string 'bad'"):
        R("r", r="bad")
