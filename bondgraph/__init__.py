"""bondgraph: acausal bond-graph modelling with symbolic ODE derivation.

Build a model from bond-graph elements (:class:`BondGraph`) or from physical components with
across/through ports (:mod:`bondgraph.components`), compile it to an immutable
:class:`ODESystem`, then simulate, step or linearize it.
"""

from .causality import Causality, StorageCausality, assign_causality
from .elements import (C, GY, MGY, MTF, TF, De, Df, Element, ElementPort, I, Junction,
                       OneJunction, R, Se, Sf, StorageState, ZeroJunction)
from .errors import (AlgebraicLoopError, AlgebraicSolveError, BondGraphError, CausalityError,
                     DerivativeCausalityError, DimensionError, ImplicitBlockError, InputError,
                     ModelError, ParameterError, PortConnectionError, SimulationError, UnitError)
from .graph import Bond, BondGraph, Topology
from .linear import LinearSystem, SymbolicLinearSystem
from .odesystem import ODESystem
from .symbols import Input, Output, Parameter, StateVar
from .units import Q

__all__ = [
    "AlgebraicLoopError", "AlgebraicSolveError", "ImplicitBlockError", "Bond", "BondGraph", "BondGraphError", "C", "Causality",
    "CausalityError", "De", "DerivativeCausalityError", "Df", "Element", "ElementPort", "GY", "I",
    "Input", "InputError", "Junction", "LinearSystem", "MGY", "MTF", "ModelError", "ODESystem",
    "OneJunction", "Output", "Parameter", "ParameterError", "PortConnectionError", "R", "Se",
    "Sf", "SimulationError", "StateVar", "StorageCausality", "StorageState",
    "SymbolicLinearSystem", "TF", "Topology", "ZeroJunction", "assign_causality", "__version__",
    "Q", "UnitError", "DimensionError",
]
from ._version import __version__  # noqa: E402

from .numeric import BoundModel, numeric_functions  # noqa: E402
from .signals import Constant, Sampled, Signal, TimeFunction  # noqa: E402
from .events import Event, EventRecord, StickSlip  # noqa: E402
from .simulate import SimulationResult, Status, simulate  # noqa: E402
from .stepper import Method, Stepper  # noqa: E402

__all__ += ["BoundModel", "numeric_functions", "Constant", "Sampled", "Signal", "TimeFunction",
            "SimulationResult", "Status", "simulate", "Method", "Stepper", "Event", "EventRecord",
            "StickSlip"]
