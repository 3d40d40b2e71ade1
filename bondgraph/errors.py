"""Exception hierarchy of :mod:`bondgraph`.

Every error the library raises on purpose derives from :class:`BondGraphError`; each subclass also
derives from the matching built-in (``ValueError`` or ``TypeError``) so that generic handlers keep
working. Messages name the element, port or signal at fault and say how to fix it.
"""

from __future__ import annotations

__all__ = [
    "BondGraphError",
    "ModelError",
    "ConnectionError_",
    "PortConnectionError",
    "CausalityError",
    "DerivativeCausalityError",
    "AlgebraicLoopError",
    "ImplicitBlockError",
    "ParameterError",
    "InputError",
    "SimulationError",
    "UnitError",
    "DimensionError",
    "AlgebraicSolveError",
]


class BondGraphError(Exception):
    """Root of all errors raised by :mod:`bondgraph`."""


class ModelError(BondGraphError, ValueError):
    """The model is malformed: duplicate names, unknown symbols, wrong element arguments."""


class PortConnectionError(ModelError):
    """Ports were connected wrongly: different domains, left unconnected, or no reference."""


ConnectionError_ = PortConnectionError  # backwards-friendly alias; never shadows the builtin


class CausalityError(ModelError):
    """The bond graph is ill-posed: causality cannot be assigned consistently.

    Typical causes: two effort sources imposing the effort of one 0-junction, two flow sources
    in series at a 1-junction, or a node whose across variable nothing determines.
    """


class DerivativeCausalityError(CausalityError):
    """A storage element in derivative causality cannot be reduced.

    Raised when the dependent storage would need the time derivative of an input (e.g. an
    inductor in series with a current source), or when its constitutive law is nonlinear.
    """


class AlgebraicLoopError(ModelError):
    """An algebraic loop among resistive elements has no closed-form solution."""


class ImplicitBlockError(AlgebraicLoopError):
    """A code path needs explicit equations but the system keeps an implicit algebraic block."""


class ParameterError(BondGraphError, ValueError):
    """A parameter value or override is invalid (unknown name, wrong sign, not finite)."""


class UnitError(ParameterError):
    """A quantity's unit is unknown, or not convertible to the unit the model expects."""


class DimensionError(ModelError):
    """A derived equation is dimensionally inconsistent (it adds volts to amperes)."""


class InputError(BondGraphError, ValueError):
    """An input signal is missing, unknown or malformed."""


class SimulationError(BondGraphError, RuntimeError):
    """The numerical solver failed; the message carries the solver's status."""


class AlgebraicSolveError(SimulationError):
    """An implicit algebraic block could not be solved at run time (singular matrix, Newton
    failure); the message names the loop's elements (and the time, from :func:`simulate`)."""
