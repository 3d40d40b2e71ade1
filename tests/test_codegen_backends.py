"""Numpy and compiled C backends agree with each other (to 1e-12) and with the physics.

Models: the linear stage's drive train and a series RLC (bondgraph.library), and a
20-cell mass-spring-damper chain. Compiled modules go to a temporary cache directory.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy

from bondgraph import Input, Method, Stepper, simulate
from bondgraph.errors import ModelError, SimulationError
from bondgraph.codegen import CodegenError, emit_c
from bondgraph.codegen.backends import Backend, CBackend, NumpyBackend, make_backend
from bondgraph.codegen.cffi_build import compiler_available
from bondgraph.components import Model, VelocitySensor
from bondgraph.components import translational as tr
from bondgraph.library import motor_gear_screw_carriage, series_rlc

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")

R_S, L_S, K_S, J_S, N_S, LEAD, ETA, M_S, D_S = 0.399, 0.556e-3, 0.03525, 46.1e-7, 21.0, 0.002, \
    0.79, 1.37, 100.0
R_RLC, L_RLC, C_RLC = 10.0, 1e-3, 1e-5


def stage_model():  # type: ignore[no-untyped-def]
    return motor_gear_screw_carriage(R=R_S, L=L_S, k=K_S, J=J_S, ratio=N_S, lead=LEAD,
                                     efficiency=ETA, m=M_S, d=D_S).compile()


def rlc_model():  # type: ignore[no-untyped-def]
    return series_rlc(R=R_RLC, L=L_RLC, C=C_RLC).compile()


def chain_model(n: int = 20):  # type: ignore[no-untyped-def]
    """n masses in a row, each tied to the next by a spring and a damper; the first to a wall."""
    m = Model(f"chain{n}")
    wall = m.add(tr.Fixed("wall"))
    prev = wall.flange
    for i in range(n):
        k = m.add(tr.Spring(f"k{i}", c=1e4 * (1 + 0.1 * i)))
        d = m.add(tr.Damper(f"d{i}", d=2.0 + 0.05 * i))
        mass = m.add(tr.Mass(f"m{i}", m=0.5 + 0.01 * i))
        m.connect(prev, k.flange_a, d.flange_a)
        m.connect(k.flange_b, d.flange_b, mass.flange)
        prev = mass.flange
    f = m.add(tr.ForceSource("push", f=Input("F")))
    speed = m.add(VelocitySensor("v_end"))        # one output, so the output paths compare values
    m.connect(prev, f.flange, speed.flange)
    return m.compile()


MODELS = {"stage": stage_model, "rlc": rlc_model, "chain": chain_model}


@pytest.fixture(scope="session")
def cache(tmp_path_factory):  # type: ignore[no-untyped-def]
    return tmp_path_factory.mktemp("bgcache")


@pytest.fixture(scope="module", params=sorted(MODELS))
def pair(request, cache):  # type: ignore[no-untyped-def]
    if not compiler_available():
        pytest.skip("no C compiler or cffi")
    s = MODELS[request.param]()
    return s, make_backend(s, Backend.NUMPY), make_backend(s, Backend.C, cache=cache)


def _close(a, b, rtol=1e-12):  # type: ignore[no-untyped-def]
    a, b = np.asarray(a), np.asarray(b)
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-300)
    assert a.shape == b.shape
    assert a.size > 0, "nothing to compare: both arrays are empty"
    assert float(np.max(np.abs(a - b))) <= rtol * scale


def _points(s, rng, N):  # type: ignore[no-untyped-def]
    X = rng.normal(size=(N, s.n_states))
    U = rng.normal(size=(N, len(s.inputs))) * 10
    P = s.parameter_vector()[None, :] * rng.uniform(0.5, 1.5, size=(N, len(s.parameters)))
    return X, U, P


# ------------------------------------------------------------------------------ the emitter
def test_emit_c_contract() -> None:
    s = stage_model()
    cf = emit_c(s)
    assert cf.jac_index == tuple(sorted(s.jacobian_entries("x")))
    code = cf.rhs_body + cf.outputs_body + cf.jac_body
    for n in s.state_names + s.parameter_names + s.input_names:
        assert n not in code                       # names never reach the statements
    assert [ln.split(" =")[0] for ln in cf.rhs_body.splitlines() if ln.startswith("dx[")] == \
        ["dx[0]", "dx[1]", "dx[2]"]
    assert "M_PI" not in code and "pow(" not in code
    assert cf.digest == emit_c(stage_model()).digest


def test_emit_c_rejects_unknown_symbols_and_functions() -> None:
    s = rlc_model()
    t = sympy.Symbol("t")
    with pytest.raises(CodegenError, match=r"uses \['t'\].*declare them as Parameters"):
        emit_c(dataclasses.replace(s, rhs=(s.rhs[0] + t, s.rhs[1])))
    g = sympy.Function("g")
    with pytest.raises(CodegenError, match="no C99 equivalent|cannot print"):
        emit_c(dataclasses.replace(s, rhs=(g(s.state_symbols[0]), s.rhs[1])))


def test_backend_must_be_an_enum() -> None:
    with pytest.raises(CodegenError, match="Backend.NUMPY or Backend.C"):
        make_backend(rlc_model(), "c")  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ agreement
@needs_cc
def test_pointwise_functions_agree(pair) -> None:  # type: ignore[no-untyped-def]
    s, nb, cb = pair
    assert isinstance(nb, NumpyBackend) and isinstance(cb, CBackend)
    rng = np.random.default_rng(1)
    X, U, P = _points(s, rng, 20)
    for x, u, p in zip(X, U, P):
        _close(cb.rhs(x, u, p), nb.rhs(x, u, p))
        if s.output_names:                   # the RLC has none; stage and chain have outputs
            _close(cb.outputs(x, u, p), nb.outputs(x, u, p))
        else:
            assert np.asarray(cb.outputs(x, u, p)).size == 0
        _close(cb.jacobian(x, u, p), nb.jacobian(x, u, p))


@needs_cc
def test_batch_rhs_and_steps_agree(pair) -> None:  # type: ignore[no-untyped-def]
    s, nb, cb = pair
    X, U, P = _points(s, np.random.default_rng(2), 64)
    _close(cb.rhs_batch(X, U, P), nb.rhs_batch(X, U, P))
    _close(cb.rhs_batch(X, U[0]), nb.rhs_batch(X, U[0]))          # shared input row
    for x, u, p, dx in zip(X, U, P, cb.rhs_batch(X, U, P)):
        _close(dx, nb.rhs(x, u, p))                                  # batch == pointwise
    for method in (Method.RK4, Method.EULER):
        _close(cb.step_batch(X, U, P, dt=1e-4, substeps=3, nsteps=4, method=method),
               nb.step_batch(X, U, P, dt=1e-4, substeps=3, nsteps=4, method=method))


@needs_cc
@pytest.mark.parametrize("method", list(Method))
def test_fixed_step_loops_agree_with_the_stepper(pair, method) -> None:  # type: ignore[no-untyped-def]
    """The compiled loop reproduces bondgraph.stepper.Stepper step by step."""
    s, nb, cb = pair
    rng = np.random.default_rng(3)
    U = rng.normal(size=(100, len(s.inputs))) * 5
    x0 = rng.normal(size=s.n_states) * 0.1
    a = cb.simulate_fixed(x0, U, 1e-4, substeps=2, method=method)
    b = nb.simulate_fixed(x0, U, 1e-4, substeps=2, method=method)
    _close(a.x, b.x)
    if s.output_names:
        _close(a.y, b.y)
    st = Stepper(s, 1e-4, method, 2)
    x = x0
    for k in range(5):
        x = st.step(x, U[k])
    _close(a.x[5], x)
    tk = cb.ticker(1e-4, substeps=2, method=method)
    _close(tk.step(x0, U[0]), a.x[1])


# ------------------------------------------------------------------------------ physics
def test_numpy_rhs_matches_the_stage_equations() -> None:
    """Hand-written stage equations: armature circuit, motor plus reflected carriage, screw."""
    nb = make_backend(stage_model(), Backend.NUMPY)
    V, P, i, w, s = 24.0, 15.0, 3.0, 120.0, 0.01
    r = LEAD / (2 * np.pi * N_S)                 # carriage metres per motor radian
    J = J_S + M_S * r * r / ETA                  # inertia at the motor, screw losses when driving
    di = (V - R_S * i - K_S * w) / L_S
    dw = (K_S * i + P * r / ETA - D_S * r * r / ETA * w) / J
    np.testing.assert_allclose(nb.rhs([i, w, s], [V, P]), [di, dw, w * r], rtol=1e-12)


@needs_cc
def test_stage_reaches_its_dc_steady_state(cache) -> None:  # type: ignore[no-untyped-def]
    """At rest di/dt = dw/dt = 0: V = R i + k w and k eta i = d r^2 w (r = lead / 2 pi n)."""
    cb = make_backend(stage_model(), Backend.C, cache=cache)
    V = 24.0
    r2 = (LEAD / (2 * np.pi * N_S)) ** 2
    A = np.array([[R_S, K_S], [K_S * ETA, -D_S * r2]])
    i_ss, w_ss = np.linalg.solve(A, [V, 0.0])
    res = cb.simulate_fixed(np.zeros(3), [V, 0.0], 1e-3, nsteps=3000, substeps=10)
    np.testing.assert_allclose(res.x[-1, :2], [i_ss, w_ss], rtol=1e-9)


@needs_cc
def test_rlc_step_response_is_the_analytic_one(cache) -> None:  # type: ignore[no-untyped-def]
    """Series RLC, V step: v_C = V (1 - e^{-at} (cos wd t + a/wd sin wd t))."""
    s = rlc_model()
    cb = make_backend(s, Backend.C, cache=cache)
    V, dt = 2.0, 1e-5
    res = cb.simulate_fixed(np.zeros(2), [V], dt, nsteps=400, substeps=10)
    a = R_RLC / (2 * L_RLC)
    wd = np.sqrt(1 / (L_RLC * C_RLC) - a * a)
    t = res.t
    vc = V * (1 - np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t)))
    ic = C_RLC * V * np.exp(-a * t) * (a * a / wd + wd) * np.sin(wd * t)
    ci = s.state_names.index("L.i")
    cq = 1 - ci
    q_or_v = res.x[:, cq]
    vc_model = q_or_v / C_RLC if "q" in s.state_names[cq] else q_or_v
    np.testing.assert_allclose(vc_model, vc, atol=1e-8 * V)
    np.testing.assert_allclose(res.x[:, ci], ic, atol=1e-8 * np.max(np.abs(ic)))


@needs_cc
def test_chain_fixed_step_matches_solve_ivp(cache) -> None:  # type: ignore[no-untyped-def]
    s = chain_model(20)
    cb = make_backend(s, Backend.C, cache=cache)
    res = cb.simulate_fixed(s.x0, [10.0], 1e-4, nsteps=500, substeps=4)
    ref = simulate(s, (0, 0.05), inputs={"F": 10.0}, t_eval=res.t, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(res.x, ref.x.T, atol=1e-8 * np.max(np.abs(ref.x)))


@needs_cc
def test_implicit_euler_is_stable_on_a_stiff_chain(cache) -> None:  # type: ignore[no-untyped-def]
    """dt far beyond the RK4 stability limit: backward Euler still settles to the static
    deflection F / c_i of each spring; RK4 blows up."""
    s = chain_model(5)
    cb = make_backend(s, Backend.C, cache=cache)
    F = 10.0
    imp = cb.simulate_fixed(s.x0, [F], 0.05, nsteps=400, method=Method.IMPLICIT_EULER)
    for i in range(5):
        k = s.state_names.index(f"k{i}.deflection")
        assert imp.x[-1, k] == pytest.approx(F / (1e4 * (1 + 0.1 * i)), rel=1e-6)
    rk = cb.simulate_fixed(s.x0, [F], 0.05, nsteps=20, method=Method.RK4)
    assert not np.all(np.abs(rk.x[-1]) < 1.0)


def test_bad_shapes_are_reported() -> None:
    nb = make_backend(stage_model(), Backend.NUMPY)
    with pytest.raises(SimulationError, match="the state has 2 entries, expected 3"):
        nb.rhs([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(SimulationError, match="substeps must be a positive integer"):
        nb.simulate_fixed(np.zeros(3), [1.0, 0.0], 1e-3, nsteps=2, substeps=0)


# ------------------------------------------------------------------------------ fast paths
@needs_cc
@pytest.mark.parametrize("method", [Method.RK4, Method.EULER])
def test_blocked_batch_is_bitwise_the_per_sample_loop(cache, method) -> None:  # type: ignore[no-untyped-def]
    """13 samples (one full block of 8 and a padded one), parameters per sample."""
    s = stage_model()
    cb = make_backend(s, Backend.C, cache=cache)
    X, U, P = _points(s, np.random.default_rng(5), 13)
    got = cb.step_batch(X, U[0], P, dt=1e-4, substeps=3, nsteps=4, method=method)
    for k in range(13):
        one = cb.simulate_fixed(X[k], U[0], 1e-4, nsteps=4, substeps=3, method=method, p=P[k])
        assert np.array_equal(got[k], one.x[-1])


@needs_cc
def test_ticker_tick_returns_the_measured_state_or_output(cache) -> None:  # type: ignore[no-untyped-def]
    s = stage_model()
    cb = make_backend(s, Backend.C, cache=cache)
    ref = cb.simulate_fixed(s.x0, [24.0, 1.0], 1e-3, nsteps=3, substeps=4)
    for name, col in (("encoder.s", ref.x[:, 2]), ("ammeter.i", ref.y[:, 1])):
        tk = cb.ticker(1e-3, substeps=4, measure=name)
        tk.set_state(s.x0)
        got = [tk.tick(24.0, 1.0), tk.advance(24.0, 1.0), tk.tick(24.0, 1.0)]
        _close(got, col[1:])
        assert tk.status == 0
    assert cb.ticker(1e-3).tick(24.0, 0.0) == 0.0
    with pytest.raises(ModelError, match="measure 'nope' is neither a state nor an output"):
        cb.ticker(1e-3, measure="nope")


@needs_cc
def test_rhs_evaluator_on_one_buffer(cache) -> None:  # type: ignore[no-untyped-def]
    s = stage_model()
    cb, nb = make_backend(s, Backend.C, cache=cache), make_backend(s, Backend.NUMPY)
    p = s.parameter_vector() * 1.1
    ev = cb.rhs_evaluator(p)
    ev.x[:] = [1.0, 2.0, 3.0]
    ev.u[:] = [24.0, -1.0]
    ev.call()
    _close(ev.dx, nb.rhs([1.0, 2.0, 3.0], [24.0, -1.0], p))
    _close(ev([0.5, 0.0, 0.0], [1.0, 0.0]), nb.rhs([0.5, 0.0, 0.0], [1.0, 0.0], p))
