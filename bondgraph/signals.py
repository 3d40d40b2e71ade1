"""Input signals for simulation: constants, functions of time and sampled arrays."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .errors import BondGraphError, InputError, SimulationError

__all__ = ["Signal", "Constant", "TimeFunction", "Sampled", "as_signal"]


class Signal:
    """An input signal ``u(t)``. ``breakpoints`` lists the instants where it jumps."""

    breakpoints: np.ndarray = np.zeros(0)

    def __call__(self, t: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def value_on(self, t0: float, t1: float) -> float | None:
        """The constant value on ``[t0, t1)`` if the signal is constant there, else ``None``."""
        return None


@dataclass(frozen=True)
class Constant(Signal):
    """A constant input."""

    value: float

    def __call__(self, t: float) -> float:
        return self.value

    def value_on(self, t0: float, t1: float) -> float:
        return self.value


@dataclass(frozen=True)
class TimeFunction(Signal):
    """An input given as a Python function of time ``fn(t) -> float``.

    Parameters
    ----------
    fn : callable
        ``fn(t) -> float``, ``t`` in [s].
    name : str
        Signal name, for error messages.
    breakpoints : array_like, optional
        Instants [s] where ``fn`` jumps or has a corner (a step, a ramp's end, a piecewise
        law's pieces): ``simulate`` restarts the solver there, so it never steps over them.

    Raises
    ------
    InputError
        When ``fn`` returns something that is not a finite number (NaN, inf, text).
    SimulationError
        When ``fn`` raises: the original exception is chained (``__cause__``).

    Examples
    --------
    >>> step = TimeFunction(lambda t: 1.0 if t >= 0.5 else 0.0, "V", breakpoints=[0.5])
    >>> step(0.4), step(0.6), step.breakpoints.tolist()
    (0.0, 1.0, [0.5])
    """

    fn: Callable[[float], float]
    name: str = "u"
    breakpoints: Any = ()

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise InputError(f"input {self.name!r}: fn must be a function of time, got "
                             f"{self.fn!r}")
        b = np.asarray(self.breakpoints, dtype=float).reshape(-1)
        if not np.all(np.isfinite(b)):
            raise InputError(f"input {self.name!r}: breakpoints must be finite times [s]")
        object.__setattr__(self, "breakpoints", np.unique(b))

    def __call__(self, t: float) -> float:
        try:
            v = self.fn(t)
        except BondGraphError:
            raise
        except Exception as exc:
            raise SimulationError(f"input {self.name!r}: the input function raised "
                                  f"{type(exc).__name__} at t={t}: {exc}") from exc
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise InputError(f"input {self.name!r}: the function returned {v!r} at t={t}, "
                             "not a number") from None
        if not math.isfinite(x):
            raise InputError(f"input {self.name!r}: the function returned {x} at t={t}, not a "
                             "finite number; check the function near that time")
        return x


@dataclass(frozen=True)
class Sampled(Signal):
    """A sampled input: ``values[k]`` holds on ``[times[k], times[k+1])`` (zero-order hold),
    or is interpolated linearly when ``hold="linear"``. Either way every sample instant is a
    breakpoint (a jump or a corner) at which ``simulate`` restarts the solver.

    Parameters
    ----------
    times : array_like
        Strictly increasing sample instants [s].
    values : array_like
        Sample values, same length [the input's unit].
    hold : {"zoh", "linear"}
        Piecewise-constant (the default, as a digital controller's output) or linear.
    name : str
        Signal name, for error messages.
    """

    times: Any
    values: Any
    hold: str = "zoh"
    name: str = "u"
    _t: np.ndarray = field(init=False, repr=False)
    _v: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float).reshape(-1)
        v = np.asarray(self.values, dtype=float).reshape(-1)
        if t.shape != v.shape or t.size == 0:
            raise InputError(f"input {self.name!r}: {t.size} times but {v.size} values")
        if not np.all(np.isfinite(t)) or not np.all(np.isfinite(v)):
            k = int(np.flatnonzero(~(np.isfinite(t) & np.isfinite(v)))[0])
            raise InputError(f"input {self.name!r}: sample {k} is not finite (t={t[k]}, "
                             f"value={v[k]})")
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
            raise InputError(f"input {self.name!r}: times must increase strictly; sample {k} "
                             f"(t={t[k]}) is not after t={t[k - 1]}")
        if self.hold not in ("zoh", "linear"):
            raise InputError(f"input {self.name!r}: hold must be 'zoh' or 'linear'")
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_v", v)
        # a zero-order hold jumps at every sample, a linear hold has a corner there: both are
        # breakpoints the solver must not step over
        object.__setattr__(self, "breakpoints", t)

    def __call__(self, t: float) -> float:
        if self.hold == "linear":
            return float(np.interp(t, self._t, self._v))
        k = int(np.searchsorted(self._t, t, side="right")) - 1
        return float(self._v[max(k, 0)])

    def value_on(self, t0: float, t1: float) -> float | None:
        if self.hold == "linear":
            return None
        k0 = int(np.searchsorted(self._t, t0, side="right")) - 1
        k1 = int(np.searchsorted(self._t, t1, side="left")) - 1
        return float(self._v[max(k0, 0)]) if k0 == k1 or (k1 < 0) else None


def as_signal(value: Any, name: str) -> Signal:
    """Turn a constant, a callable of time or a :class:`Signal` into a :class:`Signal`."""
    if isinstance(value, Signal):
        return value
    if callable(value):
        return TimeFunction(value, name)
    if isinstance(value, tuple) and len(value) == 2:
        return Sampled(value[0], value[1], name=name)
    if isinstance(value, (str, bytes)):
        raise InputError(f"input {name!r}: got the string {value!r}; give a number, a function "
                         "of time or a Sampled signal (text never becomes a value)")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"input {name!r}: {value!r} is neither a number, a function of time, "
                         "nor a Sampled signal") from None
    if not np.isfinite(v):
        raise InputError(f"input {name!r}: value {v} is not finite")
    return Constant(v)
