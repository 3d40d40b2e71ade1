"""A crash-safe, chunked writer of the ``stage-twin log v1`` CSV format (:mod:`stages.logs`).

Every tick the loop formats one row (a few microseconds); every ``chunk`` rows the text goes to
the file in one ``os.write`` on a descriptor opened with ``O_APPEND``. Written chunks are in the
kernel's page cache at once, so after Ctrl-C, an exception, SIGTERM or even SIGKILL the file holds
every tick up to the last written chunk, and it always ends on a whole line: it is readable by
:func:`stages.logs.read_log` (and so by ``stage-twin supervisor detect`` and the
identification). ``fsync`` (power loss) is done at :meth:`LogWriter.close` and, optionally, every
``fsync_every`` chunks.

Examples
--------
>>> import tempfile, pathlib
>>> from stages.logs import read_log
>>> p = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
>>> w = LogWriter(p, ("time", "reference", "voltage", "counts"), chunk=2)
>>> for k in range(3):
...     w.row((k * 1e-3, 1e-3, 24.0, 21 * k))
>>> read_log(p).counts.tolist()          # the third row is still in memory
[0, 21]
>>> w.close(); read_log(p).n
3
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

from ..logs import COLUMNS, MAGIC
from .errors import RuntimeConfigError

__all__ = ["LogWriter", "RUNTIME_COLUMNS", "MODE_CODES"]

#: Columns of a runtime log, in order (``current`` only with a current sense).
RUNTIME_COLUMNS = ("time", "reference", "command", "voltage", "counts", "current",
                   "twin_current", "twin_speed", "twin_position", "residual", "mode", "faults")

#: ``mode [-]`` column codes.
MODE_CODES = {"stiff": 0, "soft": 1, "stop": 2}

_FORMATS = {"time": "%.7f", "counts": "%d", "mode": "%d", "faults": "%d"}


class LogWriter:
    """Append rows to a ``stage-twin log v1`` CSV file in chunks.

    Parameters
    ----------
    path : path-like
        The file (created or truncated; its folder is created).
    columns : sequence of str
        Column names from :data:`stages.logs.COLUMNS` (units come from there).
    metadata : mapping of str to str
        ``# key: value`` header lines.
    chunk : int
        Rows per write (default 100: 0.1 s at 1 kHz).
    fsync_every : int
        ``fsync`` every so many chunks (0: only at close).
    """

    def __init__(self, path: str | os.PathLike[str], columns: Sequence[str],
                 metadata: Mapping[str, str] | None = None, *, chunk: int = 100,
                 fsync_every: int = 0) -> None:
        bad = [c for c in columns if c not in COLUMNS]
        if bad:
            raise RuntimeConfigError(f"LogWriter: unknown column(s) {', '.join(bad)}; allowed: "
                                     f"{', '.join(COLUMNS)}")
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise RuntimeConfigError(f"LogWriter: chunk must be a positive integer [rows], got "
                                     f"{chunk!r}")
        self.path = Path(path)
        self.columns = tuple(columns)
        self.chunk = chunk
        self.fsync_every = int(fsync_every)
        self.rows_written = 0
        self._fmt = ",".join(_FORMATS.get(c, "%.10g") for c in self.columns) + "\n"
        self._pending: list[str] = []
        self._chunks = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        head = [MAGIC]
        for k, v in (metadata or {}).items():
            key = str(k).replace("\n", " ").replace(":", "_")
            head.append(f"# {key}: {str(v).replace(chr(10), ' ')}")
        head.append(",".join(f"{c} [{COLUMNS[c][0]}]" for c in self.columns))
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC
                                       | os.O_APPEND, 0o644)
        os.write(self._fd, ("\n".join(head) + "\n").encode())

    def row(self, values: Sequence[float | int]) -> None:
        """Queue one row (one value per column); writes a chunk when one is full."""
        self._pending.append(self._fmt % tuple(values))
        if len(self._pending) >= self.chunk:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows now."""
        if not self._pending or self._fd is None:
            return
        data = "".join(self._pending).encode()
        n = len(self._pending)
        self._pending.clear()
        view = memoryview(data)
        while view:
            k = os.write(self._fd, view)
            view = view[k:]
        self.rows_written += n
        self._chunks += 1
        if self.fsync_every and self._chunks % self.fsync_every == 0:
            os.fsync(self._fd)

    def close(self) -> None:
        """Write what is queued, fsync and close (idempotent)."""
        if self._fd is None:
            return
        try:
            self.flush()
            os.fsync(self._fd)
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
