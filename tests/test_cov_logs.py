"""Corrupt and malformed logs, in memory and in files: every check of a stage log and a
supervisor log names the log, the sample or the line and column, and the repair; a log written
and read back is the same log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stages.logs import (LogFormatError, StageLog, SupervisorLog, parse_columns, read_log,
                         read_supervisor_log, write_log, write_supervisor_log)

T = [0.0, 1e-3, 2e-3]


@pytest.mark.parametrize("kw, message", [
    ({"voltage": [1.0, 2.0]}, r"log 'run': voltage has 2 samples but time has 3; give one value "
                              r"per time sample"),
    ({"current": [0.1]}, r"log 'run': current has 1 samples but time has 3"),
    ({"t": [0.0], "voltage": [1.0], "counts": [0]}, r"log 'run': needs at least 2 samples, got 1"),
    ({"current": [0.1, math.nan, 0.2]}, r"log 'run': current sample 1 is nan; remove or repair "
                                        r"the sample"),
    ({"voltage": [1.0, 1.0, math.inf]}, r"log 'run': voltage sample 2 is inf"),
    ({"t": [0.0, 2e-3, 1e-3]}, r"log 'run': time must increase strictly, but sample 2 "
                               r"\(t=0.001 s\) is not after t=0.002 s"),
    ({"counts": [0, 0.5, 1]}, r"log 'run': counts sample 1 is 0.5, not an integer; log raw "
                              r"encoder counts"),
])
def test_stage_log_checks(kw: dict, message: str) -> None:
    base = {"t": T, "voltage": [1.0, 1.0, 1.0], "counts": [0, 1, 2], "name": "run"}
    with pytest.raises(LogFormatError, match=message):
        StageLog(**{**base, **kw})


@pytest.mark.parametrize("kw, message", [
    ({"reference": [0.0, 0.0]}, r"log 'sup': reference has 2 samples but time has 3; give one "
                                r"value per tick"),
    ({"mode": [0, 1, math.nan]}, r"log 'sup': mode sample 2 is nan; remove or repair the sample"),
    ({"t": [0.0], "voltage": [0.0], "counts": [0], "reference": [0.0]},
     r"log 'sup': needs at least 2 samples"),
    ({"t": [0.0, 0.0, 1e-3]}, r"log 'sup': time must increase strictly \(sample 1\)"),
    ({"counts": [0, 1, 2.5]}, r"log 'sup': counts sample 2 is not an integer; log raw encoder "
                              r"counts"),
])
def test_supervisor_log_checks(kw: dict, message: str) -> None:
    base = {"t": T, "voltage": [0.0, 1.0, 2.0], "counts": [0, 1, 3], "reference": [0.0] * 3,
            "name": "sup"}
    with pytest.raises(LogFormatError, match=message):
        SupervisorLog(**{**base, **kw})


def test_supervisor_log_round_trip_and_its_held_voltage(tmp_path: Path) -> None:
    log = SupervisorLog(T, [1.0, 2.0, 0.0], [0, 1, 3], [0.0, 1e-6, 2e-6], current=[0.1, 0.2, 0.3],
                        mode=[0, 1, 2])
    assert log.n == 3 and log.dt == pytest.approx(1e-3) and log.duration == pytest.approx(2e-3)
    assert log.applied.tolist() == [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match="read-only"):  # the arrays are read-only (a value)
        log.voltage[0] = 5.0
    p = write_supervisor_log(tmp_path / "sup.csv", log, metadata={"stage": "bench 2"})
    back = read_supervisor_log(p)
    for name in ("t", "voltage", "counts", "reference", "current", "mode"):
        assert np.array_equal(getattr(back, name), getattr(log, name)), name
    assert "# stage: bench 2" in p.read_text()


def test_a_supervisor_log_needs_its_reference_column(tmp_path: Path) -> None:
    p = write_log(tmp_path / "plain.csv", StageLog(T, [1.0, 1.0, 1.0], [0, 1, 2]))
    with pytest.raises(LogFormatError, match=r"plain.csv.*reference"):
        read_supervisor_log(p)


@pytest.mark.parametrize("text, message", [
    ("time=t,speed", r"column mapping 'speed' has no '='; write role=name, e.g. "
                     r"time=t,voltage=u,counts=enc"),
    ("time=", r"column mapping: time= names no column; write time=NAME"),
    ("time=t,TIME=u", r"column mapping: 'time' is mapped twice"),
    (" , ", r"column mapping is empty; write e.g. time=t,voltage=u,counts=enc"),
])
def test_column_mapping_errors(text: str, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        parse_columns(text)


@pytest.mark.parametrize("body, message", [
    ("time [s],voltage [V],counts [percent]\n0,1,0\n0.001,1,1\n",
     r"bad.csv:1: column 3 \(counts\) is in \[percent\]; log raw encoder counts \[-\]"),
    ("time [s],voltage [V],voltage [mV],counts [-]\n0,1,1,0\n0.001,1,1,1\n",
     r"bad.csv:1: column 3 'voltage' appears twice"),
    ("time [s],voltage [furlong],counts [-]\n0,1,0\n0.001,1,1\n",
     r"bad.csv:1: column 2 'voltage' in \[furlong\]"),
])
def test_header_errors_name_the_line_and_column(tmp_path: Path, body: str, message: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(LogFormatError, match=message):
        read_log(p)


def test_units_in_the_header_are_scaled_and_comments_kept(tmp_path: Path) -> None:
    p = tmp_path / "ms.csv"
    p.write_text("# stage-twin log v1\n# note: scaled columns\n\n"
                 "time [ms],voltage [mV],counts [-],current [mA]\n"
                 "0,12000,0,100\n1,12000,5,200\n2,-6000,9,-50\n")
    log = read_log(p)
    assert log.t.tolist() == pytest.approx([0.0, 1e-3, 2e-3], abs=1e-15)
    assert log.voltage.tolist() == pytest.approx([12.0, 12.0, -6.0], abs=1e-12)
    assert log.current.tolist() == pytest.approx([0.1, 0.2, -0.05], abs=1e-12)
    assert log.counts.tolist() == [0, 5, 9]
