"""Offline use: replay logged runs through the supervisor (monitor mode: no switching).

:func:`detect` gives one :class:`Detection` per detection: the log's name, the detection
instant [s] and the class the isolation decided (``unknown`` when the log ends inside the
isolation window). It is what ``stage-twin supervisor detect`` writes as JSON lines.

Examples
--------
>>> import numpy as np
>>> from stages import CALIBRATED
>>> from stages.supervisor import SupervisorConfig, SupervisorLog
>>> cfg = SupervisorConfig.from_params(CALIBRATED, fitted=True)
>>> log = SupervisorLog(np.arange(100) * 1e-3, np.zeros(100), np.zeros(100), np.zeros(100))
>>> detect(cfg, [log])
[]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..errors import StageSignalError
from .config import SupervisorConfig
from .kernel import PENDING, SCALAR, KState, initial_state, tick
from .logio import SupervisorLog
from .supervisor import fault_class

__all__ = ["Detection", "detect", "trace", "check_rate"]


@dataclass(frozen=True)
class Detection:
    """One detection of a replayed log.

    Attributes
    ----------
    log : str
        The log's name (file name).
    time : float
        Detection instant [s] (the log's time axis).
    fault : str
        The isolated class (a :class:`~stages.supervisor.base.FaultClass` value).
    """

    log: str
    time: float
    fault: str

    def to_json(self) -> dict[str, Any]:
        """The JSON line of ``stage-twin supervisor detect``."""
        return {"log": self.log, "time": round(self.time, 6), "class": self.fault}


def check_rate(log: SupervisorLog, dt: float) -> None:
    """Raise :class:`~stages.errors.StageSignalError` unless ``log`` is sampled every ``dt``."""
    d = np.diff(log.t)
    if abs(log.dt - dt) > 0.02 * dt or np.max(np.abs(d - dt)) > 0.25 * dt:
        k = int(np.argmax(np.abs(d - dt))) + 1
        raise StageSignalError(f"log {log.name!r}: sampled every {log.dt * 1e3:.4g} ms (sample "
                               f"{k}: {d[k - 1] * 1e3:.4g} ms), but the supervisor runs at the "
                               f"{dt * 1e3:g} ms control tick; log every tick of the controller "
                               "(resample only if the controller itself ran at that rate)")


def trace(cfg: SupervisorConfig, log: SupervisorLog, *, fields: Sequence[str] = ("dh", "z"),
          use_current: bool = True) -> tuple[dict[str, np.ndarray], KState]:
    """Replay ``log`` tick by tick; the chosen :class:`~stages.supervisor.kernel.KState` fields
    as arrays, and the final state."""
    check_rate(log, cfg.dt)
    k = cfg.kernel()
    has_i = use_current and log.current is not None
    c = log.counts.tolist()
    V = log.applied.tolist()
    tt = log.t.tolist()
    cur = log.current.tolist() if has_i else [0.0] * log.n
    S = initial_state(k, c[0] / k.twin.counts_per_metre, c[0], 0.0)
    out: dict[str, list[float]] = {f: [] for f in fields}
    idx = [KState._fields.index(f) for f in fields]
    for j in range(log.n):
        S = tick(SCALAR, k, S, tt[j], c[j], V[j], cur[j], has_i)
        for f, i in zip(fields, idx):
            out[f].append(S[i])
    return {f: np.asarray(v) for f, v in out.items()}, S


def detect(cfg: SupervisorConfig, logs: Sequence[SupervisorLog], *, use_current: bool = True
           ) -> list[Detection]:
    """Monitor-mode replay of each log: the detections in order.

    Parameters
    ----------
    cfg : SupervisorConfig
        A fitted supervisor.
    logs : sequence of SupervisorLog
    use_current : bool
        Use the current column when a log has one.

    Raises
    ------
    SupervisorFileError
        If ``cfg`` was never fitted.
    StageSignalError
        If a log is not sampled at the supervisor's tick.
    """
    cfg.require_fitted("detect")
    found: list[Detection] = []
    for log in logs:
        tr, last = trace(cfg, log, fields=("fault", "t_det"), use_current=use_current)
        f, td = tr["fault"], tr["t_det"]
        prev = 0.0
        start = math.nan
        for j in range(log.n):
            cur = f[j]
            if prev == 0.0 and cur != 0.0:
                start = float(td[j])
            if cur not in (0.0, PENDING) and prev in (0.0, PENDING):
                fc = fault_class(cur)
                found.append(Detection(log.name, start, fc.value if fc else "unknown"))
            prev = cur
        if prev == PENDING:
            found.append(Detection(log.name, start, "unknown"))
    return found
