"""Controllers of the stage: one family with explicit state (see :mod:`stages.control.base`)."""

from .base import Controller, Measurement
from .pd import PAPER_K, PDController, PDState

__all__ = ["Controller", "Measurement", "PAPER_K", "PDController", "PDState"]
