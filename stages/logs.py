"""CSV logs of stage experiments: time, voltage, encoder counts and (optionally) motor current.

A log is a plain CSV file whose header names every column *with its unit in brackets*; lines
starting with ``#`` before the header are comments, and ``# key: value`` comments are kept as
metadata (never evaluated)::

    # stage-twin log v1
    # run: constant voltage +24 V
    time [s],voltage [V],counts [-],current [A]
    0.000,24.0,0,0.0
    0.001,24.0,3,1.52

``time``, ``voltage`` and ``counts`` are required, ``current`` is optional; columns may come in any
order. Reading checks every cell and reports the first problem by line and column, with the fix:
a missing or unknown column, a wrong unit, a non-numeric or non-finite cell, a non-integer count,
or time that does not increase strictly.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .errors import StageError

__all__ = ["StageLog", "LogFormatError", "read_log", "write_log", "COLUMNS", "MAGIC"]

MAGIC = "# stage-twin log v1"

#: column name -> (unit, required)
COLUMNS: Mapping[str, tuple[str, bool]] = {
    "time": ("s", True),
    "voltage": ("V", True),
    "counts": ("-", True),
    "current": ("A", False),
    # written by the runtime loop (stages.runtime); optional, read and checked, not returned
    "reference": ("m", False),
    "command": ("V", False),
    "twin_current": ("A", False),
    "twin_speed": ("rad/s", False),
    "twin_position": ("m", False),
    "residual": ("m", False),
    "mode": ("-", False),
    "faults": ("-", False),
}


class LogFormatError(StageError, ValueError):
    """A log file is malformed; the message names the file, line and column and the fix."""


@dataclass(frozen=True)
class StageLog:
    """One logged experiment.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample instants [s], strictly increasing.
    voltage : array_like, shape (n,)
        Voltage applied to the motor [V].
    counts : array_like of int, shape (n,)
        Encoder counts (quadrature edges) [-].
    current : array_like, shape (n,), optional
        Motor current [A].
    metadata : mapping of str to str
        Free-form ``key: value`` notes (never evaluated).
    name : str
        A label for plots and messages (the file name when read).

    Examples
    --------
    >>> log = StageLog([0.0, 0.001], [24.0, 24.0], [0, 3])
    >>> log.n
    2
    """

    t: np.ndarray
    voltage: np.ndarray
    counts: np.ndarray
    current: np.ndarray | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)
    name: str = "log"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        v = np.asarray(self.voltage, dtype=float).reshape(-1)
        c_raw = np.asarray(self.counts, dtype=float).reshape(-1)
        for label, arr in (("voltage", v), ("counts", c_raw)):
            if arr.shape != t.shape:
                raise LogFormatError(f"log {self.name!r}: {label} has {arr.size} samples but time "
                                     f"has {t.size}; give one value per time sample")
        cur = None
        if self.current is not None:
            cur = np.asarray(self.current, dtype=float).reshape(-1)
            if cur.shape != t.shape:
                raise LogFormatError(f"log {self.name!r}: current has {cur.size} samples but "
                                     f"time has {t.size}")
        if t.size < 2:
            raise LogFormatError(f"log {self.name!r}: needs at least 2 samples, got {t.size}")
        for label, col in (("time", t), ("voltage", v), ("counts", c_raw), ("current", cur)):
            if col is not None and not np.all(np.isfinite(col)):
                k = int(np.flatnonzero(~np.isfinite(col))[0])
                raise LogFormatError(f"log {self.name!r}: {label} sample {k} is {col[k]}; "
                                     "remove or repair the sample")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise LogFormatError(f"log {self.name!r}: time must increase strictly, but sample {k} "
                                 f"(t={t[k]} s) is not after t={t[k - 1]} s")
        if np.any(c_raw != np.round(c_raw)):
            k = int(np.flatnonzero(c_raw != np.round(c_raw))[0])
            raise LogFormatError(f"log {self.name!r}: counts sample {k} is {c_raw[k]}, not an "
                                 "integer; log raw encoder counts")
        for name, col in (("t", t), ("voltage", v), ("current", cur)):
            if col is not None:
                col.setflags(write=False)
            object.__setattr__(self, name, col)
        c = c_raw.astype(np.int64)
        c.setflags(write=False)
        object.__setattr__(self, "counts", c)
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """Median sample interval [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def has_current(self) -> bool:
        return self.current is not None


def write_log(path: str | os.PathLike[str], log: StageLog) -> Path:
    """Write ``log`` as CSV with a units header; returns the path.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> _ = write_log(p, StageLog([0.0, 0.001], [24.0, 24.0], [0, 3]))
    >>> read_log(p).counts.tolist()
    [0, 3]
    """
    path = Path(path)
    cols = ["time", "voltage", "counts"] + (["current"] if log.has_current else [])
    buf = io.StringIO()
    buf.write(MAGIC + "\n")
    for k, v in log.metadata.items():
        key = str(k).replace("\n", " ").replace(":", "_")
        buf.write(f"# {key}: {str(v).replace(chr(10), ' ')}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{c} [{COLUMNS[c][0]}]" for c in cols])
    data: list[Iterable[object]] = [log.t, log.voltage, log.counts]
    if log.current is not None:
        data.append(log.current)
    for row in zip(*data):
        w.writerow([repr(float(row[0])), repr(float(row[1])), str(int(row[2]))]
                   + ([repr(float(row[3]))] if len(row) > 3 else []))
    path.write_text(buf.getvalue())
    return path


def _parse_header(cells: list[str], where: str, lineno: int) -> list[str]:
    names: list[str] = []
    for j, cell in enumerate(cells, start=1):
        text = cell.strip()
        if "[" not in text or not text.endswith("]"):
            raise LogFormatError(f"{where}:{lineno}: column {j} header {text!r} has no unit; "
                                 "write it as 'name [unit]', e.g. 'time [s]'")
        name, unit = text[:-1].split("[", 1)
        name, unit = name.strip().lower(), unit.strip()
        if name not in COLUMNS:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} is not a log column; "
                                 f"allowed: {', '.join(f'{c} [{u}]' for c, (u, _) in COLUMNS.items())}")
        want = COLUMNS[name][0]
        if unit != want:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} is in [{unit}] but must "
                                 f"be in [{want}]; convert the column and fix the header")
        if name in names:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} appears twice")
        names.append(name)
    missing = [c for c, (_, req) in COLUMNS.items() if req and c not in names]
    if missing:
        raise LogFormatError(f"{where}:{lineno}: missing column(s) "
                             f"{', '.join(f'{c} [{COLUMNS[c][0]}]' for c in missing)}; the header "
                             f"has {', '.join(names)}")
    return names


def read_log(path: str | os.PathLike[str], *, name: str | None = None) -> StageLog:
    """Read a CSV log written by :func:`write_log` or by the hardware logger.

    Parameters
    ----------
    path : path-like
        The CSV file.
    name : str, optional
        Label of the log; default the file name.

    Raises
    ------
    LogFormatError
        For the first problem found, naming the line and column.
    """
    path = Path(path)
    where = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise LogFormatError(f"{where}: cannot read the log: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise LogFormatError(f"{where}: not a text file; logs are UTF-8 CSV") from None
    meta: dict[str, str] = {}
    header: list[str] | None = None
    cols: dict[str, list[float]] = {}
    header_line = 0
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or all(not c.strip() for c in row):
            continue
        first = row[0].lstrip()
        if first.startswith("#"):
            if header is None:
                body = ",".join(row).lstrip()[1:].strip()
                if ":" in body:
                    k, v = body.split(":", 1)
                    meta[k.strip()] = v.strip()
            continue
        if header is None:
            header = _parse_header(row, where, lineno)
            header_line = lineno
            cols = {c: [] for c in header}
            continue
        if len(row) != len(header):
            raise LogFormatError(f"{where}:{lineno}: {len(row)} cells but the header (line "
                                 f"{header_line}) has {len(header)} columns")
        for j, (cname, cell) in enumerate(zip(header, row), start=1):
            try:
                val = float(cell)
            except ValueError:
                raise LogFormatError(f"{where}:{lineno}: column {j} ({cname}) holds {cell!r}, "
                                     "not a number") from None
            if not math.isfinite(val):
                raise LogFormatError(f"{where}:{lineno}: column {j} ({cname}) is {cell.strip()}; "
                                     "remove or repair the sample")
            if cname == "counts" and val != round(val):
                raise LogFormatError(f"{where}:{lineno}: column {j} (counts) holds {cell!r}, not "
                                     "an integer; log raw encoder counts")
            if cname == "time" and cols["time"] and val <= cols["time"][-1]:
                raise LogFormatError(f"{where}:{lineno}: column {j} (time) is {val} s, not after "
                                     f"the previous sample ({cols['time'][-1]} s); time must "
                                     "increase strictly")
            cols[cname].append(val)
    if header is None:
        raise LogFormatError(f"{where}: no header line; the first non-comment line must name the "
                             "columns, e.g. 'time [s],voltage [V],counts [-]'")
    if len(cols["time"]) < 2:
        raise LogFormatError(f"{where}: {len(cols['time'])} data line(s); a log needs at least 2")
    return StageLog(np.array(cols["time"]), np.array(cols["voltage"]), np.array(cols["counts"]),
                    np.array(cols["current"]) if "current" in cols else None, meta,
                    name or path.name)
