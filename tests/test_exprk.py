"""The exponential RK4 (Method.EXP_RK4, bondgraph.exprk): exactness on linear models, its
order, RK4 when A = 0, the compiled step against the Python one, and its errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from bondgraph.codegen import Backend, compiler_available, make_backend
from bondgraph.errors import SimulationError
from bondgraph.exprk import exp_rk4_weights, phi_functions
from bondgraph.library import rc_circuit
from bondgraph.stepper import Method, Stepper

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler")


def test_phi_functions_match_their_closed_forms() -> None:
    for z in (-30.0, -2.0, -1e-3, 0.0, 1e-6, 0.7):
        p = phi_functions(np.array([[z]]))
        e = math.exp(z)
        if abs(z) > 0.1:
            want = [e, (e - 1) / z, (e - 1 - z) / z ** 2, (e - 1 - z - z * z / 2) / z ** 3]
        else:   # the closed forms cancel for small |z|: the series phi_k = sum z^j / (j + k)!
            want = [e] + [sum(z ** j / math.factorial(j + k) for j in range(6))
                          for k in (1, 2, 3)]
        for got, w in zip(p, want):
            assert got[0, 0] == pytest.approx(w, rel=1e-12, abs=1e-15)


def test_a_stiff_rc_charge_is_exact_in_one_step_of_ten_time_constants() -> None:
    # RC = 1 ms, dt = 10 ms: explicit RK4 would diverge (h/RC = 10 > 2.78); the exponential
    # step integrates the linear part exactly: v = 1 - exp(-10)
    rc = rc_circuit(R=1e3, C=1e-6).compile()
    x = Stepper(rc, 10e-3, Method.EXP_RK4).step([0.0], [1.0])
    assert x[0] == pytest.approx(1 - math.exp(-10.0), rel=1e-13)
    blown = Stepper(rc, 10e-3, Method.RK4).step([0.0], [1.0])
    assert abs(blown[0]) > 10                      # RK4's growth factor at h/RC = 10


def test_a_linear_two_state_model_with_constant_input_is_exact() -> None:
    # a damped oscillator x' = M x + b (constant input): x(h) = e^{hM} x0 + M^-1 (e^{hM} - I) b
    M = np.array([[0.0, 1.0], [-400.0, -3.0]])
    b = np.array([0.0, 50.0])
    w = exp_rk4_weights(M, 0.05)
    x0 = np.array([0.01, 0.0])

    def f(x: np.ndarray) -> np.ndarray:
        return M @ x + b
    k1 = f(x0)
    k2 = f(x0 + w.w[0] @ k1)
    k3 = f(x0 + w.w[1] @ k1 + w.w[2] @ k2)
    k4 = f(x0 + w.w[3] @ k1 + w.w[4] @ k2 + w.w[5] @ k3)
    x1 = x0 + w.b[0] @ k1 + w.b[1] @ k2 + w.b[2] @ k3 + w.b[3] @ k4
    E = expm(0.05 * M)
    exact = E @ x0 + np.linalg.solve(M, (E - np.eye(2)) @ b)
    np.testing.assert_allclose(x1, exact, rtol=1e-12, atol=1e-15)


def test_with_a_zero_linear_part_it_is_classical_rk4(stage_system) -> None:  # type: ignore[no-untyped-def]
    s, p = stage_system
    n = s.n_states
    a = Stepper(s, 1e-4, Method.EXP_RK4, 3, p, linear=np.zeros((n, n)))
    b = Stepper(s, 1e-4, Method.RK4, 3, p)
    x = [0.0] * n
    for _ in range(20):
        xa, xb = a.step_list(x, [6.0, 0.0]), b.step_list(x, [6.0, 0.0])
        np.testing.assert_allclose(xa, xb, rtol=1e-13, atol=1e-18)
        x = xb


def test_fourth_order_on_the_nonlinear_stage(stage_system) -> None:  # type: ignore[no-untyped-def]
    # 1 ms at 20 V from steady motion at about 20 mm/s, steps of 62 .. 16 us (h / (L/R) <=
    # 0.7, where the order shows; at larger steps the stiff pole reduces it); reference: RK4
    # with 4000 steps
    s, p = stage_system
    x0 = [1.5, 330.0, 0.0]
    ref = Stepper(s, 1e-3, Method.RK4, 4000, p).step_list(x0, [20.0, 0.0])
    errs = [abs(Stepper(s, 1e-3, Method.EXP_RK4, sub, p).step_list(x0, [20.0, 0.0])[1] - ref[1])
            for sub in (16, 32, 64)]
    assert 14 < errs[0] / errs[1] < 18 and 14 < errs[1] / errs[2] < 18     # 2^4 per halving


@needs_cc
def test_compiled_ticker_and_python_stepper_agree_to_rounding(stage_system) -> None:  # type: ignore[no-untyped-def]
    s, p = stage_system
    be = make_backend(s, Backend.C, fallback=False)
    pv = s.parameter_vector(p)
    A = be.jacobian([0.0, 500.0, 0.0], [0.0, 0.0], pv)
    tk = be.ticker(1e-3, substeps=2, method=Method.EXP_RK4, p=pv, linear=A)
    st = Stepper(s, 1e-3, Method.EXP_RK4, 2, p, linear=A)
    xc = xp = [0.0] * s.n_states
    for k in range(300):
        u = [24.0 * math.sin(k / 20.0), 0.0]
        xc, xp = tk.step_list(xc, u), st.step_list(xp, u)
    np.testing.assert_allclose(xc, xp, rtol=1e-10, atol=1e-13)


def test_bad_linear_parts_and_methods_are_named_errors(stage_system) -> None:  # type: ignore[no-untyped-def]
    s, p = stage_system
    with pytest.raises(SimulationError, match="must be 3 x 3"):
        Stepper(s, 1e-3, Method.EXP_RK4, 1, p, linear=np.zeros((2, 2)))
    with pytest.raises(SimulationError, match="NaN or inf"):
        Stepper(s, 1e-3, Method.EXP_RK4, 1, p, linear=np.full((3, 3), np.nan))
    with pytest.raises(SimulationError, match="linear= is the linear part of Method.EXP_RK4"):
        Stepper(s, 1e-3, Method.RK4, 1, p, linear=np.zeros((3, 3)))
    with pytest.raises(SimulationError, match="step must be positive"):
        exp_rk4_weights(np.zeros((1, 1)), 0.0)


@needs_cc
def test_a_compiled_step_without_its_weights_fails_instead_of_integrating_garbage(stage_system) -> None:  # type: ignore[no-untyped-def]
    from bondgraph.codegen.csteps import METHOD_CODES, status_error
    s, p = stage_system
    be = make_backend(s, Backend.C, fallback=False)
    lib, ffi = be.module.lib, be.module.ffi
    x, u = ffi.new("double[3]"), ffi.new("double[2]", [1.0, 0.0])
    pv = ffi.new("double[]", s.parameter_vector(p).tolist())
    code = METHOD_CODES[Method.EXP_RK4]
    assert lib.bg_step(code, x, u, pv, 1e-3, 2, ffi.NULL) == 5          # no work buffer
    assert lib.bg_step(code, x, u, pv, 1e-3, 2, ffi.new("double[200]")) == 5   # no tag
    assert list(x) == [0.0, 0.0, 0.0]                                   # untouched
    assert "weights are not loaded" in str(status_error(s, 5))
    with pytest.raises(SimulationError, match="linear= is the linear part of Method.EXP_RK4"):
        be.ticker(1e-3, method=Method.RK4, p=s.parameter_vector(p), linear=np.zeros((3, 3)))


@pytest.fixture(scope="module")
def stage_system():  # type: ignore[no-untyped-def]
    from stages import CALIBRATED, build_stage
    st = build_stage(CALIBRATED)
    return st.system, st.parameter_values()
