"""The C module behind :class:`~bondgraph.codegen.backends.CBackend`: source and build.

The module holds the generated functions (:mod:`.cemit`), the fixed-step integrators
(:mod:`.csteps`) and loops over steps and samples, all with internal linkage; ``cdef`` declares
what Python calls: ``bg_rhs``, ``bg_outputs``, ``bg_jac``, ``bg_pre`` (hoisted parameter
terms), ``bg_step``, ``bg_tick`` (one tick on a context buffer, inputs as scalars, returns
the measured value), ``bg_rhs_w`` (the rhs on one buffer), ``bg_rhs_loop`` (a benchmark
of the compute alone), ``bg_rhs_batch``, ``bg_simulate`` and ``bg_step_batch``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from .cemit import emit_c
from .cffi_build import DEFAULT_FLAGS, BuildMode, CompiledModule, compile_module
from .csteps import step_functions

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem
    from .cemit import CFunctions

__all__ = ["c_module"]


def _c_source(system: "ODESystem", *, extras: bool = True) -> tuple[str, str]:
    """C source (and cffi declarations) of the module: functions, steppers and, with ``extras``,
    the loops over steps and samples."""
    cf = emit_c(system)
    n = max(cf.n_states, 1)
    src = ["#include <math.h>", "#include <stdlib.h>", cf.argument_comment(),
           cf.definitions("bg", static=True), step_functions(cf, "bg")]
    if not extras:
        return "\n".join(src), ""
    src.append(_blocks(cf))
    src.append(f"""
static double bg_rhs_loop(long n, const double *x, const double *u, const double *p, double *dx,
                          int hoisted)
{{
    double xt[{n}], q[bg_NQ], acc = 0.0;
    bg_pre(p, q);
    for (int i = 0; i < {cf.n_states}; ++i) xt[i] = x[i];
    for (long k = 0; k < n; ++k) {{
        if (hoisted) bg_rhs_q(xt, u, p, q, dx); else bg_rhs(xt, u, p, dx);
        for (int i = 0; i < {cf.n_states}; ++i) xt[i] = x[i] + 1e-30 * dx[i];
    }}
    for (int i = 0; i < {cf.n_states}; ++i) acc += dx[i];
    return acc;
}}

static int bg_nq(void) {{ return bg_NQ; }}
#define BG_TICK_HEADER 8

/* One tick on a context buffer c[]: header [method, dt, nsub, status, measure, 0, 0, 0],
   then x[N], p[NP], q[NQ], work[WORK]. Inputs as scalars (no array crosses the boundary).
   Returns the measured value after the step (measure >= 0: x[measure], or output
   measure - N), 0.0 without a measure, NaN with c[3] = status when the step failed. */
static double bg_tick(double *c{''.join(f", double u_{j}" for j in range(cf.n_inputs))})
{{
    const double u[{max(cf.n_inputs, 1)}] = {{{', '.join(f"u_{j}" for j in range(cf.n_inputs)) or "0.0"}}};
    double *x = c + BG_TICK_HEADER, *p = x + {cf.n_states}, *q = p + {cf.n_parameters};
    const int st = bg_step_q((int)c[0], x, u, p, q, c[1], (long)c[2], q + bg_NQ);
    c[3] = (double)st;
    if (st) return NAN;
    const long mi = (long)c[4];
    if (mi < 0) return 0.0;
    if (mi < {cf.n_states}) return x[mi];
    double y[{max(cf.n_outputs, 1)}] = {{0.0}};
    bg_outputs_q(x, u, p, q, y);
    return y[mi - {cf.n_states}];
}}

/* The rhs on one buffer w[] = [x[N], u[M], dx[N], p[NP], q[NQ]] (q from bg_pre): the
   cheapest call from Python, one pointer. */
static void bg_rhs_w(double *w)
{{
    double *x = w, *u = x + {cf.n_states}, *dx = u + {cf.n_inputs}, *p = dx + {cf.n_states};
    bg_rhs_q(x, u, p, p + {cf.n_parameters}, dx);
}}

static int bg_sizes(int *out)
{{
    out[0] = bg_NQ; out[1] = bg_WORK; out[2] = BG_TICK_HEADER;
    return bg_NQ;
}}

static int bg_rhs_batch(long N, const double *X, const double *U, long su, const double *P,
                        long sp, double *DX)
{{
    double q[bg_NQ];
    int st = 0, sk;
    bg_pre(P, q);
    for (long k = 0; k < N; ++k) {{
        if (k > 0 && sp != 0) bg_pre(P + k * sp, q);
        sk = bg_rhs_q(X + k * {cf.n_states}, U + k * su, P + k * sp, q, DX + k * {cf.n_states});
        if (sk && !st) st = sk;
    }}
    return st;
}}

/* The status slot of q[] (implicit blocks: a singular parameter-only matrix), else 0. */
static int bg_qstatus(const double *q) {{ return {1 if cf.n_z else 0} ? (int)q[bg_NQ - 1] : 0; }}

static int bg_simulate(int method, const double *x0, const double *U, long su, const double *p,
                       double dt, long nsub, long nsteps, double *X, double *Y, int want_y,
                       long *at)
{{
    double *work = (method >= 2) ? (double *)malloc(sizeof(double) * bg_WORK + 1) : NULL;
    if (method >= 2 && work == NULL) return 4;
    for (int i = 0; i < {cf.n_states}; ++i) X[i] = x0[i];
    double q[bg_NQ];
    bg_pre(p, q);
    int st = bg_qstatus(q);
    long k = 0;
    for (; k < nsteps && st == 0; ++k) {{
        double *xk = X + (k + 1) * {cf.n_states};
        for (int i = 0; i < {cf.n_states}; ++i) xk[i] = xk[i - {cf.n_states}];
        if (want_y) st = bg_outputs_q(xk - {cf.n_states}, U + k * su, p, q,
                                      Y + k * {cf.n_outputs});
        if (st == 0) st = bg_step_q(method, xk, U + k * su, p, q, dt, nsub, work);
    }}
    *at = st ? k - 1 : nsteps;
    if (want_y && st == 0 && nsteps > 0)
        st = bg_outputs_q(X + nsteps * {cf.n_states}, U + (nsteps - 1) * su, p, q,
                          Y + nsteps * {cf.n_outputs});
    free(work);
    return st;
}}

static int bg_step_batch(int method, long N, double *X, const double *U, long su,
                         const double *P, long sp, double dt, long nsub, long nsteps)
{{
    if (BG_BLOCKED && (method == 0 || method == 1))
        return bg_step_blocks(method, N, X, U, su, P, sp, dt, nsub, nsteps);
    double *work = (method >= 2) ? (double *)malloc(sizeof(double) * bg_WORK + 1) : NULL;
    if (method >= 2 && work == NULL) return 4;
    int st = 0;
    double q[bg_NQ];
    for (long k = 0; k < N && st == 0; ++k) {{
        if (k == 0 || sp != 0) {{
            bg_pre(P + k * sp, q);
            st = bg_qstatus(q);
        }}
        if (st) break;
        for (long s = 0; s < nsteps && st == 0; ++s)
            st = bg_step_q(method, X + k * {cf.n_states}, U + k * su, P + k * sp, q, dt, nsub,
                           work);
    }}
    free(work);
    return st;
}}
""")
    cdef = """
        void bg_rhs(const double *x, const double *u, const double *p, double *dx);
        void bg_outputs(const double *x, const double *u, const double *p, double *y);
        void bg_jac(const double *x, const double *u, const double *p, double *jac);
        int bg_step(int method, double *x, const double *u, const double *p, double dt,
                    long nsub, double *work);
        double bg_rhs_loop(long n, const double *x, const double *u, const double *p,
                           double *dx, int hoisted);
        void bg_pre(const double *p, double *q);
        int bg_nq(void);
        double bg_tick(double *c%s);
        void bg_rhs_w(double *w);
        int bg_sizes(int *out);
        int bg_rhs_batch(long N, const double *X, const double *U, long su, const double *P,
                         long sp, double *DX);
        int bg_simulate(int method, const double *x0, const double *U, long su,
                        const double *p, double dt, long nsub, long nsteps, double *X,
                        double *Y, int want_y, long *at);
        int bg_rhs_q(const double *x, const double *u, const double *p, const double *q,
                     double *dx);
        int bg_outputs_q(const double *x, const double *u, const double *p, const double *q,
                         double *y);
        int bg_jac_q(const double *x, const double *u, const double *p, const double *q,
                     double *jac);
        int bg_qstatus(const double *q);
        int bg_step_batch(int method, long N, double *X, const double *U, long su,
                          const double *P, long sp, double dt, long nsub, long nsteps);
    """ % "".join(f", double u_{j}" for j in range(cf.n_inputs))
    return "\n".join(src), cdef


#: Samples per block of the batch kernel: 8 doubles are two AVX or four SSE2 registers, and
#: eight independent dependency chains hide the latency of one right-hand side.
BLOCK = 8


def _blocks(cf: "CFunctions") -> str:
    """Explicit fixed steps of N samples in blocks of ``BG_B``, structure of arrays.

    One sample's RK4 step is a chain of four dependent rhs evaluations (latency-bound); a block
    evaluates the rhs of ``BG_B`` samples in one loop over the block, which the compiler
    vectorises or at least interleaves. Every operation is the scalar one in the same order
    (no reassociation, no fast-math), so each sample's result is bitwise that of ``bg_step``.
    Samples past the end of the last block are padded with copies of its first sample.
    """
    if not cf.rhs_q_block_body:
        return ("#define BG_BLOCKED 0\nstatic int bg_step_blocks(int m, long N, double *X, "
                "const double *U, long su, const double *P, long sp, double dt, long nsub, "
                "long nsteps)\n{ (void)m; (void)N; (void)X; (void)U; (void)su; (void)P; "
                "(void)sp; (void)dt; (void)nsub; (void)nsteps; return 3; }\n")
    n, m, npar = cf.n_states, max(cf.n_inputs, 1), max(cf.n_parameters, 1)
    body = "".join(f"        {ln}\n" for ln in cf.rhs_q_block_body.splitlines())
    return f"""
#define BG_BLOCKED 1
#define BG_B {BLOCK}
static inline void bg_rhs_blk(const double *restrict x, const double *restrict u,
                              const double *restrict p, const double *restrict q,
                              double *restrict dx)
{{
    (void)u; (void)p; (void)q;
    for (int b = 0; b < BG_B; ++b) {{
{body}    }}
}}

static void bg_steps_blk(int method, double *restrict x, const double *restrict u,
                         const double *restrict p, const double *restrict q, double h,
                         long nsub)
{{
    double k1[{n} * BG_B], k2[{n} * BG_B], k3[{n} * BG_B], k4[{n} * BG_B], xt[{n} * BG_B];
    const double h2 = h / 2.0, h6 = h / 6.0;
    for (long s = 0; s < nsub; ++s) {{
        bg_rhs_blk(x, u, p, q, k1);
        if (method == 0) {{
            for (int i = 0; i < {n} * BG_B; ++i) x[i] += h * k1[i];
            continue;
        }}
        for (int i = 0; i < {n} * BG_B; ++i) xt[i] = x[i] + h2 * k1[i];
        bg_rhs_blk(xt, u, p, q, k2);
        for (int i = 0; i < {n} * BG_B; ++i) xt[i] = x[i] + h2 * k2[i];
        bg_rhs_blk(xt, u, p, q, k3);
        for (int i = 0; i < {n} * BG_B; ++i) xt[i] = x[i] + h * k3[i];
        bg_rhs_blk(xt, u, p, q, k4);
        for (int i = 0; i < {n} * BG_B; ++i)
            x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }}
}}

static int bg_step_blocks(int method, long N, double *X, const double *U, long su,
                          const double *P, long sp, double dt, long nsub, long nsteps)
{{
    double xs[{n} * BG_B], us[{m} * BG_B], ps[{npar} * BG_B], qs[bg_NQ * BG_B], qk[bg_NQ];
    const double h = dt / (double)nsub;
    bg_pre(P, qk);                      /* shared parameters: once for all samples */
    for (long k0 = 0; k0 < N; k0 += BG_B) {{
        const long nb = N - k0 < BG_B ? N - k0 : BG_B;
        for (int b = 0; b < BG_B; ++b) {{
            const long k = k0 + (b < nb ? b : 0);
            for (int i = 0; i < {n}; ++i) xs[i * BG_B + b] = X[k * {n} + i];
            for (int j = 0; j < {cf.n_inputs}; ++j) us[j * BG_B + b] = U[k * su + j];
            for (int j = 0; j < {cf.n_parameters}; ++j) ps[j * BG_B + b] = P[k * sp + j];
            if (sp != 0) bg_pre(P + k * sp, qk);
            for (int j = 0; j < bg_NQ; ++j) qs[j * BG_B + b] = qk[j];
        }}
        for (long s = 0; s < nsteps; ++s) bg_steps_blk(method, xs, us, ps, qs, h, nsub);
        for (int b = 0; b < nb; ++b)
            for (int i = 0; i < {n}; ++i) X[(k0 + b) * {n} + i] = xs[i * BG_B + b];
    }}
    return 0;
}}
"""


def c_module(system: "ODESystem", *, flags: tuple[str, ...] = DEFAULT_FLAGS,
             cache: str | os.PathLike[str] | None = None,
             mode: BuildMode = "abi") -> CompiledModule:
    """Generate, compile (or load from the cache) the C module of ``system``.

    ``mode``: ``"abi"`` (a shared library loaded with ``ffi.dlopen``, fast to build) or
    ``"api"`` (a CPython extension, faster calls); see :mod:`.cffi_build`.
    """
    src, cdef = _c_source(system)
    return compile_module(src, cdef, tag="bg", flags=flags, cache=cache, mode=mode)
