"""Batch studies over any :class:`~bondgraph.odesystem.ODESystem`: parameter grids and Monte
Carlo, run vectorised, on a local process pool, or on any ``concurrent.futures.Executor``.

Examples
--------
>>> from bondgraph.batch import grid, sweep, FixedStep               # doctest: +SKIP
>>> res = sweep(rc, grid({"R1.R": [1e3, 2e3, 4e3]}), (0.0, 5e-3),      # doctest: +SKIP
...             inputs={"V": 1.0}, integrator=FixedStep(1e-5))
>>> res.final("C1.v").sel({"R1.R": 2e3}).data                          # doctest: +SKIP
"""

from .design import Cases, Distribution, LogNormal, Normal, Uniform, grid, monte_carlo
from .errors import SweepError
from .kernels import Adaptive, FixedStep
from .labeled import NamedArray
from .sweep import SweepResult, sweep

__all__ = ["Adaptive", "Cases", "Distribution", "FixedStep", "LogNormal", "NamedArray", "Normal",
           "SweepError", "SweepResult", "Uniform", "grid", "monte_carlo", "sweep"]
