"""The README's example runs and prints the analytic steady speed of the DC motor."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import pytest

from bondgraph.codegen.cffi_build import compiler_available

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_readme_example_runs_and_matches_steady_state() -> None:
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S)
    assert code is not None
    assert len(code.group(1).strip().splitlines()) <= 17
    out = subprocess.run([sys.executable, "-c", code.group(1)], capture_output=True, text=True,
                         timeout=120, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert out.returncode == 0, out.stderr
    w_final = float(out.stdout.strip().splitlines()[-1])
    # steady state: V = R i + k w and k i = d w  ->  w = V / (k + R d / k)
    V, R, k, d = 24.0, 0.4, 0.035, 1e-5
    assert abs(w_final - V / (k + R * d / k)) < 1e-3 * V / k


def test_quick_start_is_exactly_two_commands() -> None:
    text = (ROOT / "README.md").read_text()
    block = text.split("## Quick start", 1)[1].split("```", 2)[1]
    assert [ln.strip() for ln in block.strip().splitlines()] == ["make demo", "make test"]


@pytest.mark.skipif(not compiler_available(),
                    reason="the compiled tick needs cffi (extra 'codegen') and a C compiler")
def test_readme_beyond_simulation_block_runs(tmp_path: pathlib.Path) -> None:
    text = (ROOT / "README.md").read_text()
    block = text.split("## Beyond simulation", 1)[1]
    code = re.search(r"```python\n(.*?)```", block, re.S)
    assert code is not None
    out = subprocess.run([sys.executable, "-c", code.group(1)], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path, env={**os.environ, "MPLBACKEND": "Agg"})
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "out" / "stage.fmu").is_file()
    assert (tmp_path / "out" / "stage_c").is_dir()
    travel = [float(v) for v in out.stdout.strip().splitlines()[-1].strip("[]").split()]
    # the motor runs near its no-load speed, so the carriage travel scales with the lead
    assert abs(travel[1] / travel[0] - 2.0) < 0.1 and abs(travel[2] / travel[1] - 2.0) < 0.1


def test_readme_identification_example_recovers_the_set_behind_the_logs(tmp_path: pathlib.Path
                                                                        ) -> None:
    """The shipped logs are runs of the twin with the packaged set: the identification must give
    that set's friction back (bracketing runs at 4.6 / 4.9 V and -6.5 / -6.9 V: 5 %)."""
    from stages import CALIBRATED
    block = (ROOT / "README.md").read_text().split("## Identify the stage's friction", 1)[1]
    code = re.search(r"```python\n(.*?)```", block, re.S)
    assert code is not None
    out = subprocess.run([sys.executable, "-c", code.group(1)], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path, env={**os.environ, "MPLBACKEND": "Agg"})
    assert out.returncode == 0, out.stderr
    got = dict(kv.split("=") for kv in out.stdout.strip().splitlines()[-1].split())
    for name in ("Fs_pos", "Fc_pos", "b_pos", "Fs_neg", "Fc_neg", "b_neg"):
        assert abs(float(got[name]) / getattr(CALIBRATED, name) - 1) < 0.05, name
