"""The supervisor over a batch of runs: the kernel's arithmetic on numpy arrays.

:class:`BatchSupervisor` steps N independent supervisors (one per run, same configuration) with
one call per tick; it is what the fault benchmark rides along its batch of plants. It runs the
very code of :class:`~stages.supervisor.supervisor.TwinSupervisor` (:func:`.kernel.tick` with
the array namespace), so a run gives the same detections either way.

Examples
--------
>>> import numpy as np
>>> from stages import CALIBRATED
>>> from stages.supervisor import SupervisorConfig
>>> bs = BatchSupervisor(SupervisorConfig.from_params(CALIBRATED))
>>> s = bs.init(x0=np.zeros(3), c0=np.zeros(3))
>>> s = bs.step(s, 0.001, np.zeros(3), np.zeros(3))
>>> s.fault.tolist()
[0.0, 0.0, 0.0]
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .config import SupervisorConfig
from .kernel import VECTOR, KConfig, KState, initial_state, tick

__all__ = ["BatchSupervisor"]


@dataclass(frozen=True)
class BatchSupervisor:
    """N supervisors of one configuration, stepped together.

    Parameters
    ----------
    config : SupervisorConfig
    recorder : object, optional
        Used instead of the configuration's classifier (``predict(ns, features, decide, has_i,
        t_det, table)``): the training-data collection of :mod:`.learn`.
    """

    config: SupervisorConfig
    recorder: Any = None
    _k: KConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = self.config.kernel()
        if self.recorder is not None:
            k = replace(k, classifier=self.recorder)
        object.__setattr__(self, "_k", k)

    def init(self, *, x0: Any, c0: Any) -> KState:
        """States at rest at positions ``x0`` [m] with counts ``c0`` (arrays of length N)."""
        x0 = np.asarray(x0, dtype=float)
        return initial_state(self._k, x0, np.asarray(c0, dtype=float), np.zeros_like(x0))

    def step(self, state: KState, t: float, counts: Any, applied: Any,
             current: Any = None) -> KState:
        """One tick for every run: counts [-], applied voltage [V], current [A] or ``None``."""
        has_i = current is not None
        i = np.asarray(current, dtype=float) if has_i else 0.0
        return tick(VECTOR, self._k, state, t, np.asarray(counts, dtype=float),
                    np.asarray(applied, dtype=float), i, has_i)
