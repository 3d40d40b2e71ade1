"""bondgraph: acausal bond-graph modelling with symbolic ODE derivation.

Build a model from bond-graph elements (:class:`BondGraph`) or from physical components with
across/through ports (:mod:`bondgraph.components`), compile it to an immutable
:class:`ODESystem`, then simulate, step or linearize it.

The public names are loaded on first use (PEP 562): ``import bondgraph`` costs milliseconds, and
sympy, numpy and scipy are imported only by the submodules that need them, so a process that
only loads compiled code, reads a log or parses units does not pay for the symbolic core.

Examples
--------
>>> import bondgraph
>>> bondgraph.R.__name__, bondgraph.simulate.__name__
('R', 'simulate')
"""

from __future__ import annotations

import types
from typing import TYPE_CHECKING, Any

from ._lazy import lazy_attributes
from ._version import __version__

# public name -> the submodule that defines it
_WHERE: dict[str, str] = {
    **dict.fromkeys(("Causality", "StorageCausality", "assign_causality"), "causality"),
    **dict.fromkeys(("C", "GY", "MGY", "MTF", "TF", "De", "Df", "Element", "ElementPort", "I",
                     "Junction", "OneJunction", "R", "Se", "Sf", "StorageState",
                     "ZeroJunction"), "elements"),
    **dict.fromkeys(("AlgebraicLoopError", "AlgebraicSolveError", "BondGraphError",
                     "CausalityError", "DerivativeCausalityError", "DimensionError",
                     "ImplicitBlockError", "InputError", "ModelError", "ParameterError",
                     "PortConnectionError", "SimulationError", "UnitError"), "errors"),
    **dict.fromkeys(("Bond", "BondGraph", "Topology"), "graph"),
    **dict.fromkeys(("LinearSystem", "SymbolicLinearSystem"), "linear"),
    "ODESystem": "odesystem",
    **dict.fromkeys(("Input", "Output", "Parameter", "StateVar"), "symbols"),
    "Q": "units",
    **dict.fromkeys(("BoundModel", "numeric_functions"), "numeric"),
    **dict.fromkeys(("Constant", "Sampled", "Signal", "TimeFunction"), "signals"),
    **dict.fromkeys(("Event", "EventRecord", "StickSlip"), "events"),
    **dict.fromkeys(("SimulationResult", "Status", "simulate"), "simulate"),
    **dict.fromkeys(("Method", "Stepper"), "stepper"),
}

__all__ = sorted(_WHERE) + ["__version__"]

if TYPE_CHECKING:  # pragma: no cover - what the names are, for type checkers
    from .causality import Causality, StorageCausality, assign_causality
    from .elements import (C, GY, MGY, MTF, TF, De, Df, Element, ElementPort, I, Junction,
                           OneJunction, R, Se, Sf, StorageState, ZeroJunction)
    from .errors import (AlgebraicLoopError, AlgebraicSolveError, BondGraphError,
                         CausalityError, DerivativeCausalityError, DimensionError,
                         ImplicitBlockError, InputError, ModelError, ParameterError,
                         PortConnectionError, SimulationError, UnitError)
    from .events import Event, EventRecord, StickSlip
    from .graph import Bond, BondGraph, Topology
    from .linear import LinearSystem, SymbolicLinearSystem
    from .numeric import BoundModel, numeric_functions
    from .odesystem import ODESystem
    from .signals import Constant, Sampled, Signal, TimeFunction
    from .simulate import SimulationResult, Status, simulate
    from .stepper import Method, Stepper
    from .symbols import Input, Output, Parameter, StateVar
    from .units import Q


__getattr__, __dir__ = lazy_attributes(__name__, _WHERE, globals())


class _Package(types.ModuleType):
    """The package module: a submodule named like one of its functions (``simulate``) does not
    replace the function when it is imported first (the import system binds every loaded
    submodule on its package)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if (isinstance(value, types.ModuleType) and _WHERE.get(name) == name
                and value.__name__ == f"{__name__}.{name}"):
            value = getattr(value, name)
        super().__setattr__(name, value)


import sys as _sys  # noqa: E402

_sys.modules[__name__].__class__ = _Package
