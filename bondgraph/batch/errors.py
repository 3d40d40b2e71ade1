"""Errors of :mod:`bondgraph.batch`."""

from __future__ import annotations

from ..errors import BondGraphError

__all__ = ["SweepError"]


class SweepError(BondGraphError, ValueError):
    """A sweep or Monte Carlo study is ill-posed (unknown name, bad distribution, bad grid,
    an option that does not fit the integrator, or work that cannot be sent to workers)."""
