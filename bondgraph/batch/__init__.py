"""Batch studies over any :class:`~bondgraph.odesystem.ODESystem`: parameter grids and Monte
Carlo, run vectorised, on a local process pool, or on any ``concurrent.futures.Executor``.

Examples
--------
The RC circuit charged for 5 ms at three resistances: ``1 - exp(-t / (R C))`` is 0.993, 0.918
and 0.713 for R C = 1, 2 and 4 ms:

>>> from bondgraph.batch import grid, sweep, FixedStep
>>> from bondgraph.library import rc_circuit
>>> rc = rc_circuit(C=1e-6).compile()
>>> res = sweep(rc, grid({"R.R": [1e3, 2e3, 4e3]}), (0.0, 5e-3),
...             inputs={"V": 1.0}, integrator=FixedStep(1e-5), progress=False)
>>> res.final("vC.v").data.round(3)
array([0.993, 0.918, 0.713])
"""

from .design import Cases, Distribution, LogNormal, Normal, Uniform, grid, monte_carlo
from .errors import SweepError
from .kernels import Adaptive, FixedStep
from .labeled import NamedArray
from .sweep import SweepResult, sweep

__all__ = ["Adaptive", "Cases", "Distribution", "FixedStep", "LogNormal", "NamedArray", "Normal",
           "SweepError", "SweepResult", "Uniform", "grid", "monte_carlo", "sweep"]
