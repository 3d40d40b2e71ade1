"""Reference trajectories of the carriage position: frozen values callable as ``r(t)``.

Every reference is an immutable value; ``r(t)`` takes a time [s] (a float gives a float) or an
array of times (an array comes back), and returns the reference position [m]. The smooth ones
also give their ``velocity(t)`` [m/s] and ``acceleration(t)`` [m/s^2] analytically.
:func:`stages.sim.run_closed_loop` evaluates a :class:`Reference` once on the whole tick grid.

* :class:`Step`: ``initial`` before ``t0``, ``initial + amplitude`` from ``t0``;
* :class:`Sine`: ``offset + amplitude sin(2 pi f (t - t0) + phase)`` from ``t0``;
* :class:`Chirp`: a linear sine sweep from ``f0`` to ``f1`` over ``duration`` (the paper's
  Fig. 4: 0.5 -> 2 Hz in 25 s), instantaneous frequency ``f0 + (f1 - f0) t / T``, then ``f1``;
* :class:`Trapezoid`: a point-to-point move of ``distance`` with the velocity limited to
  ``v_max`` and the acceleration to ``a_max`` (a triangular profile when the move is too short
  to reach ``v_max``).

Examples
--------
>>> r = Trapezoid(distance=2e-3, v_max=4e-3, a_max=0.02)
>>> round(r.duration, 3), float(r(10.0))
(0.7, 0.002)
>>> Sine(amplitude=1e-3, frequency=0.5)(0.5)
0.001
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import StageSignalError

__all__ = ["Reference", "Step", "Sine", "Chirp", "Trapezoid"]


def _out(t: Any, y: np.ndarray) -> Any:
    return float(y) if np.ndim(t) == 0 else y


def _finite(owner: str, role: str, v: Any, unit: str, *, positive: bool = False) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise StageSignalError(f"{owner}: {role} must be a number [{unit}], got {v!r}") from None
    if not math.isfinite(x) or (positive and not x > 0):
        raise StageSignalError(f"{owner}: {role} must be a {'positive' if positive else 'finite'} "
                               f"number [{unit}], got {v!r}")
    return x


class Reference:
    """Base of the references: ``r(t)`` [m] on floats or arrays; ``velocity``/``acceleration``."""

    def __call__(self, t: Any) -> Any:
        raise NotImplementedError

    def velocity(self, t: Any) -> Any:
        """The reference velocity [m/s]."""
        raise NotImplementedError

    def acceleration(self, t: Any) -> Any:
        """The reference acceleration [m/s^2]."""
        raise NotImplementedError


@dataclass(frozen=True)
class Step(Reference):
    """A position step of ``amplitude`` [m] at ``t0`` [s] from ``initial`` [m].

    Examples
    --------
    >>> s = Step(amplitude=1e-3, t0=0.1)
    >>> s(0.05), s(0.1), s.velocity(0.2)
    (0.0, 0.001, 0.0)
    """

    amplitude: float
    t0: float = 0.0
    initial: float = 0.0

    def __post_init__(self) -> None:
        for role in ("amplitude", "t0", "initial"):
            _finite("Step", role, getattr(self, role), "s" if role == "t0" else "m")

    def __call__(self, t: Any) -> Any:
        ta = np.asarray(t, dtype=float)
        return _out(t, np.where(ta >= self.t0 - 1e-12, self.initial + self.amplitude,
                                self.initial) + 0.0 * ta)

    def velocity(self, t: Any) -> Any:
        return _out(t, np.zeros(np.shape(t)))

    def acceleration(self, t: Any) -> Any:
        return _out(t, np.zeros(np.shape(t)))


@dataclass(frozen=True)
class Sine(Reference):
    """``offset + amplitude * sin(2 pi frequency (t - t0) + phase)`` for ``t >= t0`` (``offset
    + amplitude sin(phase)`` before).

    Parameters
    ----------
    amplitude : float
        [m].
    frequency : float
        [Hz] (> 0).
    phase : float
        [rad].
    offset : float
        [m].
    t0 : float
        Start [s].

    Examples
    --------
    >>> s = Sine(amplitude=2e-3, frequency=1.0)
    >>> round(s(0.25), 12), round(s.velocity(0.0), 9)
    (0.002, 0.012566371)
    """

    amplitude: float
    frequency: float
    phase: float = 0.0
    offset: float = 0.0
    t0: float = 0.0

    def __post_init__(self) -> None:
        _finite("Sine", "amplitude", self.amplitude, "m")
        _finite("Sine", "frequency", self.frequency, "Hz", positive=True)
        _finite("Sine", "phase", self.phase, "rad")
        _finite("Sine", "offset", self.offset, "m")
        _finite("Sine", "t0", self.t0, "s")

    def _tau(self, t: Any) -> np.ndarray:
        return np.maximum(np.asarray(t, dtype=float) - self.t0, 0.0)

    def __call__(self, t: Any) -> Any:
        w = 2 * math.pi * self.frequency
        return _out(t, self.offset + self.amplitude * np.sin(w * self._tau(t) + self.phase))

    def velocity(self, t: Any) -> Any:
        w = 2 * math.pi * self.frequency
        on = (np.asarray(t, dtype=float) >= self.t0).astype(float)
        return _out(t, on * self.amplitude * w * np.cos(w * self._tau(t) + self.phase))

    def acceleration(self, t: Any) -> Any:
        w = 2 * math.pi * self.frequency
        on = (np.asarray(t, dtype=float) >= self.t0).astype(float)
        return _out(t, -on * self.amplitude * w * w * np.sin(w * self._tau(t) + self.phase))


@dataclass(frozen=True)
class Chirp(Reference):
    """A linear sine sweep: ``amplitude sin(phi(t))``, ``phi = 2 pi (f0 t + (f1 - f0) t^2 /
    (2 T))`` for ``0 <= t <= T``, then at ``f1`` (phase continuous); 0 before ``t = 0``.

    Parameters
    ----------
    amplitude : float
        [m].
    f0, f1 : float
        Start and end frequencies [Hz] (> 0; the paper: 0.5 and 2).
    duration : float
        Sweep time ``T`` [s] (the paper: 25).

    Examples
    --------
    >>> c = Chirp(amplitude=1e-3)
    >>> c.frequency(0.0), c.frequency(12.5), c.frequency(30.0)
    (0.5, 1.25, 2.0)
    """

    amplitude: float
    f0: float = 0.5
    f1: float = 2.0
    duration: float = 25.0

    def __post_init__(self) -> None:
        _finite("Chirp", "amplitude", self.amplitude, "m")
        _finite("Chirp", "f0", self.f0, "Hz", positive=True)
        _finite("Chirp", "f1", self.f1, "Hz", positive=True)
        _finite("Chirp", "duration", self.duration, "s", positive=True)

    def frequency(self, t: Any) -> Any:
        """Instantaneous frequency [Hz]."""
        ta = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        return _out(t, self.f0 + (self.f1 - self.f0) * ta / self.duration)

    def _phase(self, t: Any) -> np.ndarray:
        ta = np.maximum(np.asarray(t, dtype=float), 0.0)
        T, k = self.duration, (self.f1 - self.f0) / self.duration
        tin = np.minimum(ta, T)
        return 2 * math.pi * (self.f0 * tin + 0.5 * k * tin ** 2 + self.f1 * (ta - tin))

    def __call__(self, t: Any) -> Any:
        on = np.asarray(t, dtype=float) >= 0
        return _out(t, on * self.amplitude * np.sin(self._phase(t)))

    def velocity(self, t: Any) -> Any:
        on = np.asarray(t, dtype=float) >= 0
        w = 2 * math.pi * np.asarray(self.frequency(t), dtype=float)
        return _out(t, on * self.amplitude * w * np.cos(self._phase(t)))

    def acceleration(self, t: Any) -> Any:
        ta = np.asarray(t, dtype=float)
        w = 2 * math.pi * np.asarray(self.frequency(t), dtype=float)
        dw = np.where((ta >= 0) & (ta <= self.duration),
                      2 * math.pi * (self.f1 - self.f0) / self.duration, 0.0)
        ph = self._phase(t)
        return _out(t, (ta >= 0) * self.amplitude * (dw * np.cos(ph) - w * w * np.sin(ph)))


@dataclass(frozen=True)
class Trapezoid(Reference):
    """A point-to-point move with limited velocity and acceleration (trapezoidal velocity).

    From ``start`` at ``t0`` the carriage accelerates at ``a_max`` to ``v_max``, cruises and
    decelerates at ``a_max`` to stop at ``start + distance``. If ``|distance| < v_max^2 /
    a_max`` the cruise vanishes and the peak velocity is ``sqrt(|distance| a_max)``
    (triangular profile). Times: ``t_acc = v_peak / a_max``, ``t_cruise = |distance| / v_peak -
    t_acc``, total ``2 t_acc + t_cruise``.

    Parameters
    ----------
    distance : float
        Signed move [m].
    v_max : float
        Velocity limit [m/s] (> 0).
    a_max : float
        Acceleration limit [m/s^2] (> 0).
    start : float
        Initial position [m].
    t0 : float
        Start of the move [s].

    Examples
    --------
    >>> r = Trapezoid(distance=-1e-3, v_max=2e-3, a_max=0.01)
    >>> r.v_peak, round(r.t_acc, 3), round(r.t_cruise, 3)
    (0.002, 0.2, 0.3)
    """

    distance: float
    v_max: float
    a_max: float
    start: float = 0.0
    t0: float = 0.0

    def __post_init__(self) -> None:
        _finite("Trapezoid", "distance", self.distance, "m")
        _finite("Trapezoid", "v_max", self.v_max, "m/s", positive=True)
        _finite("Trapezoid", "a_max", self.a_max, "m/s^2", positive=True)
        _finite("Trapezoid", "start", self.start, "m")
        _finite("Trapezoid", "t0", self.t0, "s")

    @property
    def v_peak(self) -> float:
        """Peak speed [m/s]: ``v_max``, or ``sqrt(|distance| a_max)`` for a short move."""
        return min(self.v_max, math.sqrt(abs(self.distance) * self.a_max))

    @property
    def t_acc(self) -> float:
        """Duration of the acceleration (and of the deceleration) [s]."""
        return self.v_peak / self.a_max

    @property
    def t_cruise(self) -> float:
        """Duration of the constant-velocity phase [s]."""
        vp = self.v_peak
        return 0.0 if vp == 0 else max(abs(self.distance) / vp - self.t_acc, 0.0)

    @property
    def duration(self) -> float:
        """Length of the move [s]."""
        return 2 * self.t_acc + self.t_cruise

    def _parts(self, t: Any) -> tuple[np.ndarray, float, float, float, float, float]:
        tau = np.asarray(t, dtype=float) - self.t0
        return (tau, math.copysign(1.0, self.distance), self.v_peak, self.a_max, self.t_acc,
                self.t_cruise)

    def __call__(self, t: Any) -> Any:
        tau, sgn, vp, a, ta, tc = self._parts(t)
        t1, t2, tend = ta, ta + tc, 2 * ta + tc
        s_acc = 0.5 * a * np.clip(tau, 0, t1) ** 2
        s_cru = vp * np.clip(tau - t1, 0, tc)
        td = np.clip(tau - t2, 0, ta)
        s_dec = vp * td - 0.5 * a * td ** 2
        s = np.where(tau >= tend, abs(self.distance), s_acc + s_cru + s_dec)
        return _out(t, self.start + sgn * s)

    def velocity(self, t: Any) -> Any:
        tau, sgn, vp, a, ta, tc = self._parts(t)
        v = np.where(tau < 0, 0.0, np.where(tau < ta, a * tau, np.where(
            tau < ta + tc, vp, np.maximum(vp - a * (tau - ta - tc), 0.0))))
        return _out(t, sgn * v)

    def acceleration(self, t: Any) -> Any:
        tau, sgn, vp, a, ta, tc = self._parts(t)
        acc = np.where((tau >= 0) & (tau < ta), a, np.where(
            (tau >= ta + tc) & (tau < 2 * ta + tc), -a, 0.0))
        return _out(t, sgn * acc)
