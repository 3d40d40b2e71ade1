"""Standalone C export: compiles under strict C99 flags, and its CSV matches the Python side."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from bondgraph import Method, Stepper, simulate
from bondgraph.codegen import CodegenError
from bondgraph.codegen.standalone import export_c

from test_codegen_backends import chain_model, stage_model

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="gcc not installed")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]


def _build_and_run(system, out: Path, **kw) -> np.ndarray:  # type: ignore[no-untyped-def]
    f = export_c(system, out, **kw)
    exe = out / "sim"
    r = subprocess.run([GCC, *STRICT, str(f.source), str(f.main), "-lm", "-o", str(exe)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    csv = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    lines = csv.strip().splitlines()
    assert lines[0].split(",")[0] == "t"
    assert len(lines[0].split(",")) == 1 + system.n_states + len(system.outputs)
    return np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def test_stage_export_matches_python(tmp_path: Path) -> None:
    s = stage_model()
    data = _build_and_run(s, tmp_path, inputs={"V": 24.0, "P": 5.0}, t_end=0.2, dt=1e-3,
                          substeps=40)
    t, X, Y = data[:, 0], data[:, 1:4], data[:, 4:]
    # the same RK4 in Python, step by step
    st = Stepper(s, 1e-3, Method.RK4, 40)  # h = 25 us: RK4 error far below 1e-7
    xs = [s.x0]
    for _ in range(1, t.size):
        xs.append(st.step(xs[-1], [24.0, 5.0]))
    py = np.array(xs)
    assert np.all(np.abs(X - py) <= 1e-12 * np.max(np.abs(py), axis=0))
    # and the physics with an adaptive solver
    ref = simulate(s, (0, 0.2), inputs={"V": 24.0, "P": 5.0}, t_eval=t, rtol=1e-11, atol=1e-13)
    for i in range(s.n_states):
        np.testing.assert_allclose(X[:, i], ref.x[i], rtol=0, atol=1e-7 * np.max(np.abs(ref.x[i])))
    np.testing.assert_allclose(Y, ref.y.T, rtol=0, atol=1e-7 * np.max(np.abs(ref.y)))


def test_chain_export_compiles_and_matches(tmp_path: Path) -> None:
    s = chain_model(20)
    data = _build_and_run(s, tmp_path, inputs={"F": 10.0}, t_end=0.02, dt=1e-4, substeps=2)
    ref = simulate(s, (0, 0.02), inputs={"F": 10.0}, t_eval=data[:, 0], rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(data[:, 1:1 + s.n_states], ref.x.T, rtol=0,
                               atol=1e-7 * np.max(np.abs(ref.x)))


def test_header_documents_the_argument_order(tmp_path: Path) -> None:
    f = export_c(stage_model(), tmp_path, with_main=False)
    h = f.header.read_text()
    assert f.main is None
    assert " *   x[0] = motor.L.i" in h and " *   u[1] = P" in h and " *   p[0] = motor.R.R" in h
    assert "double motor_R_R; /* motor.R.R [Ohm] resistance */" in h
    assert "int stage_step(stage_method method" in h


def test_bad_prefix_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(CodegenError, match="is not a C identifier; use 'my_stage'"):
        export_c(stage_model(), tmp_path, prefix="my stage")
