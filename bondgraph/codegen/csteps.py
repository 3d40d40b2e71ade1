"""C source of fixed-step integrators over the functions of :mod:`.cemit`.

:func:`step_functions` emits, for a prefix ``P`` whose ``P_rhs`` and ``P_jac`` are defined
earlier in the same translation unit (:meth:`CFunctions.definitions`):

``int P_step(int method, double *x, const double *u, const double *p, double dt, long nsub,
double *work)`` (and ``P_step_q`` taking the derived parameters ``q[]`` of ``P_pre``, for
loops that reuse them)
    Advance ``x[]`` in place by ``dt`` [s] with ``nsub`` substeps under the constant input
    ``u[]``. ``method`` is one of :data:`METHOD_CODES` (Euler, RK4, implicit Euler,
    trapezoidal, exponential RK4). ``work`` holds ``P_WORK`` doubles (:func:`work_size`; the
    implicit methods use it as scratch, the exponential RK4 reads its weights from it, loaded
    by :func:`load_exp_weights`; it may be NULL for Euler and RK4). Returns 0, or 1 when Newton
    did not converge, 2 when its matrix is singular, 3 for an unknown method, 4 when out of
    memory, 5 when the exponential weights are not loaded for this step, 16 and above when an
    implicit algebraic block failed (:func:`status_error` names it).

The implicit methods solve ``x1 - x0 - h*(theta*f(x1) + (1-theta)*f(x0)) = 0`` with Newton on the
dense Jacobian (Gaussian elimination with partial pivoting), the same iteration and stopping rule
as :class:`bondgraph.stepper.Stepper`, so both agree to rounding. Meant for small stiff models.

The exponential RK4 (:mod:`bondgraph.exprk`) is an explicit step with matrix weights computed
once per linear part and step in Python: ``work = [EXP_TAG, h, W21, .., B4]``; the step checks
the tag and ``h`` so that a buffer without weights, or with the weights of another step, fails
with status 5 instead of integrating with garbage.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

from ..errors import AlgebraicSolveError, SimulationError
from ..exprk import EXP_MAX_STATES, ExpRK4Weights
from ..stepper import Method
from .cemit import CFunctions, CodegenError, c_identifier

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["METHOD_CODES", "STATUS", "EXP_TAG", "status_error", "step_functions", "work_size",
           "load_exp_weights"]

#: Integer code of each :class:`~bondgraph.stepper.Method` in the generated ``P_step``.
METHOD_CODES: Mapping[Method, int] = {Method.EULER: 0, Method.RK4: 1,
                                      Method.IMPLICIT_EULER: 2, Method.TRAPEZOIDAL: 3,
                                      Method.EXP_RK4: 4}
#: First double of a work buffer that holds exponential RK4 weights (an improbable value).
EXP_TAG = 7.3890560989306495e+77


#: What each non-zero return code of ``P_step`` means (for error messages).
STATUS: Mapping[int, str] = {
    1: "the Newton iteration of the implicit step did not converge; reduce dt or raise substeps",
    2: "the Newton matrix of the implicit step is singular",
    3: "unknown integration method",
    4: "out of memory",
    5: "the exponential RK4 weights are not loaded for this step (only CTicker and "
       "compile_closed_loop load them; use Method.RK4 here)"}


def status_error(system: "ODESystem", status: int, when: str = "") -> SimulationError:
    """The exception for a non-zero status of the generated code: an
    :class:`~bondgraph.errors.AlgebraicSolveError` naming the loop for a block failure (see
    :mod:`.cblocks`), a :class:`~bondgraph.errors.SimulationError` otherwise; ``when`` (such
    as ``" at t = 0.5 s"``) is appended."""
    from .cblocks import block_status
    got = block_status(system, status)
    if got is not None:
        return AlgebraicSolveError(f"system {system.name!r}: {got}{when}")
    return SimulationError(f"system {system.name!r}: "
                           f"{STATUS.get(int(status), f'status {int(status)}')}{when}")


def work_size(n_states: int) -> int:
    """Doubles of workspace ``P_step`` needs for a system of ``n_states`` states (the
    exponential RK4's ten weight matrices, tag and step for systems of up to
    :data:`~bondgraph.exprk.EXP_MAX_STATES` states)."""
    base = n_states * n_states + 3 * n_states
    return max(base, 10 * n_states * n_states + 2) if n_states <= EXP_MAX_STATES else base


def load_exp_weights(work: Any, weights: ExpRK4Weights) -> None:
    """Write ``weights`` into a step's work buffer (anything indexable by slices: a cffi
    ``double *`` or a numpy array of at least :func:`work_size` doubles)."""
    vals = [EXP_TAG, weights.h, *weights.flat()]
    work[0:len(vals)] = vals


def step_functions(cf: CFunctions, prefix: str, *, newton_tol: float = 1e-10,
                   newton_maxiter: int = 20, static: bool = True) -> str:
    """C source of ``{prefix}_step`` (and its helpers) for the system of ``cf``.

    Parameters
    ----------
    cf : CFunctions
        Generated statements of the system.
    prefix : str
        Prefix of the functions (a C identifier), as used in :meth:`CFunctions.definitions`.
    newton_tol, newton_maxiter : float, int
        Stopping rule of the implicit methods: ``max|dx| <= tol * (1 + max|x|)`` [-].
    static : bool
        Give the functions internal linkage (one translation unit); ``False`` for a library
        whose header declares them.
    """
    if c_identifier(prefix) != prefix:
        raise CodegenError(f"function prefix {prefix!r} is not a C identifier")
    n = cf.n_states
    nd = max(n, 1)
    rows = ", ".join(str(i) for i, _ in cf.jac_index) or "0"
    cols = ", ".join(str(j) for _, j in cf.jac_index) or "0"
    nj = max(cf.n_jac, 1)
    P = prefix
    S = "static " if static else ""
    return f"""
#define {P}_N {n}
#define {P}_WORK {work_size(n)}
#define {P}_NQ {max(cf.n_derived, 1)}
static const int {P}_jrow[{nj}] = {{{rows}}};
static const int {P}_jcol[{nj}] = {{{cols}}};

{S}int {P}_euler(double *x, const double *u, const double *p, const double *q, double h,
              long nsub)
{{
    double k[{nd}];
    int st;
    for (long s = 0; s < nsub; ++s) {{
        if ((st = {P}_rhs_q(x, u, p, q, k)) != 0) return st;
        for (int i = 0; i < {n}; ++i) x[i] += h * k[i];
    }}
    return 0;
}}

{S}int {P}_rk4(double *x, const double *u, const double *p, const double *q, double h,
            long nsub)
{{
    double k1[{nd}], k2[{nd}], k3[{nd}], k4[{nd}], xt[{nd}];
    const double h2 = h / 2.0, h6 = h / 6.0;
    int st;
    for (long s = 0; s < nsub; ++s) {{
        if ((st = {P}_rhs_q(x, u, p, q, k1)) != 0) return st;
        for (int i = 0; i < {n}; ++i) xt[i] = x[i] + h2 * k1[i];
        if ((st = {P}_rhs_q(xt, u, p, q, k2)) != 0) return st;
        for (int i = 0; i < {n}; ++i) xt[i] = x[i] + h2 * k2[i];
        if ((st = {P}_rhs_q(xt, u, p, q, k3)) != 0) return st;
        for (int i = 0; i < {n}; ++i) xt[i] = x[i] + h * k3[i];
        if ((st = {P}_rhs_q(xt, u, p, q, k4)) != 0) return st;
        for (int i = 0; i < {n}; ++i)
            x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }}
    return 0;
}}

/* Exponential RK4 (bondgraph.exprk): s_i = x + sum_j W_ij f(s_j), x += sum_j B_j f(s_j), the
   ten n x n weights in w = [tag, h, W21, W31, W32, W41, W42, W43, B1, B2, B3, B4]. */
{S}int {P}_exprk4(double *x, const double *u, const double *p, const double *q, double h,
               long nsub, const double *w)
{{
    if (w == 0 || w[0] != {EXP_TAG!r} || w[1] != h) return 5;
    const int n = {n};
    const double *W21 = w + 2, *W31 = W21 + n * n, *W32 = W31 + n * n, *W41 = W32 + n * n,
                 *W42 = W41 + n * n, *W43 = W42 + n * n, *B1 = W43 + n * n, *B2 = B1 + n * n,
                 *B3 = B2 + n * n, *B4 = B3 + n * n;
    double k1[{nd}], k2[{nd}], k3[{nd}], k4[{nd}], xt[{nd}];
    int st;
    for (long s = 0; s < nsub; ++s) {{
        if ((st = {P}_rhs_q(x, u, p, q, k1)) != 0) return st;
        for (int i = 0; i < n; ++i) {{
            double a = x[i];
            for (int j = 0; j < n; ++j) a += W21[i * n + j] * k1[j];
            xt[i] = a;
        }}
        if ((st = {P}_rhs_q(xt, u, p, q, k2)) != 0) return st;
        for (int i = 0; i < n; ++i) {{
            double a = x[i];
            for (int j = 0; j < n; ++j) a += W31[i * n + j] * k1[j] + W32[i * n + j] * k2[j];
            xt[i] = a;
        }}
        if ((st = {P}_rhs_q(xt, u, p, q, k3)) != 0) return st;
        for (int i = 0; i < n; ++i) {{
            double a = x[i];
            for (int j = 0; j < n; ++j)
                a += W41[i * n + j] * k1[j] + W42[i * n + j] * k2[j] + W43[i * n + j] * k3[j];
            xt[i] = a;
        }}
        if ((st = {P}_rhs_q(xt, u, p, q, k4)) != 0) return st;
        for (int i = 0; i < n; ++i) {{
            double a = 0.0;
            for (int j = 0; j < n; ++j)
                a += B1[i * n + j] * k1[j] + B2[i * n + j] * k2[j] + B3[i * n + j] * k3[j]
                     + B4[i * n + j] * k4[j];
            x[i] += a;
        }}
    }}
    return 0;
}}

/* Solve A z = b in place (A row-major n x n, destroyed; b becomes z). 0 ok, 2 singular. */
{S}int {P}_solve(double *A, double *b)
{{
    const int n = {n};
    for (int c = 0; c < n; ++c) {{
        int piv = c;
        double best = fabs(A[c * n + c]);
        for (int r = c + 1; r < n; ++r)
            if (fabs(A[r * n + c]) > best) {{ best = fabs(A[r * n + c]); piv = r; }}
        if (!(best > 0.0)) return 2;
        if (piv != c) {{
            for (int k = 0; k < n; ++k) {{
                double t = A[c * n + k]; A[c * n + k] = A[piv * n + k]; A[piv * n + k] = t;
            }}
            double t = b[c]; b[c] = b[piv]; b[piv] = t;
        }}
        for (int r = c + 1; r < n; ++r) {{
            const double m = A[r * n + c] / A[c * n + c];
            if (m == 0.0) continue;
            for (int k = c; k < n; ++k) A[r * n + k] -= m * A[c * n + k];
            b[r] -= m * b[c];
        }}
    }}
    for (int r = n - 1; r >= 0; --r) {{
        double s = b[r];
        for (int k = r + 1; k < n; ++k) s -= A[r * n + k] * b[k];
        b[r] = s / A[r * n + r];
    }}
    return 0;
}}

{S}int {P}_theta(double *x, const double *u, const double *p, const double *q, double h,
              long nsub, double theta, double *work)
{{
    const int n = {n};
    double *A = work, *xn = work + n * n, *g = xn + n, *f0 = g + n;
    double jv[{nj}];
    int st;
    for (long s = 0; s < nsub; ++s) {{
        if ((st = {P}_rhs_q(x, u, p, q, f0)) != 0) return st;
        for (int i = 0; i < n; ++i) xn[i] = x[i] + h * f0[i];
        int ok = 0;
        for (int it = 0; it < {int(newton_maxiter)}; ++it) {{
            if ((st = {P}_rhs_q(xn, u, p, q, g)) != 0) return st;
            for (int i = 0; i < n; ++i)
                g[i] = xn[i] - x[i] - h * (theta * g[i] + (1.0 - theta) * f0[i]);
            for (int i = 0; i < n * n; ++i) A[i] = 0.0;
            for (int i = 0; i < n; ++i) A[i * n + i] = 1.0;
            if ((st = {P}_jac_q(xn, u, p, q, jv)) != 0) return st;
            for (int k = 0; k < {cf.n_jac}; ++k)
                A[{P}_jrow[k] * n + {P}_jcol[k]] -= h * theta * jv[k];
            if ({P}_solve(A, g)) return 2;
            double dmax = 0.0, xmax = 0.0;
            for (int i = 0; i < n; ++i) {{
                xn[i] -= g[i];
                if (fabs(g[i]) > dmax) dmax = fabs(g[i]);
            }}
            for (int i = 0; i < n; ++i) if (fabs(xn[i]) > xmax) xmax = fabs(xn[i]);
            if (dmax <= {float(newton_tol)!r} * (1.0 + xmax)) {{ ok = 1; break; }}
        }}
        if (!ok) return 1;
        for (int i = 0; i < n; ++i) x[i] = xn[i];
    }}
    return 0;
}}

{S}int {P}_step_q(int method, double *x, const double *u, const double *p, const double *q,
                 double dt, long nsub, double *work)
{{
    const double h = dt / (double)nsub;
    switch (method) {{
    case 0: return {P}_euler(x, u, p, q, h, nsub);
    case 1: return {P}_rk4(x, u, p, q, h, nsub);
    case 2: return {P}_theta(x, u, p, q, h, nsub, 1.0, work);
    case 3: return {P}_theta(x, u, p, q, h, nsub, 0.5, work);
    case 4: return {P}_exprk4(x, u, p, q, h, nsub, work);
    default: return 3;
    }}
}}

{S}int {P}_step(int method, double *x, const double *u, const double *p, double dt,
                    long nsub, double *work)
{{
    double q[{max(cf.n_derived, 1)}];
    {P}_pre(p, q);
    return {P}_step_q(method, x, u, p, q, dt, nsub, work);
}}
"""
