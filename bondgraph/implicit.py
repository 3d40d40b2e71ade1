"""Numeric evaluation of systems with implicit algebraic blocks (the numpy/Python backend).

At every evaluation of ``f(x, u, p)`` the unknowns ``z`` of each
:class:`~bondgraph.algebraic.AlgebraicBlock` are solved from ``r(x, u, p, z) = 0``, in block
order, then ``f(x, u, p, z)`` is evaluated:

* a linear block whose matrix depends on parameters only (every linear network) is factored once
  per parameter set (dense LU up to :data:`DENSE_MAX` unknowns, scipy's sparse LU beyond) and
  each evaluation is one residual evaluation and one back substitution;
* a linear block whose matrix varies (a modulated resistor) is factored at every evaluation;
* a nonlinear block is solved by damped Newton iterations with its analytic Jacobian, warm
  started from the previous solution.

Derivatives are exact (implicit differentiation): ``dz/dx = -r_z^-1 r_x``, so
``A = f_x + f_z dz/dx`` (and likewise ``B``, ``C``, ``D``).

Examples
--------
>>> from bondgraph.networks import from_netlist, wheatstone_bridge
>>> from bondgraph.numeric import BoundModel
>>> s = from_netlist(wheatstone_bridge()).compile(algebraic="implicit")
>>> m = BoundModel(s)

With the capacitor empty, nodes a and b are one: 1 V drives 0.5 + 100 || 220 + 330 || 150 Ohm,
and the capacitor takes the difference of the currents in R1 and R3 (2.1755 mA into 1 mF):

>>> print(f"{m.rhs(s.x0, [1.0])[0]:.5g}")
2.1755
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
import sympy

from .errors import AlgebraicSolveError

if TYPE_CHECKING:  # pragma: no cover
    from .algebraic import AlgebraicBlock
    from .odesystem import ODESystem

__all__ = ["ImplicitFunctions", "implicit_functions", "ImplicitModel", "DENSE_MAX"]

DENSE_MAX = 48         # up to this many unknowns a block is factored dense
_SINGULAR = 1e-13      # |pivot| / max |pivot| below this: the block is singular
_NEWTON_MAXITER = 60
_NEWTON_TOL = 1e-12

_MATH: list[Any] = [{"sign": lambda v: float((v > 0) - (v < 0)),
                     "Heaviside": lambda v, h0=0.5: 1.0 if v > 0 else (0.0 if v < 0 else h0)},
                    "math"]


def _lambdify(args: tuple[Any, ...], exprs: list[sympy.Expr], cse: bool = False
              ) -> Callable[..., list[float]]:
    """Lambdify on argument lists; the symbols are renamed to plain identifiers first (one
    ``xreplace``), which spares lambdify its slow renaming of dummies and dotted names, and
    common subexpressions are eliminated only in small sets (each block equation is local)."""
    plain: dict[sympy.Symbol, sympy.Symbol] = {}
    lists = []
    for k, group in enumerate(args):
        lst = []
        for i, sym in enumerate(group):
            q = sympy.Symbol(f"a{k}_{i}")
            plain[sym] = q
            lst.append(q)
        lists.append(lst)
    clean = [sympy.sympify(e, strict=True).xreplace(plain) for e in exprs]
    return sympy.lambdify(tuple(lists), clean, modules=_MATH, cse=cse and len(clean) <= 200,
                          docstring_limit=0, dummify=False)


@dataclass(frozen=True)
class _Sparse:
    """Non-zero entries ``(rows, cols)`` of a derivative and a function of their values."""

    rows: np.ndarray
    cols: np.ndarray
    values: Callable[..., list[float]]
    shape: tuple[int, int]

    def dense(self, *args: Any) -> np.ndarray:
        out = np.zeros(self.shape)
        if self.rows.size:
            np.add.at(out, (self.rows, self.cols), np.asarray(self.values(*args), dtype=float))
        return out


def _entries(exprs: list[sympy.Expr], cols: tuple[sympy.Symbol, ...], args: tuple[Any, ...],
             ) -> _Sparse:
    index = {s: j for j, s in enumerate(cols)}
    rows: list[int] = []
    cs: list[int] = []
    vals: list[sympy.Expr] = []
    for i, ex in enumerate(exprs):
        for s in sorted(ex.free_symbols & index.keys(), key=index.__getitem__):
            d = sympy.diff(ex, s)
            if d != 0:
                rows.append(i)
                cs.append(index[s])
                vals.append(d)
    return _Sparse(np.array(rows, dtype=int), np.array(cs, dtype=int), _lambdify(args, vals),
                   (len(exprs), len(cols)))


@dataclass(frozen=True)
class ImplicitFunctions:
    """Lambdified functions of a system with implicit blocks: all take ``(x, u, p, z)``.

    Attributes
    ----------
    offsets : tuple of int
        Start of each block's unknowns in ``z``.
    jac_rows, jac_cols : tuple of ndarray
        Per block, the positions of the non-zeros of ``dr/dz`` [-] (indices).
    jac_values : tuple of callable or None
        Per block, their values (None for a parameter-only matrix: see :class:`ImplicitModel`).
    rhs, outputs : callable
        ``f`` and ``g`` with the unknowns as fourth argument.
    """

    system: "ODESystem"
    offsets: tuple[int, ...]
    jac_rows: tuple[np.ndarray, ...]
    jac_cols: tuple[np.ndarray, ...]
    jac_values: tuple[Callable[..., list[float]] | None, ...]
    rhs: Callable[..., list[float]]
    outputs: Callable[..., list[float]]
    _partials: dict[str, _Sparse] = field(default_factory=dict, repr=False, compare=False)
    _residuals: dict[int, Callable[..., list[float]]] = field(default_factory=dict, repr=False,
                                                              compare=False)

    def residual(self, k: int) -> Callable[..., list[float]]:
        """The residuals of block ``k`` (lambdified on first use)."""
        got = self._residuals.get(k)
        if got is None:
            got = _lambdify(_args(self.system), list(self.system.blocks[k].residuals))
            self._residuals[k] = got  # a cache of derived functions, not state
        return got

    def partial(self, of: str, wrt: str) -> _Sparse:
        """Sparse partial derivative of ``f``, ``g`` or ``r`` (all blocks) w.r.t. ``x``, ``u``
        or ``z`` at fixed other arguments (built on first use)."""
        key = of + wrt
        got = self._partials.get(key)
        if got is None:
            s = self.system
            exprs = {"f": list(s.rhs), "g": [o.expr for o in s.outputs],
                     "r": [r for b in s.blocks for r in b.residuals]}[of]
            cols = {"x": s.state_symbols, "u": s.input_symbols, "z": s.block_symbols}[wrt]
            got = _entries(exprs, cols, _args(s))
            self._partials[key] = got  # a cache of derived functions, not state
        return got


def _args(s: "ODESystem") -> tuple[list[sympy.Symbol], ...]:
    return (list(s.state_symbols), list(s.input_symbols), list(s.parameter_symbols),
            list(s.block_symbols))


def implicit_functions(system: "ODESystem") -> ImplicitFunctions:
    """Lambdify the blocks, right-hand side and outputs of a system with implicit blocks."""
    cache = system.__dict__.get("_implicit_functions")
    if cache is not None:
        return cache
    args = _args(system)
    offsets: list[int] = []
    rows, cols, vals = [], [], []
    k = 0
    for b in system.blocks:
        offsets.append(k)
        k += b.size
        rows.append(np.array([i for (i, _), _ in b.jacobian], dtype=int))
        cols.append(np.array([j for (_, j), _ in b.jacobian], dtype=int))
        # a parameter-only matrix is evaluated once per parameter set, without lambdify
        vals.append(None if b.linear and b.parametric
                    else _lambdify(args, [e for _, e in b.jacobian]))
    fns = ImplicitFunctions(system, tuple(offsets), tuple(rows), tuple(cols),
                            tuple(vals), _lambdify(args, list(system.rhs), cse=True),
                            _lambdify(args, [o.expr for o in system.outputs], cse=True))
    object.__setattr__(system, "_implicit_functions", fns)  # a cache, not state
    return fns


class _Factor:
    """An LU factorisation of one block's matrix, dense or sparse."""

    def __init__(self, block: "AlgebraicBlock", rows: np.ndarray, cols: np.ndarray,
                 values: list[float]) -> None:
        n = block.size
        self.dense = n <= DENSE_MAX
        v = np.asarray(values, dtype=float)
        if self.dense:
            import scipy.linalg
            M = np.zeros((n, n))
            np.add.at(M, (rows, cols), v)
            if not np.all(np.isfinite(M)):
                raise AlgebraicSolveError(f"{block.describe()} has a non-finite matrix entry")
            self.lu = scipy.linalg.lu_factor(M, check_finite=False)
            piv = np.abs(np.diag(self.lu[0]))
        else:
            import scipy.sparse
            import scipy.sparse.linalg
            M = scipy.sparse.csc_matrix((v, (rows, cols)), shape=(n, n))
            try:
                self.lu = scipy.sparse.linalg.splu(M)
            except RuntimeError:
                piv = np.zeros(1)
            else:
                piv = np.abs(self.lu.U.diagonal())
        if piv.size and not (piv.min() > _SINGULAR * max(piv.max(), 1e-300)):
            raise AlgebraicSolveError(
                f"{block.describe()} is singular here (its matrix has a pivot "
                f"{piv.min():.3g} against {piv.max():.3g}): a resistance reached zero or infinity "
                "in the loop")

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self.dense:
            import scipy.linalg
            return scipy.linalg.lu_solve(self.lu, b, check_finite=False)
        return self.lu.solve(b)


def _affine_map(system: "ODESystem", block: "AlgebraicBlock", fac: _Factor,
                pmap: dict[sympy.Symbol, sympy.Expr]) -> tuple[np.ndarray, np.ndarray] | None:
    """For a block affine in ``(x, u, earlier z)`` with parameter-only coefficients, the matrix
    ``Z = -M^-1 [K k0]`` with ``z = Z [v; 1]`` over the columns of ``v = [x, u, z, 1]`` that
    occur (``None`` when the residuals are not of that form)."""
    from .algebraic import linear_coefficients
    variables = [*system.state_symbols, *system.input_symbols, *system.block_symbols]
    index = {s: i for i, s in enumerate(variables)}
    own = set(block.unknowns)
    others = set(variables) - own
    const_col = len(variables)
    entries: dict[tuple[int, int], float] = {}
    zero = {s: sympy.Integer(0) for s in variables}
    for i, r in enumerate(block.residuals):
        co = linear_coefficients(r, set(r.free_symbols & others) | (r.free_symbols & own))
        if co is None:
            return None
        for s, c in co.items():
            if s in own:
                continue
            if c.free_symbols - set(pmap):
                return None
            entries[(i, index[s])] = float(c.xreplace(pmap))
        k0 = r.xreplace(zero)
        if k0.free_symbols - set(pmap):
            return None
        entries[(i, const_col)] = float(k0.xreplace(pmap))
    cols = sorted({j for _, j in entries})
    where = {j: c for c, j in enumerate(cols)}
    K = np.zeros((block.size, len(cols)))
    for (i, j), v in entries.items():
        K[i, where[j]] += v
    return np.array(cols, dtype=int), -np.asarray(fac.solve(K), dtype=float).reshape(
        block.size, len(cols))


class ImplicitModel:
    """The block solver and evaluations of one system at one parameter set.

    It keeps the factorisations of parameter-only matrices and, for nonlinear blocks, the last
    solution as the next Newton start (a cache: results agree to the Newton tolerance).
    """

    def __init__(self, system: "ODESystem", p: list[float]) -> None:
        self.system = system
        self.fns = implicit_functions(system)
        self.p = p
        self.n_z = len(system.block_symbols)
        self._guess = [0.0] * self.n_z
        self._factors: list[_Factor | None] = []
        self._affine: list[tuple[np.ndarray, np.ndarray] | None] = []
        pmap = dict(zip(system.parameter_symbols, (sympy.Float(v) for v in p)))
        for k, b in enumerate(system.blocks):
            if b.linear and b.parametric:
                vals = [float(e.xreplace(pmap)) for _, e in b.jacobian]
                fac = _Factor(b, self.fns.jac_rows[k], self.fns.jac_cols[k], vals)
                self._factors.append(fac)
                self._affine.append(_affine_map(system, b, fac, pmap))
            else:
                self._factors.append(None)
                self._affine.append(None)

    # ------------------------------------------------------------------ solving
    def solve(self, x: list[float], u: list[float]) -> list[float]:
        """The unknowns ``z`` of all blocks at ``(x, u)``."""
        z = list(self._guess)
        fns, p = self.fns, self.p
        for k, b in enumerate(self.system.blocks):
            a = fns.offsets[k]
            sl = slice(a, a + b.size)
            if not b.linear:
                z[sl] = self._newton(k, b, x, u, z, sl)
                continue
            aff = self._affine[k]
            if aff is not None:  # z = Z [x; u; z_earlier; 1], Z = -M^-1 K once per parameter set
                cols, Z = aff
                v = [*x, *u, *z, 1.0]
                z[sl] = (Z @ np.array([v[c] for c in cols])).tolist()
                continue
            z[sl] = [0.0] * b.size
            try:
                r0 = np.asarray(fns.residual(k)(x, u, p, z), dtype=float)
                fac = self._factors[k] or _Factor(b, fns.jac_rows[k], fns.jac_cols[k],
                                                  self._jac(k, x, u, z))
            except (ArithmeticError, ValueError) as exc:  # a modulated resistance at zero
                raise AlgebraicSolveError(
                    f"{b.describe()} cannot be evaluated here ({type(exc).__name__}: {exc}): "
                    "a resistance in it reached zero or infinity") from None
            z[sl] = (-fac.solve(r0)).tolist()
        if self.n_z and not all(np.isfinite(z)):
            bad = next(b for b in self.system.blocks)
            raise AlgebraicSolveError(f"{bad.describe()} gave a non-finite solution")
        self._guess = z
        return z

    def _jac(self, k: int, x: list[float], u: list[float], z: list[float]) -> list[float]:
        fn = self.fns.jac_values[k]
        assert fn is not None  # only parameter-only matrices have none, and they are factored
        return fn(x, u, self.p, z)

    def _newton(self, k: int, b: "AlgebraicBlock", x: list[float], u: list[float],
                z: list[float], sl: slice) -> list[float]:
        fns, p = self.fns, self.p
        zk = np.array(z[sl], dtype=float)

        def res(v: np.ndarray) -> np.ndarray:
            z[sl] = v.tolist()
            try:
                return np.asarray(fns.residual(k)(x, u, p, z), dtype=float)
            except (ArithmeticError, ValueError):  # exp overflow, log of a negative ...
                return np.full(b.size, np.inf)

        r = res(zk)
        nr = float(np.linalg.norm(r))
        for _ in range(_NEWTON_MAXITER):
            if not np.isfinite(nr):
                break
            z[sl] = zk.tolist()
            try:
                fac = _Factor(b, fns.jac_rows[k], fns.jac_cols[k], self._jac(k, x, u, z))
            except AlgebraicSolveError:
                break
            dz = fac.solve(r)
            lam = 1.0
            while True:
                cand = zk - lam * dz
                rc = res(cand)
                nc = float(np.linalg.norm(rc))
                if nc <= (1.0 - 1e-4 * lam) * nr or lam < 1e-6:
                    break
                lam *= 0.5
            step = lam * float(np.linalg.norm(dz))
            zk, r, nr = cand, rc, nc
            if step <= _NEWTON_TOL * (1.0 + float(np.linalg.norm(zk))) or nr == 0.0:
                return zk.tolist()
        raise AlgebraicSolveError(
            f"Newton iterations on {b.describe()} did not converge (residual norm {nr:.3g} "
            f"after {_NEWTON_MAXITER} iterations); the loop may have no solution here, or "
            "several: check the nonlinear laws in it")

    # ------------------------------------------------------------------ evaluations
    def rhs_list(self, x: list[float], u: list[float]) -> list[float]:
        return self.fns.rhs(x, u, self.p, self.solve(x, u))

    def outputs_list(self, x: list[float], u: list[float]) -> list[float]:
        return self.fns.outputs(x, u, self.p, self.solve(x, u))

    def jacobians(self, x: list[float], u: list[float], which: str = "fx"
                  ) -> dict[str, np.ndarray]:
        """Total derivatives (``"fx"``, ``"fu"``, ``"gx"``, ``"gu"``, any of them) at ``(x, u)``."""
        z = self.solve(x, u)
        args = (x, u, self.p, z)
        fns = self.fns
        out: dict[str, np.ndarray] = {}
        wants = [which[i:i + 2] for i in range(0, len(which), 2)]
        dz: dict[str, np.ndarray] = {}
        for w in wants:
            of, wrt = w[0], w[1]
            direct = fns.partial(of, wrt).dense(*args)
            if self.n_z:
                if wrt not in dz:
                    dz[wrt] = self._dz(wrt, args)
                direct = direct + fns.partial(of, "z").dense(*args) @ dz[wrt]
            out[w] = direct
        return out

    def _dz(self, wrt: str, args: tuple[Any, ...]) -> np.ndarray:
        """``dz/dx`` or ``dz/du``: ``-r_z^-1 r_wrt`` (one factorisation of all blocks)."""
        fns = self.fns
        rz = fns.partial("r", "z")
        rw = fns.partial("r", wrt).dense(*args)
        if rw.shape[1] == 0:
            return rw
        n = self.n_z
        vals = np.asarray(rz.values(*args), dtype=float)
        if n <= DENSE_MAX:
            M = np.zeros((n, n))
            np.add.at(M, (rz.rows, rz.cols), vals)
            return -np.linalg.solve(M, rw)
        import scipy.sparse
        import scipy.sparse.linalg
        Ms = scipy.sparse.csc_matrix((vals, (rz.rows, rz.cols)), shape=(n, n))
        return -scipy.sparse.linalg.splu(Ms).solve(rw)
