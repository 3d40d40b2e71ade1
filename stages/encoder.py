"""The motor encoder: 500 PPR, x4 quadrature decoding, integer counts.

The encoder sits on the motor shaft; the carriage position follows through the gear and the lead
screw: ``counts = floor(x * counts_per_metre)`` with ``counts_per_metre = ppr * quadrature * Kg /
lead`` (21 * 2000 / 2 mm = 2.1e7 counts/m for the paper's stage: one count is 47.6 nm of carriage
travel). ``floor`` is what an up/down counter reports: the count changes when an edge is crossed.

Examples
--------
>>> enc = Encoder(gear_ratio=21.0, lead=0.002)
>>> enc.counts_per_rev
2000
>>> enc.counts(1e-3)        # 1 mm of travel
21000
>>> enc.counts(-1e-9)       # just below the start edge
-1
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import StageParameterError

__all__ = ["Encoder", "EDGE_EPS"]

#: [counts] added before the floor: absorbs round-off when a position sits exactly on an edge.
EDGE_EPS = 1e-9
_EDGE_EPS = EDGE_EPS


@dataclass(frozen=True)
class Encoder:
    """Incremental quadrature encoder on the motor shaft.

    Parameters
    ----------
    ppr : int
        Pulses (lines) per revolution per channel [1/rev], default 500.
    quadrature : int
        Edges counted per pulse [-]: 1, 2 or 4 (x4 decoding, the default).
    gear_ratio : float
        Motor revolutions per screw revolution [-].
    lead : float
        Carriage advance per screw revolution [m].
    """

    ppr: int = 500
    quadrature: int = 4
    gear_ratio: float = 21.0
    lead: float = 0.002

    def __post_init__(self) -> None:
        if isinstance(self.ppr, bool) or int(self.ppr) != self.ppr or self.ppr < 1:
            raise StageParameterError(f"Encoder: ppr must be a positive integer [1/rev], got "
                                      f"{self.ppr!r}")
        if self.quadrature not in (1, 2, 4):
            raise StageParameterError(f"Encoder: quadrature must be 1, 2 or 4 edges per pulse, "
                                      f"got {self.quadrature!r}")
        for role, v, unit in (("gear_ratio", self.gear_ratio, "1"), ("lead", self.lead, "m")):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise StageParameterError(f"Encoder: {role} must be a positive number [{unit}], "
                                          f"got {v!r}")
        object.__setattr__(self, "ppr", int(self.ppr))

    @classmethod
    def for_params(cls, params: Any, ppr: int = 500, quadrature: int = 4) -> "Encoder":
        """The encoder of a :class:`~stages.params.StageParams` (its gear ratio and lead)."""
        return cls(ppr, quadrature, float(params.Kg), float(params.lead))

    @property
    def counts_per_rev(self) -> int:
        """Counts per motor revolution [1/rev] (2000 for 500 PPR x4)."""
        return self.ppr * self.quadrature

    @property
    def counts_per_metre(self) -> float:
        """Counts per metre of carriage travel [1/m]."""
        return self.counts_per_rev * self.gear_ratio / self.lead

    @property
    def resolution(self) -> float:
        """Carriage travel of one count [m]."""
        return 1.0 / self.counts_per_metre

    def counts(self, position: Any) -> Any:
        """Integer counts for a carriage position [m] (a float gives an int, an array int64)."""
        c = np.floor(np.asarray(position, dtype=float) * self.counts_per_metre + _EDGE_EPS)
        if np.ndim(c) == 0:
            return int(c)
        return c.astype(np.int64)

    def position(self, counts: Any) -> Any:
        """Carriage position [m] of a count value (the edge position)."""
        x = np.asarray(counts, dtype=float) / self.counts_per_metre
        return float(x) if np.ndim(x) == 0 else x
