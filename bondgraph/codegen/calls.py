"""The cheapest calls into a compiled module from Python: a real-time ticker and a bound rhs.

A cffi call costs about 150 ns before its first argument (cffi releases the GIL around every
call) and about 90 ns per pointer argument on the project's machine, more than the compiled rhs
of a small model. So both objects keep everything the C function needs in one buffer allocated
once, and pass one pointer (and the inputs as Python floats): :class:`CTicker` for fixed-step
real-time stepping (``bg_tick``), :class:`CRhs` for single rhs evaluations (``bg_rhs_w``).
Build them with :meth:`CBackend.ticker <bondgraph.codegen.backends.CBackend.ticker>` and
:meth:`CBackend.rhs_evaluator <bondgraph.codegen.backends.CBackend.rhs_evaluator>`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ModelError, SimulationError
from ..exprk import exp_rk4_weights, linear_part
from ..stepper import Method
from .csteps import METHOD_CODES, load_exp_weights, status_error

if TYPE_CHECKING:  # pragma: no cover
    from .backends import CBackend

__all__ = ["CTicker", "CRhs"]


@dataclass(frozen=True)
class CTicker:
    """Compiled real-time stepper: ``step(x, u)`` advances ``dt`` with fixed substeps.

    The state, parameters, derived parameters and workspace live in one C buffer allocated
    once, so a tick passes one pointer and the inputs as Python floats. Three ways to call it,
    from the cheapest:

    * :attr:`tick` ``(*u) -> float``: the compiled call itself (a ``functools.partial`` over it,
      no Python frame); returns the value of :attr:`measure` after the step (0.0 without one).
      Explicit methods cannot fail; after a failed implicit step it returns NaN and
      :attr:`status` says why;
    * :meth:`advance` ``(*u) -> float``: the same, raising :class:`SimulationError` on failure;
    * :meth:`step_list` ``(x, u) -> list`` and :meth:`step` on arrays, like
      :class:`~bondgraph.stepper.Stepper`.

    Parameters
    ----------
    measure : str, optional
        A state or output name whose value :attr:`tick` and :meth:`advance` return (e.g. the
        encoder position of a closed loop).
    linear : array_like, shape (n, n), optional
        ``Method.EXP_RK4`` only: the linear part ``A`` [1/s] (default the Jacobian at
        ``system.x0`` with zero inputs); its weights are computed once and kept in the buffer.
    """

    backend: "CBackend"
    dt: float
    substeps: int
    method: Method
    p: np.ndarray
    measure: str | None = None
    linear: Any = field(default=None, repr=False, compare=False)
    tick: Any = field(init=False, repr=False, compare=False)
    _ctx: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ffi, lib = self.backend.module.ffi, self.backend.module.lib
        s = self.backend.system
        n = s.n_states
        sizes = ffi.new("int[3]")
        lib.bg_sizes(sizes)
        nq, nw, head = sizes[0], sizes[1], sizes[2]
        mi = -1
        if self.measure is not None:
            if self.measure in s.state_names:
                mi = s.state_names.index(self.measure)
            elif self.measure in s.output_names:
                mi = n + s.output_names.index(self.measure)
            else:
                raise ModelError(f"system {s.name!r}: measure {self.measure!r} is neither a "
                                 f"state nor an output; states: {', '.join(s.state_names)}; "
                                 f"outputs: {', '.join(s.output_names)}")
        ctx = ffi.new("double[]", head + n + len(s.parameters) + nq + nw + 1)
        ctx[0:5] = [float(METHOD_CODES[self.method]), self.dt, float(self.substeps), 0.0,
                    float(mi)]
        pb = ctx + head + n
        pb[0:len(s.parameters)] = self.p.tolist()
        lib.bg_pre(pb, pb + len(s.parameters))
        st = lib.bg_qstatus(pb + len(s.parameters))
        if st:
            raise status_error(s, st, " with these parameter values")
        if self.method is Method.EXP_RK4:
            A = linear_part(s, self.linear,
                            lambda x, u: self.backend.jacobian(x, u, self.p))
            load_exp_weights(pb + len(s.parameters) + nq,
                             exp_rk4_weights(A, self.dt / self.substeps))
        elif self.linear is not None:
            raise SimulationError(f"system {s.name!r}: linear= is the linear part of "
                                  f"Method.EXP_RK4; {self.method} does not use it")
        object.__setattr__(self, "_ctx", (ctx, ctx + head, n))
        object.__setattr__(self, "tick", functools.partial(lib.bg_tick, ctx))

    @property
    def x(self) -> Any:
        """The state buffer advanced by :meth:`advance` (cffi ``double *``; ``x[i]`` reads)."""
        return self._ctx[1]

    @property
    def status(self) -> int:
        """0, or the failure code of the last tick (1: Newton did not converge, 2: singular)."""
        return int(self._ctx[0][3])

    def set_state(self, x: Any) -> None:
        """Load the state advanced by :meth:`advance`."""
        _, xb, n = self._ctx
        vals = np.asarray(x, float).reshape(-1)
        if vals.size != n:
            raise SimulationError(f"system {self.backend.system.name!r}: the state has "
                                  f"{vals.size} entries, expected {n}")
        xb[0:n] = vals.tolist()

    def advance(self, *u: float) -> float:
        """Advance the internal state :attr:`x` by ``dt`` with inputs ``u`` (one float each);
        returns the value of :attr:`measure` after the step (0.0 without one)."""
        y = self.tick(*u)
        if y != y and self._ctx[0][3]:
            raise status_error(self.backend.system, int(self._ctx[0][3]))
        return y

    def step_list(self, x: list[float], u: list[float]) -> list[float]:
        """Advance the state ``x`` (list) by ``dt`` under the input ``u`` (list)."""
        _, xb, n = self._ctx
        xb[0:len(x)] = x
        self.advance(*u)
        return self.backend.module.ffi.unpack(xb, n)

    def step(self, x: Any, u: Any) -> np.ndarray:
        """As :meth:`step_list`, on arrays."""
        return np.array(self.step_list(np.asarray(x, float).tolist(),
                                       np.asarray(u, float).reshape(-1).tolist()))


@dataclass(frozen=True)
class CRhs:
    """The compiled rhs on one preallocated buffer: write :attr:`x` and :attr:`u`, call
    :attr:`call` ``()``, read :attr:`dx` (numpy views of the buffer; parameters fixed).

    One pointer crosses the boundary per call, the cheapest evaluation from Python.
    """

    backend: "CBackend"
    p: np.ndarray
    x: np.ndarray = field(init=False, repr=False, compare=False)
    u: np.ndarray = field(init=False, repr=False, compare=False)
    dx: np.ndarray = field(init=False, repr=False, compare=False)
    call: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        s, mod = self.backend.system, self.backend.module
        n, m, k = s.n_states, len(s.inputs), len(s.parameters)
        w = np.zeros(2 * n + m + k + self.backend.n_derived + 1)
        w[2 * n + m:2 * n + m + k] = self.p
        wp = mod.ffi.from_buffer("double[]", w)
        mod.lib.bg_pre(wp + 2 * n + m, wp + 2 * n + m + k)
        st = mod.lib.bg_qstatus(wp + 2 * n + m + k)
        if st:
            raise status_error(s, st, " with these parameter values")
        object.__setattr__(self, "x", w[:n])
        object.__setattr__(self, "u", w[n:n + m])
        object.__setattr__(self, "dx", w[n + m:2 * n + m])
        object.__setattr__(self, "call", functools.partial(mod.lib.bg_rhs_w, wp))
        object.__setattr__(self, "_keep", (w, wp))

    def __call__(self, x: Any, u: Any) -> np.ndarray:
        """``dx/dt`` at ``(x, u)`` (a copy)."""
        self.x[:] = x
        self.u[:] = u
        self.call()
        return self.dx.copy()
