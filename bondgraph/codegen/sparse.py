"""The state-linear part of a large system, for C emission that grows linearly with its size.

A bond-graph model is mostly junction structure and linear elements: ``f(x, u, p) = A(p) x +
r(x, u, p)`` with a sparse ``A`` whose entries depend on parameters only and a small remainder
``r`` (sources, nonlinear laws). :func:`linear_split` finds ``A`` by walking each expression's
sums and products (no differentiation, no expansion), and the Jacobian follows as ``A`` plus the
derivatives of the remainder's terms that contain each state. This is what makes generating C
for an N = 500 chain a matter of seconds: sympy's ``diff`` (milliseconds per entry), ``cse`` and
C printer are used only on the remainder.

:func:`sparse_bodies` emits the bodies of :class:`~bondgraph.codegen.cemit.CFunctions` for it:
``q[]`` holds the ``nnz`` coefficients of ``A`` (``P_pre``), then the parameter-only
subexpressions of the remainder (:mod:`.hoist`); ``dx = A x`` is a loop over the rows of a
compressed-sparse-row pattern in static arrays, followed by ``dx[i] += r_i``; the Jacobian
copies the coefficients and adds the remainder's derivatives. The bodies without ``q[]`` compute
it on the stack first (``n_derived`` doubles).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping

import sympy

from .cprint import CodegenError, CPrinter, body, check, fast_print
from .hoist import hoist

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["AffineParts", "linear_split", "affine_parts", "sparse_bodies", "grouped"]

_ZERO = sympy.Integer(0)
_ONE = sympy.Integer(1)


def linear_split(e: sympy.Expr, states: frozenset[sympy.Symbol],
                 varying: frozenset[sympy.Symbol]) -> tuple[dict[sympy.Symbol, sympy.Expr],
                                                            sympy.Expr]:
    """``e = sum_j c_j x_j + r``: coefficients ``c_j`` free of ``varying`` (states and inputs).

    Only sums and products by ``varying``-free factors are opened; anything else (a product of
    two varying factors, a function of a state, a quotient by a state) stays in ``r``, so the
    split is exact and costs one walk over the expression.
    """
    fs = e.free_symbols
    if not (fs & states):
        return {}, e
    if e.is_Symbol:
        return {e: _ONE}, _ZERO
    if e.is_Add:
        coeffs: dict[sympy.Symbol, sympy.Expr] = {}
        rest: list[sympy.Expr] = []
        for a in e.args:
            c, r = linear_split(a, states, varying)
            for s, v in c.items():
                coeffs[s] = coeffs[s] + v if s in coeffs else v
            if r != 0:
                rest.append(r)
        return coeffs, sympy.Add(*rest)
    if e.is_Mul:
        var = [a for a in e.args if a.free_symbols & varying]
        if len(var) == 1:
            k = sympy.Mul(*[a for a in e.args if not (a.free_symbols & varying)])
            c, r = linear_split(var[0], states, varying)
            return {s: k * v for s, v in c.items()}, (k * r if r != 0 else _ZERO)
    return {}, e


@dataclass(frozen=True)
class AffineParts:
    """``f = A x + r`` and the sparse Jacobian of a system.

    Attributes
    ----------
    entries : tuple of (int, int, sympy.Expr)
        ``(row, column, coefficient)`` of the non-zero entries of ``A(p)``, row-major.
    rest : tuple of (int, sympy.Expr)
        ``(row, r_row)`` for the rows with a non-zero remainder.
    jac_index : tuple of (int, int)
        Non-zero entries of ``df/dx``, row-major.
    jac_from_a : tuple of int
        Per Jacobian entry, the index into :attr:`entries` of its ``A`` part, or -1.
    jac_rest : tuple of (int, sympy.Expr)
        ``(k, d r_i / d x_j)`` for the Jacobian entries ``k`` with a remainder part.
    """

    entries: tuple[tuple[int, int, sympy.Expr], ...]
    rest: tuple[tuple[int, sympy.Expr], ...]
    jac_index: tuple[tuple[int, int], ...]
    jac_from_a: tuple[int, ...]
    jac_rest: tuple[tuple[int, sympy.Expr], ...]

    def jacobian(self) -> dict[tuple[int, int], sympy.Expr]:
        """The Jacobian entries as expressions (``A`` part plus remainder part)."""
        out: dict[tuple[int, int], sympy.Expr] = {}
        rest = dict(self.jac_rest)
        for k, (ij, a) in enumerate(zip(self.jac_index, self.jac_from_a)):
            out[ij] = (self.entries[a][2] if a >= 0 else _ZERO) + rest.get(k, _ZERO)
        return out


def affine_parts(system: "ODESystem") -> AffineParts:
    """Split every rhs row into ``A(p) x + r`` and assemble the sparse Jacobian (linear time)."""
    xs = system.state_symbols
    col = {s: j for j, s in enumerate(xs)}
    states = frozenset(xs)
    varying = states | frozenset(system.input_symbols)
    entries: list[tuple[int, int, sympy.Expr]] = []
    rest: list[tuple[int, sympy.Expr]] = []
    jac: dict[tuple[int, int], list[object]] = {}
    for i, f in enumerate(system.rhs):
        coeffs, r = linear_split(sympy.sympify(f, strict=True), states, varying)
        for s in sorted(coeffs, key=col.__getitem__):
            if coeffs[s] != 0:
                jac[(i, col[s])] = [len(entries), None]
                entries.append((i, col[s], coeffs[s]))
        if r == 0:
            continue
        rest.append((i, r))
        terms = sympy.Add.make_args(r)
        for s in r.free_symbols & states:
            d = sympy.Add(*[sympy.diff(t, s) for t in terms if s in t.free_symbols])
            if d != 0:
                jac.setdefault((i, col[s]), [-1, None])[1] = d
    index = tuple(sorted(jac))
    return AffineParts(tuple(entries), tuple(rest), index,
                       tuple(int(jac[k][0]) for k in index),  # type: ignore[call-overload]
                       tuple((k, jac[ij][1]) for k, ij in enumerate(index)  # type: ignore[misc]
                             if jac[ij][1] is not None))


def _ints(vals: list[int] | tuple[int, ...]) -> str:
    return ", ".join(map(str, vals)) or "0"


_PARAM = re.compile(r"p\[(\d+)\]")
_GROUP_MIN = 4


def grouped(lines: list[str], target: str = "q") -> list[str]:
    """``q[k] = h(p[i], p[j]);`` statements of one shape (the same ``h``) as one loop over a
    static table of ``(k, i, j)``: straight-line code of thousands of stores through pointers
    costs the C compiler's alias analysis quadratic time, a loop costs it nothing. ``target``
    is the array written (``q`` or a work array)."""
    groups: dict[str, list[list[int]]] = {}
    cut = len(target) + 1
    for ln in lines:
        dst, rhs = ln[cut:].split("] = ", 1)
        shape = _PARAM.sub("p[@]", rhs)
        groups.setdefault(shape, []).append([int(dst)] + [int(m) for m in _PARAM.findall(rhs)])
    out: list[str] = []
    for g, (shape, rows) in enumerate(groups.items()):
        if len(rows) < _GROUP_MIN:
            for r in rows:
                parts = shape.split("p[@]")
                out.append(f"{target}[{r[0]}] = " + "".join(
                    a + (f"p[{r[i + 1]}]" if i + 1 < len(parts) else "")
                    for i, a in enumerate(parts)))
            continue
        parts = shape.split("p[@]")
        expr = "".join(a + (f"p[t_[{i + 1}]]" if i + 1 < len(parts) else "")
                       for i, a in enumerate(parts))
        table = ", ".join("{" + _ints(r) + "}" for r in rows)
        out.append(f"{{ static const int g{g}_[{len(rows)}][{len(rows[0])}] = {{{table}}};")
        out.append(f"  for (int k = 0; k < {len(rows)}; ++k) {{ const int *t_ = g{g}_[k]; "
                   f"{target}[t_[0]] = {expr} }} }}")
    return out


def sparse_bodies(system: "ODESystem", parts: AffineParts, names: Mapping[sympy.Symbol, str],
                  cse: bool) -> dict[str, object]:
    """The fields of :class:`~bondgraph.codegen.cemit.CFunctions` for the sparse layout."""
    n = system.n_states
    nnz = len(parts.entries)
    pr = CPrinter(names)
    try:
        pre = [f"q[{k}] = {fast_print(c, pr)};" for k, (_, _, c) in enumerate(parts.entries)]
    except Exception as exc:  # pragma: no cover - sympy raises many types
        raise CodegenError(f"system {system.name!r}: cannot print the linear coefficients as C "
                           f"({type(exc).__name__}: {exc})") from None
    check(pr, "linear coefficients", system.name)
    pre = grouped(pre)
    rest_exprs = [r for _, r in parts.rest] + [d for _, d in parts.jac_rest]
    derived, rewritten = hoist(rest_exprs, system.parameter_symbols)
    qnames = dict(names)
    for k, (q, _) in enumerate(derived):
        qnames[q] = f"q[{nnz + k}]"
    pre_tail = body([e for _, e in derived], "q", names, "derived parameters", system.name, cse,
                    rows=[nnz + k for k in range(len(derived))])
    nr = len(parts.rest)
    rowptr = [0] * (n + 1)
    for i, _, _ in parts.entries:
        rowptr[i + 1] += 1
    for i in range(n):
        rowptr[i + 1] += rowptr[i]
    cols = [j for _, j, _ in parts.entries]
    rhs_q = [f"static const int rp_[{n + 1}] = {{{_ints(rowptr)}}};",
             f"static const int ci_[{max(nnz, 1)}] = {{{_ints(cols)}}};",
             f"for (int i = 0; i < {n}; ++i) {{",
             "    double s = 0.0;",
             "    for (int k = rp_[i]; k < rp_[i + 1]; ++k) s += q[k] * x[ci_[k]];",
             "    dx[i] = s;",
             "}"]
    tail = body(rewritten[:nr], "dx", qnames, "right-hand side", system.name, cse,
                rows=[i for i, _ in parts.rest], op="+=")
    nj = len(parts.jac_index)
    jac_q = [f"static const int ja_[{max(nj, 1)}] = {{{_ints(parts.jac_from_a)}}};",
             f"for (int k = 0; k < {nj}; ++k) jac[k] = ja_[k] >= 0 ? q[ja_[k]] : 0.0;"]
    jtail = body(rewritten[nr:], "jac", qnames, "Jacobian", system.name, cse,
                 rows=[k for k, _ in parts.jac_rest], op="+=")
    pre_body = "\n".join(pre + ([pre_tail] if pre_tail else []))
    rhs_q_body = "\n".join(rhs_q + ([tail] if tail else []))
    jac_q_body = "\n".join(jac_q + ([jtail] if jtail else []))
    nq = max(nnz + len(derived), 1)

    def standalone(b: str) -> str:  # the body over p alone: q[] on the stack first
        return "\n".join([f"double q[{nq}];", "{", *pre_body.splitlines(), "}", "{",
                          *b.splitlines(), "}"])
    return {"rhs_body": standalone(rhs_q_body), "jac_body": standalone(jac_q_body),
            "jac_index": parts.jac_index, "n_derived": nnz + len(derived),
            "pre_body": pre_body, "rhs_q_body": rhs_q_body, "jac_q_body": jac_q_body}
