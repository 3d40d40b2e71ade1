"""Closed-loop logs for the supervisor (the ``stage-twin log v1`` CSV plus ``reference [m]``).

They live in :mod:`stages.logs`, beside the identification logs and read by the same reader
(:func:`stages.logs.read_table`); this module keeps the supervisor's names importable from here.

Examples
--------
>>> from stages.supervisor.logio import SupervisorLog
>>> SupervisorLog([0.0, 0.001], [0.0, 1.0], [0, 1], [0.0, 1e-6]).n
2
"""

from __future__ import annotations

from ..logs import COLUMNS, SupervisorLog, read_supervisor_log, write_supervisor_log

__all__ = ["SupervisorLog", "read_supervisor_log", "write_supervisor_log", "COLUMNS"]
