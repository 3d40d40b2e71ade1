"""examples/obstruction.py runs, and tells the story it prints: the wall is met at T_HIT,
detected within 20 ms of the first contact, isolated as an obstruction, the loop goes soft; the
offline replay (monitor mode) finds the same class."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from stages.reproduce_supervisor import T_HIT
from stages.supervisor import EventKind, FaultClass

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "obstruction.py"


def test_obstruction_example_detects_isolates_and_switches(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("obstruction_example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(tmp_path, nominal_s=20.0, duration=4.0)
    run = out["run"]
    touch = run.t[np.flatnonzero(run.contact > 0.0)[0]]
    assert T_HIT <= touch < T_HIT + 0.05                   # the wall is met where it was placed
    det = [e for e in out["events"] if e.kind is EventKind.DETECTION]
    iso = [e for e in out["events"] if e.kind is EventKind.ISOLATION]
    assert det and 0.0 <= det[0].t - touch <= 0.020
    assert iso and iso[0].fault is FaultClass.OBSTRUCTION
    k = int(np.searchsorted(run.t, iso[0].t))
    assert "soft" in run.mode[k:k + 5]
    assert all(m == "stiff" for m in run.mode[:int(np.searchsorted(run.t, T_HIT))])
    assert [d.fault for d in out["detections"]][:1] == ["obstruction"]
    assert out["figure"].stat().st_size > 10_000
    assert (tmp_path / "supervisor.json").is_file() and (tmp_path / "obstructed.csv").is_file()
