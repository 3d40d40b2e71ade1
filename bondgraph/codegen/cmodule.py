"""The C module behind :class:`~bondgraph.codegen.backends.CBackend`: source and build.

The module holds the generated functions (:mod:`.cemit`), the fixed-step integrators
(:mod:`.csteps`) and loops over steps and samples, all with internal linkage; ``cdef`` declares
what Python calls: ``bg_rhs``, ``bg_outputs``, ``bg_jac``, ``bg_pre`` (hoisted parameter
terms), ``bg_step``, ``bg_advance`` (one tick, inputs as scalars), ``bg_rhs_loop`` (a benchmark
of the compute alone), ``bg_rhs_batch``, ``bg_simulate`` and ``bg_step_batch``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from .cemit import emit_c
from .cffi_build import DEFAULT_FLAGS, CompiledModule, compile_module
from .csteps import step_functions

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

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

static int bg_advance(double *x, const double *p, const double *q, double *work, int method,
                      double dt, long nsub{''.join(f", double u_{j}" for j in range(cf.n_inputs))})
{{
    const double u[{max(cf.n_inputs, 1)}] = {{{', '.join(f"u_{j}" for j in range(cf.n_inputs)) or "0.0"}}};
    return bg_step_q(method, x, u, p, q, dt, nsub, work);
}}

static void bg_rhs_batch(long N, const double *X, const double *U, long su, const double *P,
                         long sp, double *DX)
{{
    for (long k = 0; k < N; ++k)
        bg_rhs(X + k * {cf.n_states}, U + k * su, P + k * sp, DX + k * {cf.n_states});
}}

static int bg_simulate(int method, const double *x0, const double *U, long su, const double *p,
                       double dt, long nsub, long nsteps, double *X, double *Y, int want_y)
{{
    double *work = (method >= 2) ? (double *)malloc(sizeof(double) * bg_WORK + 1) : NULL;
    if (method >= 2 && work == NULL) return 4;
    for (int i = 0; i < {cf.n_states}; ++i) X[i] = x0[i];
    double q[bg_NQ];
    bg_pre(p, q);
    int st = 0;
    for (long k = 0; k < nsteps && st == 0; ++k) {{
        double *xk = X + (k + 1) * {cf.n_states};
        for (int i = 0; i < {cf.n_states}; ++i) xk[i] = xk[i - {cf.n_states}];
        if (want_y) bg_outputs(xk - {cf.n_states}, U + k * su, p, Y + k * {cf.n_outputs});
        st = bg_step_q(method, xk, U + k * su, p, q, dt, nsub, work);
    }}
    if (want_y && st == 0 && nsteps > 0)
        bg_outputs(X + nsteps * {cf.n_states}, U + (nsteps - 1) * su, p,
                   Y + nsteps * {cf.n_outputs});
    free(work);
    return st;
}}

static int bg_step_batch(int method, long N, double *X, const double *U, long su,
                         const double *P, long sp, double dt, long nsub, long nsteps)
{{
    double *work = (method >= 2) ? (double *)malloc(sizeof(double) * bg_WORK + 1) : NULL;
    if (method >= 2 && work == NULL) return 4;
    int st = 0;
    double q[bg_NQ];
    for (long k = 0; k < N && st == 0; ++k) {{
        if (k == 0 || sp != 0) bg_pre(P + k * sp, q);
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
        int bg_advance(double *x, const double *p, const double *q, double *work, int method,
                       double dt, long nsub, %s);
        void bg_rhs_batch(long N, const double *X, const double *U, long su, const double *P,
                          long sp, double *DX);
        int bg_simulate(int method, const double *x0, const double *U, long su,
                        const double *p, double dt, long nsub, long nsteps, double *X,
                        double *Y, int want_y);
        int bg_step_batch(int method, long N, double *X, const double *U, long su,
                          const double *P, long sp, double dt, long nsub, long nsteps);
    """ % (", ".join(f"double u_{j}" for j in range(cf.n_inputs)) or "...")
    return "\n".join(src), cdef


def c_module(system: "ODESystem", *, flags: tuple[str, ...] = DEFAULT_FLAGS,
             cache: str | os.PathLike[str] | None = None) -> CompiledModule:
    """Generate, compile (or load from the cache) the C module of ``system``."""
    src, cdef = _c_source(system)
    return compile_module(src, cdef, tag="bg", flags=flags, cache=cache)
