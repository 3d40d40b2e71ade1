"""The numeric backends' failure paths and their fixed steps by hand, on an RC circuit
(``dv/dt = (V - v) / (R C)``): a compiler that rejects a flag, a compiler that fails without a
word, a module cache that cannot be written, a backend that is not a Backend, malformed
arguments of every entry point (each naming the system, the argument and its expected shape),
and batched implicit-Euler and trapezoidal steps against the recursions written out by hand."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from bondgraph import Method
from bondgraph.codegen import CodegenError
from bondgraph.codegen.backends import Backend, make_backend
from bondgraph.codegen.cffi_build import compiler_available
from bondgraph.errors import SimulationError
from bondgraph.library import rc_circuit

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")
R, C = 1e3, 1e-6
TAU = R * C


def rc():  # type: ignore[no-untyped-def]
    return rc_circuit(R=R, C=C).compile()


@needs_cc
@pytest.mark.parametrize("build, says", [
    ("abi", r"error: .*-fno-such-flag"),                  # the compiler's own words
    ("api", r"CompileError: command .* failed with exit code 1")])  # cffi keeps only this
def test_a_compiler_that_rejects_a_flag_is_named_with_its_message(tmp_path, build: str,  # type: ignore[no-untyped-def]
                                                                  says: str) -> None:
    with pytest.raises(CodegenError, match=r"compiling module _bg_\w+ with .* failed: .*"
                                           + says + r".*; the generated source is "
                                           r"reproducible with emit_c\(system\)"):
        make_backend(rc(), Backend.C, flags=("-fno-such-flag",), cache=tmp_path, build=build)
    assert not list(tmp_path.glob(".build-*"))                  # no half-built module left


@needs_cc
@pytest.mark.skipif(shutil.which("false") is None, reason="no false(1)")
def test_a_compiler_that_fails_silently_gives_its_exit_status(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("CC", shutil.which("false"))            # runs, says nothing, exits 1
    with pytest.raises(CodegenError, match=r"compiling module _bg_\w+ with .*false failed: no "
                                           r"output, exit status 1; the generated source"):
        make_backend(rc(), Backend.C, cache=tmp_path, fallback=False)


@needs_cc
@pytest.mark.parametrize("build", ["abi", "api"])
def test_an_unwritable_module_cache_is_named_with_the_fix(build: str) -> None:
    with pytest.raises(CodegenError, match=r"the module cache '/proc/bondgraph-cache' is not "
                                           r"writable \(.*\); give cache= or set "
                                           r"BONDGRAPH_CACHE to a writable folder"):
        make_backend(rc(), Backend.C, cache="/proc/bondgraph-cache", build=build)


def test_a_backend_must_be_a_backend() -> None:
    with pytest.raises(CodegenError, match=r"backend must be a Backend \(Backend.NUMPY or "
                                           r"Backend.C\), got 'c'"):
        make_backend(rc(), "c")                                 # type: ignore[arg-type]


@pytest.fixture(scope="module")
def backends(tmp_path_factory):  # type: ignore[no-untyped-def]
    """The numpy backend and (with a compiler) the C one, compiled once for this module."""
    out = [make_backend(rc(), Backend.NUMPY)]
    if compiler_available():
        out.append(make_backend(rc(), Backend.C, cache=tmp_path_factory.mktemp("cache")))
    return out


@pytest.mark.parametrize("call, message", [
    (lambda b: b.rhs([1.0, 2.0], [1.0]), r"system 'rc': the state has 2 entries, expected 1"),
    (lambda b: b.rhs([0.0], [1.0], [1.0]), r"system 'rc': the parameter vector has 1 entries, "
                                           r"expected 2"),
    (lambda b: b.rhs_batch(np.zeros((3, 1)), np.zeros((2, 1))),
     r"system 'rc': the input batch has shape \(2, 1\), expected \(3, 1\) or \(1,\)"),
    (lambda b: b.rhs_batch(np.zeros((3, 2)), [1.0]),
     r"system 'rc': the state batch has shape \(3, 2\), expected \(N, 1\) or \(1,\)"),
    (lambda b: b.simulate_fixed([0.0], [1.0], 0.0, nsteps=3), r"dt must be a positive number "
                                                              r"of seconds, got 0.0"),
    (lambda b: b.simulate_fixed([0.0], [1.0], 1e-4, nsteps=3, substeps=1.5),
     r"substeps must be a positive integer, got 1.5"),
    (lambda b: b.simulate_fixed([0.0], [1.0], 1e-4, nsteps=3, method="rk4"),
     r"method must be a bondgraph.stepper.Method, got 'rk4'"),
    (lambda b: b.simulate_fixed([0.0], [1.0], 1e-4), r"give nsteps= when the input is one "
                                                     r"constant row"),
    (lambda b: b.simulate_fixed([0.0], np.ones((4, 1)), 1e-4, nsteps=3),
     r"the input array has 4 rows for 3 steps"),
    (lambda b: b.ticker(-1e-3), r"dt must be a positive number of seconds, got -0.001"),
    (lambda b: b.ticker(1e-3, substeps=0), r"substeps must be a positive integer, got 0"),
    (lambda b: b.ticker(1e-3, method="euler"), r"method must be a (bondgraph.stepper.)?Method, "
                                               r"got 'euler'"),
])
def test_malformed_arguments_name_the_system_and_the_shape(backends, call, message: str) -> None:  # type: ignore[no-untyped-def]
    for b in backends:
        with pytest.raises(SimulationError, match=message):
            call(b)


def test_rhs_and_parameters_by_mapping_by_hand(backends) -> None:  # type: ignore[no-untyped-def]
    for b in backends:
        assert b.rhs([2.0], [5.0]).tolist() == [pytest.approx(3.0 / TAU, rel=1e-15)]
        assert b.rhs([2.0], [5.0], {"R.R": 2 * R}).tolist() == \
            [pytest.approx(3.0 / (2 * TAU), rel=1e-15)]
        assert b.jacobian([0.0], [0.0]).tolist() == [[pytest.approx(-1 / TAU, rel=1e-15)]]
        X = np.array([[0.0], [1.0], [2.0]])
        assert np.allclose(b.rhs_batch(X, [3.0]), (3.0 - X) / TAU, rtol=1e-15, atol=0)


@pytest.mark.parametrize("method", [Method.IMPLICIT_EULER, Method.TRAPEZOIDAL])
def test_batched_implicit_steps_against_the_recursion_by_hand(backends,  # type: ignore[no-untyped-def]
                                                              method: Method) -> None:
    h, n, V = 2e-4, 5, 1.0
    a = h / TAU
    # implicit Euler: v+ = (v + a V) / (1 + a); trapezoidal: v+ = ((1 - a/2) v + a V) / (1 + a/2)
    g = (1 / (1 + a), a / (1 + a)) if method is Method.IMPLICIT_EULER else \
        ((1 - a / 2) / (1 + a / 2), a / (1 + a / 2))
    X0 = np.array([[0.0], [0.5], [2.0]])
    want = X0[:, 0].copy()
    for _ in range(n):
        want = g[0] * want + g[1] * V
    for b in backends:
        got = b.step_batch(X0, [V], dt=h, nsteps=n, method=method)
        assert np.allclose(got[:, 0], want, rtol=1e-12, atol=1e-15), (type(b).__name__, got)
        assert X0[:, 0].tolist() == [0.0, 0.5, 2.0]            # the input batch is untouched
