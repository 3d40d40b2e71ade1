"""Every failure path of ``simulate`` and of the inputs ends in a specific error or a FAILED
status with a message naming the time and the culprit: never a silent NaN, never a bare
ZeroDivisionError or AttributeError from inside the library."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import sympy

from bondgraph import (Input, InputError, ParameterError, Sampled, SimulationError, Status,
                       TimeFunction, simulate)
from bondgraph.components import Capacitor, Ground, Inductor, Model, Resistor, VoltageSource
from bondgraph.odesystem import ODESystem
from bondgraph.symbols import StateVar


def rc(R: float = 1.0, C: float = 1.0, L: float | None = None) -> ODESystem:
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r, c, g = m.add(Resistor("R", R=R)), m.add(Capacitor("C", C=C)), m.add(Ground("gnd"))
    if L is None:
        m.connect(src.p, r.p)
        m.connect(r.n, c.p)
    else:
        ind = m.add(Inductor("L", L=L))
        m.connect(src.p, ind.p)
        m.connect(ind.n, r.p)
        m.connect(r.n, c.p)
    m.connect(c.n, src.n, g.p)
    return m.compile()


def blow_up() -> ODESystem:
    """dx/dt = x^2, x(0) = 1: x = 1/(1 - t) leaves every float before t = 1."""
    x = StateVar("x", sympy.Symbol("x", real=True), 1.0)
    return ODESystem("blow", (x,), (), (), (x.symbol ** 2,))


# ------------------------------------------------------------------------------ inputs
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_function_names_input_and_time(bad: float) -> None:
    with pytest.raises(InputError, match=r"input 'V'.* returned (nan|inf|-inf) at t=0\.5"):
        simulate(rc(), (0.0, 1.0), inputs={"V": lambda t: bad if t >= 0.5 else 1.0},
                 t_eval=[0.0, 0.5, 1.0])


@pytest.mark.parametrize("kind", [RuntimeError, KeyError, ZeroDivisionError, ValueError])
def test_exception_in_input_function_is_chained(kind: type[Exception]) -> None:
    def fn(t: float) -> float:
        raise kind("sensor table missing")
    with pytest.raises(SimulationError, match=rf"input 'V'.*raised {kind.__name__} at t=") as e:
        simulate(rc(), (0.0, 1.0), inputs={"V": fn})
    assert isinstance(e.value.__cause__, kind)


def test_linear_sampled_input_registers_its_corners() -> None:
    sig = Sampled([0.0, 0.3, 1.0], [0.0, 1.0, 1.0], hold="linear")
    assert sig.breakpoints.tolist() == [0.0, 0.3, 1.0]


def test_linear_ramp_corner_not_stepped_over() -> None:
    """RC driven by a ramp 0 -> 1 V over [0, 0.3] then held: closed form on both pieces."""
    tc, tau = 0.3, 1.0
    res = simulate(rc(), (0.0, 1.0), inputs={"V": Sampled([0.0, tc, 1.0], [0.0, 1.0, 1.0],
                                                           hold="linear")},
                   t_eval=np.linspace(0, 1, 11), rtol=1e-10, atol=1e-12, method="RK45")
    k = 1 / tc  # ramp slope [V/s]

    def ramp(t: np.ndarray) -> np.ndarray:  # v' = (k t - v) / tau, v(0) = 0
        return k * (t - tau * (1 - np.exp(-t / tau)))
    vc = ramp(np.array(tc))
    t = res.t
    exact = np.where(t <= tc, ramp(t), 1.0 + (vc - 1.0) * np.exp(-(t - tc) / tau))
    assert np.max(np.abs(res["C.v"] - exact)) < 1e-8


def test_time_function_breakpoints_are_honoured() -> None:
    """A step at 0.5 s declared as a breakpoint: exact charging curve after it."""
    step = TimeFunction(lambda t: 1.0 if t >= 0.5 else 0.0, "V", breakpoints=[0.5])
    res = simulate(rc(), (0.0, 1.0), inputs={"V": step}, t_eval=[0.5, 0.75, 1.0],
                   method="RK45", rtol=1e-10, atol=1e-12)
    exact = 1 - np.exp(-(res.t - 0.5))
    assert np.max(np.abs(res["C.v"] - exact)) < 1e-8


def test_time_function_rejects_non_finite_breakpoints() -> None:
    with pytest.raises(InputError, match="breakpoints must be finite"):
        TimeFunction(lambda t: 0.0, "V", breakpoints=[math.nan])


# ------------------------------------------------------------------------------ spans
@pytest.mark.parametrize("span, match", [((0.0, math.inf), "must be finite"),
                                         ((math.nan, 1.0), "must be finite"),
                                         ((1.0, 0.0), "must increase"),
                                         ((0.0, 0.0), "must increase"),
                                         ((0.0,), "two times")])
def test_bad_span_rejected(span: tuple[float, ...], match: str) -> None:
    with pytest.raises(SimulationError, match=match):
        simulate(rc(), span, inputs={"V": 1.0})


@pytest.mark.parametrize("t_eval, match", [([0.0, 2.0], r"t_eval point 2\.0 .* outside"),
                                           ([-0.1, 0.5], r"t_eval point -0\.1"),
                                           ([0.5, 0.2], "sorted"), ([], "empty")])
def test_t_eval_outside_span_rejected(t_eval: list[float], match: str) -> None:
    with pytest.raises(SimulationError, match=match):
        simulate(rc(), (0.0, 1.0), inputs={"V": 1.0}, t_eval=t_eval)


# ------------------------------------------------------------------------------ parameters
def test_zero_ohm_in_series_rejected_naming_the_parameter() -> None:
    with pytest.raises(ParameterError, match=r"R\.R = 0\.0.*give R\.R a non-zero value"):
        simulate(rc(), (0.0, 1.0), inputs={"V": 1.0}, params={"R.R": 0.0})


def test_zero_ohm_at_compile_time_default_rejected_when_bound() -> None:
    system = rc(R=0.0)
    with pytest.raises(ParameterError, match=r"R\.R = 0\.0"):
        simulate(system, (0.0, 1.0), inputs={"V": 1.0})


def test_zero_ohm_beside_an_inductor_is_fine() -> None:
    """With the inductor in series, R appears in a numerator: R = 0 is an LC circuit."""
    res = simulate(rc(L=1.0), (0.0, 1.0), inputs={"V": 1.0}, params={"R.R": 0.0},
                   t_eval=[1.0], rtol=1e-10, atol=1e-12)
    assert res["C.v"][-1] == pytest.approx(1 - math.cos(1.0), abs=1e-8)


def test_denormal_product_rejected() -> None:
    with pytest.raises(ParameterError, match=r"C\.C\*R\.R.*R\.R = 1e-300, C\.C = 1e-300.*"
                                             "ordinary magnitude"):
        simulate(rc(), (0.0, 1.0), inputs={"V": 1.0}, params={"R.R": 1e-300, "C.C": 1e-300})


# ------------------------------------------------------------------------------ solver failures
def test_divergence_returns_failed_with_time_and_state() -> None:
    res = simulate(blow_up(), (0.0, 2.0))
    assert res.status is Status.FAILED
    assert "failed at t=" in res.message and "'x'" in res.message
    t_fail = float(res.message.split("failed at t=")[1].split(":")[0])
    assert 0.99 < t_fail <= 1.0  # the blow-up time of 1/(1 - t)
    assert res.t.size > 0 and np.all(np.isfinite(res.x))
    assert res.t[-1] == pytest.approx(t_fail)


def test_divergence_raises_with_throw() -> None:
    with pytest.raises(SimulationError, match=r"LSODA failed at t=0\.99.*state x="):
        simulate(blow_up(), (0.0, 2.0), throw=True)


def test_solver_give_up_is_failed_status_naming_the_state() -> None:
    res = simulate(blow_up(), (0.0, 2.0), method="RK45")
    assert res.status is Status.FAILED
    assert re.search(r"RK45 failed at t=.*largest state 'x'", res.message)
    with pytest.raises(SimulationError, match="RK45 failed at t="):
        simulate(blow_up(), (0.0, 2.0), method="RK45", throw=True)


def test_long_span_failure_path_reports_cleanly() -> None:
    """A span of 1e9 s: the failure path (it crashed with AttributeError once) reports the
    blow-up time, and a decaying model over the same span succeeds."""
    res = simulate(blow_up(), (0.0, 1e9))
    assert res.status is Status.FAILED and "failed at t=0.99" in res.message
    x = StateVar("x", sympy.Symbol("x", real=True), 1.0)
    decay = ODESystem("decay", (x,), (), (), (-x.symbol,))
    ok = simulate(decay, (0.0, 1e9), t_eval=[0.0, 1.0, 1e9])
    assert ok.status is Status.SUCCESS
    assert ok["x"][1] == pytest.approx(math.exp(-1.0), rel=1e-6)
    assert abs(ok["x"][-1]) < 1e-6


def test_explicit_method_on_stiff_model_warns() -> None:
    """dx/dt = -k x^3 is stiff at the start (|lambda| = 3 k x0^2 = 3e7 1/s: an explicit method
    would need ~1e7 steps over 1 s) and not later (|lambda| = 3 / (2 t)), so the warning fires
    while RK45 still finishes quickly, on the analytic x(t) = 1 / sqrt(1 + 2 k t)."""
    k = 1e7
    x = StateVar("x", sympy.Symbol("x", real=True), 1.0)
    stiff = ODESystem("stiff", (x,), (), (), (-k * x.symbol ** 3,))
    with pytest.warns(RuntimeWarning, match=r"'stiff' is stiff at the start \(fastest rate "
                                            r"\|lambda\| = 3e\+07 1/s\).*use method='LSODA'"):
        res = simulate(stiff, (0.0, 1.0), method="RK45", t_eval=[0.0, 1e-6, 1.0])
    t = np.array([0.0, 1e-6, 1.0])
    np.testing.assert_allclose(res["x"], 1.0 / np.sqrt(1.0 + 2.0 * k * t), rtol=1e-4)
