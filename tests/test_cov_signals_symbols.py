"""Inputs and named quantities: the value a signal holds on an interval (what ``simulate`` may
freeze between breakpoints), zero-order and linear holds by hand, every malformed signal, and
the arithmetic of parameters and inputs as sympy expressions (both operand orders), with the
errors for text, booleans and out-of-range values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from bondgraph import Input, InputError, ModelError, Parameter, ParameterError, SimulationError
from bondgraph.signals import Constant, Sampled, Signal, TimeFunction, as_signal
from bondgraph.symbols import as_expr, real_symbol


# ------------------------------------------------------------------------------ signals
def test_a_zero_order_hold_by_hand() -> None:
    s = Sampled([0.0, 1.0, 2.0], [5.0, 7.0, 11.0])
    assert [s(t) for t in (-1.0, 0.0, 0.999, 1.0, 1.5, 2.0, 9.0)] == \
        [5.0, 5.0, 5.0, 7.0, 7.0, 11.0, 11.0]               # held before the first sample too
    assert s.value_on(1.0, 2.0) == 7.0                      # one sample interval: constant
    assert s.value_on(0.2, 0.8) == 5.0
    assert s.value_on(0.5, 1.5) is None                     # across a sample: not constant
    assert s.value_on(-2.0, -1.0) == 5.0                    # before the first sample


def test_a_linear_hold_by_hand_is_never_frozen() -> None:
    s = Sampled([0.0, 1.0, 3.0], [0.0, 2.0, -2.0], hold="linear")
    assert [s(t) for t in (0.25, 1.0, 2.0, 2.5, 5.0)] == [0.5, 2.0, 0.0, -1.0, -2.0]
    assert s.value_on(1.2, 1.3) is None


def test_constants_and_functions_on_an_interval() -> None:
    c = as_signal(3, "V")
    assert isinstance(c, Constant) and c(123.0) == 3.0 and c.value_on(0.0, 1.0) == 3.0
    f = as_signal(math.sin, "V")
    assert isinstance(f, TimeFunction) and f(0.5) == math.sin(0.5)
    assert f.value_on(0.0, 1.0) is None                     # a function may change anywhere
    assert Signal().value_on(0.0, 1.0) is None
    s = as_signal(([0.0, 1.0], [1.0, 2.0]), "V")            # (times, values): zero-order hold
    assert isinstance(s, Sampled) and s(0.5) == 1.0 and s.name == "V"
    assert as_signal(s, "other") is s


@pytest.mark.parametrize("value, message", [
    ("12", r"input 'V': got the string '12'; give a number, a function of time or a Sampled "
           r"signal \(text never becomes a value\)"),
    (b"12", r"input 'V': got the string b'12'"),
    ([1.0, 2.0], r"input 'V': \[1.0, 2.0\] is neither a number, a function of time, nor a "
                 r"Sampled signal"),
    (math.nan, r"input 'V': value nan is not finite"),
    (-math.inf, r"input 'V': value -inf is not finite"),
])
def test_as_signal_refuses(value: object, message: str) -> None:
    with pytest.raises(InputError, match=message):
        as_signal(value, "V")


@pytest.mark.parametrize("times, values, hold, message", [
    ([0.0, 1.0], [1.0], "zoh", r"input 'u': 2 times but 1 values"),
    ([], [], "zoh", r"input 'u': 0 times but 0 values"),
    ([0.0, math.nan], [1.0, 2.0], "zoh", r"input 'u': sample 1 is not finite \(t=nan, "
                                         r"value=2.0\)"),
    ([0.0, 1.0], [math.inf, 2.0], "zoh", r"input 'u': sample 0 is not finite \(t=0.0, "
                                         r"value=inf\)"),
    ([0.0, 1.0, 1.0], [1.0, 2.0, 3.0], "zoh", r"input 'u': times must increase strictly; "
                                              r"sample 2 \(t=1.0\) is not after t=1.0"),
    ([0.0, 1.0], [1.0, 2.0], "cubic", r"input 'u': hold must be 'zoh' or 'linear'"),
])
def test_sampled_refuses(times: list, values: list, hold: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        Sampled(times, values, hold=hold)


def test_time_function_failures_name_the_input_and_the_time() -> None:
    with pytest.raises(InputError, match=r"input 'F': fn must be a function of time, got 3.0"):
        TimeFunction(3.0, "F")                               # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"input 'F': the function returned 'high' at t=0.25, "
                                         r"not a number"):
        TimeFunction(lambda t: "high", "F")(0.25)            # type: ignore[arg-type,return-value]
    with pytest.raises(InputError, match=r"input 'F': the function returned None at t=1.0"):
        TimeFunction(lambda t: None, "F")(1.0)               # type: ignore[arg-type,return-value]
    with pytest.raises(SimulationError, match=r"input 'F': the input function raised IndexError "
                                              r"at t=2.0: list index out of range") as ei:
        TimeFunction(lambda t: [][int(t)], "F")(2.0)
    assert isinstance(ei.value.__cause__, IndexError)

    def own(t: float) -> float:                              # the library's own error passes
        raise InputError("table 'F' ends at 1 s")
    with pytest.raises(InputError, match=r"^table 'F' ends at 1 s$"):
        TimeFunction(own, "F")(2.0)
    f = TimeFunction(lambda t: np.float32(0.5), "F", breakpoints=[[2.0, 1.0], [1.0, 0.5]])
    assert f(0.0) == 0.5 and type(f(0.0)) is float
    assert f.breakpoints.tolist() == [0.5, 1.0, 2.0]         # flattened, sorted, unique


# ------------------------------------------------------------------------------ symbols
def test_parameter_and_input_arithmetic_in_both_orders() -> None:
    p, u = Parameter("k", 2.0), Input("u")
    k, v = real_symbol("k"), real_symbol("u")
    assert (p + 1, 1 + p, p - 1, 1 - p) == (k + 1, 1 + k, k - 1, 1 - k)
    assert (p * u, 3 * p, p / u, 3 / p) == (k * v, 3 * k, k / v, 3 / k)
    assert (p ** 2, 2 ** p, -p, +p) == (k ** 2, 2 ** k, -k, k)
    assert sympy.sympify(p) == k and as_expr(u) == v
    assert sympy.sin(p) == sympy.sin(k)                      # sympy takes them as their symbol
    assert k.is_real and Parameter("k", 1.0).symbol == k     # the same symbol for the same name


def test_as_expr_refuses_text_booleans_and_foreign_objects() -> None:
    with pytest.raises(ModelError, match=r"got the string 'x\*\*2' where a number or expression "
                                         r"was expected; build expressions from Parameter/Input "
                                         r"objects and sympy functions, never from text"):
        as_expr("x**2")
    with pytest.raises(ModelError, match=r"got the boolean True where a number or expression "
                                         r"was expected"):
        as_expr(True)
    with pytest.raises(ModelError, match=r"cannot use <object object at .*> \(type object\) as "
                                         r"a number or expression"):
        as_expr(object())
    assert as_expr(2.5) == sympy.Float(2.5) and as_expr(3) == sympy.Integer(3)


@pytest.mark.parametrize("kw, value, message", [
    ({}, "1e3", r"parameter 'R': value '1e3' is a string, not a number; give a float \(text "
                r"never becomes a value\)"),
    ({}, [1.0], r"parameter 'R': value \[1.0\] is not a number; give a float \(use an Input "
                r"for signals that vary in time\)"),
    ({}, math.inf, r"parameter 'R': value inf is not finite"),
    ({"minimum": 0.0}, -1.0, r"parameter 'R': value -1.0 \[Ohm\] must be >= 0.0"),
    ({"minimum": 0.0, "exclusive_minimum": True}, 0.0, r"parameter 'R': value 0.0 \[Ohm\] must "
                                                       r"be > 0.0"),
    ({"maximum": 10.0}, 11.0, r"parameter 'R': value 11.0 \[Ohm\] must be <= 10.0"),
])
def test_parameter_values_out_of_range(kw: dict, value: object, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        Parameter("R", value, "Ohm", **kw)                   # type: ignore[arg-type]
    ok = Parameter("R", 5.0, "Ohm", **kw)
    with pytest.raises(ParameterError, match=message):
        ok.with_value(value)                                 # type: ignore[arg-type]


def test_a_parameter_copy_keeps_its_range_and_names_must_be_text() -> None:
    p = Parameter("R", 5.0, "Ohm", "winding", minimum=0.0, maximum=10.0,
                  exclusive_minimum=True)
    q = p.with_value(7.0)
    assert (q.name, q.value, q.unit, q.description, q.minimum, q.maximum,
            q.exclusive_minimum) == ("R", 7.0, "Ohm", "winding", 0.0, 10.0, True)
    assert p.value == 5.0                                    # the original is unchanged
    for bad in ("", 3, None):
        with pytest.raises(ParameterError, match=rf"parameter name must be a non-empty string, "
                                                 rf"got {bad!r}"):
            Parameter(bad, 1.0)                              # type: ignore[arg-type]
        with pytest.raises(ModelError, match=rf"input name must be a non-empty string, got "
                                             rf"{bad!r}"):
            Input(bad)                                       # type: ignore[arg-type]
