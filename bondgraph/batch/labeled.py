"""A small array with named axes and coordinates (xarray-like, without requiring xarray)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .errors import SweepError

__all__ = ["NamedArray"]


@dataclass(frozen=True)
class NamedArray:
    """An n-d array whose axes have names and coordinate values.

    Attributes
    ----------
    dims : tuple of str
        Axis names, e.g. ``("R1.R", "signal", "time")``.
    coords : mapping of str to ndarray
        Coordinates along each axis (same length as the axis) [each axis in its quantity's unit].
    data : ndarray
        The values [the unit of the named quantity].

    Examples
    --------
    >>> a = NamedArray(("R", "time"), {"R": np.array([1.0, 2.0]), "time": np.array([0.0, 1.0])},
    ...                np.array([[0.0, 1.0], [0.0, 2.0]]))
    >>> float(a.sel({"R": 2.0, "time": 1.0}).data)
    2.0
    """

    dims: tuple[str, ...]
    coords: Mapping[str, np.ndarray]
    data: np.ndarray

    def __post_init__(self) -> None:
        if len(set(self.dims)) != len(self.dims):
            raise SweepError(f"NamedArray: repeated axis names in {self.dims}")
        if np.ndim(self.data) != len(self.dims):
            raise SweepError(f"NamedArray: data has {np.ndim(self.data)} axes but dims are "
                             f"{self.dims}")
        for d, n in zip(self.dims, np.shape(self.data)):
            c = self.coords.get(d)
            if c is None or len(c) != n:
                raise SweepError(f"NamedArray: axis {d!r} has length {n} but its coordinates "
                                 f"have {None if c is None else len(c)}")

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(np.shape(self.data))

    @property
    def sizes(self) -> dict[str, int]:
        """Axis name -> length."""
        return dict(zip(self.dims, self.shape))

    def _axis(self, dim: str) -> int:
        try:
            return self.dims.index(dim)
        except ValueError:
            raise SweepError(f"no axis {dim!r}; axes are {', '.join(map(repr, self.dims))}"
                             ) from None

    def _position(self, dim: str, value: Any) -> int:
        self._axis(dim)
        c = np.asarray(self.coords[dim])
        if c.dtype.kind in "fc" and not isinstance(value, str):
            hit = np.flatnonzero(np.isclose(c, float(value), rtol=1e-12, atol=0.0))
        else:
            hit = np.flatnonzero(c == value)
        if hit.size == 0:
            shown = ", ".join(map(repr, c[:10].tolist())) + (" ..." if c.size > 10 else "")
            raise SweepError(f"axis {dim!r} has no coordinate {value!r}; it has {shown}")
        return int(hit[0])

    def isel(self, indexers: Mapping[str, int] | None = None, **kw: int) -> "NamedArray":
        """Select by integer position; selected axes are dropped."""
        idx = {**(indexers or {}), **kw}
        sl: list[Any] = [slice(None)] * len(self.dims)
        for d, i in idx.items():
            sl[self._axis(d)] = int(i)
        keep = tuple(d for d in self.dims if d not in idx)
        return NamedArray(keep, {d: self.coords[d] for d in keep}, self.data[tuple(sl)])

    def sel(self, indexers: Mapping[str, Any] | None = None, **kw: Any) -> "NamedArray":
        """Select by coordinate value (floats match to 1e-12 relative); axes are dropped.

        Axis names with dots (``"R1.R"``) go in the mapping: ``a.sel({"R1.R": 1e3})``.
        """
        idx = {**(indexers or {}), **kw}
        return self.isel({d: self._position(d, v) for d, v in idx.items()})

    def to_xarray(self) -> Any:
        """An ``xarray.DataArray`` of the same data (needs xarray installed)."""
        try:
            import xarray
        except ImportError:
            raise SweepError("to_xarray needs xarray: pip install xarray") from None
        return xarray.DataArray(self.data, dims=self.dims,
                                coords={d: self.coords[d] for d in self.dims})
