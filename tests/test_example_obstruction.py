"""examples/obstruction.py runs, and tells the story it prints: the wall is met at T_HIT,
detected within 20 ms of the first contact, isolated as an obstruction, the loop goes soft; the
Table 3 numbers it prints are what the physics of the two P laws says; the offline replay
(monitor mode) finds the same class. (20 s of nominal running, the shortest a fit accepts, and
4 s obstructed: the soft law presses on the wall until the reference turns at 4 s.)"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from stages import CALIBRATED
from stages.reproduce_supervisor import K_SOFT, K_STIFF, T_HIT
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
    # Table 3 as printed: the nominal run is never obstructed (its wall is 1 m away)
    assert not np.any(out["nominal"].contact > 0.0)
    tab = out["table3"]
    assert abs(tab["delay"] - (det[0].t - T_HIT)) < 1e-9
    # the stiff P law cannot track better than the breakaway voltage over its gain (the
    # carriage sticks at every reversal until K e reaches it), nor exceed the supply
    assert CALIBRATED.breakaway_voltage(-1) / K_STIFF < tab["e_stiff"] < 0.1e-3
    assert tab["v_stiff"] <= CALIBRATED.V_supply + 1e-9
    # pressed on the wall the soft law is V = K_soft e (Kd = 0, one tick of delay)
    assert abs(tab["v_soft"] - K_SOFT * tab["e_soft"]) < 0.02 * tab["v_soft"]
    assert out["figure"].stat().st_size > 10_000
    assert (tmp_path / "supervisor.json").is_file() and (tmp_path / "obstructed.csv").is_file()
