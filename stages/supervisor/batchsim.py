"""Many closed-loop runs of the stage at once: compiled plant batch, PD, encoder, faults.

The fault benchmark and the tests need thousands of runs; :func:`simulate_batch` advances N runs
together, one control tick at a time: the plant is the compiled stage (``step_batch`` of the
generated C, the same code as :func:`stages.make_plant_stepper`'s ticker, each run with its own
parameter vector), the controller a PD with a one-tick delay, saturated at 24 V (the arithmetic
of :class:`stages.control.PDController`, stiff or soft gains by run and by the supervisor's
requested mode), the encoder ``floor(x * counts_per_metre)``, and the faults of
:class:`FaultSpec` injected by run. A :class:`~stages.supervisor.batch.BatchSupervisor` may ride
along (monitor or closed loop).

Examples
--------
>>> import numpy as np
>>> from stages import CALIBRATED
>>> ref = np.zeros((2, 11))
>>> out = simulate_batch([CALIBRATED, CALIBRATED], ref, dt=1e-3)
>>> out.counts.shape
(2, 11)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from bondgraph.codegen import Backend, make_backend
from bondgraph.components.friction import friction_parameter_names

from ..errors import StageSignalError
from ..model import build_stage
from ..obstruction import Obstruction, Wall
from ..params import CALIBRATED, StageParams

__all__ = ["FaultSpec", "BatchRun", "simulate_batch", "NO_FAULT"]

_KINDS = ("none", "wall", "load", "friction", "friction_drift", "encoder_lost",
          "encoder_spike", "encoder_stuck", "supply", "driver")


@dataclass(frozen=True)
class FaultSpec:
    """One fault of one run.

    Parameters
    ----------
    kind : str
        ``"none"``, ``"wall"`` (a wall ``gap`` [m] ahead of the carriage at ``t_on``, in its
        direction of motion; ``size`` its stiffness [N/m]; removed at ``t_off``), ``"load"``
        (``size`` [N] opposing positive motion), ``"friction"`` (every friction level times
        ``size`` from ``t_on``), ``"friction_drift"`` (from 1 to ``size`` over ``ramp`` [s]),
        ``"encoder_lost"`` (``size`` counts lost at ``t_on``), ``"encoder_spike"`` (one reading
        off by ``size`` counts), ``"encoder_stuck"`` (counts frozen from ``t_on``),
        ``"supply"`` (supply sags to ``size`` [V]: the bridge's duty is computed for 24 V, so
        every voltage scales by ``size / 24``), ``"driver"`` (the bridge delivers 0 V for
        commands of the sign of ``size``).
    t_on, t_off : float
        Onset and end [s].
    size : float
        See ``kind`` [the unit ``kind`` gives].
    gap : float
        Wall distance ahead of the carriage at ``t_on`` [m].
    ramp : float
        Duration of a drift [s].
    """

    kind: str = "none"
    t_on: float = math.inf
    size: float = 0.0
    t_off: float = math.inf
    gap: float = 5e-6
    ramp: float = 5.0

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise StageSignalError(f"FaultSpec: kind {self.kind!r} is not one of "
                                   f"{', '.join(_KINDS)}")


NO_FAULT = FaultSpec()


@dataclass(frozen=True)
class BatchRun:
    """Trajectories of N runs (rows) over n ticks (columns)."""

    t: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    counts: np.ndarray
    voltage: np.ndarray     # commanded, applied over [t_k, t_k + dt)
    current: np.ndarray
    contact: np.ndarray     # wall contact force [N]
    mode: np.ndarray        # requested mode (0 stiff, 1 soft, 2 stop)
    extra: dict[str, Any] = field(default_factory=dict)


@functools.lru_cache(maxsize=4)
def _plant(side: int) -> tuple[Any, Any]:
    model = build_stage(CALIBRATED, obstruction=Obstruction(wall=Wall(position=0.0, side=side)))
    return model, make_backend(model.system, Backend.C)


def _param_rows(model: Any, params: Sequence[StageParams]) -> np.ndarray:
    return np.array([model.system.parameter_vector(model.parameter_values(p)) for p in params])


def simulate_batch(params: Sequence[StageParams], reference: np.ndarray, *, dt: float = 1e-3,
                   faults: Sequence[FaultSpec] | None = None, kp: Any = 1e5, kd: Any = 0.0,
                   soft_kp: float = 2e4, soft_kd: float = 0.0, side: int = 1,
                   supervisor: Any = None, closed_loop: bool = False, has_current: bool = False,
                   current_noise: float = 0.01, voltage_noise: float = 0.05,
                   substeps: int = 8, seed: int = 0, record: Sequence[str] = (),
                   store: bool = True, progress: Callable[[int], None] | None = None,
                   progress_every: int = 1000, mirror: bool = True) -> BatchRun:
    """Run N closed loops together.

    Parameters
    ----------
    params : sequence of StageParams
        The plant of each run.
    reference : ndarray, shape (N, n)
        Reference position of each run at each tick [m].
    dt : float
        Tick [s].
    faults : sequence of FaultSpec, optional
        One per run (default none). Walls need ``side`` (+1: blocking positive motion) to be the
        direction the carriage moves at onset: group the runs by side.
    kp, kd : float or ndarray
        Stiff PD gains [V/m], [V*s/m] (per run if arrays).
    soft_kp, soft_kd : float
        Soft PD gains, used where the supervisor requests ``soft`` [V/m] and [V s/m].
    supervisor : BatchSupervisor, optional
        Stepped at every tick with the counts, the applied voltage and the current.
    closed_loop : bool
        Whether the requested mode is obeyed (soft gains, stop = 0 V); otherwise monitor only.
    has_current : bool
        Whether the supervisor is given the (noisy) current.
    current_noise, voltage_noise : float
        Standard deviations of the current reading [A] and of the bridge voltage [V].
    substeps : int
        RK4 steps of the plant per tick.
    seed : int
        Noise seed.
    record : sequence of str
        Supervisor state fields to keep at every tick (in ``extra``, arrays ``(N, n)``).
    store : bool
        Keep the trajectories (arrays ``(N, n)``); ``False`` keeps only the last tick (arrays
        ``(N, 1)``, and the supervisor's final state): long nominal batches in little memory.
    progress : callable, optional
        Called with the number of ticks advanced since the last call, every
        ``progress_every`` ticks and at the end (a progress bar's ``update``).
    progress_every : int
        Ticks between two calls of ``progress``.
    mirror : bool
        For ``side = -1``, step the compiled plant of the ``+1`` wall in mirrored coordinates
        (every state, the voltage and the load negated, the wall position negated, the
        friction parameters of the two directions swapped; the stage is otherwise symmetric:
        the efficiencies depend on the direction of the power flow, which the mirror keeps),
        so that one compiled plant serves both sides; ``False`` compiles the ``-1`` plant.
    """
    flip = mirror and side == -1
    model, be = _plant(1 if flip else side)
    ref = np.atleast_2d(np.asarray(reference, dtype=float))
    N, n = ref.shape
    if len(params) != N:
        raise StageSignalError(f"simulate_batch: {len(params)} parameter sets for {N} references")
    fl = list(faults) if faults is not None else [NO_FAULT] * N
    if len(fl) != N:
        raise StageSignalError(f"simulate_batch: {len(fl)} faults for {N} references")
    rng = np.random.default_rng(seed)
    P = _param_rows(model, params)
    names = model.system.parameter_names
    fnames = friction_parameter_names("bearing")
    fidx = [names.index(fnames[r]) for r in fnames if r.split("_")[0] in ("Fc", "Fs", "b")]
    fric0 = P[:, fidx].copy()
    iwp, iwk = names.index("wall.position"), names.index("wall.stiffness")
    kinds = np.array([f.kind for f in fl])
    t_on = np.array([f.t_on for f in fl])
    t_off = np.array([f.t_off for f in fl])
    size = np.array([f.size for f in fl])
    gap = np.array([f.gap for f in fl])
    ramp = np.array([f.ramp for f in fl])
    wall = kinds == "wall"
    P[wall, iwk] = size[wall]
    P[:, iwp] = side * 1.0                      # far away until the wall appears
    cpm = model.encoder.counts_per_metre
    X = np.tile(model.initial_state(0.0), (N, 1))
    X[:, 2] = X[:, 3] = ref[:, 0]
    U = np.zeros((N, 3))
    t = np.arange(n) * dt
    kp_a = np.broadcast_to(np.asarray(kp, dtype=float), (N,))
    kd_a = np.broadcast_to(np.asarray(kd, dtype=float), (N,))
    ns = n if store else 1                      # stored columns
    pos = np.empty((N, ns))
    cnt = np.empty((N, ns))
    volt = np.zeros((N, ns))
    cur = np.empty((N, ns))
    contact = np.zeros((N, ns))
    modes = np.zeros((N, ns))
    e_prev = np.full(N, np.nan)
    pending = np.zeros(N)
    stuck_val = np.full(N, np.nan)
    applied_prev = np.zeros(N)
    sup_state = None
    if supervisor is not None:
        c0 = np.floor(X[:, 2] * cpm + 1e-9)
        sup_state = supervisor.init(x0=c0 / cpm, c0=c0)
    mode = np.zeros(N)
    rec = {f: np.zeros((N, ns)) for f in record}
    reported = 0
    fr_kind = (kinds == "friction") | (kinds == "friction_drift")
    if flip:
        swap = np.arange(P.shape[1])
        for a in ("Fc", "Fs", "vs", "b"):
            ip, ineg = names.index(fnames[f"{a}_pos"]), names.index(fnames[f"{a}_neg"])
            swap[ip], swap[ineg] = ineg, ip
    for k in range(n):
        tk = t[k]
        j = k if store else 0
        x = X[:, 2]
        if progress is not None and k - reported >= progress_every:
            progress(k - reported)
            reported = k
        # faults that change the plant at this tick
        on = tk >= t_on
        newwall = wall & (np.abs(tk - t_on) < 0.5 * dt)
        if newwall.any():
            P[newwall, iwp] = x[newwall] + side * gap[newwall]
        if fr_kind.any():
            scale = np.ones(N)
            sud = (kinds == "friction") & on
            scale[sud] = size[sud]
            dr = (kinds == "friction_drift") & on
            scale[dr] = 1 + (size[dr] - 1) * np.clip((tk - t_on[dr]) / ramp[dr], 0, 1)
            P[:, fidx] = fric0 * scale[:, None]
        c_true = np.floor(x * cpm + 1e-9)
        c = c_true.copy()
        ls = (kinds == "encoder_lost") & on
        c[ls] -= size[ls]
        sp = (kinds == "encoder_spike") & (np.abs(tk - t_on) < 0.5 * dt)
        c[sp] += size[sp]
        stk = (kinds == "encoder_stuck") & on
        first = stk & np.isnan(stuck_val)
        stuck_val[first] = c[first]
        c[stk] = stuck_val[stk]
        pos[:, j], cnt[:, j] = x, c
        cur[:, j] = X[:, 0]
        pen = side * (x - P[:, iwp])
        gate = wall & on & (tk < t_off)
        contact[:, j] = np.where(gate & (pen > 0), P[:, iwk] * np.maximum(pen, 0.0), 0.0)
        i_meas = X[:, 0] + current_noise * rng.standard_normal(N)
        if supervisor is not None:
            sup_state = supervisor.step(sup_state, tk, c, applied_prev,
                                        i_meas if has_current else None)
            mode = sup_state.mode
            for f, arr in rec.items():
                arr[:, j] = getattr(sup_state, f)
        modes[:, j] = mode
        # controller: PD on the counts, one-tick delay, saturated at 24 V
        e = ref[:, k] - c / cpm
        soft = closed_loop & (mode == 1.0)
        gk = np.where(soft, soft_kp, kp_a)
        gd = np.where(soft, soft_kd, kd_a)
        de = np.where(np.isnan(e_prev), 0.0, (e - e_prev) / dt)
        u = np.clip(gk * e + gd * de, -24.0, 24.0)
        if closed_loop:
            u = np.where(mode == 2.0, 0.0, u)
        e_prev = e
        v_cmd, pending = pending, u
        volt[:, j] = v_cmd
        applied_prev = v_cmd
        # the bridge: supply sag, failed direction, noise
        v_out = v_cmd + voltage_noise * rng.standard_normal(N)
        sg = (kinds == "supply") & on
        v_out[sg] = v_out[sg] * size[sg] / 24.0
        dv = (kinds == "driver") & on & (np.sign(v_cmd) == np.sign(size))
        v_out[dv] = 0.0
        if k == n - 1:
            break
        U[:, 0] = v_out
        U[:, 1] = np.where((kinds == "load") & on, size, 0.0)
        U[:, 2] = gate
        if flip:                                    # the +1 plant in mirrored coordinates
            Pm = P[:, swap]
            Pm[:, iwp] = -P[:, iwp]
            U[:, :2] = -U[:, :2]
            X = -be.step_batch(-X, U, Pm, dt=dt, substeps=substeps)
        else:
            X = be.step_batch(X, U, P, dt=dt, substeps=substeps)
    if progress is not None:
        progress(n - reported)
    return BatchRun(t if store else t[-1:], ref if store else ref[:, -1:], pos, cnt, volt, cur, contact, modes,
                    {"supervisor_state": sup_state, **rec})
