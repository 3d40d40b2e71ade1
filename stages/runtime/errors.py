"""Errors of the runtime: bad configuration, hardware that refuses, a lifecycle misuse.

Every one derives from :class:`stages.errors.StageError`; messages name the file, pin, port or
setting at fault and the fix.
"""

from __future__ import annotations

from ..errors import StageError

__all__ = ["RuntimeConfigError", "HardwareError", "LifecycleError"]


class RuntimeConfigError(StageError, ValueError):
    """A runtime setting is malformed (a limit, a pin, a path, a backend option)."""


class HardwareError(StageError, RuntimeError):
    """The hardware (or its kernel driver, or the link to it) refused or failed.

    Attributes
    ----------
    trigger : str
        The safety trigger this maps to (a :class:`~stages.runtime.safety.Trigger` value).
    """

    def __init__(self, message: str, trigger: str = "io_error") -> None:
        super().__init__(message)
        self.trigger = trigger


class LifecycleError(StageError, RuntimeError):
    """A lifecycle transition that is not allowed (arming a faulted axis, ...)."""
