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
order. A header without a unit (``time,voltage,counts``) is read in the default unit of its
column (:data:`COLUMNS`: time [s], voltage [V], counts [-], current [A]). Other column names are
mapped with ``columns={"time": "t", "voltage": "u", "counts": "enc"}`` (or the CLI's
``--columns time=t,voltage=u,counts=enc``, :func:`parse_columns`); with a mapping, columns it
does not name are ignored. Reading checks every cell and reports the first problem by line and column, with the fix:
a missing or unknown column, a unit of the wrong dimension, a non-numeric or non-finite cell, a non-integer count,
or time that does not increase strictly.
A column may also be logged in any unit convertible to its own (``time [ms]``, ``voltage
[mV]``, ``current [mA]``) and is converted on reading (:mod:`stages.units`).

There is one reader, :func:`read_table` (every cell checked, the columns by role); the records
built on it are :class:`StageLog` (:func:`read_log`, identification) and :class:`SupervisorLog`
(:func:`read_supervisor_log`: the same format with the ``reference [m]`` column required and
``mode [-]`` kept, for :mod:`stages.supervisor`); the runtime's own columns are read by
:func:`stages.runtime.scenario.read_columns`, also through :func:`read_table`.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from .errors import StageError
from .units import column_scale

__all__ = ["StageLog", "LogFormatError", "read_log", "write_log", "COLUMNS", "MAGIC",
           "parse_columns", "LogTable", "read_table", "SupervisorLog", "read_supervisor_log",
           "write_supervisor_log"]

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


class _SampledInTime:
    """Sample count and interval of a log whose time axis is the array ``t`` [s]."""

    t: np.ndarray

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """Median sample interval [s]."""
        return float(np.median(np.diff(self.t)))


@dataclass(frozen=True)
class StageLog(_SampledInTime):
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
    cols = ["time", "voltage", "counts"] + (["current"] if log.has_current else [])
    data: list[Iterable[Any]] = [log.t, log.voltage, log.counts]
    if log.current is not None:
        data.append(log.current)
    return _write(path, cols, data, log.metadata)


def _write(path: str | os.PathLike[str], cols: list[str], data: list[Iterable[Any]],
           metadata: Mapping[str, str]) -> Path:
    """The one writer: magic line, ``# key: value`` metadata, units header, one row per tick
    (floats by ``repr``, counts and mode as integers)."""
    path = Path(path)
    buf = io.StringIO()
    buf.write(MAGIC + "\n")
    for k, v in metadata.items():
        key = str(k).replace("\n", " ").replace(":", "_")
        buf.write(f"# {key}: {str(v).replace(chr(10), ' ')}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{c} [{COLUMNS[c][0]}]" for c in cols])
    ints = [c in ("counts", "mode", "faults") for c in cols]
    for row in zip(*data):
        w.writerow([str(int(v)) if i else repr(float(v)) for i, v in zip(ints, row)])
    path.write_text(buf.getvalue())
    return path


def parse_columns(text: str) -> dict[str, str]:
    """Parse a column mapping ``"time=t,voltage=u,counts=enc"`` into ``{role: header name}``.

    Examples
    --------
    >>> parse_columns("time=t, voltage=u,counts=enc")
    {'time': 't', 'voltage': 'u', 'counts': 'enc'}
    """
    out: dict[str, str] = {}
    for item in str(text).split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise LogFormatError(f"column mapping {item.strip()!r} has no '='; write "
                                 "role=name, e.g. time=t,voltage=u,counts=enc")
        role, name = (x.strip() for x in item.split("=", 1))
        role = role.lower()
        if role not in COLUMNS:
            raise LogFormatError(f"column mapping: {role!r} is not a log column; roles: "
                                 f"{', '.join(COLUMNS)}")
        if not name:
            raise LogFormatError(f"column mapping: {role}= names no column; write {role}=NAME")
        if role in out:
            raise LogFormatError(f"column mapping: {role!r} is mapped twice")
        out[role] = name
    if not out:
        raise LogFormatError("column mapping is empty; write e.g. time=t,voltage=u,counts=enc")
    return out


def _parse_header(cells: list[str], where: str, lineno: int,
                  columns: Mapping[str, str] | None = None,
                  scales: dict[str, float] | None = None) -> list[str | None]:
    """Role of each column (None: ignored, only with a mapping)."""
    by_name = {v.strip().lower(): k for k, v in (columns or {}).items()}
    names: list[str | None] = []
    for j, cell in enumerate(cells, start=1):
        text = cell.strip()
        if "[" in text and text.endswith("]"):
            name, unit = text[:-1].split("[", 1)
            name, unit = name.strip().lower(), unit.strip()
        else:
            name, unit = text.lower(), None
        role = by_name.get(name, None if columns else name)
        if role is None:
            names.append(None)
            continue
        if role not in COLUMNS:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} is not a log column; "
                                 f"allowed: {', '.join(f'{c} [{u}]' for c, (u, _) in COLUMNS.items())}"
                                 "; map your names with columns= (CLI: --columns "
                                 "time=t,voltage=u,counts=enc)")
        want = COLUMNS[role][0]  # a convertible unit is scaled into it (stages.units)
        if unit is not None and scales is not None:
            scales[role] = column_scale(unit, want, error=LogFormatError,
                                        what=f"{where}:{lineno}: column {j} {name!r} in [{unit}]")
            if role == "counts" and scales[role] != 1.0:
                raise LogFormatError(f"{where}:{lineno}: column {j} (counts) is in [{unit}]; "
                                     "log raw encoder counts [-]")
        if role in names:
            raise LogFormatError(f"{where}:{lineno}: column {j} {role!r} appears twice")
        names.append(role)
    missing = [c for c, (_, req) in COLUMNS.items() if req and c not in names]
    if missing:
        hint = (f"the mapping names {', '.join(f'{k}={v}' for k, v in columns.items())}"
                if columns else "map your names with columns= (CLI: --columns "
                "time=t,voltage=u,counts=enc)")
        raise LogFormatError(f"{where}:{lineno}: missing column(s) "
                             f"{', '.join(f'{c} [{COLUMNS[c][0]}]' for c in missing)}; the header "
                             f"has {', '.join(c.strip() for c in cells)}; {hint}")
    return names


@dataclass(frozen=True)
class LogTable:
    """The checked cells of one log: a float array per column role, in the role's unit.

    Parameters
    ----------
    columns : mapping of str to ndarray
        Role (a key of :data:`COLUMNS`) -> values, in the header's order.
    metadata : mapping of str to str
        The ``# key: value`` comments before the header (never evaluated).
    path : Path
        The file read.
    header_line : int
        Line number of the header (1-based).
    """

    columns: Mapping[str, np.ndarray]
    metadata: Mapping[str, str]
    path: Path
    header_line: int


def read_table(path: str | os.PathLike[str], *,
               columns: Mapping[str, str] | str | None = None,
               require: Mapping[str, str] | None = None, use: str = "") -> LogTable:
    """Read and check every cell of a ``stage-twin log v1`` CSV (the one reader of the project).

    Parameters
    ----------
    path : path-like
        The CSV file.
    columns : mapping or str, optional
        Header name of each role in this file (see :func:`read_log`); unmapped columns are
        ignored.
    require : mapping of str to str, optional
        Optional columns of :data:`COLUMNS` that this reader needs, each with the reason told
        when it is missing (``{"reference": "the supervisor compares ..."}``).
    use : str
        What the log is read for, added to the message about a non-finite cell.

    Returns
    -------
    LogTable

    Raises
    ------
    LogFormatError
        For the first problem found, naming the file, line and column and the fix.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> _ = f.write_text("time [ms],voltage [V],counts [-]\\n0,24,0\\n1,24,3\\n")
    >>> read_table(f).columns["time"].tolist()
    [0.0, 0.001]
    """
    path = Path(path)
    where = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise LogFormatError(f"{where}: cannot read the log: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise LogFormatError(f"{where}: not a text file; logs are UTF-8 CSV") from None
    if isinstance(columns, str):
        columns = parse_columns(columns)
    meta: dict[str, str] = {}
    header: list[str | None] | None = None
    cols: dict[str, list[float]] = {}
    header_line = 0
    scales: dict[str, float] = {}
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
            header = _parse_header(row, where, lineno, columns, scales)
            header_line = lineno
            for role, why in (require or {}).items():
                if role not in header:
                    raise LogFormatError(f"{where}:{lineno}: no '{role} [{COLUMNS[role][0]}]' "
                                         f"column; {why}")
            cols = {c: [] for c in header if c is not None}
            continue
        if len(row) != len(header):
            raise LogFormatError(f"{where}:{lineno}: {len(row)} cells but the header (line "
                                 f"{header_line}) has {len(header)} columns")
        for j, (cname, cell) in enumerate(zip(header, row), start=1):
            if cname is None:
                continue
            try:
                val = float(cell)
            except ValueError:
                raise LogFormatError(f"{where}:{lineno}: column {j} ({cname}) holds {cell!r}, "
                                     "not a number") from None
            if not math.isfinite(val):
                raise LogFormatError(f"{where}:{lineno}: column {j} ({cname}) is {cell.strip()}; "
                                     "remove or repair the sample" + (f" ({use})" if use else ""))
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
    return LogTable({c: np.array(v) * scales.get(c, 1.0) for c, v in cols.items()}, meta, path,
                    header_line)


def read_log(path: str | os.PathLike[str], *, name: str | None = None,
             columns: Mapping[str, str] | str | None = None) -> StageLog:
    """Read a CSV log written by :func:`write_log` or by the hardware logger.

    Parameters
    ----------
    path : path-like
        The CSV file.
    name : str, optional
        Label of the log; default the file name.
    columns : mapping or str, optional
        Header name of each role in this file, ``{"time": "t", "voltage": "u", "counts":
        "enc"}`` (or the text form of :func:`parse_columns`); unmapped columns are ignored.
        Headers without ``[unit]`` are read in the role's default unit (:data:`COLUMNS`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> _ = f.write_text("t,u,enc,temp\\n0,24,0,20\\n0.001,24,3,20\\n")
    >>> read_log(f, columns="time=t,voltage=u,counts=enc").counts.tolist()
    [0, 3]

    Raises
    ------
    LogFormatError
        For the first problem found, naming the line and column.
    """
    tab = read_table(path, columns=columns)
    arr = tab.columns
    return StageLog(arr["time"], arr["voltage"], arr["counts"], arr.get("current"),
                    tab.metadata, name or tab.path.name)


# ---------------------------------------------------------------- closed-loop logs (supervisor)
#: why the supervisor needs the reference column
_WHY_REFERENCE = ("the supervisor compares the run with its twin along the reference, so log "
                  "the reference position of every tick as 'reference [m]'")


@dataclass(frozen=True)
class SupervisorLog(_SampledInTime):
    """One closed-loop run (arrays of one value per tick).

    Parameters
    ----------
    t : array_like
        Tick times [s], strictly increasing.
    voltage : array_like
        Voltage applied over ``[t_k, t_k + dt)`` [V].
    counts : array_like of int
        Encoder counts [-].
    reference : array_like
        Reference position [m].
    current : array_like, optional
        Motor current [A].
    mode : array_like, optional
        Controller mode (0 stiff, 1 soft, 2 stop) [-].
    name : str
        Label (the file name when read).

    Examples
    --------
    >>> log = SupervisorLog([0.0, 0.001, 0.002], [1.0, 2.0, 0.0], [0, 1, 3], [0.0, 0.0, 1e-6])
    >>> log.applied.tolist()             # held over the tick that ended at each sample [V]
    [0.0, 1.0, 2.0]
    """

    t: Any
    voltage: Any
    counts: Any
    reference: Any
    current: Any = None
    mode: Any = None
    name: str = "log"

    def __post_init__(self) -> None:
        cols: dict[str, Any] = {}
        for label in ("t", "voltage", "counts", "reference", "current", "mode"):
            v = getattr(self, label)
            if v is None:
                continue
            a = np.asarray(v, dtype=float).reshape(-1)
            if cols and a.size != cols["t"].size:
                raise LogFormatError(f"log {self.name!r}: {label} has {a.size} samples but time "
                                     f"has {cols['t'].size}; give one value per tick")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise LogFormatError(f"log {self.name!r}: {label} sample {int(bad[0])} is "
                                     f"{a[bad[0]]}; remove or repair the sample")
            a.setflags(write=False)
            cols[label] = a
        if cols["t"].size < 2:
            raise LogFormatError(f"log {self.name!r}: needs at least 2 samples")
        if np.any(np.diff(cols["t"]) <= 0):
            k = int(np.flatnonzero(np.diff(cols["t"]) <= 0)[0]) + 1
            raise LogFormatError(f"log {self.name!r}: time must increase strictly (sample {k})")
        if np.any(cols["counts"] != np.round(cols["counts"])):
            k = int(np.flatnonzero(cols["counts"] != np.round(cols["counts"]))[0])
            raise LogFormatError(f"log {self.name!r}: counts sample {k} is not an integer; log "
                                 "raw encoder counts")
        for label, arr in cols.items():
            object.__setattr__(self, label, arr)

    @property
    def duration(self) -> float:
        """Length of the log [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def applied(self) -> np.ndarray:
        """Voltage applied over the tick that ended at each sample [V] (0 before the first)."""
        return np.concatenate([[0.0], self.voltage[:-1]])


def write_supervisor_log(path: str | os.PathLike[str], log: SupervisorLog,
                         metadata: Mapping[str, str] | None = None) -> Path:
    """Write ``log`` as a ``stage-twin log v1`` CSV with the reference (and mode) columns.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> log = SupervisorLog([0.0, 0.001], [0.0, 1.0], [0, 1], [0.0, 1e-6])
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> read_supervisor_log(write_supervisor_log(p, log)).reference.tolist()
    [0.0, 1e-06]
    """
    names = ["time", "voltage", "counts", "reference"] + (
        ["current"] if log.current is not None else []) + (
        ["mode"] if log.mode is not None else [])
    return _write(path, names, [getattr(log, "t" if c == "time" else c) for c in names],
                  metadata or {})


def read_supervisor_log(path: str | os.PathLike[str]) -> SupervisorLog:
    """Read a closed-loop log: the ``stage-twin log v1`` columns with ``reference [m]`` required
    and ``mode [-]`` (0 stiff, 1 soft, 2 stop) kept; ``voltage`` at row ``k`` is the voltage
    applied over ``[t_k, t_k + dt)``, as :func:`stages.run_closed_loop` and the runtime record it.

    Raises
    ------
    LogFormatError
        For the first problem, naming the file, line and column and the fix (no reference
        column, a non-finite cell, a non-integer count, time not increasing).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> _ = f.write_text("time [s],voltage [V],counts [-]\\n0,0,0\\n0.001,1,0\\n")
    >>> read_supervisor_log(f)
    Traceback (most recent call last):
    ...
    stages.logs.LogFormatError: ...run.csv:1: no 'reference [m]' column; the supervisor ...
    """
    tab = read_table(path, require={"reference": _WHY_REFERENCE},
                     use="the supervisor cannot be fitted or replayed on it")
    c = tab.columns
    return SupervisorLog(c["time"], c["voltage"], c["counts"], c["reference"], c.get("current"),
                         c.get("mode"), tab.path.name)
