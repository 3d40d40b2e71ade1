"""Exception hierarchy of :mod:`stages`.

Every error the twin raises on purpose derives from :class:`StageError`; each subclass also derives
from the matching built-in (``ValueError``, ``TypeError``, ``RuntimeError``) so generic handlers keep
working. Messages name the parameter or signal at fault and say how to fix it.
"""

from __future__ import annotations

__all__ = ["StageError", "StageParameterError", "StageModelError", "StageSignalError",
           "StageSimulationError"]


class StageError(Exception):
    """Root of all errors raised by :mod:`stages`."""


class StageParameterError(StageError, ValueError):
    """A stage parameter is unknown, missing, not finite or out of its physical range."""


class StageModelError(StageError, ValueError):
    """The stage cannot be built as asked (inconsistent options, unknown realisation)."""


class StageSignalError(StageError, ValueError):
    """A reference, input signal or controller setting is malformed."""


class StageSimulationError(StageError, RuntimeError):
    """A closed-loop run failed (the state became non-finite, a step diverged)."""
