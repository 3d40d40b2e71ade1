"""The stick-slip stepper of :mod:`bondgraph.stickslip`, compiled to C.

:func:`compiled_stick_slip` turns a :class:`~bondgraph.stickslip.StickSlipStepper` (one or several
friction inputs) into a C module: the model's generated right-hand side (:mod:`bondgraph.codegen`)
and, around it, the same Karnopp rule for every friction site as the Python stepper's
several-input rule (joint hold forces by Newton on a finite-difference matrix, the largest
relative breakaway excess released first, RK4 with the sliding forces at every stage). It agrees
with the Python stepper to rounding (1e-12 in the tests) and runs a whole trajectory in one call.

Requirements: a C compiler and cffi (extra ``codegen``); each velocity must be a linear form
``g . x`` of the states with constant coefficients (a velocity state or a sum of them); the
friction laws must be :class:`~bondgraph.friction.FrictionLaw` (Stribeck/band branches).

Examples
--------
>>> from bondgraph.components import Model, translational as tr
>>> from bondgraph.components.friction import FrictionRealisation, TranslationalFriction
>>> from bondgraph.friction import FrictionLaw
>>> from bondgraph.stickslip import StickSlipStepper
>>> law = FrictionLaw.symmetric(2.0, 3.0)
>>> m = Model("block")
>>> mass, push = m.add(tr.Mass("mass", m=1.0)), m.add(tr.ForceSource("push", f=2.5))
>>> fr = m.add(TranslationalFriction("fr", law=law, realisation=FrictionRealisation.INPUT))
>>> m.connect(mass.flange, push.flange, fr.flange_b); m.connect(fr.flange_a, m.add(tr.Fixed("g")).flange)
>>> fast = compiled_stick_slip(StickSlipStepper(m.compile(), "fr.f", "mass.v", law, dt=1e-3))
>>> traj = fast.run([0.0], [0.0], 100)    # held: 2.5 N < 3 N breakaway
>>> traj.shape, abs(float(traj[-1, 0])) < 1e-12
((101, 1), True)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy

from .errors import ModelError, SimulationError
from .friction import FrictionShape

if TYPE_CHECKING:  # pragma: no cover
    from .codegen.cffi_build import CompiledModule
    from .stickslip import StickSlipStepper

__all__ = ["compiled_stick_slip", "CompiledStickSlip"]


def _num(v: float) -> str:
    if not math.isfinite(v):
        raise ModelError(f"compiled stick-slip: a friction or velocity coefficient is {v}")
    return repr(float(v))


def _source(stepper: "StickSlipStepper") -> tuple[str, str, list[list[float]]]:
    from .codegen.cemit import emit_c
    s = stepper.system
    cf = emit_c(s)
    nx, nu, nf = s.n_states, len(s.inputs), stepper.n_frictions
    p = stepper.model.p
    subs = dict(zip(s.parameter_symbols, p.tolist()))
    grads: list[list[float]] = []
    branches: list[str] = []
    brk: list[str] = []
    for k, _, _, law in stepper._sites:
        name = s.input_names[k]
        expr = _velocity(stepper, k)
        g = [sympy.diff(expr, x).xreplace(subs) for x in s.state_symbols]
        if any(not gi.is_number for gi in g):
            raise ModelError(f"compiled stick-slip: the velocity of {name!r} has coefficients "
                             "that depend on inputs; use the Python StickSlipStepper")
        rest = sympy.expand(expr.xreplace(subs) - sum(gi * x for gi, x in zip(g, s.state_symbols)))
        if rest != 0:
            raise ModelError(f"compiled stick-slip: the velocity of {name!r} is not a linear "
                             f"form of the states (offset {rest}); use the Python "
                             "StickSlipStepper")
        grads.append([float(gi) for gi in g])
        for br in (law.positive, law.negative):
            fc, fs, vs, b = br.values()
            branches.append("{" + ", ".join(_num(v) for v in (fc, fs, vs, b, br.exponent)) +
                            f", {1 if br.shape is FrictionShape.BAND else 0}" + "}")
        brk.append("{" + _num(law.breakaway(1)) + ", " + _num(law.breakaway(-1)) + "}")
    ks = ", ".join(str(k) for k, _, _, _ in stepper._sites)
    gtxt = ", ".join("{" + ", ".join(_num(v) for v in g) + "}" for g in grads)
    src = f"""#include <math.h>
#include <stdlib.h>
{cf.argument_comment()}
{cf.definitions("ss", static=True)}
#define NX {nx}
#define NU {max(nu, 1)}
#define NF {nf}
static const int KS[NF] = {{{ks}}};
static const double G[NF][NX] = {{{gtxt}}};
static const double BR[2 * NF][6] = {{{", ".join(branches)}}};
static const double BRK[NF][2] = {{{", ".join(brk)}}};

static double ss_sliding(int i, double v, int dir)
{{
    const double *br = BR[2 * i + (dir >= 0 ? 0 : 1)];
    const double s = fabs(v) / br[2];
    const double g = br[5] != 0.0 ? (1.0 - s > 0.0 ? 1.0 - s : 0.0) : exp(-pow(s, br[4]));
    const double mag = br[0] + (br[1] - br[0]) * g;
    return (dir >= 0 ? 1.0 : -1.0) * mag + br[3] * v;
}}

static double ss_dot(int i, const double *v)
{{
    double a = 0.0;
    for (int j = 0; j < NX; ++j) a += G[i][j] * v[j];
    return a;
}}

/* rates of the held sites minus their targets */
static void ss_resid(const double *x, double *u, const double *p, int nh, const int *held,
                     const double *target, double *r)
{{
    double dx[NX];
    ss_rhs(x, u, p, dx);
    for (int j = 0; j < nh; ++j) r[j] = ss_dot(held[j], dx) - target[j];
}}

/* Gaussian elimination with partial pivoting; 1 when singular */
static int ss_solve(int n, double *A, double *b)
{{
    for (int c = 0; c < n; ++c) {{
        int piv = c;
        for (int r = c + 1; r < n; ++r) if (fabs(A[r * n + c]) > fabs(A[piv * n + c])) piv = r;
        if (A[piv * n + c] == 0.0) return 1;
        if (piv != c) {{
            for (int k = 0; k < n; ++k) {{ double t = A[c * n + k]; A[c * n + k] = A[piv * n + k]; A[piv * n + k] = t; }}
            double t = b[c]; b[c] = b[piv]; b[piv] = t;
        }}
        for (int r = c + 1; r < n; ++r) {{
            const double f = A[r * n + c] / A[c * n + c];
            for (int k = c; k < n; ++k) A[r * n + k] -= f * A[c * n + k];
            b[r] -= f * b[c];
        }}
    }}
    for (int c = n - 1; c >= 0; --c) {{
        double acc = b[c];
        for (int k = c + 1; k < n; ++k) acc -= A[c * n + k] * b[k];
        b[c] = acc / A[c * n + c];
    }}
    return 0;
}}

static int ss_hold(const double *x, double *u, const double *p, int nh, const int *held,
                   const double *target, double *F)
{{
    double r[NF], rj[NF], A[NF * NF], step[NF];
    double mr = 0.0, mt = 0.0;
    for (int j = 0; j < nh; ++j) {{ F[j] = 0.0; u[KS[held[j]]] = 0.0; }}
    ss_resid(x, u, p, nh, held, target, r);
    for (int j = 0; j < nh; ++j) {{
        if (fabs(r[j]) > mr) mr = fabs(r[j]);
        if (fabs(target[j]) > mt) mt = fabs(target[j]);
    }}
    const double tol = 1e-9 * (mr + mt + 1e-12);
    for (int it = 0; it < 6; ++it) {{
        for (int j = 0; j < nh; ++j) {{
            const int i = held[j], k = KS[i];
            double d = BRK[i][0] > BRK[i][1] ? BRK[i][0] : BRK[i][1];
            if (d < 1e-12) d = 1e-12;
            d *= 1e-3;
            u[k] = F[j] + d;
            ss_resid(x, u, p, nh, held, target, rj);
            u[k] = F[j];
            for (int a = 0; a < nh; ++a) A[a * nh + j] = (rj[a] - r[a]) / d;
        }}
        for (int j = 0; j < nh; ++j) step[j] = r[j];
        if (ss_solve(nh, A, step)) return 1;
        for (int j = 0; j < nh; ++j) {{ F[j] -= step[j]; u[KS[held[j]]] = F[j]; }}
        ss_resid(x, u, p, nh, held, target, r);
        double m = 0.0;
        for (int j = 0; j < nh; ++j) if (fabs(r[j]) > m) m = fabs(r[j]);
        if (m <= tol) break;
    }}
    return 0;
}}

static void ss_forces(const double *xs, const int *stuck, const double *hold, const int *dirs,
                      double *u)
{{
    for (int i = 0; i < NF; ++i)
        u[KS[i]] = stuck[i] ? hold[i] : ss_sliding(i, ss_dot(i, xs), dirs[i]);
}}

/* one substep of length h; stuck[] and force[] report the decision */
static void ss_substep(double *x, double *u, const double *p, double h, double stick_v,
                       int *stuck, double *force)
{{
    double v[NF], hold[NF], F[NF], target[NF];
    int dirs[NF], held[NF], nh = 0;
    for (int i = 0; i < NF; ++i) {{
        v[i] = ss_dot(i, x);
        dirs[i] = v[i] > 0.0 ? 1 : -1;
        stuck[i] = 0;
        hold[i] = 0.0;
        if (fabs(v[i]) < stick_v) held[nh++] = i;
    }}
    while (nh > 0) {{
        for (int i = 0; i < NF; ++i) {{
            int h_ = 0;
            for (int j = 0; j < nh; ++j) if (held[j] == i) h_ = 1;
            if (!h_) u[KS[i]] = ss_sliding(i, v[i], dirs[i]);
        }}
        for (int j = 0; j < nh; ++j) target[j] = -v[held[j]] / h;
        if (ss_hold(x, u, p, nh, held, target, F)) {{ nh = 0; break; }}
        int worst = -1;
        double excess = 0.0;
        for (int j = 0; j < nh; ++j) {{
            const int d = F[j] >= 0.0 ? 1 : -1, i = held[j];
            const double brk = d >= 0 ? BRK[i][0] : BRK[i][1];
            const double over = (fabs(F[j]) - brk) / (brk > 1e-300 ? brk : 1e-300);
            if (over > excess) {{ worst = j; excess = over; }}
        }}
        if (worst < 0) {{
            for (int j = 0; j < nh; ++j) {{ stuck[held[j]] = 1; hold[held[j]] = F[j]; }}
            break;
        }}
        dirs[held[worst]] = F[worst] >= 0.0 ? 1 : -1;
        for (int j = worst; j < nh - 1; ++j) {{ held[j] = held[j + 1]; F[j] = F[j + 1]; }}
        --nh;
    }}
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX];
    ss_forces(x, stuck, hold, dirs, u);
    for (int i = 0; i < NF; ++i) force[i] = u[KS[i]];
    ss_rhs(x, u, p, k1);
    for (int j = 0; j < NX; ++j) xt[j] = x[j] + (h / 2.0) * k1[j];
    ss_forces(xt, stuck, hold, dirs, u);
    ss_rhs(xt, u, p, k2);
    for (int j = 0; j < NX; ++j) xt[j] = x[j] + (h / 2.0) * k2[j];
    ss_forces(xt, stuck, hold, dirs, u);
    ss_rhs(xt, u, p, k3);
    for (int j = 0; j < NX; ++j) xt[j] = x[j] + h * k3[j];
    ss_forces(xt, stuck, hold, dirs, u);
    ss_rhs(xt, u, p, k4);
    for (int j = 0; j < NX; ++j)
        x[j] = x[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
}}

int ss_run(double *traj, const double *u0, const double *p, double dt, long nsub,
           long nsteps, double stick_v, int *stuck, double *force)
{{
    double u[NU];
    const double h = dt / (double)nsub;
    for (long s = 0; s < nsteps; ++s) {{
        double *x = traj + (s + 1) * NX;
        for (int j = 0; j < NX; ++j) x[j] = traj[s * NX + j];
        for (long k = 0; k < nsub; ++k) {{
            for (int j = 0; j < NU; ++j) u[j] = u0[j];
            ss_substep(x, u, p, h, stick_v, stuck, force);
        }}
        for (int j = 0; j < NX; ++j) if (!isfinite(x[j])) return 1;
    }}
    return 0;
}}
"""
    cdef = ("int ss_run(double *traj, const double *u0, const double *p, double dt, long nsub, "
            "long nsteps, double stick_v, int *stuck, double *force);")
    return src, cdef, grads


def _velocity(stepper: "StickSlipStepper", k: int) -> sympy.Expr:
    s = stepper.system
    names = stepper.friction_inputs
    j = names.index(s.input_names[k])
    vels = stepper.velocity if stepper.n_frictions > 1 else [stepper.velocity]
    return stepper._velocity_expr(list(vels)[j])


@dataclass(frozen=True)
class CompiledStickSlip:
    """A compiled :class:`~bondgraph.stickslip.StickSlipStepper`: :meth:`run` and :meth:`step`.

    Attributes
    ----------
    stepper : StickSlipStepper
        The Python stepper it was generated from (same system, laws, dt, substeps, parameters).
    module : CompiledModule
        The loaded C module.
    """

    stepper: "StickSlipStepper"
    module: "CompiledModule" = field(repr=False)

    def run(self, x0: Any, u: Any, n_steps: int) -> np.ndarray:
        """``n_steps`` steps of ``dt`` from ``x0`` under the constant input ``u``; returns the
        trajectory, shape ``(n_steps + 1, n_states)``.

        Raises
        ------
        SimulationError
            When a state becomes non-finite.
        """
        st = self.stepper
        s = st.system
        ffi, lib = self.module.ffi, self.module.lib
        n = int(n_steps)
        if n < 0:
            raise SimulationError(f"compiled stick-slip: n_steps must be >= 0, got {n_steps!r}")
        traj = np.zeros((n + 1, s.n_states))
        traj[0] = np.asarray(x0, dtype=float).reshape(s.n_states)
        uu = np.zeros(max(len(s.inputs), 1))
        uu[:len(s.inputs)] = np.asarray(u, dtype=float).reshape(len(s.inputs))
        p = np.ascontiguousarray(st.model.p, dtype=float)
        stuck = ffi.new("int[]", st.n_frictions)
        force = ffi.new("double[]", st.n_frictions)
        fp = ffi.cast("double *", ffi.from_buffer(traj))
        rc = lib.ss_run(fp, ffi.cast("double *", ffi.from_buffer(uu)),
                        ffi.cast("double *", ffi.from_buffer(p)) if p.size else ffi.NULL,
                        float(st.dt), int(st.substeps), n, float(st.stick_velocity), stuck, force)
        object.__setattr__(self, "_last", (tuple(bool(stuck[i]) for i in range(st.n_frictions)),
                                           tuple(float(force[i]) for i in range(st.n_frictions))))
        if rc != 0:
            raise SimulationError(f"compiled stick-slip of {s.name!r}: a state became "
                                  "non-finite; reduce dt or check the parameters")
        return traj

    def step(self, x: Any, u: Any) -> np.ndarray:
        """Advance ``x`` by ``dt`` (as :meth:`StickSlipStepper.step`)."""
        return self.run(x, u, 1)[1]

    def step_info(self, x: Any, u: Any) -> tuple[np.ndarray, tuple[Any, Any]]:
        """Advance by ``dt``; also ``(stuck, force)`` of the last substep, one entry per site."""
        xn = self.step(x, u)
        return xn, self.__dict__["_last"]


def compiled_stick_slip(stepper: "StickSlipStepper", *,
                        cache: str | os.PathLike[str] | None = None) -> CompiledStickSlip:
    """Compile ``stepper`` (any number of friction inputs) to C.

    Raises
    ------
    ModelError
        For a velocity that is not a constant-coefficient linear form of the states.
    CompilerUnavailableError
        Without a C compiler or cffi.
    """
    from .codegen.cffi_build import compile_module
    src, cdef, _ = _source(stepper)
    return CompiledStickSlip(stepper, compile_module(src, cdef, tag="ss", cache=cache))
