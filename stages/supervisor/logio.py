"""Closed-loop logs for the supervisor: the ``stage-twin log v1`` CSV plus ``reference [m]``.

The columns of :mod:`stages.logs` (``time [s]``, ``voltage [V]``, ``counts [-]``, optional
``current [A]``) plus ``reference [m]`` (required: the reference position at each tick) and
``mode [-]`` (optional: 0 stiff, 1 soft, 2 stop), in any order::

    # stage-twin log v1
    time [s],voltage [V],counts [-],reference [m]
    0.000,0.0,0,0.0
    0.001,2.4,0,2.4e-05

``voltage`` at row ``k`` is the voltage applied over ``[t_k, t_k + dt)`` (what the controller
computed for that tick), as :func:`stages.run_closed_loop` records it.

Examples
--------
>>> import tempfile, pathlib
>>> log = SupervisorLog([0.0, 0.001], [0.0, 1.0], [0, 1], [0.0, 1e-6])
>>> p = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
>>> _ = write_supervisor_log(p, log)
>>> read_supervisor_log(p).reference.tolist()
[0.0, 1e-06]
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..logs import COLUMNS as _LOG_COLUMNS
from ..logs import MAGIC, LogFormatError

__all__ = ["SupervisorLog", "read_supervisor_log", "write_supervisor_log", "COLUMNS"]

#: column -> (unit, required)
COLUMNS = {"time": ("s", True), "voltage": ("V", True), "counts": ("-", True),
           "reference": ("m", True), "current": ("A", False), "mode": ("-", False),
           # the runtime's extra columns (stages.runtime): checked, not used
           **{c: (u, False) for c, (u, _) in _LOG_COLUMNS.items()
              if c not in ("time", "voltage", "counts", "reference", "current", "mode")}}


@dataclass(frozen=True)
class SupervisorLog:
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
    def n(self) -> int:
        """Number of ticks."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """Median tick [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        """Length of the log [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def applied(self) -> np.ndarray:
        """Voltage applied over the tick that ended at each sample [V] (0 before the first)."""
        return np.concatenate([[0.0], self.voltage[:-1]])


def write_supervisor_log(path: str | os.PathLike[str], log: SupervisorLog,
                         metadata: dict[str, str] | None = None) -> Path:
    """Write ``log`` as a ``stage-twin log v1`` CSV with the reference (and mode) columns."""
    p = Path(path)
    names = ["time", "voltage", "counts", "reference"] + (
        ["current"] if log.current is not None else []) + (
        ["mode"] if log.mode is not None else [])
    data: list[Iterable[Any]] = [getattr(log, "t" if c == "time" else c) for c in names]
    buf = io.StringIO()
    buf.write(MAGIC + "\n")
    for k, v in (metadata or {}).items():
        buf.write(f"# {k.replace(':', '_')}: {v}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{c} [{COLUMNS[c][0]}]" for c in names])
    for row in zip(*data):
        w.writerow([str(int(v)) if c in ("counts", "mode") else repr(float(v))
                    for c, v in zip(names, row)])
    p.write_text(buf.getvalue())
    return p


def _header(cells: list[str], where: str, lineno: int) -> list[str]:
    names: list[str] = []
    for j, cell in enumerate(cells, start=1):
        text = cell.strip()
        if "[" not in text or not text.endswith("]"):
            raise LogFormatError(f"{where}:{lineno}: column {j} header {text!r} has no unit; "
                                 "write it as 'name [unit]', e.g. 'reference [m]'")
        name, unit = (s.strip() for s in text[:-1].split("[", 1))
        name = name.lower()
        if name not in COLUMNS:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} is not a supervisor log "
                                 f"column; allowed: "
                                 f"{', '.join(f'{c} [{u}]' for c, (u, _) in COLUMNS.items())}")
        if unit != COLUMNS[name][0]:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} is in [{unit}] but must "
                                 f"be in [{COLUMNS[name][0]}]; convert it and fix the header")
        if name in names:
            raise LogFormatError(f"{where}:{lineno}: column {j} {name!r} appears twice")
        names.append(name)
    if "reference" not in names:
        raise LogFormatError(f"{where}:{lineno}: no 'reference [m]' column; the supervisor "
                             "compares the run with its twin along the reference, so log the "
                             "reference position of every tick as 'reference [m]'")
    missing = [c for c, (_, req) in COLUMNS.items() if req and c not in names]
    if missing:
        raise LogFormatError(f"{where}:{lineno}: missing column(s) "
                             f"{', '.join(f'{c} [{COLUMNS[c][0]}]' for c in missing)}")
    return names


def read_supervisor_log(path: str | os.PathLike[str]) -> SupervisorLog:
    """Read a closed-loop log (see the module docstring).

    Raises
    ------
    LogFormatError
        For the first problem, naming the file, line and column and the fix (no reference
        column, a non-finite cell, a non-integer count, time not increasing).
    """
    p = Path(path)
    where = str(p)
    try:
        text = p.read_text()
    except OSError as exc:
        raise LogFormatError(f"{where}: cannot read the log: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise LogFormatError(f"{where}: not a text file; logs are UTF-8 CSV") from None
    header: list[str] | None = None
    cols: dict[str, list[float]] = {}
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = _header(row, where, lineno)
            cols = {c: [] for c in header}
            continue
        if len(row) != len(header):
            raise LogFormatError(f"{where}:{lineno}: {len(row)} cells but the header has "
                                 f"{len(header)} columns")
        for j, (name, cell) in enumerate(zip(header, row), start=1):
            try:
                v = float(cell)
            except ValueError:
                raise LogFormatError(f"{where}:{lineno}: column {j} ({name}) holds {cell!r}, "
                                     "not a number") from None
            if not math.isfinite(v):
                raise LogFormatError(f"{where}:{lineno}: column {j} ({name}) is {cell.strip()}: "
                                     f"a non-finite {name} measurement; repair or remove the "
                                     "line (the supervisor cannot be fitted or replayed on it)")
            if name == "time" and cols["time"] and v <= cols["time"][-1]:
                raise LogFormatError(f"{where}:{lineno}: time {v} s is not after the previous "
                                     f"sample ({cols['time'][-1]} s); time must increase strictly")
            cols[name].append(v)
    if header is None:
        raise LogFormatError(f"{where}: no header line; the first non-comment line must name the "
                             "columns, e.g. 'time [s],voltage [V],counts [-],reference [m]'")
    if len(cols["time"]) < 2:
        raise LogFormatError(f"{where}: {len(cols['time'])} data line(s); a log needs at least 2")
    return SupervisorLog(cols["time"], cols["voltage"], cols["counts"], cols["reference"],
                         cols.get("current"), cols.get("mode"), p.name)
