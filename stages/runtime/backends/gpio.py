"""GPIO lines behind a small interface: libgpiod (``gpiod``), legacy sysfs, or in memory.

The VNH5019's INA/INB are :class:`OutputLine`s, its EN/DIAG and an e-stop are
:class:`InputLine`s. On the BeagleBone the lines come from libgpiod (the ``gpiod`` package, the
``gpio`` extra: ``pip install bondgraph-twin[gpio]``); :class:`SysfsLine` drives the legacy
``/sys/class/gpio/gpioN/value`` files (also what the tests' fake tree uses, real file I/O);
:class:`MemoryLine` keeps the value in memory.

Examples
--------
>>> line = MemoryLine(1)
>>> line.set(0); line.get()
0
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from ..errors import HardwareError, RuntimeConfigError
from .sysfs import SysfsAttr

__all__ = ["OutputLine", "InputLine", "MemoryLine", "SysfsLine", "GpiodLine", "LineSpec",
           "open_line"]


@runtime_checkable
class InputLine(Protocol):
    def get(self) -> int:
        """The line's value (0 or 1)."""
        ...


@runtime_checkable
class OutputLine(Protocol):
    def get(self) -> int:
        ...

    def set(self, value: int) -> None:
        """Drive the line to ``value`` (0 or 1)."""
        ...


class MemoryLine:
    """A line that only lives in memory."""

    def __init__(self, value: int = 0) -> None:
        self.value = int(value)

    def get(self) -> int:
        return self.value

    def set(self, value: int) -> None:
        self.value = 1 if value else 0

    def close(self) -> None:
        pass


class SysfsLine:
    """A legacy sysfs GPIO: ``{root}/sys/class/gpio/gpio{number}/value``."""

    def __init__(self, root: str | os.PathLike[str], number: int, output: bool) -> None:
        base = os.path.join(os.fspath(root), "sys/class/gpio", f"gpio{number}")
        if not os.path.isdir(base):
            raise HardwareError(f"{base}: GPIO {number} is not exported; echo {number} > "
                                f"/sys/class/gpio/export (or use gpio='gpiod')")
        self.value_attr = SysfsAttr(os.path.join(base, "value"), writable=output)
        self._last: int | None = None

    def get(self) -> int:
        return 1 if self.value_attr.read().startswith("1") else 0

    def set(self, value: int) -> None:
        v = 1 if value else 0
        self.value_attr.write(str(v))
        self._last = v

    def close(self) -> None:
        self.value_attr.close()


class GpiodLine:
    """A line requested through libgpiod v2 (the ``gpiod`` package)."""

    def __init__(self, chip: str, offset: int, output: bool, consumer: str = "stage-twin",
                 initial: int = 0) -> None:
        try:
            import gpiod  # type: ignore[import-not-found]
            from gpiod.line import Direction, Value  # type: ignore[import-not-found]
        except ImportError:
            raise RuntimeConfigError("gpio='gpiod' needs the gpiod package (pip install "
                                     "'bondgraph-twin[gpio]'); or use gpio='sysfs'") from None
        self._Value: Any = Value
        settings = gpiod.LineSettings(
            direction=Direction.OUTPUT if output else Direction.INPUT,
            **({"output_value": Value.ACTIVE if initial else Value.INACTIVE} if output else {}))
        path = chip if chip.startswith("/") else f"/dev/{chip}"
        try:
            self._req = gpiod.request_lines(path, consumer=consumer,
                                            config={offset: settings})
        except OSError as exc:
            from .sysfs import kernel_error
            raise kernel_error(exc, f"{path} line {offset}") from None
        self.offset = offset

    def get(self) -> int:
        return 1 if self._req.get_value(self.offset) == self._Value.ACTIVE else 0

    def set(self, value: int) -> None:
        self._req.set_value(self.offset, self._Value.ACTIVE if value else self._Value.INACTIVE)

    def close(self) -> None:
        self._req.release()


@dataclass(frozen=True)
class LineSpec:
    """Where a line is: a gpiochip and offset (libgpiod) and/or a legacy sysfs number.

    Parameters
    ----------
    chip : str
        ``"gpiochip1"`` (libgpiod).
    offset : int
        Line offset on the chip.
    number : int
        Legacy sysfs GPIO number (``32 * bank + offset`` on the BeagleBone).
    """

    chip: str
    offset: int
    number: int


def open_line(spec: LineSpec, kind: str, root: str | os.PathLike[str], output: bool,
              initial: int = 0) -> Any:
    """Open a line with the implementation ``kind``: ``"gpiod"``, ``"sysfs"`` or ``"memory"``."""
    if kind == "gpiod":
        return GpiodLine(spec.chip, spec.offset, output, initial=initial)
    if kind == "sysfs":
        line = SysfsLine(root, spec.number, output)
        if output:
            line.set(initial)
        return line
    if kind == "memory":
        return MemoryLine(initial if output else 1)
    raise RuntimeConfigError(f"gpio must be 'gpiod', 'sysfs' or 'memory', got {kind!r}")
