"""The sparse C layout of large systems (``A(p) x`` loops + remainder): exact split, the same
numbers as the numpy backend, strict-C99 export, the emit_c cache (timings are in
benchmarks/bench_codegen.py, never asserted here)."""

from __future__ import annotations

import dataclasses
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import sympy

from bondgraph import Method
from bondgraph.codegen import cemit, emit_c
from bondgraph.codegen.backends import Backend, make_backend
from bondgraph.codegen.cffi_build import compiler_available
from bondgraph.codegen.sparse import affine_parts, linear_split

from test_codegen_backends import _close, chain_model, stage_model

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")


def nonlinear_chain(n: int = 5):  # type: ignore[no-untyped-def]
    """The chain with a hardening first spring (-k0 x0^3 / m0), a velocity-squared drag on the
    last mass and the force entering through sin(F): a remainder in three rows."""
    s = chain_model(n)
    x = s.state_symbols
    p = {q.name: q.symbol for q in s.parameters}
    F = s.input_symbols[0]
    rhs = list(s.rhs)
    rhs[1] = rhs[1] - p["k0.c"] * x[0] ** 3 / p["m0.m"]
    rhs[-1] = rhs[-1] - 0.1 * x[-1] * sympy.Abs(x[-1]) + sympy.sin(F) * x[-2] / p["m0.m"]
    rhs[2] = rhs[2] + sympy.tanh(x[2]) * x[1]
    return dataclasses.replace(s, rhs=tuple(rhs))


def test_linear_split_is_exact_and_keeps_nonlinear_terms() -> None:
    """(F - d (v1 - v0) - k x) / m + x v0: A row {v0: d/m, v1: -d/m, x: -k/m}, rest F/m + x v0."""
    F, d, k, m, x, v0, v1 = sympy.symbols("F d k m x v0 v1", real=True)
    f = (F - d * (v1 - v0) - k * x) / m + x * v0
    coeffs, rest = linear_split(f, frozenset({x, v0, v1}), frozenset({x, v0, v1, F}))
    assert {s: sympy.simplify(c) for s, c in coeffs.items()} == {v0: d / m, v1: -d / m,
                                                                 x: -k / m}
    assert sympy.simplify(rest - (F / m + x * v0)) == 0
    assert sympy.expand(sum(c * s for s, c in coeffs.items()) + rest - f) == 0


def test_affine_jacobian_equals_sympy_jacobian() -> None:
    s = nonlinear_chain(5)
    jac = affine_parts(s).jacobian()
    ref = s.jacobian_entries("x")
    assert set(jac) == set(ref)
    for ij, e in ref.items():
        assert sympy.simplify(jac[ij] - e) == 0, ij


@needs_cc
@pytest.mark.parametrize("make", [nonlinear_chain, stage_model])
def test_sparse_layout_agrees_with_numpy(make, monkeypatch, tmp_path) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(cemit, "SPARSE_MIN_STATES", 1)
    s = make()
    assert emit_c(s).sparse
    cb = make_backend(s, Backend.C, cache=tmp_path)
    nb = make_backend(s, Backend.NUMPY)
    rng = np.random.default_rng(4)
    for _ in range(10):
        x = rng.normal(size=s.n_states)
        u = rng.normal(size=len(s.inputs)) * 5
        p = s.parameter_vector() * rng.uniform(0.5, 1.5, size=len(s.parameters))
        _close(cb.rhs(x, u, p), nb.rhs(x, u, p))
        _close(cb.jacobian(x, u, p), nb.jacobian(x, u, p))
    x0 = rng.normal(size=s.n_states) * 0.01
    U = rng.normal(size=(50, len(s.inputs)))
    for method in (Method.RK4, Method.TRAPEZOIDAL):        # the implicit one uses the Jacobian
        _close(cb.simulate_fixed(x0, U, 1e-4, substeps=2, method=method).x,
               nb.simulate_fixed(x0, U, 1e-4, substeps=2, method=method).x)


def test_large_systems_use_the_sparse_layout_and_emit_c_is_cached() -> None:
    s = chain_model(cemit.SPARSE_MIN_STATES // 2)
    cf = emit_c(s)
    assert cf.sparse and emit_c(s) is cf
    assert cf.jac_index == tuple(sorted(s.jacobian_entries("x")))
    assert not emit_c(s, sparse=False).sparse
    back = pickle.loads(pickle.dumps(s))           # the cache does not travel
    assert "_codegen" not in back.__dict__ and emit_c(back).digest == cf.digest


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_sparse_export_compiles_strictly_and_matches(tmp_path: Path) -> None:
    from bondgraph import simulate
    from test_codegen_standalone import _build_and_run
    s = chain_model(cemit.SPARSE_MIN_STATES // 2)
    assert emit_c(s).sparse
    data = _build_and_run(s, tmp_path, inputs={"F": 10.0}, t_end=0.01, dt=1e-4, substeps=2)
    ref = simulate(s, (0, 0.01), inputs={"F": 10.0}, t_eval=data[:, 0], rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(data[:, 1:1 + s.n_states], ref.x.T, rtol=0,
                               atol=1e-7 * np.max(np.abs(ref.x)))
