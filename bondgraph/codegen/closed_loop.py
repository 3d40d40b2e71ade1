"""A whole sampled control loop in compiled code: a generic discrete PD law around any plant.

This is the generic layer: a fixed-step plant of :mod:`bondgraph` with a discrete law given as
a value (:class:`DiscretePD`: gains, limits, quantisation, delay), nothing of any particular
machine. Application controllers with explicit state run in Python around a compiled plant
ticker (:class:`~bondgraph.codegen.calls.CTicker`); this loop is the reference for what a loop
entirely in C costs, and the engine of large gain sweeps.

For studies that need thousands of closed-loop runs (Monte Carlo over parameters, gain sweeps),
:func:`compile_closed_loop` generates one C function that runs, for each controller tick
``k = 0 .. n-1`` at ``t_k = k * dt``:

1. measure the position ``y_k`` (a state, or an output evaluated with the input held over the
   previous tick) and quantise it to encoder counts: ``yq = floor(y_k * c + 0.5) / c``
   (no quantisation when ``counts_per_unit`` is 0);
2. ``e_k = r_k - yq``; ``d_k = (e_k - e_{k-1}) / dt`` (``d_0 = 0``);
3. command ``v_k = clip(kp * e_k + kd * d_k, u_min, u_max)``;
4. apply ``v_{k-1}`` (one-sample delay, ``v_{-1} = 0``) or ``v_k`` (no delay) to the actuator
   input, the other inputs held at constant values, and integrate the plant over ``dt`` with
   fixed substeps (RK4 by default; ``Method.EXP_RK4`` with a linear part ``linear=``, the
   exponential RK4 of :mod:`bondgraph.exprk`, whose weights each run loads into its work
   buffer).

The loop is generic in the plant: which input is the actuator and which state or output is the
measured position are arguments. ``bondgraph`` knows no stage; :mod:`stages` supplies the names.

Examples
--------
>>> law = DiscretePD(kp=2000.0, kd=20.0, u_max=24.0, counts_per_unit=1e5)
>>> law.limits
(-24.0, 24.0)

A compiled loop (needs a C compiler; see ``tests/test_codegen_closed_loop.py``)::

    loop = compile_closed_loop(system, actuator="V", position="encoder.s", substeps=10)
    res = loop.run(reference, law, dt=1e-3)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from ..errors import ModelError, SimulationError
from ..exprk import exp_rk4_weights, linear_part
from ..numeric import BoundModel
from ..stepper import Method
from .backends import _nz, _rows, _vec
from .csteps import STATUS as _STATUS
from .cmodule import _c_source
from .cffi_build import DEFAULT_FLAGS, CompiledModule, compile_module
from .cemit import CodegenError
from .csteps import METHOD_CODES, load_exp_weights, work_size

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["DiscretePD", "ClosedLoop", "CompiledLoopRun", "ManyRunsResult", "compile_closed_loop"]


@dataclass(frozen=True)
class DiscretePD:
    """The generic discrete law of the compiled loop: PD with saturation, quantised
    measurement and delay (a specification the generated C evaluates; not a controller object
    with state: applications define those).

    Parameters
    ----------
    kp : float
        Proportional gain [actuator unit / position unit], e.g. [V/m].
    kd : float
        Derivative gain [actuator unit * s / position unit], e.g. [V*s/m].
    u_max : float
        Upper command limit [actuator unit].
    u_min : float, optional
        Lower limit; default ``-u_max`` [the command's unit, as ``u_max``].
    counts_per_unit : float
        Encoder resolution [counts / position unit]; 0 disables quantisation.
    delay : bool
        Apply each command one sample late (computation and transport delay).
    """

    kp: float
    kd: float
    u_max: float
    u_min: float | None = None
    counts_per_unit: float = 0.0
    delay: bool = True

    def __post_init__(self) -> None:
        lo = -self.u_max if self.u_min is None else self.u_min
        if not (np.isfinite(self.kp) and np.isfinite(self.kd)):
            raise SimulationError(f"DiscretePD: gains must be finite, got kp={self.kp}, "
                                  f"kd={self.kd}")
        if not lo < self.u_max:
            raise SimulationError(f"DiscretePD: u_min ({lo}) must be below u_max "
                                  f"({self.u_max})")
        if not (self.counts_per_unit >= 0 and np.isfinite(self.counts_per_unit)):
            raise SimulationError("DiscretePD: counts_per_unit must be >= 0 (0: no "
                                  f"quantisation), got {self.counts_per_unit}")

    @property
    def limits(self) -> tuple[float, float]:
        """``(u_min, u_max)`` [actuator unit]."""
        return (-self.u_max if self.u_min is None else self.u_min, self.u_max)


@dataclass(frozen=True)
class CompiledLoopRun:
    """One run of the compiled loop (the raw arrays; applications wrap them in their own
    result types).

    Attributes
    ----------
    t : ndarray, shape (n + 1,)
        Tick times [s].
    x : ndarray, shape (n + 1, n_states)
        Plant states at the ticks [each state in its own unit].
    position : ndarray, shape (n + 1,)
        True (unquantised) position at the ticks [the measured output's unit, m for a stage].
    measured : ndarray, shape (n,)
        Quantised measurement used by the controller at tick k [the measured output's unit, m for
        a stage].
    command : ndarray, shape (n,)
        Actuator input applied over ``[t_k, t_k+1)``.
    """

    t: np.ndarray
    x: np.ndarray
    position: np.ndarray
    measured: np.ndarray
    command: np.ndarray


@dataclass(frozen=True)
class ManyRunsResult:
    """Summary of R runs (one row each).

    Attributes
    ----------
    rms_error, max_error : ndarray, shape (R,)
        RMS and maximum of ``|r_k - position_k|`` over the ticks [position unit].
    final_x : ndarray, shape (R, n_states)
        States at the end [each state in its own unit].
    position : ndarray, shape (R, n + 1) or None
        True positions, when recorded [the measured output's unit, m for a stage].
    """

    rms_error: np.ndarray
    max_error: np.ndarray
    final_x: np.ndarray
    position: np.ndarray | None


def _loop_c(n: int, ny: int, pos_kind: int, pos_index: int, act: int, m: int) -> str:
    pos = f"x[{pos_index}]" if pos_kind == 0 else f"yb[{pos_index}]"
    outs = "bg_outputs(x, ub, p, yb);" if pos_kind == 1 else ""
    return f"""
static double cl_position(const double *x, const double *ub, const double *p)
{{
    double yb[{max(ny, 1)}];
    (void)yb; (void)ub; (void)p;
    {outs}
    return {pos};
}}

static int cl_run(int method, double *x, const double *p, const double *ubase,
                  const double *ref, long nt, double dt, long nsub, double kp, double kd,
                  double umin, double umax, double cpu, int delay, double *work,
                  double *xlog, double *poslog, double *meas, double *cmd, double *stats)
{{
    double ub[{max(m, 1)}];
    for (int i = 0; i < {m}; ++i) ub[i] = ubase[i];
    double pending = 0.0, eprev = 0.0, se = 0.0, me = 0.0, q[bg_NQ];
    bg_pre(p, q);
    ub[{act}] = 0.0;
    for (long k = 0; k < nt; ++k) {{
        const double y = cl_position(x, ub, p);
        if (xlog) for (int i = 0; i < {n}; ++i) xlog[k * {n} + i] = x[i];
        if (poslog) poslog[k] = y;
        const double err_true = fabs(ref[k] - y);
        se += err_true * err_true;
        if (err_true > me) me = err_true;
        const double yq = cpu > 0.0 ? floor(y * cpu + 0.5) / cpu : y;
        const double e = ref[k] - yq;
        const double d = k == 0 ? 0.0 : (e - eprev) / dt;
        eprev = e;
        double c = kp * e + kd * d;
        if (c > umax) c = umax;
        if (c < umin) c = umin;
        double a = c;
        if (delay) {{ a = pending; pending = c; }}
        ub[{act}] = a;
        if (meas) meas[k] = yq;
        if (cmd) cmd[k] = a;
        const int st = bg_step_q(method, x, ub, p, q, dt, nsub, work);
        if (st) return st;
    }}
    if (xlog) for (int i = 0; i < {n}; ++i) xlog[nt * {n} + i] = x[i];
    if (poslog) poslog[nt] = cl_position(x, ub, p);
    stats[0] = nt > 0 ? sqrt(se / (double)nt) : 0.0;
    stats[1] = me;
    return 0;
}}

static int cl_many(int method, long R, const double *X0, long sx, const double *P, long sp,
                   const double *KP, const double *KD, long sg, const double *ubase,
                   const double *ref, long nt, double dt, long nsub, double umin, double umax,
                   double cpu, int delay, double *XF, double *POS, double *STATS,
                   const double *W, long sw)
{{
    double *work = (double *)malloc(sizeof(double) * (bg_WORK + 1));
    if (work == NULL) return 4;
    int st = 0;
    for (long r = 0; r < R && st == 0; ++r) {{
        /* the exponential step's weights of this run (sw = 0: shared) */
        if (W && (r == 0 || sw)) for (long i = 0; i < bg_WORK; ++i) work[i] = W[r * sw + i];
        double *x = XF + r * {n};
        for (int i = 0; i < {n}; ++i) x[i] = X0[r * sx + i];
        st = cl_run(method, x, P + r * sp, ubase, ref, nt, dt, nsub, KP[r * sg], KD[r * sg],
                    umin, umax, cpu, delay, work, NULL, POS ? POS + r * (nt + 1) : NULL, NULL,
                    NULL, STATS + 2 * r);
    }}
    free(work);
    return st;
}}
"""


_CDEF = """
    int bg_step(int method, double *x, const double *u, const double *p, double dt, long nsub,
                double *work);
    int cl_run(int method, double *x, const double *p, const double *ubase, const double *ref,
               long nt, double dt, long nsub, double kp, double kd, double umin, double umax,
               double cpu, int delay, double *work, double *xlog, double *poslog, double *meas,
               double *cmd, double *stats);
    int cl_many(int method, long R, const double *X0, long sx, const double *P, long sp,
                const double *KP, const double *KD, long sg, const double *ubase,
                const double *ref, long nt, double dt, long nsub, double umin, double umax,
                double cpu, int delay, double *XF, double *POS, double *STATS,
                const double *W, long sw);
"""


@dataclass(frozen=True)
class ClosedLoop:
    """A compiled closed loop of one plant; build with :func:`compile_closed_loop`."""

    system: "ODESystem"
    actuator: str
    position: str
    substeps: int
    method: Method
    module: CompiledModule = field(repr=False)
    linear: Any = field(default=None, repr=False, compare=False)

    def _work(self, pv: np.ndarray, dt: float) -> np.ndarray:
        """A step work buffer; for ``Method.EXP_RK4`` with the weights of the linear part
        (:attr:`linear`, or the Jacobian at ``x0`` with zero inputs and the parameters ``pv``)."""
        s = self.system
        work = np.zeros(work_size(s.n_states) + 1)
        if self.method is Method.EXP_RK4:
            model = BoundModel(s, dict(zip(s.parameter_symbols, pv.tolist())))
            A = linear_part(s, self.linear, model.jacobian)
            load_exp_weights(work, exp_rk4_weights(A, float(dt) / self.substeps))
        return work

    def _common(self, reference: Any, dt: float, inputs: Mapping[str, float] | None
                ) -> tuple[np.ndarray, np.ndarray]:
        if not (dt > 0 and np.isfinite(dt)):
            raise SimulationError(f"dt must be a positive number of seconds, got {dt}")
        ref = np.ascontiguousarray(reference, dtype=float).reshape(-1)
        if not np.all(np.isfinite(ref)):
            raise SimulationError("the reference contains non-finite values")
        ub = self.system.input_vector(dict(inputs or {}))
        return ref, ub

    def _ptr(self, a: np.ndarray) -> Any:
        return self.module.ffi.from_buffer("double[]", _nz(a))

    def run(self, reference: Any, controller: DiscretePD, *, dt: float, x0: Any = None,
            p: Any = None, inputs: Mapping[str, float] | None = None) -> CompiledLoopRun:
        """One run over ``len(reference)`` ticks of ``dt`` [s].

        Parameters
        ----------
        reference : array_like, shape (n,)
            Position reference at each tick [position unit].
        controller : DiscretePD
            Gains, limits, quantisation and delay.
        dt : float
            Controller period [s] (e.g. 1e-3 for 1 kHz).
        x0 : array or mapping, optional
            Initial plant state; default the system's.
        p : array or mapping, optional
            Parameters (values or overrides).
        inputs : mapping, optional
            Constant values of the inputs other than the actuator (default 0).
        """
        ref, ub = self._common(reference, dt, inputs)
        s = self.system
        x = s.state_vector(x0)
        pv = s.parameter_vector(p) if p is None or isinstance(p, Mapping) else _vec(
            p, len(s.parameters), "the parameter vector", s.name)
        nt = ref.size
        xlog = np.empty((nt + 1, max(s.n_states, 1)))
        pos = np.empty(nt + 1)
        meas = np.empty(max(nt, 1))
        cmd = np.empty(max(nt, 1))
        stats = np.empty(2)
        work = self._work(pv, dt)
        lo, hi = controller.limits
        st = self.module.lib.cl_run(
            METHOD_CODES[self.method], self._ptr(x), self._ptr(pv), self._ptr(ub),
            self._ptr(ref), nt, float(dt), self.substeps, float(controller.kp),
            float(controller.kd), float(lo), float(hi), float(controller.counts_per_unit),
            int(controller.delay), self._ptr(work), self._ptr(xlog), self._ptr(pos),
            self._ptr(meas), self._ptr(cmd), self._ptr(stats))
        if st:
            raise SimulationError(f"closed loop of {s.name!r}: {_STATUS.get(st, 'failed')}")
        return CompiledLoopRun(np.arange(nt + 1) * dt, xlog[:, :s.n_states], pos,
                                meas[:nt], cmd[:nt])

    def run_many(self, reference: Any, controller: DiscretePD, *, dt: float,
                 kp: Any = None, kd: Any = None, x0: Any = None, p: Any = None,
                 inputs: Mapping[str, float] | None = None, record: bool = False
                 ) -> ManyRunsResult:
        """R runs in one compiled call, differing in gains, parameters or initial states.

        ``kp``, ``kd`` are arrays of shape (R,) (default the controller's); ``p`` is
        ``(R, n_parameters)`` or one vector; ``x0`` is ``(R, n_states)`` or one state. R is the
        largest of their lengths. ``record`` keeps every run's position trajectory.
        """
        ref, ub = self._common(reference, dt, inputs)
        s = self.system
        P = _rows(s.parameter_vector() if p is None else p, len(s.parameters), None,
                  "the parameter batch", s.name)
        X0 = _rows(s.x0 if x0 is None else x0, s.n_states, None, "the initial states", s.name)
        KP = np.ascontiguousarray(controller.kp if kp is None else kp, dtype=float).reshape(-1)
        KD = np.ascontiguousarray(controller.kd if kd is None else kd, dtype=float).reshape(-1)
        if KP.size != KD.size and 1 not in (KP.size, KD.size):
            raise SimulationError(f"kp has {KP.size} values and kd {KD.size}; give equal "
                                  "lengths or one value")
        R = max(P.shape[0], X0.shape[0], KP.size, KD.size)
        for name, arr in (("parameter batch", P), ("initial states", X0)):
            if arr.shape[0] not in (1, R):
                raise SimulationError(f"the {name} has {arr.shape[0]} rows for {R} runs")
        KP = np.broadcast_to(KP, (R,)).copy() if KP.size != R else KP
        KD = np.broadcast_to(KD, (R,)).copy() if KD.size != R else KD
        if KP.size != R or KD.size != R:
            raise SimulationError(f"kp/kd must have {R} values or one")
        nt = ref.size
        XF = np.empty((R, max(s.n_states, 1)))
        POS = np.empty((R, nt + 1)) if record else None
        STATS = np.empty((R, 2))
        lo, hi = controller.limits
        ffi = self.module.ffi
        W, sw = None, 0
        if self.method is Method.EXP_RK4:
            rows = [self._work(P[r], dt) for r in range(P.shape[0] if self.linear is None else 1)]
            W, sw = np.ascontiguousarray(rows), (rows[0].size if len(rows) > 1 else 0)
        st = self.module.lib.cl_many(
            METHOD_CODES[self.method], R, self._ptr(X0), X0.shape[1] if X0.shape[0] > 1 else 0,
            self._ptr(P), P.shape[1] if P.shape[0] > 1 else 0, self._ptr(KP), self._ptr(KD), 1,
            self._ptr(ub), self._ptr(ref), nt, float(dt), self.substeps, float(lo), float(hi),
            float(controller.counts_per_unit), int(controller.delay), self._ptr(XF),
            self._ptr(POS) if POS is not None else ffi.NULL, self._ptr(STATS),
            self._ptr(W) if W is not None else ffi.NULL, sw)
        if st:
            raise SimulationError(f"closed loop of {s.name!r}: {_STATUS.get(st, 'failed')}")
        return ManyRunsResult(STATS[:, 0].copy(), STATS[:, 1].copy(), XF[:, :s.n_states], POS)


def compile_closed_loop(system: "ODESystem", *, actuator: str, position: str,
                        substeps: int = 10, method: Method = Method.RK4,
                        flags: tuple[str, ...] = DEFAULT_FLAGS,
                        cache: str | os.PathLike[str] | None = None,
                        linear: Any = None) -> ClosedLoop:
    """Generate and compile the sampled PD loop around ``system``.

    Parameters
    ----------
    system : ODESystem
        The plant.
    actuator : str
        Name of the input the controller drives (e.g. the bridge voltage ``"V"``).
    position : str
        Name of the state or output that is measured (e.g. ``"encoder.s"``); a state is
        preferred when both have the name.
    substeps : int
        Integration substeps per controller tick.
    method : Method
        Integration formula of the plant (RK4 by default; ``Method.EXP_RK4``: the exponential
        RK4 of :mod:`bondgraph.exprk`).
    flags, cache
        Compiler flags and cache directory, as in :func:`make_backend`.
    linear : array_like, shape (n, n), optional
        ``Method.EXP_RK4`` only: its linear part [1/s]; default the Jacobian at ``x0`` with
        zero inputs and each run's parameters.

    Raises
    ------
    ModelError
        ``actuator`` is not an input or ``position`` neither a state nor an output.
    CompilerUnavailableError
        No C compiler (a compiled loop has no numpy fallback; use a Python loop with
        :class:`~bondgraph.stepper.Stepper`).
    """
    act = system.input_index(actuator)
    if position in system.state_names:
        kind, idx = 0, system.state_names.index(position)
    elif position in system.output_names:
        kind, idx = 1, system.output_names.index(position)
    else:
        raise ModelError(f"system {system.name!r}: {position!r} is neither a state nor an "
                         f"output; states: {', '.join(system.state_names)}; outputs: "
                         f"{', '.join(system.output_names)}")
    if int(substeps) != substeps or substeps < 1:
        raise SimulationError(f"substeps must be a positive integer, got {substeps}")
    if not isinstance(method, Method):
        raise CodegenError(f"method must be a bondgraph.stepper.Method, got {method!r}")
    if linear is not None:
        if method is not Method.EXP_RK4:
            raise SimulationError(f"linear= is the linear part of Method.EXP_RK4; {method} "
                                  "does not use it")
        linear = linear_part(system, linear, lambda x, u: None)
    src, _ = _c_source(system, extras=False)
    src += _loop_c(system.n_states, len(system.outputs), kind, idx, act, len(system.inputs))
    mod = compile_module(src, _CDEF, tag="bgloop", flags=flags, cache=cache)
    return ClosedLoop(system, system.inputs[act].name, position, int(substeps), method, mod,
                      linear)
