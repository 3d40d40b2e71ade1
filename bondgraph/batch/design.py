"""What varies in a study: full-factorial grids and Monte Carlo samples over named quantities.

A :class:`Cases` value lists N cases; each case assigns numbers to some named quantities of a
system: parameters, initial states, or constant inputs. It does not know the system, so the same
design can be run on several models; names are resolved when :func:`~bondgraph.batch.sweep` runs.
Keys may be names or the model's own objects (:class:`~bondgraph.symbols.Parameter`,
:class:`~bondgraph.symbols.Input`, :class:`~bondgraph.symbols.StateVar`, sympy symbols).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np
import sympy

from .errors import SweepError

__all__ = ["Cases", "Distribution", "Normal", "Uniform", "LogNormal", "grid", "monte_carlo",
           "key_name"]


def key_name(key: Any) -> str:
    """The name of a varied quantity given as a name, a model object or a sympy symbol."""
    if isinstance(key, str) and key:
        return key
    if isinstance(key, sympy.Symbol):
        return key.name
    name = getattr(key, "name", None)
    if isinstance(name, str) and name and hasattr(key, "symbol"):
        return name
    raise SweepError(f"cannot vary {key!r}: give a parameter, state or input by name or by its "
                     "Parameter/StateVar/Input object")


def _finite_array(name: str, values: Any) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SweepError(f"{name!r}: values {values!r} are not numbers") from None
    if arr.size == 0:
        raise SweepError(f"{name!r}: no values given; give at least one")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise SweepError(f"{name!r}: value {arr[bad[0]]} at position {bad[0]} is not finite")
    return arr


@runtime_checkable
class Distribution(Protocol):
    """Anything that draws ``n`` samples from a numpy ``Generator``."""

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` independent samples [unit of the quantity]."""
        ...  # pragma: no cover


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise SweepError(msg)


@dataclass(frozen=True)
class Normal:
    """Normal distribution.

    Parameters
    ----------
    mean : float
        Mean [unit of the quantity].
    std : float
        Standard deviation, >= 0 [unit of the quantity].
    """

    mean: float
    std: float

    def __post_init__(self) -> None:
        _check(math.isfinite(self.mean) and math.isfinite(self.std) and self.std >= 0,
               f"Normal(mean={self.mean}, std={self.std}): mean must be finite and std a "
               "finite number >= 0")

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.normal(self.mean, self.std, n)


@dataclass(frozen=True)
class Uniform:
    """Uniform distribution on ``[low, high)``.

    Parameters
    ----------
    low, high : float
        Bounds, ``low < high`` [unit of the quantity].
    """

    low: float
    high: float

    def __post_init__(self) -> None:
        _check(math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high,
               f"Uniform(low={self.low}, high={self.high}): bounds must be finite with "
               "low < high")

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(self.low, self.high, n)


@dataclass(frozen=True)
class LogNormal:
    """Log-normal distribution, for positive quantities with a relative spread (R, L, J ...).

    Parameters
    ----------
    median : float
        Median, > 0 [unit of the quantity].
    sigma : float
        Standard deviation of ``log(value)``, >= 0 [1] (0.05 is about 5 % spread).
    """

    median: float
    sigma: float

    def __post_init__(self) -> None:
        _check(math.isfinite(self.median) and self.median > 0 and math.isfinite(self.sigma)
               and self.sigma >= 0, f"LogNormal(median={self.median}, sigma={self.sigma}): "
               "median must be > 0 and sigma a finite number >= 0")

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.lognormal(math.log(self.median), self.sigma, n)


@dataclass(frozen=True)
class Cases:
    """N cases of a study, laid out along named axes.

    Attributes
    ----------
    dims : tuple of str
        Case axes: the varied names for a grid, ``("sample",)`` for Monte Carlo.
    coords : mapping of str to ndarray
        Coordinate values along each axis [each axis in its quantity's unit].
    values : mapping of str to ndarray
        Per varied quantity, its value in each case, shape ``(N,)``, cases in C order over
        ``dims`` [each in its quantity's unit].
    """

    dims: tuple[str, ...]
    coords: Mapping[str, np.ndarray]
    values: Mapping[str, np.ndarray]
    shape: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        _check(set(self.coords) == set(self.dims),
               f"Cases: coords {sorted(self.coords)} do not match dims {list(self.dims)}")
        shape = tuple(len(self.coords[d]) for d in self.dims)
        object.__setattr__(self, "shape", shape)
        n = math.prod(shape)
        for k, v in self.values.items():
            _check(np.shape(v) == (n,), f"Cases: {k!r} has {np.size(v)} values for {n} cases")

    @property
    def size(self) -> int:
        """Number of cases N."""
        return math.prod(self.shape)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the varied quantities."""
        return tuple(self.values)

    def case(self, i: int) -> dict[str, float]:
        """The assignments of case ``i`` (flat index) as ``{name: value}``."""
        return {k: float(v[i]) for k, v in self.values.items()}


def grid(axes: Mapping[Any, Any]) -> Cases:
    """Full-factorial grid: every combination of the given values.

    Parameters
    ----------
    axes : mapping
        Varied quantity (name or model object) -> 1-D values [unit of the quantity].
        Each becomes one case axis, in the given order.

    Returns
    -------
    Cases
        ``prod(len(values))`` cases on axes named after the quantities.

    Examples
    --------
    >>> cases = grid({"R1.R": [1e3, 2e3, 4e3], "C1.C": [1e-6, 2e-6]})
    >>> cases.dims, cases.shape
    (('R1.R', 'C1.C'), (3, 2))
    """
    if not axes:
        raise SweepError("grid: give at least one quantity to vary, e.g. grid({'R1.R': [1, 2]})")
    coords: dict[str, np.ndarray] = {}
    for k, v in axes.items():
        name = key_name(k)
        if name in coords:
            raise SweepError(f"grid: {name!r} is given twice")
        coords[name] = _finite_array(name, v)
    mesh = np.meshgrid(*coords.values(), indexing="ij")
    values = {n: m.reshape(-1).copy() for n, m in zip(coords, mesh)}
    return Cases(tuple(coords), coords, values)


def monte_carlo(distributions: Mapping[Any, Any], n: int,
                seed: int | np.random.Generator | None = None) -> Cases:
    """Monte Carlo design: ``n`` independent draws of each quantity.

    Parameters
    ----------
    distributions : mapping
        Varied quantity (name or model object) -> a :class:`Distribution` (:class:`Normal`,
        :class:`Uniform`, :class:`LogNormal`), a frozen ``scipy.stats`` distribution, or an
        array of ``n`` given samples [unit of the quantity].
    n : int
        Number of samples (>= 1).
    seed : int or numpy.random.Generator, optional
        Seed for reproducible draws; quantities are drawn in the given order.

    Returns
    -------
    Cases
        ``n`` cases on the axis ``"sample"``.

    Examples
    --------
    >>> mc = monte_carlo({"R1.R": LogNormal(1e3, 0.05), "C1.v": Uniform(0.0, 1.0)}, 100, seed=1)
    >>> mc.shape, sorted(mc.values)
    ((100,), ['C1.v', 'R1.R'])
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise SweepError(f"monte_carlo: n must be a positive integer, got {n!r}")
    n = int(n)
    if not distributions:
        raise SweepError("monte_carlo: give at least one quantity, e.g. "
                         "{'R1.R': Normal(1e3, 10)}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    values: dict[str, np.ndarray] = {}
    for k, d in distributions.items():
        name = key_name(k)
        if name in values:
            raise SweepError(f"monte_carlo: {name!r} is given twice")
        if isinstance(d, Distribution):
            draw = d.sample(rng, n)
        elif hasattr(d, "rvs"):  # a frozen scipy.stats distribution
            draw = d.rvs(size=n, random_state=rng)
        else:
            draw = d
        arr = _finite_array(name, draw)
        if arr.shape != (n,):
            raise SweepError(f"monte_carlo: {name!r} has {arr.size} samples, expected n={n}")
        values[name] = arr
    return Cases(("sample",), {"sample": np.arange(n)}, values)
