"""Linearisation of an :class:`~bondgraph.odesystem.ODESystem`: state space, poles, zeros, transfer
functions, and an optional export to python-control."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np
import sympy

from .errors import BondGraphError

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["LinearSystem", "SymbolicLinearSystem", "linearize", "linearize_symbolic"]


@dataclass(frozen=True)
class SymbolicLinearSystem:
    """Symbolic Jacobians ``A = df/dx``, ``B = df/du``, ``C = dg/dx``, ``D = dg/du``."""

    A: sympy.Matrix
    B: sympy.Matrix
    C: sympy.Matrix
    D: sympy.Matrix
    system: "ODESystem"

    def transfer_function(self, output: int = 0, input: int = 0) -> sympy.Expr:
        """``G(s) = C (sI - A)^-1 B + D`` for one output/input pair, as a rational in ``s``."""
        s = sympy.Symbol("s")
        n = self.A.shape[0]
        M = s * sympy.eye(n) - self.A
        adj = M.adjugate()
        det = M.det(method="berkowitz")
        g = (self.C[output, :] * adj * self.B[:, input])[0, 0] / det + self.D[output, input]
        return sympy.cancel(sympy.together(g))


@dataclass(frozen=True)
class LinearSystem:
    """A numeric linear state-space model ``dx = A x + B u``, ``y = C x + D u``.

    The operating point ``(x0, u0)`` and the names of states, inputs and outputs are kept.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` [1/s], sorted by real part."""
        ev = np.linalg.eigvals(self.A) if self.A.size else np.zeros(0)
        return ev[np.argsort(ev.real)]

    def zeros(self, output: int = 0, input: int = 0) -> np.ndarray:
        """Transmission zeros of one SISO channel [1/s] (finite generalized eigenvalues)."""
        n = self.A.shape[0]
        M = np.block([[self.A, self.B[:, [input]]], [self.C[[output], :], self.D[[output]][:, [input]]]])
        N = np.zeros_like(M)
        N[:n, :n] = np.eye(n)
        import scipy.linalg  # imported on use: keeps `import bondgraph` light
        ev = scipy.linalg.eigvals(M, N)
        return ev[np.isfinite(ev)]

    def transfer_function(self, output: int = 0, input: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator polynomial coefficients (highest power first)."""
        import scipy.signal  # 0.5 s to import: only here
        num, den = scipy.signal.ss2tf(self.A, self.B, self.C, self.D, input=input)
        return np.atleast_2d(num)[output], den

    def frequency_response(self, w: np.ndarray, output: int = 0, input: int = 0) -> np.ndarray:
        """Complex frequency response at angular frequencies ``w`` [rad/s]."""
        n = self.A.shape[0]
        out = np.empty(len(w), dtype=complex)
        for k, wk in enumerate(w):
            x = np.linalg.solve(1j * wk * np.eye(n) - self.A, self.B[:, input])
            out[k] = self.C[output] @ x + self.D[output, input]
        return out

    def to_control(self) -> Any:
        """The model as a python-control ``StateSpace`` (needs the ``control`` package).

        python-control refuses dots in signal names, so ``"motor.L.i"`` becomes ``"motor_L_i"``.
        """
        try:
            import control  # type: ignore[import-not-found]
        except ImportError:
            raise BondGraphError("python-control is not installed: pip install control") from None

        def clean(names: tuple[str, ...]) -> list[str]:
            return [n.replace(".", "_") for n in names]
        return control.ss(self.A, self.B, self.C, self.D, states=clean(self.state_names),
                          inputs=clean(self.input_names), outputs=clean(self.output_names))


def linearize_symbolic(system: "ODESystem") -> SymbolicLinearSystem:
    x, u = system.state_symbols, system.input_symbols
    f = sympy.Matrix(system.rhs) if system.rhs else sympy.zeros(0, 1)
    g = sympy.Matrix([o.expr for o in system.outputs]) if system.outputs else sympy.zeros(0, 1)
    jac = (lambda m, v: m.jacobian(sympy.Matrix(v)) if len(v) and m.shape[0]
           else sympy.zeros(m.shape[0], len(v)))
    return SymbolicLinearSystem(jac(f, x), jac(f, u), jac(g, x), jac(g, u), system)


def linearize(system: "ODESystem", x0: Any = None, u0: Any = None,
              params: Mapping[Any, float] | None = None) -> LinearSystem:
    """Numeric linearisation of ``system`` at ``(x0, u0)`` with parameters ``params``."""
    xv = system.state_vector(x0)
    uv = system.input_vector(u0)
    pv = system.parameter_vector(params)
    if system.blocks:  # exact: implicit differentiation through the algebraic blocks
        from .implicit import ImplicitModel
        jac = ImplicitModel(system, pv.tolist()).jacobians(xv.tolist(), uv.tolist(), "fxfugxgu")
        return LinearSystem(jac["fx"], jac["fu"], jac["gx"], jac["gu"], xv, uv,
                            system.state_names, system.input_names, system.output_names)
    subs = dict(zip(system.state_symbols, xv))
    subs.update(zip(system.input_symbols, uv))
    subs.update(zip(system.parameter_symbols, pv))
    n, m, q = system.n_states, len(system.inputs), len(system.outputs)
    A, B = np.zeros((n, n)), np.zeros((n, m))
    for (i, j), ex in system.jacobian_entries("x").items():
        A[i, j] = float(ex.xreplace(subs))
    for (i, j), ex in system.jacobian_entries("u").items():
        B[i, j] = float(ex.xreplace(subs))
    Cm, Dm = np.zeros((q, n)), np.zeros((q, m))
    xi = {s: j for j, s in enumerate(system.state_symbols)}
    ui = {s: j for j, s in enumerate(system.input_symbols)}
    for k, o in enumerate(system.outputs):
        for s in o.expr.free_symbols:
            if s in xi:
                Cm[k, xi[s]] = float(sympy.diff(o.expr, s).xreplace(subs))
            elif s in ui:
                Dm[k, ui[s]] = float(sympy.diff(o.expr, s).xreplace(subs))
    return LinearSystem(A, B, Cm, Dm, xv, uv, system.state_names, system.input_names,
                        system.output_names)
