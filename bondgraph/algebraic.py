"""Algebraic loops: solved in closed form while small, kept implicit beyond.

An algebraic loop is a strongly connected set of bond variables whose assignments depend on each
other (a mesh of resistors). A small loop is *torn* (a few tear variables kept as unknowns) and
solved symbolically, so the equations stay explicit. The closed form of a resistive network grows
with its number of spanning trees, so a large loop, or one that is nonlinear in its unknowns,
stays **implicit** in the :class:`~bondgraph.odesystem.ODESystem` as an :class:`AlgebraicBlock`:
residuals ``r(x, u, p, z) = 0`` in unknowns ``z``, solved numerically at every evaluation (one
sparse LU per parameter set for a linear network, Newton with the analytic Jacobian otherwise).

The unknowns of an implicit block are found by *bounded elimination*: every variable of the loop
starts as an unknown and is substituted into its users (cheapest first, Markowitz order) while
that keeps each equation local, so building a block costs time linear in the number of elements
and leaves about one unknown per node and mesh.

Examples
--------
>>> from bondgraph.networks import from_netlist, wheatstone_bridge
>>> sys_ = from_netlist(wheatstone_bridge()).compile(algebraic="implicit")
>>> [(r.solution, r.n_unknowns > 0) for r in sys_.loops]
[('implicit', True)]
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Callable, Hashable, Literal, TypeVar

import sympy
from sympy.solvers.solveset import NonlinearError

from .errors import AlgebraicLoopError, ModelError

__all__ = ["AlgebraicBlock", "LoopReport", "AlgebraicMode", "check_mode", "SYMBOLIC_MAX_VARIABLES",
           "SYMBOLIC_MAX_TEARS", "SYMBOLIC_SMALL_LOOP", "SYMBOLIC_MAX_OPS", "strongly_connected", "eliminate", "make_block",
           "max_matching", "subs_raw"]

AlgebraicMode = Literal["auto", "symbolic", "implicit"]
T = TypeVar("T", bound=Hashable)
_MODES = ("auto", "symbolic", "implicit")

SYMBOLIC_MAX_VARIABLES = 200  # bond variables of a loop worth tearing (auto)
SYMBOLIC_MAX_TEARS = 1        # tear variables of a loop solved in closed form (auto) ...
SYMBOLIC_SMALL_LOOP = 16      # ... or 2 tear variables in a loop of at most this many variables
SYMBOLIC_MAX_OPS = 400       # operations of the closed form, beyond which it stays implicit
_MAX_DEPS = 6                 # unknowns an equation may reference after an elimination
_MAX_SIZE = 60                # and the size of its expression tree


def strongly_connected(users: dict[T, list[T]]) -> list[list[T]]:
    """Strongly connected components of the graph ``v -> users[v]``, dependencies first.

    Iterative Tarjan, linear in nodes and edges; within a component the nodes keep the order
    of ``users``. (No networkx here: importing it is a tenth of a second of first use.)
    """
    index: dict[T, int] = {}
    low: dict[T, int] = {}
    on: set[T] = set()
    stack: list[T] = []
    out: list[list[T]] = []
    pos = {v: k for k, v in enumerate(users)}
    for root in users:
        if root in index:
            continue
        work = [(root, iter(users[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(users[w])))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    u = work[-1][0]
                    low[u] = min(low[u], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w is v:
                            break
                    out.append(sorted(comp, key=pos.__getitem__))
    out.reverse()  # Tarjan emits a component after everything it reaches (its users)
    return out


def check_mode(mode: object) -> AlgebraicMode:
    """Validate the ``algebraic=`` option."""
    if mode not in _MODES:
        raise ModelError(f"algebraic={mode!r} is not an option; use 'auto' (closed form for small "
                         "loops, implicit beyond), 'symbolic' or 'implicit'")
    return mode  # type: ignore[return-value]


@dataclass(frozen=True)
class LoopReport:
    """How one algebraic loop was solved (``ODESystem.loops``).

    Attributes
    ----------
    elements : tuple of str
        The elements whose equations form the loop.
    n_variables : int
        Bond variables in the loop.
    n_unknowns : int
        Tear variables (symbolic) or unknowns of the implicit block.
    solution : str
        ``"symbolic"`` (closed form substituted into the equations) or ``"implicit"``.
    linear : bool
        Whether the loop is linear in its unknowns.
    reason : str
        Why this solution was chosen.
    """

    elements: tuple[str, ...]
    n_variables: int
    n_unknowns: int
    solution: str
    linear: bool
    reason: str

    def __str__(self) -> str:
        shown = ", ".join(self.elements[:6]) + (" ..." if len(self.elements) > 6 else "")
        return (f"{self.solution} {'linear' if self.linear else 'nonlinear'} loop through "
                f"{len(self.elements)} element(s) ({shown}): {self.n_variables} variables, "
                f"{self.n_unknowns} unknowns; {self.reason}")


@dataclass(frozen=True)
class AlgebraicBlock:
    """An implicit algebraic block ``r(x, u, p, z) = 0`` of an ODE system.

    For a linear block ``r = M z - b``: ``M`` is :attr:`jacobian` (entries ``dr_i/dz_j``) and
    ``b = -r(z = 0)``. Residuals may use the unknowns of earlier blocks; the right-hand side and
    the outputs of the system use these unknowns like any other variable.

    Attributes
    ----------
    name : str
        ``"loop<k>"``: the block's index in the system.
    elements : tuple of str
        The elements of the loop (for messages).
    unknowns : tuple of sympy.Symbol
        ``z``, named after the bond variable each stands for (``<element>.e`` / ``.f``).
    residuals : tuple of sympy.Expr
        ``r``, one per unknown.
    jacobian : tuple of ((int, int), sympy.Expr)
        Non-zero entries of ``dr/dz``.
    linear : bool
        ``r`` is affine in ``z``.
    parametric : bool
        ``dr/dz`` depends on parameters only: one factorisation per parameter set.
    """

    name: str
    elements: tuple[str, ...]
    unknowns: tuple[sympy.Symbol, ...]
    residuals: tuple[sympy.Expr, ...]
    jacobian: tuple[tuple[tuple[int, int], sympy.Expr], ...]
    linear: bool
    parametric: bool

    @property
    def size(self) -> int:
        return len(self.unknowns)

    def describe(self) -> str:
        shown = ", ".join(repr(e) for e in self.elements[:8])
        more = f" and {len(self.elements) - 8} more" if len(self.elements) > 8 else ""
        return f"the algebraic loop {self.name} through {shown}{more}"

    def lines(self, limit: int = 12) -> list[str]:
        kind = ("linear, factored once per parameter set" if self.linear and self.parametric
                else "linear" if self.linear else "nonlinear, Newton")
        out = [f"  implicit block {self.name} ({kind}): {self.size} unknown(s), "
               f"{len(self.jacobian)} non-zeros, through {', '.join(self.elements[:8])}"
               f"{' ...' if len(self.elements) > 8 else ''}"]
        for r in self.residuals[:limit]:
            out.append(f"    0 = {r}")
        if self.size > limit:
            out.append(f"    ... ({self.size - limit} more residuals)")
        return out


def eliminate(vs: list[sympy.Symbol], exprs: dict[sympy.Symbol, sympy.Expr]
              ) -> tuple[list[sympy.Symbol], dict[sympy.Symbol, sympy.Expr], list[sympy.Expr]]:
    """Bounded elimination of a loop ``v = exprs[v]`` (v in ``vs``).

    Returns the unknowns ``z`` left, for every variable of the loop its expression in them (an
    unknown maps to itself) and the residuals ``z - expr(z)``, one per unknown. A variable is substituted into its users when that does not make
    any equation reference more than a few unknowns, cheapest first; the cost is linear in the
    size of the loop for networks of bounded degree.
    """
    inloop = set(vs)
    e = dict(exprs)
    deps = {v: set(e[v].free_symbols) & inloop for v in vs}
    users: dict[sympy.Symbol, set[sympy.Symbol]] = {v: set() for v in vs}
    for v in vs:
        for d in deps[v]:
            users[d].add(v)
    order = {v: k for k, v in enumerate(vs)}
    alive = set(vs)
    size = {v: _tree_size(e[v]) for v in vs}

    def cost(v: sympy.Symbol) -> int:
        return len(users[v]) * len(deps[v])

    heap = [(cost(v), order[v], v) for v in vs]
    heapq.heapify(heap)
    eliminated: list[sympy.Symbol] = []
    while heap:
        c, _, v = heapq.heappop(heap)
        if v not in alive or c != cost(v):
            continue
        if v in deps[v]:
            continue
        dv = deps[v]
        if any(len((deps[w] - {v}) | dv) > _MAX_DEPS or size[w] + size[v] > _MAX_SIZE
               for w in users[v]):
            continue
        ev = e[v]
        for w in users[v]:
            e[w] = subs_raw(e[w], {v: ev})
            size[w] += size[v]
            deps[w].discard(v)
            deps[w] |= dv
            for d in dv:
                users[d].add(w)
        for d in dv:
            users[d].discard(v)
        touched = users[v] | dv
        users[v] = set()
        alive.discard(v)
        eliminated.append(v)
        for w in touched:
            if w in alive:
                heapq.heappush(heap, (cost(w), order[w], w))
    unknowns = [v for v in vs if v in alive]
    final: dict[sympy.Symbol, sympy.Expr] = {v: v for v in unknowns}
    for v in reversed(eliminated):
        ex = e[v]
        # evaluated: a flat sum per variable (unevaluated, the back substitution would nest
        # the shared expressions of its unknowns into trees that grow along the network)
        final[v] = ex.xreplace({d: final[d] for d in ex.free_symbols if d in final})
    return unknowns, final, [sympy.Add(z, sympy.Mul(-1, e[z], evaluate=False), evaluate=False)
                             for z in unknowns]


_RAW = (sympy.Add, sympy.Mul)


def subs_raw(ex: sympy.Expr, mapping: dict[sympy.Symbol, sympy.Expr]) -> sympy.Expr:
    """``ex.xreplace(mapping)`` without re-canonicalising the sums and products on the way up.

    ``xreplace`` rebuilds every ancestor of a replaced symbol through sympy's automatic
    simplification (sorting and merging the terms of each sum and product), which is most of
    the cost of eliminating a large network; here sums and products are rebuilt unevaluated,
    so the result is the same expression as a tree, evaluated where it is used (coefficients
    read by :func:`linear_coefficients`, printing, lambdify). Other nodes are rebuilt as usual.
    """
    if not mapping:
        return ex
    return xreplace_rebuilding(ex, mapping, lambda e, args: isinstance(e, _RAW))


def xreplace_rebuilding(ex: sympy.Expr, mapping: dict[sympy.Symbol, sympy.Expr],
                        unevaluated: Callable[[sympy.Expr, list[sympy.Expr]], bool]
                        ) -> sympy.Expr:
    """``ex.xreplace(mapping)``, rebuilding the changed nodes for which
    ``unevaluated(node, new_args)`` is true with ``evaluate=False`` (the others as usual)."""
    def rec(e: sympy.Expr) -> sympy.Expr:
        got = mapping.get(e)  # type: ignore[call-overload]
        if got is not None:
            return got
        if e.is_Atom:
            return e
        args = [rec(a) for a in e.args]
        if all(a is b for a, b in zip(args, e.args)):
            return e
        if unevaluated(e, args):
            return e.func(*args, evaluate=False)
        return e.func(*args)
    return rec(ex)


def linear_coefficients(ex: sympy.Expr, zset: set[sympy.Symbol]
                        ) -> dict[sympy.Symbol, sympy.Expr] | None:
    """``{z: d ex / d z}`` when ``ex`` is affine in the symbols ``zset`` (read off its tree,
    much cheaper than ``sympy.diff`` on the nested sums a network gives), else ``None``."""
    Terms = list[tuple[sympy.Expr, ...]]  # a coefficient as a sum of products of factors

    def lin(e: sympy.Expr) -> dict[sympy.Symbol, Terms] | None:
        if not (e.free_symbols & zset):
            return {}
        if e in zset:
            return {e: [()]}  # type: ignore[dict-item]
        if e.is_Add:
            acc: dict[sympy.Symbol, Terms] = {}
            for a in e.args:
                r = lin(a)
                if r is None:
                    return None
                for z, v in r.items():
                    acc.setdefault(z, []).extend(v)
            return acc
        if e.is_Mul:
            dep = [a for a in e.args if a.free_symbols & zset]
            if len(dep) != 1:
                return None
            rest = tuple(a for a in e.args if a is not dep[0])
            r = lin(dep[0])
            if r is None:
                return None
            return {z: [rest + t for t in v] for z, v in r.items()}
        return None  # a power or a function of an unknown: nonlinear
    got = lin(ex)
    if got is None:
        return None
    # the products are built once, at the end (no sympy arithmetic on the way up the tree)
    return {z: sympy.Add(*[sympy.Mul(*t) for t in v]) for z, v in got.items()}


def _tree_size(ex: sympy.Expr) -> int:
    return sum(1 for _ in sympy.preorder_traversal(ex))


def make_block(name: str, elements: tuple[str, ...], unknowns: list[sympy.Symbol],
               residuals: list[sympy.Expr], states: set[sympy.Symbol],
               inputs: set[sympy.Symbol], earlier: set[sympy.Symbol]) -> AlgebraicBlock:
    """An :class:`AlgebraicBlock` with its sparse Jacobian, after checking that it is regular."""
    zset = set(unknowns)
    col = {z: j for j, z in enumerate(unknowns)}
    jac: list[tuple[tuple[int, int], sympy.Expr]] = []
    linear = True
    parametric = True
    varying = states | inputs | earlier
    for i, r in enumerate(residuals):
        got = linear_coefficients(r, zset)
        if got is None:
            linear = False
            coeffs = {z: sympy.diff(r, z) for z in r.free_symbols & zset}
        else:
            coeffs = got
        for z in sorted(coeffs, key=col.__getitem__):
            d = coeffs[z]
            if d == 0:
                continue
            fs = d.free_symbols
            if fs & zset:
                linear = False
            if fs & (varying | zset):
                parametric = False
            jac.append(((i, col[z]), d))
    block = AlgebraicBlock(name, elements, tuple(unknowns), tuple(residuals), tuple(jac),
                           linear, parametric)
    _check_structure(block)
    return block


def max_matching(n: int, adj: list[list[int]]) -> list[int]:
    """Maximum bipartite matching of rows ``0..n-1`` to columns (``adj[i]``: the columns of row
    ``i``): ``match[j]`` is the row matched to column ``j`` or -1. A greedy pass, then one
    iterative depth-first augmenting path per unmatched row (Kuhn); for the bounded-degree
    blocks of a network the greedy pass leaves few rows and each path is short. (No networkx:
    importing it costs a large part of a small model's compile.)"""
    match = [-1] * n
    row_of = [-1] * n
    for i in range(n):
        for j in adj[i]:
            if match[j] < 0:
                match[j], row_of[i] = i, j
                break
    for root in range(n):
        if row_of[root] >= 0:
            continue
        seen = [False] * n
        # stack of (row, index of its next column to try); parent column per row on the path
        stack = [(root, 0)]
        via: list[int] = []
        done = False
        while stack and not done:
            i, k = stack[-1]
            if k >= len(adj[i]):
                stack.pop()
                if via:
                    via.pop()
                continue
            stack[-1] = (i, k + 1)
            j = adj[i][k]
            if seen[j]:
                continue
            seen[j] = True
            if match[j] < 0:  # augment along the path
                via.append(j)
                for (r, _), c in zip(stack, via):
                    match[c], row_of[r] = r, c
                done = True
            else:
                via.append(j)
                stack.append((match[j], 0))
    return match


def _check_structure(block: AlgebraicBlock) -> None:
    """Reject a block whose Jacobian is structurally singular (no perfect matching)."""
    n = block.size
    adj: list[list[int]] = [[] for _ in range(n)]
    for (i, j), _ in block.jacobian:
        adj[i].append(j)
    match = max_matching(n, adj)
    matched = sum(1 for j in range(n) if match[j] >= 0)
    if matched < n:
        free = [block.unknowns[j] for j in range(n) if match[j] < 0]
        raise AlgebraicLoopError(
            f"{block.describe()} is singular: its {n} equations fix only {matched} of its "
            f"unknowns (e.g. {', '.join(str(z) for z in free[:4])} is left undetermined). "
            "This is an ill-posed circuit (a loop of ideal sources, a short across an ideal "
            "source, or a node with no path to ground); add a resistance")


def symbolic_solve(eqs: list[sympy.Expr], unknowns: list[sympy.Symbol], what: str,
                   err: type[Exception]) -> dict[sympy.Symbol, sympy.Expr] | None:
    """Closed-form solution of a linear system, ``None`` when it is nonlinear in the unknowns."""
    try:
        A, b = sympy.linear_eq_to_matrix(eqs, unknowns)
    except NonlinearError:
        return None
    if len(unknowns) == 1:
        a = sympy.cancel(A[0, 0])
        if a == 0:
            raise err(f"{what} is singular (its coefficient vanishes identically); this is an "
                      "ill-posed circuit (a loop of ideal sources or a short across one)")
        return {unknowns[0]: b[0] / a}
    det = sympy.cancel(A.det(method="berkowitz"))
    if det == 0:
        raise err(f"{what} is singular (determinant zero); this is an ill-posed circuit (a loop "
                  "of ideal sources or a short across one)")
    sol = A.LUsolve(b)
    return {u: sympy.together(s) for u, s in zip(unknowns, sol)}
