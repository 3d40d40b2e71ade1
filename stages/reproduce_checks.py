"""The checks behind the "within 10 %" column of :func:`stages.reproduce.reproduce`.

Each check is a plain function of the twin's numbers, returning ``True`` or ``False``: none
answers "yes" regardless of its input (``tests/test_reproduce_checks.py`` makes each one fail).
:func:`mark` turns a result into the table's ``yes`` / ``no``.

Examples
--------
>>> within(11.5e-3, 11e-3), within(12.5e-3, 11e-3)
(True, False)
>>> band_edges_ok((2.6e-3, 2.4e-3)), band_edges_ok((2.6e-3, float("nan")))
(True, False)
>>> mark(barely_move([0.3e-3, 0.9e-3])), mark(barely_move([1.5e-3]))
('yes', 'no')
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["within", "inside", "band_edges_ok", "asymmetric_slopes", "barely_move",
           "zones_grow", "soft_stiff_tradeoff", "roots_trend", "mark"]


def mark(ok: bool) -> str:
    """``"yes"`` or ``"no"``."""
    return "yes" if ok else "no"


def within(twin: float, paper: float, tol: float = 0.1) -> bool:
    """``|twin - paper| <= tol |paper|`` (False for NaN)."""
    return math.isfinite(twin) and abs(twin - paper) <= tol * abs(paper)


def inside(values: Sequence[float], lo: float, hi: float) -> bool:
    """Every value in ``[lo, hi]`` (False when there are none or one is NaN)."""
    vals = [float(v) for v in values]
    return bool(vals) and all(math.isfinite(v) and lo <= v <= hi for v in vals)


def band_edges_ok(edges: Sequence[float], band: float = 2.5e-3, tol: float = 0.2) -> bool:
    """Both identified band edges [m/s] within ``tol`` of the paper's ``band`` (Fig. 2a, read
    off a figure: 20 %)."""
    return len(edges) == 2 and all(within(float(e), band, tol) for e in edges)


def asymmetric_slopes(slopes: Sequence[float], min_difference: float = 0.05) -> bool:
    """Both viscous slopes positive (linear beyond the band) and differing by more than
    ``min_difference`` relative to the positive one (asymmetric)."""
    if len(slopes) != 2 or not all(math.isfinite(s) and s > 0 for s in slopes):
        return False
    return abs(slopes[1] / slopes[0] - 1) > min_difference


def barely_move(speeds: Sequence[float], limit: float = 1e-3) -> bool:
    """Every low-voltage run's terminal speed below ``limit`` [m/s] (Fig. 2b)."""
    return inside([abs(s) for s in speeds], 0.0, limit)


def zones_grow(errors: Sequence[float], efforts: Sequence[float]) -> bool:
    """Fig. 4: the error grows from zone to zone and the effort of zone III exceeds zone I's."""
    return (len(errors) == 3 and len(efforts) == 3 and errors[0] < errors[1] < errors[2]
            and efforts[0] < efforts[2])


def soft_stiff_tradeoff(stiff_error: float, soft_error: float) -> bool:
    """Fig. 5a: the soft controller tracks worse than the stiff one (its larger error is what
    buys the lower fluctuation and effort)."""
    return math.isfinite(stiff_error) and math.isfinite(soft_error) and soft_error > stiff_error


def roots_trend(stiff: Sequence[complex], soft: Sequence[complex],
                complex_somewhere: bool) -> bool:
    """Fig. 5b: the stiff loop's dominant roots real and stable, the softer loop's further
    right, and a complex pair somewhere on the way to too soft."""
    s, w = np.asarray(stiff, dtype=complex), np.asarray(soft, dtype=complex)
    if s.size == 0 or w.size == 0:
        return False
    real = bool(np.all(np.abs(s.imag) < 1e-6) and np.all(s.real < 0))
    return real and float(np.max(w.real)) > float(np.max(s.real)) and bool(complex_somewhere)
