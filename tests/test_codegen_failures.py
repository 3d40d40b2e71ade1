"""Failure paths of the generated C integrators, on models whose failure is known by hand:
Newton's iteration that cannot converge in its 20 iterations, a Newton matrix that is exactly
singular, a prefix that is not a C identifier. Each ends in the package's own exception naming
the system, the cause and the fix."""

from __future__ import annotations

from typing import Callable

import numpy as np
import pytest
import sympy

from bondgraph import Method
from bondgraph.codegen import CodegenError
from bondgraph.codegen.backends import Backend, make_backend
from bondgraph.codegen.cffi_build import compiler_available
from bondgraph.codegen.cemit import emit_c
from bondgraph.codegen.csteps import status_error, step_functions, work_size
from bondgraph.errors import SimulationError
from bondgraph.odesystem import ODESystem
from bondgraph.symbols import StateVar

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):  # type: ignore[no-untyped-def]
    return tmp_path_factory.mktemp("ccache")


def _scalar(name: str, rhs: Callable[[sympy.Symbol], sympy.Expr]) -> ODESystem:
    x = StateVar("x", sympy.Symbol("x", real=True), 1.0)
    return ODESystem(name, (x,), (), (), (rhs(x.symbol),))


def _newton_iterations(x0: float, hk: float, tol: float = 1e-10) -> tuple[int, float]:
    """Newton on g(x) = x - x0 + hk x^3 from the explicit predictor x0 - hk x0^3, with the
    generated code's stopping rule |dx| <= tol (1 + |x|): iterations and the root."""
    x = x0 - hk * x0 ** 3
    for it in range(1, 200):
        dx = (x - x0 + hk * x ** 3) / (1 + 3 * hk * x ** 2)
        x -= dx
        if abs(dx) <= tol * (1 + abs(x)):
            return it, x
    raise AssertionError("no convergence")


@needs_cc
def test_backward_euler_newton_gives_up_after_20_iterations_and_names_the_fix(cache) -> None:  # type: ignore[no-untyped-def]
    """dx/dt = -k x^3, k = 1e3 1/s, from x = 1 with dt = 1 s: the predictor lands at -999 and
    Newton on a cubic only shrinks a far iterate by about 2/3 per iteration, so it needs 30
    (counted by hand below), more than the generated limit of 20; 100 substeps (hk = 10) need
    at most 16."""
    k = 1e3
    n_one, _ = _newton_iterations(1.0, k * 1.0)
    assert n_one > 20
    s = _scalar("cubic_decay", lambda x: -k * x ** 3)
    cb = make_backend(s, Backend.C, cache=cache)
    with pytest.raises(SimulationError, match=r"system 'cubic_decay': the Newton iteration of "
                       r"the implicit step did not converge; reduce dt or raise substeps in "
                       r"the step from t = 0 s"):
        cb.simulate_fixed(s.x0, np.zeros((1, 0)), 1.0, nsteps=1,
                          method=Method.IMPLICIT_EULER)
    # the fix the message names: 100 substeps of 10 ms converge, to the same backward Euler
    # recursion computed by hand
    sub = 100
    res = cb.simulate_fixed(s.x0, np.zeros((1, 0)), 1.0, nsteps=1, substeps=sub,
                            method=Method.IMPLICIT_EULER)
    x, worst = 1.0, 0
    for _ in range(sub):
        it, x = _newton_iterations(x, k / sub)
        worst = max(worst, it)
    assert worst <= 20
    assert res.x[-1, 0] == pytest.approx(x, rel=1e-9)
    # and the exact solution 1 / sqrt(1 + 2 k t) to backward Euler's first-order accuracy
    # (h = 10 ms: 2.3 % high)
    assert res.x[-1, 0] == pytest.approx(1.0 / np.sqrt(1.0 + 2.0 * k), rel=0.03)


@needs_cc
@pytest.mark.parametrize(("method", "dt"), [(Method.IMPLICIT_EULER, 0.5),
                                            (Method.TRAPEZOIDAL, 1.0)])
def test_newton_matrix_exactly_singular_is_reported(cache, method: Method, dt: float) -> None:  # type: ignore[no-untyped-def]
    """dx/dt = a x with a = 2 1/s: the Newton matrix 1 - h theta a is exactly 0 when
    h theta = 1/2 (backward Euler at dt = 0.5 s, the trapezoidal rule at dt = 1 s): its pole
    z = (1 + h (1 - theta) a) / (1 - h theta a) is at infinity, there is no next state."""
    s = _scalar("growth", lambda x: 2 * x)
    cb = make_backend(s, Backend.C, cache=cache)
    with pytest.raises(SimulationError, match=r"system 'growth': the Newton matrix of the "
                       r"implicit step is singular in the step from t = 0 s"):
        cb.simulate_fixed(s.x0, np.zeros((1, 0)), dt, nsteps=1, method=method)
    # half the step: the matrix is 1 - 1/2 = 1/2, and the step is the linear recursion by hand
    theta = 1.0 if method is Method.IMPLICIT_EULER else 0.5
    h = dt / 2
    res = cb.simulate_fixed(s.x0, np.zeros((1, 0)), h, nsteps=3, method=method)
    z = (1 + h * (1 - theta) * 2) / (1 - h * theta * 2)
    np.testing.assert_allclose(res.x[:, 0], z ** np.arange(4), rtol=1e-12)


def test_step_functions_reject_a_prefix_that_is_not_a_c_identifier() -> None:
    s = _scalar("decay", lambda x: -x)
    cf = emit_c(s)
    with pytest.raises(CodegenError, match=r"function prefix '2bad-name' is not a C identifier"):
        step_functions(cf, "2bad-name")
    assert "int ok_step(int method" in step_functions(cf, "ok")
    assert work_size(3) == 10 * 3 * 3 + 2      # the exponential RK4's ten weights, tag, step
    assert work_size(80) == 80 * 80 + 3 * 80  # above EXP_MAX_STATES: n*n matrix + three vectors


def test_status_error_names_every_code_and_an_unknown_one() -> None:
    s = _scalar("decay", lambda x: -x)
    assert str(status_error(s, 3, " here")) == "system 'decay': unknown integration method here"
    assert str(status_error(s, 4)) == "system 'decay': out of memory"
    err = status_error(s, 7)
    assert type(err) is SimulationError and str(err) == "system 'decay': status 7"


def _oscillator() -> ODESystem:
    """x' = v, v' = -x (unit mass and stiffness): a Jacobian with two entries off the diagonal."""
    x = StateVar("x", sympy.Symbol("x", real=True), 1.0)
    v = StateVar("v", sympy.Symbol("v", real=True), 0.0)
    return ODESystem("oscillator", (x, v), (), (), (v.symbol, -x.symbol))


@needs_cc
@pytest.mark.parametrize("method", [Method.IMPLICIT_EULER, Method.TRAPEZOIDAL])
def test_implicit_steps_of_the_oscillator_by_hand(cache, method: Method) -> None:  # type: ignore[no-untyped-def]
    """The theta method on z' = A z, A = [[0, 1], [-1, 0]]: z1 = (I - h theta A)^-1
    (I + h (1 - theta) A) z0, i.e. a rotation scaled by 1 / sqrt(1 + h^2) per step for
    backward Euler (it damps) and a pure rotation for the trapezoidal rule (the Cayley
    transform: x^2 + v^2 stays 1 to rounding)."""
    s = _oscillator()
    cb = make_backend(s, Backend.C, cache=cache)
    h, n = 0.1, 50
    theta = 1.0 if method is Method.IMPLICIT_EULER else 0.5
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    M = np.linalg.solve(np.eye(2) - h * theta * A, np.eye(2) + h * (1 - theta) * A)
    z = [np.array([1.0, 0.0])]
    for _ in range(n):
        z.append(M @ z[-1])
    res = cb.simulate_fixed(s.x0, np.zeros((1, 0)), h, nsteps=n, method=method)
    np.testing.assert_allclose(res.x, np.array(z), rtol=1e-9, atol=1e-12)
    r2 = res.x[:, 0] ** 2 + res.x[:, 1] ** 2
    if method is Method.TRAPEZOIDAL:
        np.testing.assert_allclose(r2, 1.0, rtol=1e-12)
    else:
        np.testing.assert_allclose(r2, (1 + h * h) ** -np.arange(n + 1.0), rtol=1e-9)


def test_step_functions_linkage() -> None:
    cf = emit_c(_oscillator())
    one_tu = step_functions(cf, "osc")
    lib = step_functions(cf, "osc", static=False)
    for name in ("euler", "rk4", "solve", "theta", "step_q", "step"):
        assert f"static int osc_{name}(" in one_tu
        assert f"\nint osc_{name}(" in lib and f"static int osc_{name}(" not in lib


@needs_cc
def test_a_system_without_jacobian_entries_compiles_and_steps_exactly(cache) -> None:  # type: ignore[no-untyped-def]
    """dx/dt = 2 has an empty Jacobian (the index tables fall back to one dummy entry): every
    method integrates the constant rate exactly, x = 1 + 2 t."""
    s = _scalar("ramp", lambda x: sympy.Integer(2))
    assert emit_c(s).n_jac == 0
    cb = make_backend(s, Backend.C, cache=cache)
    for method in (Method.EULER, Method.RK4, Method.IMPLICIT_EULER, Method.TRAPEZOIDAL):
        res = cb.simulate_fixed(s.x0, np.zeros((1, 0)), 0.25, nsteps=4, method=method)
        np.testing.assert_allclose(res.x[:, 0], 1.0 + 2.0 * res.t, rtol=1e-15)
