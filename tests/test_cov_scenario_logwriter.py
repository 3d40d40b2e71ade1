"""Run settings and the runtime log: every trajectory kind by hand, malformed trajectory specs,
Table 3's figures from a log written by hand, and the log writer's chunks, flushes and errors
(written to a file and read back by the project's log reader)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stages.runtime import RuntimeConfigError
from stages.runtime.logwriter import LogWriter
from stages.runtime.scenario import Table3, parse_options, parse_trajectory, read_columns, table3


def test_each_trajectory_kind_by_hand() -> None:
    assert parse_trajectory("hold:position=2e-3")(5.0) == 2e-3
    step = parse_trajectory("step:amplitude=1e-3,t0=0.5,initial=-1e-3")
    assert (step(0.4), step(0.6)) == (-1e-3, 0.0)                       # a jump by amplitude
    sine = parse_trajectory("sine:amplitude=2e-3,frequency=0.25,offset=1e-3")
    assert sine(1.0) == pytest.approx(1e-3 + 2e-3, abs=1e-15)            # quarter period
    chirp = parse_trajectory("chirp:amplitude=1e-3,f0=1,f1=1,duration=10")
    assert chirp(0.25) == pytest.approx(1e-3, abs=1e-12)                 # f0 = f1: a sine
    trap = parse_trajectory("trapezoid:distance=2e-3,v_max=5e-3,a_max=0.05")
    assert trap(0.05) == pytest.approx(0.5 * 0.05 * 0.05 ** 2, rel=1e-9)  # accelerating
    assert trap(10.0) == pytest.approx(2e-3, rel=1e-12)                   # arrived


@pytest.mark.parametrize("spec, message", [
    ("sine:amplitude", r"trajectory sine: 'amplitude' is not one of amplitude=..., "
                       r"frequency=..., phase=..., offset=..."),
    ("sine:frequency=inf", r"trajectory sine: frequency must be finite, got 'inf'"),
    ("step:t0=soon", r"trajectory step: t0='soon' is not a number \(SI units: m, Hz, s\)"),
    ("trapezoid:v_max=0", r"trajectory 'trapezoid:v_max=0': .*v_max"),
])
def test_malformed_trajectories(spec: str, message: str) -> None:
    with pytest.raises(RuntimeConfigError, match=message):
        parse_trajectory(spec)


def test_options_defaults_when_none_given() -> None:
    assert parse_options("", {"a": 1.0}, "x") == {"a": 1.0}


def test_table3_from_a_log_written_by_hand() -> None:
    # 1 kHz log: stiff until 3.4 s, soft from then on; the wall hits at 3.3 s
    t = np.round(np.arange(0, 4000) * 1e-3, 9)
    mode = np.where(t < 3.4, 0, 1)
    ref = np.zeros_like(t)
    counts = np.zeros_like(t)
    counts[(t >= 1.0) & (t < 3.3)] = 21          # 1 um at 2.1e7 counts/m, stiff before the hit
    counts[t == 0.5] = 210                       # before t_settle: left out
    counts[3500] = 2100                          # 0.1 mm while soft
    counts[3400] = 10500                         # first soft tick (delay line): left out
    v = np.where(t < 3.4, 1.0, 0.5)
    v[3399] = 24.0                               # the stiff peak, just before the switch
    v[3400] = 20.0                               # the first soft tick: left out
    v[3700] = -16.0
    tab = table3({"time": t, "mode": mode, "reference": ref, "counts": counts, "voltage": v},
                 2.1e7, 3.3)
    assert tab.stiff_error == pytest.approx(1e-6, rel=1e-12)
    assert tab.stiff_peak == 24.0
    assert tab.soft_error == pytest.approx(1e-4, rel=1e-12)
    assert tab.soft_peak == 16.0
    assert tab.detection_delay == pytest.approx(0.1, abs=1e-9)
    md = tab.markdown()
    assert "| soft: peak of the 24 V supply [%] | 69.86 |    66.67 |" in md   # 16 / 24
    never = table3({"time": t, "mode": np.zeros_like(t), "reference": ref, "counts": counts,
                    "voltage": v}, 2.1e7, 3.3)
    assert math.isnan(never.soft_error) and never.detection_delay == math.inf
    # the ratio is of the supply (main's 91440d9), so no stiff peak still gives one: 0 of 24 V
    assert "| soft: peak of the 24 V supply [%] | 69.86 |     0.00 |" in \
        Table3(0.0, 0.0, 0.0, 0.0, 0.1).markdown()


def test_log_writer_chunks_flushes_and_reads_back(tmp_path: Path) -> None:
    p = tmp_path / "deep" / "run.csv"
    with LogWriter(p, ("time", "voltage", "counts", "mode"), {"stage": "bench\n2",
                                                             "a:b": "c"},
                   chunk=2, fsync_every=1) as w:
        w.flush()                                     # nothing queued: nothing written
        w.row((0.0, 1.5, 0, 0))
        assert w.rows_written == 0
        w.row((0.001, -2.25, 7, 1))                   # the chunk is full: written
        assert w.rows_written == 2
        w.row((0.002, 0.0, -3, 2))
    w.close()                                         # idempotent
    assert w.rows_written == 3
    text = p.read_text().splitlines()
    assert text[:3] == ["# stage-twin log v1", "# stage: bench 2", "# a_b: c"]
    cols = read_columns(p)
    assert cols["time"].tolist() == [0.0, 0.001, 0.002]
    assert cols["voltage"].tolist() == [1.5, -2.25, 0.0]
    assert cols["counts"].tolist() == [0, 7, -3] and cols["mode"].tolist() == [0, 1, 2]


@pytest.mark.parametrize("kw, message", [
    ({"columns": ("time", "speed")}, r"LogWriter: unknown column\(s\) speed; allowed: time, "),
    ({"chunk": 0}, r"LogWriter: chunk must be a positive integer \[rows\], got 0"),
    ({"chunk": True}, r"LogWriter: chunk must be a positive integer \[rows\], got True"),
])
def test_log_writer_errors(tmp_path: Path, kw: dict, message: str) -> None:
    with pytest.raises(RuntimeConfigError, match=message):
        LogWriter(tmp_path / "x.csv", **{"columns": ("time",), **kw})
    assert not (tmp_path / "x.csv").exists()
