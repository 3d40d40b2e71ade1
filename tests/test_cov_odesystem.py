"""The compiled system's bookkeeping, on a hand-written two-state system whose every number is
known: look-ups by name, symbol and object (with the close-match hint on a typo), initial states
and inputs by mapping or sequence, extra outputs, named variables evaluated against the formula,
the sparse Jacobian by hand, and every malformed system or argument with its message."""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from bondgraph import Input, InputError, ModelError, Parameter, ParameterError
from bondgraph.library import rc_circuit
from bondgraph.odesystem import ODESystem
from bondgraph.symbols import Output, StateVar, real_symbol


def spring_mass() -> ODESystem:
    """x' = v, v' = (F - k x - c v) / m: a driven, damped oscillator."""
    x, v = real_symbol("mass.x"), real_symbol("mass.v")
    k, c, m = Parameter("k", 4.0, "N/m"), Parameter("c", 0.5, "N*s/m"), Parameter("m", 2.0, "kg")
    F = Input("F", "N")
    return ODESystem("osc", (StateVar("mass.x", x, 0.1, "m"), StateVar("mass.v", v, 0.0, "m/s")),
                     (F,), (k, c, m),
                     (v, (F.symbol - k.symbol * x - c.symbol * v) / m.symbol),
                     (Output("spring.f", k.symbol * x, "N"),))


def test_look_ups_by_name_symbol_and_object() -> None:
    s = spring_mass()
    assert s.state_index("mass.v") == 1 and s.state_index(real_symbol("mass.x")) == 0
    assert s.input_index("F") == 0 and s.input_index(s.inputs[0]) == 0
    assert s.input_index(real_symbol("F")) == 0
    assert s.parameter_index(s.parameters[2]) == 2 and s.parameter("c").value == 0.5
    # an equal symbol from another object: found by its symbol
    assert s.parameter_index(Parameter("m", 9.0)) == 2


@pytest.mark.parametrize("call, error, message", [
    (lambda s: s.state_index("mass.vv"), ModelError,
     r"unknown state 'mass.vv'; did you mean 'mass.v', 'mass.x'\?"),
    (lambda s: s.parameter_index("zeta"), ParameterError, r"unknown parameter 'zeta'; known: k, c, m$"),
    (lambda s: s.input_index(Input("G")), InputError, r"Input\(name='G'.*\) is not a input of "
                                                       r"this system"),
    (lambda s: s.state_vector([1.0]), ModelError,
     r"system 'osc': initial state has 1 entries, expected 2 \(mass.x, mass.v\)"),
    (lambda s: s.input_vector([1.0, 2.0]), InputError,
     r"system 'osc': 2 input values for 1 inputs \(F\)"),
    (lambda s: s.with_outputs({"power": real_symbol("P") * 2}), ModelError,
     r"output 'power' uses \['P'\], which are not states, inputs or parameters of 'osc'"),
    (lambda s: s.variable("mass.a"), ModelError, r"mass.a"),
])
def test_look_up_errors_name_the_key_and_the_choices(call, error: type, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=message):
        call(spring_mass())


def test_states_inputs_and_parameters_by_mapping_or_sequence() -> None:
    s = spring_mass()
    assert s.x0.tolist() == [0.1, 0.0] and s.state_vector(None).tolist() == [0.1, 0.0]
    assert s.state_vector({"mass.v": 2.0}).tolist() == [0.1, 2.0]
    assert s.state_vector(np.array([[3.0], [4.0]])).tolist() == [3.0, 4.0]
    assert s.input_vector(None).tolist() == [0.0] and s.input_vector({"F": 5.0}).tolist() == [5.0]
    assert s.input_vector((7.0,)).tolist() == [7.0]
    assert s.parameter_vector({"k": 10.0}).tolist() == [10.0, 0.5, 2.0]
    stiff = s.with_parameters({"k": 10.0})
    assert stiff.parameter("k").value == 10.0 and stiff.parameter("k").unit == "N/m"
    assert s.parameter("k").value == 4.0                     # the original is unchanged


def test_extra_outputs_and_named_variables_against_the_formula() -> None:
    s = spring_mass().with_outputs({"damper.f": Parameter("c", 0.5) * real_symbol("mass.v")})
    assert s.output_names == ("spring.f", "damper.f")
    X = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, 0.0]])
    # each variable evaluated over three states at once: k x, c v, and the acceleration
    got = s.evaluate(["spring.f", "damper.f", "mass.x"], X, np.array([[1.0, 1.0, 1.0]]))
    assert np.allclose(got, [[0.4, 0.8, 1.2], [0.5, -0.5, 0.0], [0.1, 0.2, 0.3]], rtol=0,
                       atol=1e-15)
    assert s.variable("F") == real_symbol("F")
    one = s.evaluate(["spring.f"], np.array([0.25, 0.0]), params={"k": 8.0})
    assert one.tolist() == [2.0]


def test_the_sparse_jacobians_by_hand() -> None:
    s = spring_mass()
    x, v = real_symbol("mass.x"), real_symbol("mass.v")
    k, c, m = (real_symbol(n) for n in ("k", "c", "m"))
    assert s.jacobian_entries("x") == {(0, 1): sympy.Integer(1), (1, 0): -k / m, (1, 1): -c / m}
    assert s.jacobian_entries("u") == {(1, 0): 1 / m}
    assert [e.rhs for e in s.equations()] == [v, (real_symbol("F") - k * x - c * v) / m]
    text = str(s)
    assert text.startswith("ODESystem osc: 2 state(s), 1 input(s)") and "mass.x" in text


def _sys(**kw: object) -> ODESystem:
    x = real_symbol("x")
    base = dict(name="bad", states=(StateVar("x", x),), inputs=(), parameters=(), rhs=(-x,))
    base.update(kw)
    return ODESystem(**base)                                  # type: ignore[arg-type]


@pytest.mark.parametrize("kw, message", [
    ({"rhs": ()}, r"system 'bad': 0 equations for 1 states"),
    ({"inputs": (Input("x"),)}, r"system 'bad': the name 'x' is used by a state and a input; "
                                r"rename one"),
    ({"parameters": (Parameter("x", 1.0),)}, r"the name 'x' is used by a state and a parameter"),
    ({"outputs": (Output("y", real_symbol("x")), Output("y", 2 * real_symbol("x")))},
     r"system 'bad': duplicate output names \['y'\]"),
])
def test_malformed_systems_are_refused(kw: dict, message: str) -> None:
    with pytest.raises(ModelError, match=message):
        _sys(**kw)


def test_element_efforts_and_flows_of_a_derived_circuit() -> None:
    s = rc_circuit().compile()
    vc, R, C = real_symbol("C.v"), real_symbol("R.R"), real_symbol("C.C")
    V = s.input_symbols[0]
    assert sympy.simplify(s.variable("R.i") - (V - vc) / R) == 0
    assert sympy.simplify(s.variable("C.i") - C * s.rhs[0]) == 0      # i = C dv/dt
    wide = s.with_variable_outputs(["R.i", "C.v"])                   # a state becomes an output
    assert wide.output_names == s.output_names + ("R.i", "C.v")
    assert s.with_variable_outputs(["vC.v"]) is s                    # already an output
    got = wide.evaluate(["R.i"], np.array([2.0]), np.array([5.0]), params={"R.R": 1e3})
    assert got.tolist() == [pytest.approx(3e-3, rel=1e-15)]         # (5 V - 2 V) / 1 kOhm
