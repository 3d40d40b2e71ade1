"""The compiled-module cache: a second build loads from disk; no compiler means numpy + warning."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from bondgraph.codegen.backends import Backend, CodegenWarning, NumpyBackend, c_module, make_backend
from bondgraph.codegen.cffi_build import CompilerUnavailableError, compiler_available

from test_codegen_backends import rlc_model

needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")


@needs_cc
def test_second_build_loads_from_the_cache(tmp_path: Path) -> None:
    s = rlc_model()
    first = c_module(s, cache=tmp_path)
    again = c_module(s, cache=tmp_path)
    assert first.path == again.path and first.path.exists() and not again.compiled
    other = c_module(s, cache=tmp_path, flags=("-O1", "-std=c99"))
    assert other.key != first.key                     # flags are part of the key
    changed = c_module(s.with_parameters({"R.R": 1.0}), cache=tmp_path)
    assert changed.key == first.key                   # parameters are arguments, not code
    # a fresh process finds the module without compiling
    code = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_codegen_backends import rlc_model
        from bondgraph.codegen.backends import c_module
        print(c_module(rlc_model(), cache={str(tmp_path)!r}).compiled)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.skipif(importlib.util.find_spec("cffi") is None,
                    reason="cffi is not installed (extra 'codegen'); this test is about a missing "
                           "C compiler with cffi present")
def test_without_a_compiler_numpy_is_used_with_a_warning(monkeypatch, tmp_path) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    s = rlc_model()
    with pytest.warns(CodegenWarning, match="no C compiler found.*falling back to Backend.NUMPY"):
        be = make_backend(s, Backend.C, cache=tmp_path)
    assert isinstance(be, NumpyBackend)
    assert np.all(np.isfinite(be.rhs([0.1, 0.2], [1.0])))
    with pytest.raises(CompilerUnavailableError, match="install gcc or clang"):
        make_backend(s, Backend.C, cache=tmp_path, fallback=False)
