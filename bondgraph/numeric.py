"""Numeric functions of an :class:`~bondgraph.odesystem.ODESystem` (the numpy/Python backend).

The right-hand side, outputs and Jacobian are turned into Python functions with sympy's
``lambdify`` (with common-subexpression elimination). Two flavours:

* :attr:`NumericFunctions.rhs_scalar`: arguments and results are Python lists of floats, using the
  ``math`` module: the fastest path for a single small system stepped in real time;
* :attr:`NumericFunctions.rhs_vector`: arguments are numpy arrays whose first axis indexes the
  variables, so any trailing batch axis (N parameter sets or initial states) is vectorised.

The generated code never depends on the names of the model's symbols (arguments are positional
lists), so any element name is safe. Richer backends (compiled C, FMU) live in
:mod:`bondgraph.codegen`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np
import sympy

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["NumericFunctions", "numeric_functions", "BoundModel", "AffineSplit", "affine_split",
           "hoisted_scalar"]



def _sign(v: float) -> float:
    return float((v > 0) - (v < 0))


def _heaviside(v: float, h0: float = 0.5) -> float:
    return 1.0 if v > 0 else (0.0 if v < 0 else h0)


def _np_heaviside(v: Any, h0: float = 0.5) -> Any:
    return np.heaviside(v, h0)


_MATH: list[Any] = [{"sign": _sign, "Heaviside": _heaviside}, "math"]
_NUMPY: list[Any] = [{"Heaviside": _np_heaviside}, "numpy"]


def _lambdify(args: tuple[Any, ...], exprs: list[sympy.Expr], modules: Any) -> Callable[..., Any]:
    return sympy.lambdify(args, exprs, modules=modules, cse=True, docstring_limit=0)


class NumericFunctions:
    """Lambdified functions of a system, ``f(x, u, p)`` with positional argument lists.

    Each function is lambdified on first use (a compiled model ready in a fraction of a second;
    lambdify and the symbolic Jacobian are the expensive steps, and most uses need only some).

    Attributes
    ----------
    rhs_scalar, outputs_scalar : callable
        ``(x: list, u: list, p: list) -> list`` of floats (math module).
    rhs_vector, outputs_vector : callable
        ``(x: ndarray[n, ...], u: ndarray[m, ...], p: ndarray[k, ...]) -> list`` of arrays.
    jac_scalar : callable
        ``(x, u, p) -> list`` of the non-zero Jacobian entries at :attr:`jac_index`.
    """

    def __init__(self, system: "ODESystem") -> None:
        self.system = system
        self._built: dict[str, Any] = {}  # a cache of derived functions, not state

    def _get(self, key: str, build: Callable[[], Any]) -> Any:
        got = self._built.get(key)
        if got is None:
            got = build()
            self._built[key] = got
        return got

    def _args(self) -> tuple[list[sympy.Symbol], ...]:
        s = self.system
        return (list(s.state_symbols), list(s.input_symbols), list(s.parameter_symbols))

    @property
    def rhs_scalar(self) -> Callable[..., list[float]]:
        return self._get("rhs_scalar", lambda: _lambdify(self._args(), list(self.system.rhs),
                                                          _MATH))

    @property
    def rhs_vector(self) -> Callable[..., list[Any]]:
        return self._get("rhs_vector", lambda: _lambdify(self._args(), list(self.system.rhs),
                                                          _NUMPY))

    @property
    def outputs_scalar(self) -> Callable[..., list[float]]:
        return self._get("outputs_scalar", lambda: _lambdify(
            self._args(), [o.expr for o in self.system.outputs], _MATH))

    @property
    def outputs_vector(self) -> Callable[..., list[Any]]:
        return self._get("outputs_vector", lambda: _lambdify(
            self._args(), [o.expr for o in self.system.outputs], _NUMPY))

    def _jac(self) -> dict[tuple[int, int], sympy.Expr]:
        return self._get("jac", lambda: self.system.jacobian_entries("x"))

    @property
    def jac_index(self) -> tuple[tuple[int, int], ...]:
        return tuple(self._jac())

    @property
    def jac_scalar(self) -> Callable[..., list[float]]:
        jac = self._jac()
        return self._get("jac_scalar", lambda: _lambdify(self._args(), [jac[k] for k in jac],
                                                          _MATH))


def numeric_functions(system: "ODESystem") -> NumericFunctions:
    """The system's right-hand side, outputs and sparse Jacobian as Python functions
    (lambdified on first use of each)."""
    cache = system.__dict__.get("_numeric_functions")
    if cache is not None:
        return cache
    system.require_explicit("numeric_functions (the lambdified explicit equations)")
    nf = NumericFunctions(system)
    object.__setattr__(system, "_numeric_functions", nf)  # a cache, not state
    return nf


_AFFINE_MIN_STATES = 16  # below this, one scalar lambdified call beats a matrix product
_DENSE_MAX_STATES = 512  # up to this, A is stored dense (2 MB), above it as CSR


@dataclass(frozen=True)
class AffineSplit:
    """``f(x, u, p) = A(p) x + r(x, u, p)``: the part of the rhs linear in the states.

    ``A`` holds every coefficient that depends on parameters only (the junction structure and
    linear elements of a model), so large, mostly linear models evaluate as one sparse product
    plus the few nonlinear or input-driven remainder terms.
    """

    index: tuple[tuple[int, int], ...]
    coeffs: Callable[..., list[float]]
    rest_rows: tuple[int, ...]
    rest: Callable[..., list[float]]
    rest_args: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]] | None = None
    """Indices of the states, inputs and parameters :attr:`rest` takes (``None``: all): the
    remainder of a large model touches only a few of them."""


def affine_split(system: "ODESystem") -> AffineSplit:
    """Split the rhs into its state-linear, parameter-only part and a remainder."""
    fns = numeric_functions(system)  # the split is cached beside the lambdified functions
    cache = fns.__dict__.get("_affine_split")
    if cache is not None:
        return cache
    xs = set(system.state_symbols)
    us = set(system.input_symbols)
    col = {s: j for j, s in enumerate(system.state_symbols)}
    index: list[tuple[int, int]] = []
    coeffs: list[sympy.Expr] = []
    rest_rows: list[int] = []
    rest: list[sympy.Expr] = []
    for i, f in enumerate(system.rhs):
        linear: dict[sympy.Symbol, sympy.Expr] = {}
        for s in f.free_symbols & xs:
            d = sympy.diff(f, s)
            if not (d.free_symbols & (xs | us)):
                linear[s] = d
        r = f.xreplace({s: sympy.Integer(0) for s in linear}) if linear else f
        for s, d in linear.items():
            if d != 0:
                index.append((i, col[s]))
                coeffs.append(d)
        if r != 0:
            rest_rows.append(i)
            rest.append(r)
    args = (list(system.state_symbols), list(system.input_symbols),
            list(system.parameter_symbols))
    used = set().union(*(r.free_symbols for r in rest)) if rest else set()
    picks = tuple(tuple(i for i, q in enumerate(group) if q in used) for group in args)
    sub = tuple([group[i] for i in pick] for group, pick in zip(args, picks))
    sp = AffineSplit(tuple(index), _lambdify(args[2:], coeffs, _MATH), tuple(rest_rows),
                     _lambdify(sub, rest, _MATH), (picks[0], picks[1], picks[2]))
    object.__setattr__(fns, "_affine_split", sp)
    return sp


def hoisted_scalar(system: "ODESystem") -> tuple[Callable[..., list[float]],
                                                 Callable[..., list[float]]]:
    """``(pre(p) -> q, rhs_q(x, u, p, q) -> list)``: the rhs with its parameter-only
    subexpressions computed once per parameter set (math module, lists); what
    :meth:`BoundModel.rhs_list` evaluates for small systems (about 3x faster than
    :attr:`NumericFunctions.rhs_scalar`)."""
    fns = numeric_functions(system)  # cached beside the lambdified functions
    cache = fns.__dict__.get("_hoisted_scalar")
    if cache is not None:
        return cache
    from .codegen.hoist import hoist  # the same hoisting as the compiled backend's q[]
    derived, rewritten = hoist(list(system.rhs), system.parameter_symbols)
    pre = _lambdify((list(system.parameter_symbols),), [e for _, e in derived], _MATH)
    rhs_q = _lambdify((list(system.state_symbols), list(system.input_symbols),
                       list(system.parameter_symbols), [d for d, _ in derived]), rewritten, _MATH)
    got = (pre, rhs_q)
    object.__setattr__(fns, "_hoisted_scalar", got)
    return got


@dataclass(frozen=True)
class BoundModel:
    """A system with its parameters fixed to numbers: fast ``f(x, u)`` for solvers and steppers.

    Parameters
    ----------
    system : ODESystem
        The compiled system.
    params : mapping, optional
        Parameter overrides (by name, object or symbol).

    Examples
    --------
    >>> from bondgraph import Input
    >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
    >>> m = Model("rc")
    >>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
    >>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
    >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    >>> system = m.compile()
    >>> model = BoundModel(system)
    >>> model.rhs([0.0], [5.0])               # dv/dt = V / (R C) = 5 / 1e-3 [V/s]
    array([5000.])
    """

    system: "ODESystem"
    params: "Mapping[Any, float] | None" = None
    p: np.ndarray = field(init=False, repr=False)
    _fns: NumericFunctions = field(init=False, repr=False)
    _plist: list[float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p = self.system.parameter_vector(self.params)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "_plist", p.tolist())
        key = tuple(self._plist)
        if self.system.blocks:  # implicit algebraic blocks: solved at each evaluation
            from .implicit import ImplicitModel, implicit_functions
            holder = implicit_functions(self.system).__dict__
            got = holder.get("_bound")
            if got is None or got[0] != key:  # factorisations kept for the last parameter set
                got = (key, ImplicitModel(self.system, self._plist))
                holder["_bound"] = got  # a cache of derived numbers, not state
            object.__setattr__(self, "_implicit", got[1])
            return
        object.__setattr__(self, "_fns", numeric_functions(self.system))
        if self.system.n_states < _AFFINE_MIN_STATES:
            pre, rhs_q = hoisted_scalar(self.system)
            object.__setattr__(self, "_hoisted", (rhs_q, self._plist, pre(self._plist)))
        else:
            got = self._fns.__dict__.get("_bound_matrix")
            if got is not None and got[0] == key:  # the matrix of the last parameter set
                object.__setattr__(self, "_matrix", got[1])
                return
            import scipy.sparse
            sp = affine_split(self.system)
            n = self.system.n_states
            vals = sp.coeffs(self._plist) if sp.index else []
            ij = np.array(sp.index, dtype=int).reshape(-1, 2)
            A = scipy.sparse.csr_matrix((np.asarray(vals, dtype=float), (ij[:, 0], ij[:, 1])),
                                        shape=(n, n))
            if n <= _DENSE_MAX_STATES:  # a dense product has far less call overhead
                A = A.toarray()
            assert sp.rest_args is not None
            rx, ru, rp = (np.array(i, dtype=int) for i in sp.rest_args)
            prest = [self._plist[i] for i in sp.rest_args[2]]
            mat = (A, np.array(sp.rest_rows, dtype=int), sp.rest, rx, ru, prest)
            object.__setattr__(self, "_matrix", mat)
            self._fns.__dict__["_bound_matrix"] = (key, mat)  # a cache of derived numbers

    def rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``dx/dt`` at state ``x`` and input ``u``."""
        mat = self.__dict__.get("_matrix")
        if mat is None:
            return np.array(self.rhs_list(np.asarray(x, dtype=float).tolist(),
                                          np.asarray(u, dtype=float).tolist()), dtype=float)
        A, rows, rest, rx, ru, prest = mat
        out = A @ x
        if rows.size:
            out[rows] += rest(x[rx].tolist(), np.asarray(u, dtype=float)[ru].tolist(), prest)
        return out

    def rhs_list(self, x: list[float], u: list[float]) -> list[float]:
        """``dx/dt`` on plain lists (no numpy): the cheapest call for tiny systems."""
        h = self.__dict__.get("_hoisted")
        if h is None:
            im = self.__dict__.get("_implicit")
            if im is not None:
                return im.rhs_list(x, u)
            return self._fns.rhs_scalar(x, u, self._plist)
        return h[0](x, u, h[1], h[2])

    def outputs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Outputs ``y`` at ``(x, u)``."""
        im = self.__dict__.get("_implicit")
        if im is not None:
            return np.array(im.outputs_list(np.asarray(x, dtype=float).tolist(),
                                            np.asarray(u, dtype=float).tolist()), dtype=float)
        return np.array(self._fns.outputs_scalar(x.tolist(), u.tolist(), self._plist),
                        dtype=float)

    def outputs_batch(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Outputs for many points: ``X`` is ``(n_states, N)``, ``U`` is ``(n_inputs, N)``."""
        n = X.shape[1]
        if "_implicit" in self.__dict__:
            return np.array([self.outputs(X[:, k], U[:, k]) for k in range(n)],
                            dtype=float).reshape(n, -1).T.reshape(-1, n)
        vals = self._fns.outputs_vector(X, U, self.p[:, None] if self.p.size else self.p)
        return np.array([np.broadcast_to(v, (n,)) for v in vals], dtype=float).reshape(-1, n)

    def jacobian(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Dense ``df/dx`` at ``(x, u)`` (built from the sparse symbolic entries)."""
        im = self.__dict__.get("_implicit")
        if im is not None:  # total derivative through the blocks (implicit differentiation)
            return im.jacobians(np.asarray(x, dtype=float).tolist(),
                                np.asarray(u, dtype=float).tolist(), "fx")["fx"]
        n = self.system.n_states
        J = np.zeros((n, n))
        vals = self._fns.jac_scalar(x.tolist(), u.tolist(), self._plist)
        for (i, j), v in zip(self._fns.jac_index, vals):
            J[i, j] = v
        return J
