"""CSV logs: round trip, and every malformed file gives an error naming line and column."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stages.errors import StageError
from stages.logs import LogFormatError, StageLog, read_log, write_log


def _log(current: bool = True) -> StageLog:
    t = np.arange(50) * 1e-3
    cur = 1.5 + 0.01 * np.arange(50) if current else None
    return StageLog(t, np.full(50, 24.0), np.arange(50) * 7, cur, {"run": "+24 V"}, "run")


def test_round_trip_keeps_every_sample_exactly(tmp_path: Path) -> None:
    log = _log()
    back = read_log(write_log(tmp_path / "a.csv", log))
    np.testing.assert_array_equal(back.t, log.t)
    np.testing.assert_array_equal(back.voltage, log.voltage)
    np.testing.assert_array_equal(back.counts, log.counts)
    np.testing.assert_array_equal(back.current, log.current)
    assert back.metadata["run"] == "+24 V"
    assert back.counts.dtype == np.int64


def test_current_is_optional_and_columns_may_be_reordered(tmp_path: Path) -> None:
    p = tmp_path / "b.csv"
    p.write_text("counts [-],time [s],voltage [V]\n0,0.0,1.0\n5,0.001,1.0\n")
    log = read_log(p)
    assert not log.has_current and log.counts.tolist() == [0, 5] and log.dt == pytest.approx(1e-3)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, match", [
    ("time [s],voltage [V]\n0,1\n", r"bad.csv:1: missing column\(s\) counts \[-\]"),
    ("time [s],voltage [A],counts [-]\n0,1,0\n",
     r"bad.csv:1: column 2 'voltage' in \[A\]: \[A\] cannot be converted to \[V\]"),
    ("time [s],voltage [V],counts [mm]\n0,1,0\n",
     r"bad.csv:1: column 3 'counts' in \[mm\]: \[mm\] cannot be converted to \[-\]"),
    ("time [s],voltage [V],counts [-],speed [m/s]\n0,1,0,0\n",
     r"column 4 'speed' is not a log column"),
    ("# c\ntime [s],voltage [V],counts [-]\n0,1,0\n0.001,nan,1\n",
     r"bad.csv:4: column 2 \(voltage\) is nan"),
    ("time [s],voltage [V],counts [-]\n0,1,0\n0.001,1,abc\n",
     r"bad.csv:3: column 3 \(counts\) holds 'abc', not a number"),
    ("time [s],voltage [V],counts [-]\n0,1,0\n0.002,1,1\n0.001,1,2\n",
     r"bad.csv:4: column 1 \(time\) is 0.001 s, not after the previous sample"),
    ("time [s],voltage [V],counts [-]\n0,1,0\n0.001,1,1.5\n",
     r"bad.csv:3: column 3 \(counts\) holds '1.5', not an integer"),
    ("time [s],voltage [V],counts [-]\n0,1,0\n0.001,1\n",
     r"bad.csv:3: 2 cells but the header \(line 1\) has 3 columns"),
    ("# only comments\n", r"no header line"),
    ("time [s],voltage [V],counts [-]\n0,1,0\n", r"1 data line\(s\)"),
])
def test_malformed_files_name_line_and_column(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(LogFormatError, match=match) as info:
        read_log(_write(tmp_path, text))
    assert isinstance(info.value, StageError) and isinstance(info.value, ValueError)


def test_missing_file_is_a_log_error(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="cannot read the log"):
        read_log(tmp_path / "nope.csv")


def test_in_memory_logs_are_checked_too() -> None:
    with pytest.raises(LogFormatError, match="sample 1 .* is not after"):
        StageLog([0.0, 0.0], [1.0, 1.0], [0, 1])
    with pytest.raises(LogFormatError, match="voltage has 1 samples but time has 2"):
        StageLog([0.0, 1.0], [1.0], [0, 1])
    log = _log()
    with pytest.raises(ValueError):
        log.t[0] = 5.0  # arrays are read-only: a log is a value


def test_unitless_headers_read_in_the_default_units(tmp_path) -> None:
    f = tmp_path / "plain.csv"
    f.write_text("time,voltage,counts\n0,24,0\n0.001,24,5\n0.002,24,11\n")
    log = read_log(f)
    assert log.t.tolist() == [0.0, 0.001, 0.002] and log.counts.tolist() == [0, 5, 11]


def test_column_mapping_in_python_and_text(tmp_path) -> None:
    from stages.logs import parse_columns
    f = tmp_path / "user.csv"
    f.write_text("enc,t [s],u [V],temperature [degC]\n0,0,-12,21\n-4,0.001,-12,21\n")
    for cols in ({"time": "t", "voltage": "u", "counts": "enc"}, "time=t,voltage=u,counts=enc"):
        log = read_log(f, columns=cols)
        assert log.voltage.tolist() == [-12.0, -12.0] and log.counts.tolist() == [0, -4]
    with pytest.raises(LogFormatError, match="missing column\\(s\\) counts .*the mapping names"):
        read_log(f, columns={"time": "t", "voltage": "u"})
    with pytest.raises(LogFormatError, match="'speed' is not a log column"):
        parse_columns("speed=v")
    with pytest.raises(LogFormatError, match="has no '='"):
        parse_columns("time")
