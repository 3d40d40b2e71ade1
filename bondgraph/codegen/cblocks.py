"""C code of implicit algebraic blocks: a dense LU in the generated code, no external library.

A system with :class:`~bondgraph.algebraic.AlgebraicBlock` s evaluates ``f(x, u, p, z)`` after
solving ``r(x, u, p, z) = 0`` block by block. :func:`emit_blocks` writes the C for that, with
``@P@`` standing for the function prefix (filled in by
:meth:`~bondgraph.codegen.cemit.CFunctions.definitions`):

* ``@P@_lu`` / ``@P@_lus``: LU factorisation with partial pivoting (row-major, pivots stored as
  doubles so a factor fits in ``q[]``) and its solve; a pivot below ``1e-13`` of the largest, or
  a non-finite entry, is *singular*;
* per block one of four kinds, chosen here (:attr:`BlockCode.kinds`):

  ``affine``  the matrix ``M`` depends on parameters only and the residuals are affine in
              ``(x, u, earlier z)`` with parameter-only coefficients (every linear network):
              ``P_pre`` computes ``Z = -M^-1 [K k0]`` once per parameter set and an evaluation
              is ``z = Z [v; 1]`` over the few variables ``v`` the block reads;
  ``lu``      ``M`` depends on parameters only (up to :data:`LU_ONCE_MAX` unknowns): ``P_pre``
              stores its LU factors in ``q[]``, an evaluation is one residual and one solve;
  ``direct``  a linear block whose ``M`` varies (a modulated resistor): factored per evaluation;
  ``newton``  a nonlinear block: damped Newton iterations with the analytic Jacobian from
              ``z = 0`` (the same iteration and stopping rule as :mod:`bondgraph.implicit`);

* ``@P@_zsolve(x, u, p, q, z)`` solves all blocks in order and ``@P@_zjac(x, u, p, q, z, D)``
  gives ``D = dz/dx`` by implicit differentiation (``-M^-1 (r_x + r_z' D')``, exact).

Failures are status codes (0 is success): :data:`STATUS_BASE` ``+ 2 k`` when block ``k`` is
singular, ``+ 2 k + 1`` when its Newton iterations do not converge; a singular parameter-only
matrix is found by ``P_pre`` and kept in the status slot of ``q[]``. :func:`block_status`
turns a code into an :class:`~bondgraph.errors.AlgebraicSolveError` message naming the loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import sympy

from ..algebraic import linear_coefficients
from .cprint import CodegenError, CPrinter, check, fast_print
from .sparse import grouped

if TYPE_CHECKING:  # pragma: no cover
    from ..algebraic import AlgebraicBlock
    from ..odesystem import ODESystem
    from .cemit import CFunctions

__all__ = ["BlockCode", "emit_blocks", "block_status", "STATUS_BASE", "LU_ONCE_MAX",
           "STACK_MAX"]

#: First status code of a block failure (below it: the stepper's own codes, see ``csteps``).
STATUS_BASE = 16
#: A parameter-only matrix whose residuals are not affine is kept factored in ``q[]`` up to
#: this many unknowns (beyond, it is factored per evaluation: ``q[]`` lives on the stack).
LU_ONCE_MAX = 64
#: Matrices up to this many entries live on the stack, larger ones are allocated.
STACK_MAX = 4096

_HELPERS = """
#include <stdlib.h>
/* LU factorisation with partial pivoting of the row-major n x n matrix A, in place; row swaps
   in piv[] (as doubles). Returns 1 when A is singular (a non-finite entry, or a pivot below
   1e-13 of the largest), else 0. */
static inline int @P@_lu(int n, double *A, double *piv)
{
    double big = 0.0, small = HUGE_VAL;
    for (int c = 0; c < n; ++c) {
        int r0 = c;
        double best = fabs(A[c * n + c]);
        for (int r = c + 1; r < n; ++r)
            if (fabs(A[r * n + c]) > best) { best = fabs(A[r * n + c]); r0 = r; }
        piv[c] = (double)r0;
        if (!(best > 0.0) || !isfinite(best)) return 1;
        if (r0 != c)
            for (int k = 0; k < n; ++k) {
                const double t = A[c * n + k]; A[c * n + k] = A[r0 * n + k]; A[r0 * n + k] = t;
            }
        const double d = A[c * n + c];
        if (best > big) big = best;
        if (best < small) small = best;
        for (int r = c + 1; r < n; ++r) {
            const double m = A[r * n + c] / d;
            A[r * n + c] = m;
            if (m == 0.0) continue;
            for (int k = c + 1; k < n; ++k) A[r * n + k] -= m * A[c * n + k];
        }
    }
    return (n == 0 || small > 1e-13 * big) ? 0 : 1;
}

/* Solve A z = b with the factors of @P@_lu; b becomes z. */
static inline void @P@_lus(int n, const double *A, const double *piv, double *b)
{
    for (int c = 0; c < n; ++c) {
        const int r = (int)piv[c];
        if (r != c) { const double t = b[c]; b[c] = b[r]; b[r] = t; }
    }
    for (int i = 0; i < n; ++i) {
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= A[i * n + k] * b[k];
        b[i] = s;
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = b[i];
        for (int k = i + 1; k < n; ++k) s -= A[i * n + k] * b[k];
        b[i] = s / A[i * n + i];
    }
}
"""


@dataclass(frozen=True)
class BlockCode:
    """The C of a system's implicit blocks (``@P@`` is the function prefix).

    Attributes
    ----------
    n_z : int
        Unknowns of all blocks (length of ``z[]``).
    nq : int
        Doubles the blocks append to ``q[]`` (factors, affine maps, the status slot last).
    status_index : int
        Index in ``q[]`` of the status slot written by ``P_pre``.
    functions : str
        The helpers, the per-block functions, ``P_zsolve`` and ``P_zjac``.
    pre : str
        Statements of ``P_pre`` (after the hoisted parameter terms).
    kinds : tuple of str
        Per block: ``"affine"``, ``"lu"``, ``"direct"`` or ``"newton"``.
    """

    n_z: int
    nq: int
    status_index: int
    functions: str
    pre: str
    kinds: tuple[str, ...]


def block_status(system: "ODESystem", status: int) -> str | None:
    """The message of a block failure code, naming the loop (``None`` for other codes)."""
    k, newton = divmod(int(status) - STATUS_BASE, 2)
    if status < STATUS_BASE or k >= len(system.blocks):
        return None
    b = system.blocks[k]
    if newton:
        return (f"Newton iterations on {b.describe()} did not converge in the compiled code; "
                "the loop may have no solution here, or several: check the nonlinear laws in it")
    return (f"{b.describe()} is singular here (its matrix has a zero or non-finite pivot): a "
            "resistance in it reached zero or infinity")


def _alloc(name: str, size: int, fail: str) -> tuple[str, str]:
    """Declaration of a work array (stack when small) and its release."""
    if size <= STACK_MAX:
        return f"double {name}[{max(size, 1)}];", ""
    return (f"double *{name} = (double *)malloc(sizeof(double) * {size});\n"
            f"if ({name} == 0) {fail}"), f"free({name});"


class _Emitter:
    def __init__(self, system: "ODESystem", names: Mapping[sympy.Symbol, str], q0: int) -> None:
        self.s = system
        self.nx = system.n_states
        self.names = dict(names)
        for i, z in enumerate(system.block_symbols):
            self.names[z] = f"z[{i}]"
        self.pr = CPrinter(self.names)
        self.q = q0
        self.funcs: list[str] = [_HELPERS]
        self.pre: list[str] = []
        self.solve: list[str] = []
        self.jac: list[str] = []
        self.kinds: list[str] = []
        self.zpos = {z: i for i, z in enumerate(system.block_symbols)}

    def c(self, e: sympy.Expr) -> str:
        try:
            return fast_print(sympy.sympify(e, strict=True), self.pr)
        except CodegenError:
            raise
        except Exception as exc:  # sympy raises many types for unprintable expressions
            raise CodegenError(f"system {self.s.name!r}: cannot print an algebraic block as C "
                               f"({type(exc).__name__}: {exc})") from None

    # ---------------------------------------------------------------- per-block functions
    def residual_fn(self, k: int, b: "AlgebraicBlock") -> None:
        rows = "".join(f"    r[{i}] = {self.c(r)};\n" for i, r in enumerate(b.residuals))
        self.funcs.append(f"static inline void @P@_r{k}(const double *x, const double *u, "
                          "const double *p, const double *z, double *r)\n{\n"
                          f"    (void)x; (void)u; (void)p; (void)z;\n{rows}}}\n")

    def matrix_fn(self, k: int, b: "AlgebraicBlock") -> None:
        n = b.size
        vals = [f"w[{j}] = {self.c(e)};" for j, (_, e) in enumerate(b.jacobian)]
        where = ", ".join(str(i * n + j) for (i, j), _ in b.jacobian) or "0"
        nw = max(len(b.jacobian), 1)
        body = "\n".join("    " + ln for ln in grouped(vals, "w"))
        self.funcs.append(
            f"static inline void @P@_m{k}(const double *x, const double *u, const double *p, "
            "const double *z, double *M)\n{\n"
            "    (void)x; (void)u; (void)p; (void)z;\n"
            f"    static const int at_[{nw}] = {{{where}}};\n"
            f"    double w[{nw}];\n{body}\n"
            f"    for (int i = 0; i < {n * n}; ++i) M[i] = 0.0;\n"
            f"    for (int k = 0; k < {len(b.jacobian)}; ++k) M[at_[k]] += w[k];\n}}\n")

    def rx_fn(self, k: int, b: "AlgebraicBlock", a: int) -> None:
        """``R = dr/dx + dr/dz_earlier D`` (n x NX) at the solution."""
        nx = self.nx
        xs = {s: j for j, s in enumerate(self.s.state_symbols)}
        lines = [f"    for (int i = 0; i < {b.size * nx}; ++i) R[i] = 0.0;"]
        for i, r in enumerate(b.residuals):
            for s in sorted(r.free_symbols, key=str):
                if s in xs:
                    lines.append(f"    R[{i * nx + xs[s]}] += {self.c(sympy.diff(r, s))};")
                elif s in self.zpos and self.zpos[s] < a:
                    lines.append(f"    {{ const double c_ = {self.c(sympy.diff(r, s))};\n"
                                 f"      for (int j = 0; j < {nx}; ++j) R[{i * nx} + j] += "
                                 f"c_ * D[{self.zpos[s] * nx} + j]; }}")
        self.funcs.append(f"static inline void @P@_rx{k}(const double *x, const double *u, "
                          "const double *p, const double *z, const double *D, double *R)\n{\n"
                          "    (void)x; (void)u; (void)p; (void)z; (void)D;\n"
                          + "\n".join(lines) + "\n}\n")

    # ---------------------------------------------------------------- kinds
    def affine_map(self, b: "AlgebraicBlock", a: int
                   ) -> tuple[list[tuple[int, int]], dict[tuple[int, int], sympy.Expr]] | None:
        """Columns ``(kind, index)`` of ``v`` (0: x, 1: u, 2: z, 3: the constant 1) and the
        entries of ``K`` with ``r = M z_own + K v``, when every coefficient is parameter-only."""
        s = self.s
        params = set(s.parameter_symbols)
        var: dict[sympy.Symbol, tuple[int, int]] = {}
        for kind, group in ((0, s.state_symbols), (1, s.input_symbols)):
            for j, q in enumerate(group):
                var[q] = (kind, j)
        for z, j in self.zpos.items():
            if j < a:
                var[z] = (2, j)
        own = set(b.unknowns)
        cols: list[tuple[int, int]] = []
        where: dict[tuple[int, int], int] = {}
        K: dict[tuple[int, int], sympy.Expr] = {}
        zero = {q: sympy.Integer(0) for q in (*var, *own)}
        for i, r in enumerate(b.residuals):
            fs = r.free_symbols
            if fs - params - own - set(var):
                return None  # a later block's unknown cannot occur; be safe
            co = linear_coefficients(r, set(fs & (own | set(var))))
            if co is None:
                return None
            terms = [(var[q], c) for q, c in co.items() if q not in own]
            k0 = r.xreplace(zero)
            terms.append(((3, 0), k0))
            for col, c in terms:
                if c.free_symbols - params:
                    return None
                if c == 0:
                    continue
                if col not in where:
                    where[col] = len(cols)
                    cols.append(col)
                key = (i, where[col])
                K[key] = K.get(key, sympy.Integer(0)) + c
        return cols, K

    def block(self, k: int, b: "AlgebraicBlock", a: int) -> None:
        n = b.size
        code = STATUS_BASE + 2 * k
        aff = self.affine_map(b, a) if b.linear and b.parametric else None
        if aff is not None:
            self.kinds.append("affine")
            self.affine(k, b, a, aff, code)
            return
        self.residual_fn(k, b)
        self.matrix_fn(k, b)
        self.rx_fn(k, b, a)
        own0 = f"for (int i = 0; i < {n}; ++i) z[{a} + i] = 0.0;"
        if b.linear and b.parametric and n <= LU_ONCE_MAX:
            self.kinds.append("lu")
            off = self.q
            self.q += n * n + n
            self.pre.append(f"@P@_m{k}(0, 0, p, 0, q + {off});\n"
                            f"if (q[@S@] == 0.0 && @P@_lu({n}, q + {off}, q + {off + n * n})) "
                            f"q[@S@] = {code}.0;")
            self.solve.append(
                f"{{   /* loop{k}: one solve with the factors of @P@_pre */\n"
                f"    double r[{n}];\n    {own0}\n    @P@_r{k}(x, u, p, z, r);\n"
                f"    @P@_lus({n}, q + {off}, q + {off + n * n}, r);\n"
                f"    for (int i = 0; i < {n}; ++i) z[{a} + i] = -r[i];\n}}")
            self.jac_solve(k, b, a, f"q + {off}", f"q + {off + n * n}", "", "")
            return
        decl, free = _alloc("M", n * n, f"return {code};")
        if b.linear:
            self.kinds.append("direct")
            self.solve.append(
                f"{{   /* loop{k}: linear, factored at every evaluation */\n"
                f"    double r[{n}], piv[{n}];\n    {decl}\n    {own0}\n"
                f"    @P@_r{k}(x, u, p, z, r);\n    @P@_m{k}(x, u, p, z, M);\n"
                f"    if (@P@_lu({n}, M, piv)) {{ {free} return {code}; }}\n"
                f"    @P@_lus({n}, M, piv, r);\n    {free}\n"
                f"    for (int i = 0; i < {n}; ++i) z[{a} + i] = -r[i];\n}}")
        else:
            self.kinds.append("newton")
            self.solve.append(self.newton(k, n, a, decl, free, code))
        self.jac_solve(k, b, a, "M", "piv", decl, free, refactor=True)

    def newton(self, k: int, n: int, a: int, decl: str, free: str, code: int) -> str:
        return f"""{{   /* loop{k}: nonlinear, damped Newton with the analytic Jacobian */
    double r[{n}], rc[{n}], dz[{n}], zk[{n}], piv[{n}];
    {decl}
    double nr = 0.0, nc = 0.0;
    int ok = 0;
    for (int i = 0; i < {n}; ++i) {{ zk[i] = 0.0; z[{a} + i] = 0.0; }}
    @P@_r{k}(x, u, p, z, r);
    for (int i = 0; i < {n}; ++i) nr += r[i] * r[i];
    nr = sqrt(nr);
    for (int it = 0; it < 60 && !ok; ++it) {{
        if (!isfinite(nr)) break;
        for (int i = 0; i < {n}; ++i) z[{a} + i] = zk[i];
        @P@_m{k}(x, u, p, z, M);
        if (@P@_lu({n}, M, piv)) break;
        for (int i = 0; i < {n}; ++i) dz[i] = r[i];
        @P@_lus({n}, M, piv, dz);
        double lam = 1.0;
        for (;;) {{
            for (int i = 0; i < {n}; ++i) z[{a} + i] = zk[i] - lam * dz[i];
            @P@_r{k}(x, u, p, z, rc);
            nc = 0.0;
            for (int i = 0; i < {n}; ++i) nc += rc[i] * rc[i];
            nc = isfinite(nc) ? sqrt(nc) : HUGE_VAL;
            if (nc <= (1.0 - 1e-4 * lam) * nr || lam < 1e-6) break;
            lam *= 0.5;
        }}
        double sd = 0.0, sz = 0.0;
        for (int i = 0; i < {n}; ++i) {{
            sd += dz[i] * dz[i];
            zk[i] = z[{a} + i];
            sz += zk[i] * zk[i];
            r[i] = rc[i];
        }}
        nr = nc;
        if (lam * sqrt(sd) <= 1e-12 * (1.0 + sqrt(sz)) || nr == 0.0) ok = 1;
    }}
    {free}
    if (!ok) return {code + 1};
    for (int i = 0; i < {n}; ++i) z[{a} + i] = zk[i];
}}"""

    def jac_solve(self, k: int, b: "AlgebraicBlock", a: int, lu: str, piv: str, decl: str,
                  free: str, refactor: bool = False) -> None:
        n, nx = b.size, self.nx
        code = STATUS_BASE + 2 * k
        rdecl, rfree = _alloc("R", n * nx, f"return 4;")
        fac = (f"    double piv[{n}];\n    {decl}\n    @P@_m{k}(x, u, p, z, M);\n"
               f"    if (@P@_lu({n}, M, piv)) {{ {free} return {code}; }}\n") if refactor else ""
        self.jac.append(
            f"{{   /* loop{k}: dz/dx = -M^-1 (r_x + r_z' dz'/dx) */\n{fac}"
            f"    {rdecl}\n    double col[{n}];\n    @P@_rx{k}(x, u, p, z, D, R);\n"
            f"    for (int j = 0; j < {nx}; ++j) {{\n"
            f"        for (int i = 0; i < {n}; ++i) col[i] = R[i * {nx} + j];\n"
            f"        @P@_lus({n}, {lu}, {piv}, col);\n"
            f"        for (int i = 0; i < {n}; ++i) D[({a} + i) * {nx} + j] = -col[i];\n"
            f"    }}\n    {rfree}\n    {free if refactor else ''}\n}}")

    def affine(self, k: int, b: "AlgebraicBlock", a: int,
               aff: tuple[list[tuple[int, int]], dict[tuple[int, int], sympy.Expr]],
               code: int) -> None:
        n, nx = b.size, self.nx
        cols, K = aff
        nc = len(cols)
        off = self.q
        self.q += n * nc
        nm, nk = len(b.jacobian), len(K)
        mvals = [f"w[{j}] = {self.c(e)};" for j, (_, e) in enumerate(b.jacobian)]
        kvals = [f"w[{nm + j}] = {self.c(e)};" for j, e in enumerate(K.values())]
        mat = ", ".join(str(i * n + j) for (i, j), _ in b.jacobian) or "0"
        kat = ", ".join(str(i * nc + c) for (i, c) in K) or "0"
        body = "\n".join("    " + ln for ln in grouped(mvals + kvals, "w"))
        self.funcs.append(f"""/* loop{k}: Z = -M^-1 K once per parameter set (q + {off}, {n} x {nc}) */
static inline int @P@_pre{k}(const double *p, double *q)
{{
    static const int mat_[{max(nm, 1)}] = {{{mat}}};
    static const int kat_[{max(nk, 1)}] = {{{kat}}};
    double *w = (double *)malloc(sizeof(double) * ({n * n + n + nm + nk + 1}));
    if (w == 0) return 4;
    double *M = w + {nm + nk}, *piv = M + {n * n};
    double *Z = q + {off};
{body}
    for (int i = 0; i < {n * n}; ++i) M[i] = 0.0;
    for (int i = 0; i < {n * nc}; ++i) Z[i] = 0.0;
    for (int j = 0; j < {nm}; ++j) M[mat_[j]] += w[j];
    for (int j = 0; j < {nk}; ++j) Z[kat_[j]] -= w[{nm} + j];
    const int bad = @P@_lu({n}, M, piv);
    if (!bad) {{
        double col[{n}];
        for (int c = 0; c < {nc}; ++c) {{
            for (int i = 0; i < {n}; ++i) col[i] = Z[i * {nc} + c];
            @P@_lus({n}, M, piv, col);
            for (int i = 0; i < {n}; ++i) Z[i * {nc} + c] = col[i];
        }}
    }}
    free(w);
    return bad ? {code} : 0;
}}
""")
        self.pre.append(f"if (q[@S@] == 0.0) q[@S@] = (double)@P@_pre{k}(p, q);")
        kinds = ", ".join(str(c[0]) for c in cols)
        idx = ", ".join(str(c[1]) for c in cols)
        self.solve.append(
            f"{{   /* loop{k}: z = Z v, Z from @P@_pre */\n"
            f"    static const int vk_[{nc}] = {{{kinds}}}, vi_[{nc}] = {{{idx}}};\n"
            f"    const double *Z = q + {off};\n    double v[{nc}];\n"
            f"    for (int c = 0; c < {nc}; ++c)\n"
            "        v[c] = vk_[c] == 0 ? x[vi_[c]] : vk_[c] == 1 ? u[vi_[c]] : "
            "vk_[c] == 2 ? z[vi_[c]] : 1.0;\n"
            f"    for (int i = 0; i < {n}; ++i) {{\n        double s = 0.0;\n"
            f"        for (int c = 0; c < {nc}; ++c) s += Z[i * {nc} + c] * v[c];\n"
            f"        z[{a} + i] = s;\n    }}\n}}")
        self.jac.append(
            f"{{   /* loop{k}: dz/dx from Z */\n"
            f"    static const int vk_[{nc}] = {{{kinds}}}, vi_[{nc}] = {{{idx}}};\n"
            f"    const double *Z = q + {off};\n"
            f"    for (int i = 0; i < {n}; ++i)\n"
            f"        for (int c = 0; c < {nc}; ++c) {{\n"
            f"            const double zc = Z[i * {nc} + c];\n"
            f"            if (vk_[c] == 0) D[({a} + i) * {nx} + vi_[c]] += zc;\n"
            f"            else if (vk_[c] == 2)\n"
            f"                for (int j = 0; j < {nx}; ++j)\n"
            f"                    D[({a} + i) * {nx} + j] += zc * D[vi_[c] * {nx} + j];\n"
            f"        }}\n}}")

    def finish(self, q0: int) -> BlockCode:
        s = self.s
        S = self.q
        nz, nx = len(s.block_symbols), self.nx
        ind = lambda rows: "".join(f"    {ln}\n" for r in rows for ln in r.splitlines())  # noqa: E731
        check(self.pr, "algebraic blocks", s.name)
        checked = [f"{code}\nfor (int i = {a}; i < {a + b.size}; ++i) if (!isfinite(z[i])) "
                   f"return {STATUS_BASE + 2 * k};"
                   for k, (code, (a, b)) in enumerate(zip(self.solve, _offsets(s)))]
        zsolve = ("static inline int @P@_zsolve(const double *x, const double *u, const double *p, "
                  "const double *q, double *z)\n{\n    (void)x; (void)u; (void)p;\n"
                  "    if (q[@S@] != 0.0) return (int)q[@S@];\n" + ind(checked)
                  + "    return 0;\n}\n")
        zjac = ("static inline int @P@_zjac(const double *x, const double *u, const double *p, "
                "const double *q, const double *z, double *D)\n{\n"
                "    (void)x; (void)u; (void)p; (void)q; (void)z;\n"
                f"    for (int i = 0; i < {nz * nx}; ++i) D[i] = 0.0;\n" + ind(self.jac)
                + "    return 0;\n}\n")
        sub = lambda t: t.replace("@S@", str(S))  # noqa: E731
        pre = "\n".join([f"q[{S}] = 0.0;", *self.pre])
        return BlockCode(nz, S + 1 - q0, S, sub("\n".join([*self.funcs, zsolve, zjac])),
                         sub(pre), tuple(self.kinds))


def _offsets(s: "ODESystem") -> list[tuple[int, "AlgebraicBlock"]]:
    out, a = [], 0
    for b in s.blocks:
        out.append((a, b))
        a += b.size
    return out


def emit_blocks(system: "ODESystem", names: Mapping[sympy.Symbol, str], q0: int) -> BlockCode:
    """The C of ``system``'s implicit blocks; their part of ``q[]`` starts at ``q0``.

    ``names`` maps states, inputs and parameters to ``x[i]``, ``u[i]``, ``p[i]``; the block
    unknowns become ``z[i]`` in the order of ``system.block_symbols``.
    """
    em = _Emitter(system, names, q0)
    for k, (a, b) in enumerate(_offsets(system)):
        em.block(k, b, a)
    return em.finish(q0)


def block_fields(system: "ODESystem", names: Mapping[sympy.Symbol, str], cse: bool
                 ) -> dict[str, Any]:
    """The fields of :class:`~bondgraph.codegen.cemit.CFunctions` for a system with implicit
    blocks: ``q[]`` holds the hoisted parameter terms of ``f``, then the blocks' factors and
    maps, then the status slot; the Jacobian is the dense total derivative ``f_x + f_z dz/dx``."""
    from .cprint import body
    from .hoist import hoist
    n = system.n_states
    znames = dict(names)
    for i, z in enumerate(system.block_symbols):
        znames[z] = f"z[{i}]"
    derived, rewritten = hoist(list(system.rhs), system.parameter_symbols)
    qnames = dict(znames)
    for k, (q, _) in enumerate(derived):
        qnames[q] = f"q[{k}]"
    bc = emit_blocks(system, names, len(derived))
    pre = body([e for _, e in derived], "q", names, "derived parameters", system.name, cse)
    outs = [o.expr for o in system.outputs]
    xs = {s: j for j, s in enumerate(system.state_symbols)}
    zs = {s: j for j, s in enumerate(system.block_symbols)}
    pr = CPrinter(znames)
    jac = [f"for (int i = 0; i < {n * n}; ++i) jac[i] = 0.0;"]
    for i, f in enumerate(system.rhs):
        for s in sorted(f.free_symbols, key=str):
            if s in xs:
                jac.append(f"jac[{i * n + xs[s]}] += {fast_print(sympy.diff(f, s), pr)};")
            elif s in zs:
                jac.append(f"{{ const double c_ = {fast_print(sympy.diff(f, s), pr)};\n"
                           f"  for (int j = 0; j < {n}; ++j) jac[{i * n} + j] += "
                           f"c_ * D[{zs[s] * n} + j]; }}")
    check(pr, "Jacobian", system.name)
    return {
        "rhs_body": "", "jac_body": "\n".join(jac),
        "jac_index": tuple((i, j) for i in range(n) for j in range(n)),
        "n_derived": len(derived) + bc.nq,
        "pre_body": "\n".join(t for t in (pre, bc.pre) if t),
        "rhs_q_body": body(rewritten, "dx", qnames, "right-hand side", system.name, cse),
        "outputs_q_body": body(outs, "y", znames, "outputs", system.name,
                               cse and len(outs) <= 64),
        "n_z": bc.n_z, "blocks_c": bc.functions, "block_kinds": bc.kinds,
    }


def block_definitions(cf: "CFunctions", prefix: str, qual: str) -> str:
    """Complete C functions of a system with implicit blocks (see
    :meth:`~bondgraph.codegen.cemit.CFunctions.definitions`)."""
    P, n, ny = prefix, cf.n_states, cf.n_outputs
    nq, nz = max(cf.n_derived, 1), max(cf.n_z, 1)
    ind = lambda t: "".join(f"    {ln}\n" for ln in t.splitlines())  # noqa: E731
    xup = "const double *x, const double *u, const double *p"
    solve = (f"    double z[{nz}] = {{0.0}};\n    const int st_ = {P}_zsolve(x, u, p, q, z);\n")

    def fail(arr: str, size: int) -> str:
        return (f"    if (st_) {{ for (int i = 0; i < {size}; ++i) {arr}[i] = NAN; "
                "return st_; }\n")
    ddecl, dfree = _alloc("D", cf.n_z * n, "return 4;")
    out = [cf.blocks_c,
           f"{qual}void {P}_pre(const double *p, double *q)\n{{\n    (void)p; (void)q;\n"
           + ind(cf.pre_body) + "}\n",
           f"{qual}int {P}_rhs_q({xup}, const double *q, double *dx)\n{{\n" + solve
           + fail("dx", n) + ind(cf.rhs_q_body) + "    return 0;\n}\n",
           f"{qual}int {P}_outputs_q({xup}, const double *q, double *y)\n{{\n    (void)y;\n"
           + solve + fail("y", ny) + ind(cf.outputs_q_body) + "    return 0;\n}\n",
           f"{qual}int {P}_jac_q({xup}, const double *q, double *jac)\n{{\n" + solve
           + fail("jac", n * n) + ind(ddecl)
           + f"    const int sj_ = {P}_zjac(x, u, p, q, z, D);\n"
           + f"    if (sj_) {{ {dfree} return sj_; }}\n"
           + ind(cf.jac_body) + ind(dfree) + "    return 0;\n}\n"]
    for kind, res in (("rhs", "dx"), ("outputs", "y"), ("jac", "jac")):
        out.append(f"{qual}void {P}_{kind}({xup}, double *{res})\n{{\n    double q[{nq}];\n"
                   f"    {P}_pre(p, q);\n    (void){P}_{kind}_q(x, u, p, q, {res});\n}}\n")
    return "\n".join(out).replace("@P@", P)
