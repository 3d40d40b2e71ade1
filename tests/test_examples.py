"""The teaching examples run as scripts and print results that agree with their analytic values."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run(name: str, out: Path) -> str:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / name), str(out)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.\d+(?:e[-+]?\d+)?", line)]


def line_with(text: str, start: str) -> str:
    return next(ln for ln in text.splitlines() if ln.startswith(start))


@pytest.mark.parametrize("name, pngs", [
    ("rc.py", ["rc_step.png", "rc_bond_graph.png"]),
    ("rlc.py", ["rlc_step.png", "rlc_bond_graph.png"]),
    ("dc_motor.py", ["dc_motor.png", "dc_motor_bond_graph.png"]),
])
def test_example_runs_and_agrees_with_theory(name: str, pngs: list[str], tmp_path: Path) -> None:
    text = run(name, tmp_path)
    assert "d/dt" in text and "storage element" in text  # equations and causality printed
    for png in pngs:
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
    if name == "rc.py":
        found = numbers(line_with(text, "time constant"))  # tau, 63.2 (%), t63
        tau, t63 = found[0], found[-1]
        assert t63 == pytest.approx(tau, rel=2e-3) and tau == pytest.approx(0.1)
    elif name == "rlc.py":
        sim, exact = numbers(line_with(text, "step overshoot"))
        assert sim == pytest.approx(exact, abs=0.05)
    else:
        exact, sim = numbers(line_with(text, "steady speed"))
        assert sim == pytest.approx(exact, rel=1e-3)
        assert "load                   derivative" in text
