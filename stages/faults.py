"""Faults that appear during a run: immutable values the closed loop consults every tick.

Each fault is a frozen value with an onset ``t_on`` [s] (and, where it makes sense, an end
``t_off`` [s], default never) and answers a few questions per control tick. The defaults of
:class:`Fault` answer "no effect", so a fault overrides only what its physics touches:

==========================  ==============================================================
``voltage(t, v, v_supply)``  the voltage the H-bridge applies [V] for a command ``v`` [V]
                             (the bridge itself saturates at ``+-v_supply``)
``counts(t, counts)``        the counter value the controller reads for the true counts
``counter_frozen(t)``        True while the counter is stuck (the previous reading repeats)
``driver_fault(t)``          True while the driver's fault pin is active
``load(t)``                  extra load force on the carriage [N] (opposing positive motion)
``friction_scale(t)``        factor on every friction level and viscous coefficient [-]
``wall``                     a :class:`~stages.obstruction.Wall` that appears in the way
==========================  ==============================================================

A :class:`FaultSet` combines several faults and answers the same questions (voltages and counts
are passed through every fault in order, loads add, friction factors multiply, the driver fault
is any one's); :meth:`FaultSet.read_counts` applies the stuck counter last, so a frozen counter
repeats exactly its previous reading. :func:`stages.sim.run_closed_loop` and the runtime's
simulated backend call these once per tick; the wall and the friction change act on the plant's
parameters, which the runner swaps without recompiling.

Times are compared with a tolerance of 1 ns (:data:`TIME_TOL`), so a fault at ``t_on = 0.5``
is active at the tick ``500 * 1e-3`` whatever the rounding of the tick times.

Examples
--------
>>> faults = FaultSet((SupplySag(volts=12.0, t_on=1.0), LostCounts(offset=-40, t_on=2.0)))
>>> faults.voltage(0.5, 20.0, 24.0), faults.voltage(1.5, 20.0, 24.0)
(20.0, 12.0)
>>> faults.read_counts(2.5, 1000, 999)
960
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

from .errors import StageParameterError
from .obstruction import Wall

__all__ = ["TIME_TOL", "Fault", "SupplySag", "BridgeDirectionFailure", "DriverFault",
           "LostCounts", "EncoderSpike", "EncoderStuck", "LoadStep", "FrictionIncrease",
           "WallFault", "FaultSet", "as_fault_set"]

#: Tolerance of the time comparisons [s]: tick times within 1 ns of an onset count as at it.
TIME_TOL = 1e-9


def _num(owner: str, role: str, v: object, unit: str, *, positive: bool = False,
         nonneg: bool = False, finite: bool = True) -> float:
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise StageParameterError(f"{owner}: {role} must be a number [{unit}], got {v!r}") from None
    if math.isnan(x) or (finite and not math.isfinite(x)):
        raise StageParameterError(f"{owner}: {role} must be a finite number [{unit}], got {v!r}")
    if positive and not x > 0:
        raise StageParameterError(f"{owner}: {role} must be > 0 [{unit}], got {v!r}")
    if nonneg and not x >= 0:
        raise StageParameterError(f"{owner}: {role} must be >= 0 [{unit}], got {v!r}")
    return x


def _int(owner: str, role: str, v: object) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise StageParameterError(f"{owner}: {role} must be an integer number of counts, got "
                                  f"{v!r}")
    return v


@dataclass(frozen=True)
class Fault:
    """Base of the faults: active on ``[t_on, t_off)``; every answer defaults to "no effect".

    Parameters
    ----------
    t_on : float
        Onset [s].
    t_off : float
        End [s] (default ``inf``: the fault stays).
    """

    t_on: float = 0.0
    t_off: float = math.inf

    def __post_init__(self) -> None:
        name = type(self).__name__
        on = _num(name, "t_on", self.t_on, "s")
        off = _num(name, "t_off", self.t_off, "s", finite=False)
        if not off > on:
            raise StageParameterError(f"{name}: t_off = {self.t_off} s must be after t_on = "
                                      f"{self.t_on} s")

    def active(self, t: float) -> bool:
        """True while the fault is present at time ``t`` [s]."""
        return self.t_on - TIME_TOL <= t < self.t_off - TIME_TOL

    def voltage(self, t: float, v: float, v_supply: float) -> float:
        """The voltage the bridge applies [V] for the command ``v`` [V] (supply ``v_supply``)."""
        return v

    def counts(self, t: float, counts: int) -> int:
        """The counter value read at ``t`` for the true counts."""
        return counts

    def counter_frozen(self, t: float) -> bool:
        """True while the counter is stuck at its previous reading."""
        return False

    def driver_fault(self, t: float) -> bool:
        """True while the driver's fault pin is active."""
        return False

    def load(self, t: float) -> float:
        """Extra load force [N], opposing positive motion."""
        return 0.0

    def friction_scale(self, t: float) -> float:
        """Factor on the friction levels and viscous coefficients [-]."""
        return 1.0


@dataclass(frozen=True)
class SupplySag(Fault):
    """The supply voltage drops to ``volts`` on ``[t_on, t_off)``.

    Physics: the H-bridge can apply at most its supply, so it saturates at the sagged voltage:
    ``v_applied = clip(v, -volts, volts)`` (a sag to 20, 18 or 12 V from the nominal 24 V). The
    controller does not know: it keeps commanding up to its own ``v_max``.

    Parameters
    ----------
    volts : float
        Sagged supply voltage [V] (> 0).

    Examples
    --------
    >>> sag = SupplySag(volts=18.0, t_on=1.0, t_off=2.0)
    >>> sag.voltage(1.5, 24.0, 24.0), sag.voltage(1.5, -20.0, 24.0), sag.voltage(2.5, 24.0, 24.0)
    (18.0, -18.0, 24.0)
    """

    volts: float = 24.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _num("SupplySag", "volts", self.volts, "V", positive=True)

    def voltage(self, t: float, v: float, v_supply: float) -> float:
        if not self.active(t):
            return v
        lim = min(self.volts, v_supply)
        return lim if v > lim else (-lim if v < -lim else v)


@dataclass(frozen=True)
class BridgeDirectionFailure(Fault):
    """One H-bridge direction fails: commands of sign ``direction`` give 0 V.

    Physics: one diagonal pair of switches no longer conducts (an open gate driver or a blown
    MOSFET), so the bridge can still drive the other direction but applies 0 V (the motor
    terminals shorted through the body diodes' freewheeling path is neglected) for commands of
    the failed sign.

    Parameters
    ----------
    direction : int
        +1: positive commands fail; -1: negative commands fail.

    Examples
    --------
    >>> f = BridgeDirectionFailure(direction=1, t_on=0.1)
    >>> f.voltage(0.2, 5.0, 24.0), f.voltage(0.2, -5.0, 24.0), f.voltage(0.0, 5.0, 24.0)
    (0.0, -5.0, 5.0)
    """

    direction: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.direction not in (1, -1) or isinstance(self.direction, bool):
            raise StageParameterError(f"BridgeDirectionFailure: direction must be +1 (positive "
                                      f"commands fail) or -1, got {self.direction!r}")

    def voltage(self, t: float, v: float, v_supply: float) -> float:
        if self.active(t) and v * self.direction > 0:
            return 0.0
        return v


@dataclass(frozen=True)
class DriverFault(Fault):
    """The driver disables the bridge (over-current, over-temperature, under-voltage lock-out).

    Physics: all switches open, the bridge applies 0 V whatever the command, and the driver's
    fault pin reads active (:meth:`driver_fault`), which the runtime's safety layer watches.

    Examples
    --------
    >>> f = DriverFault(t_on=0.3)
    >>> f.voltage(0.4, 24.0, 24.0), f.driver_fault(0.4), f.driver_fault(0.2)
    (0.0, True, False)
    """

    def voltage(self, t: float, v: float, v_supply: float) -> float:
        return 0.0 if self.active(t) else v

    def driver_fault(self, t: float) -> bool:
        return self.active(t)


@dataclass(frozen=True)
class LostCounts(Fault):
    """The counter loses ``counts`` counts at ``t_on`` (a missed edge burst, noise on A/B).

    Physics: the decoder missed (or double-counted) edges once; from then on the reading is
    offset by a constant ``offset`` (negative: counts lost while moving positively) until the
    stage is homed again (``t_off``).

    Parameters
    ----------
    offset : int
        The offset added to the reading [counts].

    Examples
    --------
    >>> f = LostCounts(offset=-25, t_on=1.0)
    >>> f.counts(0.9, 1000), f.counts(1.0, 1000), f.counts(9.0, 5000)
    (1000, 975, 4975)
    """

    offset: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        _int("LostCounts", "offset", self.offset)

    def counts(self, t: float, counts: int) -> int:
        return counts + self.offset if self.active(t) else counts


@dataclass(frozen=True)
class EncoderSpike(Fault):
    """A spike of ``jump`` counts for ``ticks`` control ticks from ``t_on`` (EMI on the bus).

    Physics: a glitch corrupts the counter read (not the counter): the reading jumps by
    ``jump`` counts for ``ticks`` samples of period ``dt`` [s] and then is correct again.
    ``t_off`` is ``t_on + ticks * dt``.

    Parameters
    ----------
    jump : int
        Size of the spike [counts].
    ticks : int
        Its length in control ticks (default 1).
    dt : float
        The control period [s] (default 1e-3: 1 kHz).

    Examples
    --------
    >>> f = EncoderSpike.at(0.5, jump=800)
    >>> f.counts(0.499, 10), f.counts(0.5, 10), f.counts(0.501, 10)
    (10, 810, 10)
    """

    jump: int = 0

    @classmethod
    def at(cls, t_on: float, *, jump: int, ticks: int = 1, dt: float = 1e-3) -> "EncoderSpike":
        """A spike of ``jump`` counts for ``ticks`` ticks of ``dt`` [s] from ``t_on`` [s]."""
        if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 1:
            raise StageParameterError(f"EncoderSpike: ticks must be a positive integer, got "
                                      f"{ticks!r}")
        step = _num("EncoderSpike", "dt", dt, "s", positive=True)
        t0 = _num("EncoderSpike", "t_on", t_on, "s")
        return cls(t_on=t0, t_off=t0 + ticks * step, jump=jump)

    def __post_init__(self) -> None:
        super().__post_init__()
        _int("EncoderSpike", "jump", self.jump)

    def counts(self, t: float, counts: int) -> int:
        return counts + self.jump if self.active(t) else counts


@dataclass(frozen=True)
class EncoderStuck(Fault):
    """The counter freezes on ``[t_on, t_off)`` (a broken cable, a hung decoder).

    Physics: the reading repeats the last value read before ``t_on`` while the carriage keeps
    moving; :meth:`counter_frozen` is True and :meth:`FaultSet.read_counts` returns the previous
    reading.

    Examples
    --------
    >>> FaultSet((EncoderStuck(t_on=1.0),)).read_counts(1.2, 5000, 4321)
    4321
    """

    def counter_frozen(self, t: float) -> bool:
        return self.active(t)


@dataclass(frozen=True)
class LoadStep(Fault):
    """A load force ``force`` [N] on the carriage from ``t_on`` (a part dropped on it, a cable
    snagging), opposing positive motion as the paper's ``P`` in Eq. (4).

    Examples
    --------
    >>> LoadStep(force=50.0, t_on=1.0).load(1.5)
    50.0
    """

    force: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _num("LoadStep", "force", self.force, "N")

    def load(self, t: float) -> float:
        return float(self.force) if self.active(t) else 0.0


@dataclass(frozen=True)
class FrictionIncrease(Fault):
    """The carriage friction grows by the factor ``scale`` (lost lubrication, debris, wear).

    Physics: every friction level and viscous coefficient of both directions (``Fc``, ``Fs``,
    ``b``) is multiplied by ``friction_scale(t)``: 1 before ``t_on``, then a linear drift over
    ``ramp`` seconds to ``scale`` (``ramp = 0``: a sudden change, as
    :class:`~stages.obstruction.FrictionChange`), ``scale`` until ``t_off``, then 1 again. The
    runner applies the factor to the plant's parameters, updating them whenever it has moved by
    more than its resolution (a slow drift is a fine staircase).

    Parameters
    ----------
    scale : float
        Final factor [-] (> 0; 1.5 = 50 % more friction).
    ramp : float
        Duration of the drift [s] (>= 0; 0 = sudden).

    Examples
    --------
    >>> f = FrictionIncrease(scale=1.5, t_on=1.0, ramp=2.0)
    >>> f.friction_scale(0.5), f.friction_scale(2.0), f.friction_scale(5.0)
    (1.0, 1.25, 1.5)
    """

    scale: float = 1.0
    ramp: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _num("FrictionIncrease", "scale", self.scale, "1", positive=True)
        _num("FrictionIncrease", "ramp", self.ramp, "s", nonneg=True)

    def friction_scale(self, t: float) -> float:
        if not self.active(t):
            return 1.0
        if self.ramp <= 0:
            return float(self.scale)
        frac = min(max((t - self.t_on) / self.ramp, 0.0), 1.0)
        return 1.0 + (float(self.scale) - 1.0) * frac


@dataclass(frozen=True)
class WallFault(Fault):
    """A wall appears in the carriage's way at ``wall.t_on`` and is removed at ``wall.t_off``.

    Physics: :class:`~stages.obstruction.Wall` (a stiff one-sided spring-damper contact). A wall
    with a fixed ``position`` is used as it is; a wall given with a ``gap`` instead is placed at
    the carriage's position at ``t_on`` plus ``side * gap`` (:meth:`Wall.placed`), which the
    runner does at the first tick at or after ``t_on``. The onset and end are the wall's.

    Parameters
    ----------
    wall : Wall
        The wall (its ``t_on`` / ``t_off`` are this fault's).

    Examples
    --------
    >>> f = WallFault(Wall(gap=0.1e-3, t_on=3.3, t_off=4.3))
    >>> f.t_on, f.wall.placed(1.0e-3).position
    (3.3, 0.0011)
    """

    wall: Wall = None  # type: ignore[assignment]

    def __init__(self, wall: Wall) -> None:
        if not isinstance(wall, Wall):
            raise StageParameterError(f"WallFault: wall must be a stages.obstruction.Wall, got "
                                      f"{wall!r}")
        object.__setattr__(self, "wall", wall)
        object.__setattr__(self, "t_on", float(wall.t_on))
        object.__setattr__(self, "t_off", float(wall.t_off))
        self.__post_init__()


@dataclass(frozen=True)
class FaultSet:
    """Several faults acting together (an empty set is a healthy stage).

    Parameters
    ----------
    faults : tuple of Fault
        In the order their voltages and counts are applied.

    Examples
    --------
    >>> fs = FaultSet((DriverFault(t_on=1.0), LoadStep(force=10.0, t_on=0.5)))
    >>> fs.driver_fault(1.2), fs.load(0.7), fs.voltage(0.7, 3.0, 24.0)
    (True, 10.0, 3.0)
    """

    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        fs = tuple(self.faults)
        for f in fs:
            if not isinstance(f, Fault):
                raise StageParameterError(f"FaultSet: every fault must be a stages.faults.Fault "
                                          f"(SupplySag, LostCounts, WallFault, ...), got {f!r}")
        walls = [f for f in fs if isinstance(f, WallFault)]
        if len(walls) > 1:
            raise StageParameterError(f"FaultSet: {len(walls)} walls given; the stage model has "
                                      "one wall contact, give at most one WallFault")
        object.__setattr__(self, "faults", fs)

    def __bool__(self) -> bool:
        return bool(self.faults)

    @property
    def wall(self) -> Wall | None:
        """The wall of the set's :class:`WallFault`, if any."""
        for f in self.faults:
            if isinstance(f, WallFault):
                return f.wall
        return None

    @property
    def changes_friction(self) -> bool:
        """True when a fault of the set changes the friction."""
        return any(type(f).friction_scale is not Fault.friction_scale for f in self.faults)

    def voltage(self, t: float, v: float, v_supply: float) -> float:
        """The applied voltage [V]: the command through every fault in order."""
        for f in self.faults:
            v = f.voltage(t, v, v_supply)
        return v

    def counts(self, t: float, counts: int) -> int:
        """The counts through every fault's offset or spike in order (no freezing)."""
        for f in self.faults:
            counts = f.counts(t, counts)
        return counts

    def counter_frozen(self, t: float) -> bool:
        """True while a fault freezes the counter."""
        return any(f.counter_frozen(t) for f in self.faults)

    def read_counts(self, t: float, counts: int, previous: int) -> int:
        """The counter reading at ``t``: ``previous`` while frozen, else :meth:`counts`."""
        if self.counter_frozen(t):
            return previous
        return self.counts(t, counts)

    def driver_fault(self, t: float) -> bool:
        """True while any driver fault pin is active."""
        return any(f.driver_fault(t) for f in self.faults)

    def load(self, t: float) -> float:
        """The sum of the extra load forces [N]."""
        return sum((f.load(t) for f in self.faults), 0.0)

    def friction_scale(self, t: float) -> float:
        """The product of the friction factors [-]."""
        s = 1.0
        for f in self.faults:
            s *= f.friction_scale(t)
        return s


def as_fault_set(faults: FaultSet | Fault | Iterable[Fault] | None) -> FaultSet:
    """A :class:`FaultSet` from ``None``, one fault, an iterable of faults or a set.

    Examples
    --------
    >>> len(as_fault_set(LoadStep(force=1.0)).faults), bool(as_fault_set(None))
    (1, False)
    """
    if faults is None:
        return FaultSet()
    if isinstance(faults, FaultSet):
        return faults
    if isinstance(faults, Fault):
        return FaultSet((faults,))
    try:
        items = tuple(faults)
    except TypeError:
        raise StageParameterError(f"faults must be a Fault, an iterable of faults or a FaultSet, "
                                  f"got {faults!r}") from None
    return FaultSet(items)
