"""The two ways to build a C module (cffi_build): a plain shared library (ABI mode, the default)
and a CPython extension (API mode) give the same numbers; bad declarations are named."""

import numpy as np
import pytest

from bondgraph.codegen import Backend, CodegenError, make_backend
from bondgraph.codegen.cffi_build import compile_module, compiler_available, exported_source
from bondgraph.library import rc_circuit
from bondgraph.networks import from_netlist, wheatstone_bridge

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")


@needs_cc
def test_abi_and_api_modules_agree_with_the_rc_law(tmp_path):
    s = rc_circuit().compile()
    R, C = (s.parameter(n).value for n in ("R.R", "C.C"))
    x, u = np.array([0.3]), np.array([5.0])
    got = {}
    for mode in ("abi", "api"):
        be = make_backend(s, Backend.C, fallback=False, cache=tmp_path, build=mode)
        assert be.module.path.exists()
        got[mode] = be.rhs(x, u)
    assert got["abi"][0] == pytest.approx((5.0 - 0.3) / (R * C), rel=1e-15)
    assert np.array_equal(got["abi"], got["api"])
    again = make_backend(s, Backend.C, fallback=False, cache=tmp_path)
    assert not again.module.compiled  # loaded from the cache, not rebuilt


@needs_cc
def test_abi_module_with_an_implicit_block_matches_numpy(tmp_path):
    s = from_netlist(wheatstone_bridge(), "bridge").compile(algebraic="implicit")
    assert s.blocks
    x, u = s.x0 + 0.2, np.array([1.5])
    c = make_backend(s, Backend.C, fallback=False, cache=tmp_path)
    ref = make_backend(s, Backend.NUMPY).rhs(x, u)
    np.testing.assert_allclose(c.rhs(x, u), ref, rtol=1e-12)
    tk = c.ticker(1e-4, substeps=2)
    assert np.all(np.isfinite(tk.step(x, u)))


@needs_cc
def test_unknown_build_mode_is_named(tmp_path):
    with pytest.raises(CodegenError, match="mode='shared' is not a build mode"):
        compile_module("static int f(void) { return 1; }", "int f(void);", cache=tmp_path,
                       mode="shared")  # type: ignore[arg-type]


def test_only_functions_are_exported():
    with pytest.raises(CodegenError, match="cannot export the declaration 'struct s"):
        exported_source("struct s { int a; };", "struct s { int a; };")
    with pytest.raises(CodegenError, match="parameter 'double' of f has no name"):
        exported_source("static int f(double x) { return 0; }", "int f(double);")


@needs_cc
def test_compiler_errors_carry_the_first_lines(tmp_path):
    with pytest.raises(CodegenError, match="compiling module .* failed"):
        compile_module("static int f(void) { return undefined_name; }", "int f(void);",
                       cache=tmp_path)
