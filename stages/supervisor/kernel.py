"""One supervisor tick as arithmetic: the same code steps one run (floats) or a batch (arrays).

:func:`tick` is written with ``+ - * /``, comparisons and the functions of a small namespace
(:data:`SCALAR` wraps :mod:`math`, :data:`VECTOR` wraps :mod:`numpy`), so the scalar supervisor
(:class:`~stages.supervisor.supervisor.TwinSupervisor`, <= 50 us per tick) and the batch one
(:class:`~stages.supervisor.batch.BatchSupervisor`, numpy over thousands of runs) run the very
same formulas; ``tests/test_supervisor.py`` checks that they agree tick by tick.

What happens in one tick (every symbol of the state is a field of :class:`KState`):

1. encoder plausibility: the second difference of the counts ``|c_k - 2 c_{k-1} + c_{k-2}|``
   against the largest the carriage's inertia allows (``enc_jump``); counts frozen for
   ``stuck_ticks`` while the applied voltage changed by more than ``stuck_volts`` (a carriage
   pressed on a wall moves with the drive force: the wall compresses); a non-finite reading;
2. the disturbance observer (twin (T1) of :mod:`.twin` plus the adapted friction offset): predict
   ``x, v`` over the tick with the applied voltage, correct ``x, v, d`` with the innovation (an
   implausible reading is not used for the correction);
3. the normalised residual ``z = d / sigma(v)`` into a two-sided CUSUM; with current sensing the
   electrical residual ``i - (V/R - Kb N v / R)`` into a second CUSUM; both held at zero for the
   first ``settle_ticks`` after start-up, while the observer converges (the encoder tests run
   from the first tick);
4. a detection opens an isolation window of ``iso_ticks``, at the end of which the signature
   table (:mod:`.isolation`) names the fault; the requested mode follows (obstruction: soft,
   encoder or driver fault: stop, latched; otherwise stiff; back to stiff once the CUSUMs,
   capped at their threshold while the fault lasts, have stayed below ``clear_z`` for
   ``clear_ticks``);
5. an obstruction or load verdict becomes ``friction`` when the disturbance, which opposed the
   motion at detection, also opposes the motion once the carriage moves back (``rev_ticks``);
   without current sensing a supply verdict becomes ``friction`` (or ``load``) when, over
   ``post_ticks`` ticks of motion after it, the drive force ``G V`` explains less than
   ``post_share`` of the disturbance (a sag scales the drive; friction follows its law);
6. the friction offsets are adapted by recursive least squares when no abrupt fault is active
   (or after the fault was isolated as a friction or load change); under a friction verdict the
   direction not yet driven takes the relative change of the other (``prop_ticks``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .isolation import classify, window_features
from .twin import TwinModel

__all__ = ["KConfig", "KState", "tick", "initial_state", "SCALAR", "VECTOR", "FAULT_CODES",
           "PENDING", "MODE_CODES"]

#: fault codes of the kernel (0: no fault, PENDING: detected, isolating)
FAULT_CODES = ("obstruction", "load", "friction", "encoder", "supply", "driver", "unknown")
PENDING = 9.0
MODE_CODES = ("stiff", "soft", "stop")


class _Scalar:
    """The namespace of one run: Python floats."""

    tanh = staticmethod(math.tanh)
    exp = staticmethod(math.exp)
    sqrt = staticmethod(math.sqrt)

    @staticmethod
    def where(c: Any, a: Any, b: Any) -> Any:
        return a if c else b

    @staticmethod
    def maximum(a: float, b: float) -> float:
        return a if a > b else b

    @staticmethod
    def minimum(a: float, b: float) -> float:
        return a if a < b else b

    @staticmethod
    def abs(a: float) -> float:
        return a if a >= 0 else -a

    @staticmethod
    def isfinite(a: float) -> bool:
        return math.isfinite(a)

    @staticmethod
    def sign(a: float) -> float:
        return 1.0 if a > 0 else (-1.0 if a < 0 else 0.0)

    @staticmethod
    def land(a: Any, b: Any) -> Any:
        return a and b

    @staticmethod
    def lor(a: Any, b: Any) -> Any:
        return a or b

    @staticmethod
    def lnot(a: Any) -> Any:
        return not a

    @staticmethod
    def any(a: Any) -> bool:
        return bool(a)


class _Vector:
    """The namespace of a batch: numpy arrays."""

    tanh = staticmethod(np.tanh)
    exp = staticmethod(np.exp)
    sqrt = staticmethod(np.sqrt)
    where = staticmethod(np.where)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    abs = staticmethod(np.abs)
    isfinite = staticmethod(np.isfinite)
    sign = staticmethod(np.sign)
    land = staticmethod(np.logical_and)
    lor = staticmethod(np.logical_or)
    lnot = staticmethod(np.logical_not)
    any = staticmethod(np.any)


SCALAR = _Scalar()
VECTOR = _Vector()


@dataclass(frozen=True)
class KConfig:
    """Every number the tick uses (built by :class:`~stages.supervisor.config.SupervisorConfig`).

    Units: [m], [s], [N], [V], [A], [counts]; ``z`` thresholds are in units of ``sigma``.
    """

    dt: float
    twin: TwinModel
    lx: float
    lv: float
    ld: float
    sigma_lo: float
    sigma_hi: float
    v_sigma: float
    cusum_k: float
    cusum_h: float
    sigma_i: float
    cusum_h_i: float
    enc_jump: float
    stuck_ticks: float
    stuck_volts: float
    iso_ticks: float
    clear_z: float
    clear_ticks: float
    freeze_z: float
    rls_lambda: float
    rls_lambda_fault: float
    rls_p0: float
    soft_force: float
    k_wall: float
    v_stop: float
    settle_ticks: float = 0.0  # start-up hold-off: no residual detection before this tick
    classifier: Any = None     # a learned classifier (``.learn.Forests``) or None: the table
    rev_ticks: float = 30.0    # re-isolation: ticks of friction-like evidence after a reversal
    post_ticks: float = 400.0  # re-isolation of a supply verdict: moving ticks of evidence
    post_share: float = 0.1    # ... largest share of d that the drive may explain for friction
    prop_ticks: float = 50.0   # friction verdict: own ticks after which a direction stops
                               # taking the other's relative change


class KState(NamedTuple):
    """Supervisor memory (floats for one run, arrays of one value per run for a batch)."""

    xh: Any        # observer position [m]
    vh: Any        # observer velocity [m/s]
    dh: Any        # disturbance force [N] (opposes positive motion)
    ap: Any        # adapted friction offset, positive motion [N]
    bp: Any        # adapted viscous offset, positive motion [N*s/m]
    an: Any
    bn: Any
    p11p: Any      # RLS covariance, positive branch (symmetric 2x2)
    p12p: Any
    p22p: Any
    p11n: Any
    p12n: Any
    p22n: Any
    gp: Any        # CUSUM of +z and of -z
    gn: Any
    gip: Any       # CUSUM of the electrical residual
    gin: Any
    c1: Any        # counts at the previous tick and the one before
    c2: Any
    stuck: Any     # ticks with unchanged counts
    fault: Any     # 0: none; 1..7: FAULT_CODES; PENDING
    mode: Any      # index of MODE_CODES
    t_det: Any     # detection instant [s]
    n_iso: Any     # ticks in the isolation window
    enc: Any       # encoder implausibility seen (0/1)
    s_v: Any       # window sums: drive force G V, disturbance d, products
    s_vv: Any
    s_d: Any
    s_dd: Any
    s_dv: Any
    s_ri: Any      # electrical residual times V/R, and (V/R)^2
    s_ii: Any
    dir0: Any      # direction of motion at detection (+1/-1)
    x_mid: Any     # position and disturbance at mid-window
    d_mid: Any
    g_mid: Any     # drive force at mid-window [N]
    n_clear: Any   # ticks the residual has been back in its band
    z: Any         # last normalised residual
    zi: Any        # last normalised electrical residual
    n_det: Any     # detections so far
    s_st: Any = 0.0    # window: ticks with unchanged counts
    s_av: Any = 0.0    # window: sum of |G V| [N]
    s_w: Any = 0.0     # window: sums of the observer velocity, its square, times d
    s_ww: Any = 0.0
    s_dw: Any = 0.0
    s_zi: Any = 0.0    # window: sum of the normalised electrical residual
    jmax: Any = 0.0    # window: largest |second difference| / enc_jump
    x_det: Any = 0.0   # position [m] and velocity [m/s] at detection
    v_det: Any = 0.0
    v_frz: Any = 0.0   # applied voltage when the counts last changed [V]
    n_tick: Any = 0.0  # ticks since init (the start-up hold-off)
    n_rev: Any = 0.0   # ticks moving back with the disturbance opposing that motion too
    s_x: Any = 0.0     # window: sums of the travel since detection [counts], its square, times d
    s_xx: Any = 0.0
    s_dx: Any = 0.0
    s_v2: Any = 0.0    # window, second half: sums of G V, its square, d, d times G V
    s_vv2: Any = 0.0
    s_d2: Any = 0.0
    s_dv2: Any = 0.0
    v_min: Any = 0.0   # window: least velocity in the direction of motion at detection [m/s]
    q_n: Any = 0.0     # after a supply verdict (no current), moving ticks: sums of G V, the
    q_g: Any = 0.0     # twin's friction shape f, d, their products and squares, |G V|, |d|
    q_f: Any = 0.0
    q_d: Any = 0.0
    q_gg: Any = 0.0
    q_gf: Any = 0.0
    q_ff: Any = 0.0
    q_gd: Any = 0.0
    q_fd: Any = 0.0
    q_dd: Any = 0.0
    q_ag: Any = 0.0
    q_ad: Any = 0.0
    m_p: Any = 0.0     # moving ticks adapted in each direction since a friction verdict
    m_n: Any = 0.0


def initial_state(cfg: KConfig, x0: Any, c0: Any, zeros: Any) -> KState:
    """State at rest at position ``x0`` [m] with counts ``c0``; ``zeros`` is ``0.0`` or an
    array of zeros (the batch shape)."""
    z = zeros
    p0 = cfg.rls_p0
    return KState(x0 + z, z, z, z, z, z, z, p0 + z, z, p0 * 1e-6 + z, p0 + z, z, p0 * 1e-6 + z,
                  z, z, z, z, c0 + z, c0 + z, z, z, z, -1.0 + z, z, z, z, z, z, z, z, z, z,
                  1.0 + z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, x0 + z, z, z, z,
                  z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z)


def _rls(ns: Any, on: Any, phi1: Any, phi2: Any, err: Any, a: Any, b: Any, p11: Any, p12: Any,
         p22: Any, lam: Any, pmax: float) -> tuple[Any, Any, Any, Any, Any]:
    """One recursive-least-squares step of ``err ~ [phi1, phi2] . [da, db]`` where ``on``."""
    q1 = p11 * phi1 + p12 * phi2
    q2 = p12 * phi1 + p22 * phi2
    den = lam + phi1 * q1 + phi2 * q2
    k1, k2 = q1 / den, q2 / den
    n11 = ns.minimum((p11 - k1 * q1) / lam, pmax)
    n12 = (p12 - k1 * q2) / lam
    n22 = ns.minimum((p22 - k2 * q2) / lam, pmax * 1e-6)
    n12 = ns.where(n12 * n12 < n11 * n22, n12, 0.0)
    return (ns.where(on, a + k1 * err, a), ns.where(on, b + k2 * err, b),
            ns.where(on, n11, p11), ns.where(on, n12, p12), ns.where(on, n22, p22))


def tick(ns: Any, cfg: KConfig, S: KState, t: Any, c: Any, V: Any, i: Any, has_i: bool
         ) -> KState:
    """One supervisor tick.

    Parameters
    ----------
    ns : SCALAR or VECTOR
        The namespace (floats or arrays).
    cfg : KConfig
    S : KState
    t : float
        Time of the reading [s].
    c : float or array
        Encoder counts (float; NaN for an invalid reading) [counts].
    V : float or array
        Voltage applied over the tick that ended at ``t`` [V].
    i : float or array
        Measured current [A] (ignored unless ``has_i``; NaN: invalid reading).
    has_i : bool
        Whether a current is measured.
    """
    tw = cfg.twin
    dt = cfg.dt
    cpm = tw.counts_per_metre
    ok = ns.isfinite(c)
    if has_i:
        ok = ns.land(ok, ns.isfinite(i))
    # ---- 1. encoder plausibility
    cc = ns.where(ok, c, S.c1)
    ddc = cc - 2.0 * S.c1 + S.c2
    jump = ns.abs(ddc) > cfg.enc_jump
    same = cc == S.c1
    stuck = ns.where(same, S.stuck + 1.0, 0.0)
    v_frz = ns.where(same, S.v_frz, V)
    # frozen while the drive changed: a wall would move with it (compression), a stuck
    # counter does not
    frozen = ns.land(stuck >= cfg.stuck_ticks, ns.abs(V - v_frz) > cfg.stuck_volts)
    # ---- 2. observer (predict with the twin + adapted friction, correct with the innovation)
    vh = S.vh
    s = ns.tanh(vh / tw.v_reg)
    wp = 0.5 + 0.5 * s
    wn = 0.5 - 0.5 * s
    ep, en = tw.decay(vh, ns)
    phi_p, phi_n = s * wp, s * wn
    fr = (phi_p * (tw.Fc_pos + tw.dS_pos * ep + S.ap) + phi_n * (tw.Fc_neg + tw.dS_neg * en + S.an)
          + vh * (wp * (tw.B_pos + S.bp) + wn * (tw.B_neg + S.bn)))
    drive = tw.G * V
    acc = (drive - fr - S.dh) / tw.M
    xp = S.xh + vh * dt + 0.5 * acc * dt * dt
    vp = vh + acc * dt
    use = ns.land(ok, ns.lnot(jump))
    e = ns.where(use, cc / cpm - xp, 0.0)
    xh = xp + cfg.lx * e
    vh = vp + cfg.lv * e
    dh = S.dh + cfg.ld * e
    # ---- 3. residuals and CUSUMs
    sig = cfg.sigma_hi + (cfg.sigma_lo - cfg.sigma_hi) * ns.exp(-(vh / cfg.v_sigma) ** 2)
    z = dh / sig
    gp = ns.maximum(S.gp + z - cfg.cusum_k, 0.0)
    gn = ns.maximum(S.gn - z - cfg.cusum_k, 0.0)
    settling = S.n_tick < cfg.settle_ticks          # start-up: the observer converges
    gp = ns.where(settling, 0.0, gp)
    gn = ns.where(settling, 0.0, gn)
    det = ns.lor(gp > cfg.cusum_h, gn > cfg.cusum_h)
    if has_i:
        ipred = tw.i_per_volt * V - tw.i_per_velocity * vh
        ri = ns.where(ok, i, ipred) - ipred
        zi = ri / cfg.sigma_i
        gip = ns.where(settling, 0.0, ns.maximum(S.gip + zi - cfg.cusum_k, 0.0))
        gin = ns.where(settling, 0.0, ns.maximum(S.gin - zi - cfg.cusum_k, 0.0))
        det = ns.lor(det, ns.lor(gip > cfg.cusum_h_i, gin > cfg.cusum_h_i))
        iv = tw.i_per_volt * V
    else:
        ri = zi = gip = gin = iv = 0.0 * dh
    enc_now = ns.lor(ns.lor(jump, frozen), ns.lnot(ok))
    # ---- 4. detection, isolation window, decision, clearing
    idle = S.fault == 0.0
    new = ns.land(idle, ns.lor(det, enc_now))
    pending = ns.where(new, 1.0, 0.0) + ns.where(S.fault == PENDING, 1.0, 0.0) > 0.0
    n_iso = ns.where(new, 1.0, ns.where(pending, S.n_iso + 1.0, S.n_iso))
    dir0 = ns.where(new, ns.where(S.vh >= 0.0, 1.0, -1.0), S.dir0)
    keep = ns.lnot(new)
    w = ns.where(pending, 1.0, 0.0)
    s_v = ns.where(keep, S.s_v, 0.0) + w * drive
    s_vv = ns.where(keep, S.s_vv, 0.0) + w * drive * drive
    s_d = ns.where(keep, S.s_d, 0.0) + w * dh
    s_dd = ns.where(keep, S.s_dd, 0.0) + w * dh * dh
    s_dv = ns.where(keep, S.s_dv, 0.0) + w * dh * drive
    s_ri = ns.where(keep, S.s_ri, 0.0) + w * ri * iv
    s_ii = ns.where(keep, S.s_ii, 0.0) + w * iv * iv
    s_st = ns.where(keep, S.s_st, 0.0) + w * ns.where(stuck > 0.0, 1.0, 0.0)
    s_av = ns.where(keep, S.s_av, 0.0) + w * ns.abs(drive)
    s_w = ns.where(keep, S.s_w, 0.0) + w * vh
    s_ww = ns.where(keep, S.s_ww, 0.0) + w * vh * vh
    s_dw = ns.where(keep, S.s_dw, 0.0) + w * dh * vh
    s_zi = ns.where(keep, S.s_zi, 0.0) + w * zi
    jm = ns.where(use, ns.abs(ddc) / cfg.enc_jump, 0.0)
    jmax = ns.where(new, jm, ns.where(pending, ns.maximum(S.jmax, jm), S.jmax))
    x_det = ns.where(new, xh, S.x_det)
    # the disturbance against the travel (a wall's force grows with the travel into it)
    xr = (xh - x_det) * cpm
    s_x = ns.where(keep, S.s_x, 0.0) + w * xr
    s_xx = ns.where(keep, S.s_xx, 0.0) + w * xr * xr
    s_dx = ns.where(keep, S.s_dx, 0.0) + w * dh * xr
    # the second half-window's regression of d on G V (past the observer's own rise)
    w2 = w * ns.where(n_iso > math.floor(cfg.iso_ticks / 2), 1.0, 0.0)
    s_v2 = ns.where(keep, S.s_v2, 0.0) + w2 * drive
    s_vv2 = ns.where(keep, S.s_vv2, 0.0) + w2 * drive * drive
    s_d2 = ns.where(keep, S.s_d2, 0.0) + w2 * dh
    s_dv2 = ns.where(keep, S.s_dv2, 0.0) + w2 * dh * drive
    v_min = ns.where(new, vh * dir0, ns.where(pending, ns.minimum(S.v_min, vh * dir0), S.v_min))
    v_det = ns.where(new, S.vh, S.v_det)
    # a jump or a non-finite reading decides at once; frozen counts while the drive changes
    # are also what a dead bridge direction does (the carriage stops), so with a learned
    # classifier they are one of its features, not a verdict
    enc_ev = enc_now if cfg.classifier is None else ns.lor(jump, ns.lnot(ok))
    enc = ns.where(new, ns.where(enc_ev, 1.0, 0.0),
                   ns.where(ns.land(pending, enc_ev), 1.0, S.enc))
    half = n_iso == math.floor(cfg.iso_ticks / 2)
    x_mid = ns.where(ns.land(pending, half), xh, S.x_mid)
    d_mid = ns.where(ns.land(pending, half), dh, S.d_mid)
    g_mid = ns.where(ns.land(pending, half), drive, S.g_mid)
    decide = ns.land(pending, n_iso >= cfg.iso_ticks)
    decide = ns.lor(decide, ns.land(pending, enc > 0.0))
    if ns.any(decide):
        cls = classify(ns, cfg, n_iso, s_v, s_vv, s_d, s_dd, s_dv, s_ri, s_ii, has_i, enc, dir0,
                       x_mid, d_mid, g_mid, drive, xh, dh, vh, ok)
        if cfg.classifier is not None:
            feats = window_features(ns, cfg, n_iso, s_v, s_vv, s_d, s_dd, s_dv, s_ri, s_ii,
                                    s_st, s_av, s_w, s_ww, s_dw, s_zi, jmax, dir0, x_mid, d_mid,
                                    g_mid, x_det, v_det, drive, xh, dh, vh, has_i,
                                    (s_x, s_xx, s_dx, s_v2, s_vv2, s_d2, s_dv2, v_min))
            learned = cfg.classifier.predict(ns, feats, decide, has_i, S.t_det, cls)
            cls = ns.where(ns.lor(enc > 0.0, ns.lnot(ok)), cls, learned)
    else:
        cls = 0.0
    fault = ns.where(new, PENDING, S.fault)
    fault = ns.where(decide, cls, fault)
    t_det = ns.where(new, t, S.t_det)
    # clearing (hysteresis): back inside the band for clear_ticks; STOP faults latch
    settled = fault > 0.0
    settled = ns.land(settled, fault != PENDING)
    # (frozen counts are no evidence while an obstruction holds the carriage: pressed on the
    # wall, the drive can change by twice the static friction over G before it moves back)
    late_ev = ns.lor(ns.lor(jump, ns.lnot(ok)), ns.land(frozen, fault != 1.0))
    late_enc = ns.land(ns.land(settled, late_ev), ns.land(fault != 4.0, fault != 6.0))
    fault = ns.where(late_enc, 4.0, fault)
    latch = ns.lor(fault == 4.0, fault == 6.0)
    # while a fault is settled the CUSUMs are capped at their threshold, so that they fall
    # back within a few ticks once the fault has gone; the fault clears when they have stayed
    # below clear_z for clear_ticks (isolated residual spikes do not accumulate in a CUSUM)
    gp = ns.where(settled, ns.minimum(gp, cfg.cusum_h), gp)
    gn = ns.where(settled, ns.minimum(gn, cfg.cusum_h), gn)
    inband = ns.land(gp < cfg.clear_z, gn < cfg.clear_z)
    if has_i:
        gip = ns.where(settled, ns.minimum(gip, cfg.cusum_h_i), gip)
        gin = ns.where(settled, ns.minimum(gin, cfg.cusum_h_i), gin)
        inband = ns.land(inband, ns.land(gip < cfg.clear_z, gin < cfg.clear_z))
    n_clear = ns.where(ns.land(settled, inband), S.n_clear + 1.0, 0.0)
    clear = ns.land(ns.land(settled, ns.lnot(latch)), n_clear >= cfg.clear_ticks)
    fault = ns.where(clear, 0.0, fault)
    # re-isolation: a disturbance that opposed the motion at detection and, once the carriage
    # moves back, opposes that motion too is friction (a wall pushes only while touched, a
    # load the same way in both directions): an obstruction or load verdict becomes friction
    # after rev_ticks of such evidence, so the twin adapts (and the stiff law returns)
    f_rev = cfg.cusum_k * cfg.sigma_hi
    was_wl = ns.lor(fault == 1.0, fault == 2.0)
    back = ns.land(ns.land(was_wl, S.d_mid * dir0 > f_rev),
                   ns.land(vh * dir0 < -cfg.v_stop, dh * dir0 < -f_rev))
    n_rev = ns.where(back, S.n_rev + 1.0, 0.0)
    refric = n_rev >= cfg.rev_ticks
    fault = ns.where(refric, 3.0, fault)
    # re-isolation of a supply verdict (no current): a sagging supply scales the drive, d = beta
    # G V; a friction change follows the friction law's shape f (it turns with the velocity),
    # a load is constant. Over post_ticks moving ticks d is fitted on [G V, f] and on [G V, 1]
    # (the better of the two), and again after twice and three times as many (the trajectory
    # varies the drive more); when the drive explains less than post_share of d, the verdict
    # becomes friction (or load): the twin adapts. (With current sensing the electrical residual
    # names a supply sag at once.)
    q = (S.q_n, S.q_g, S.q_f, S.q_d, S.q_gg, S.q_gf, S.q_ff, S.q_gd, S.q_fd, S.q_dd, S.q_ag,
         S.q_ad)
    if not has_i and ns.any(fault == 5.0):
        fsh = phi_p * (tw.Fc_pos + tw.dS_pos * ep) + phi_n * (tw.Fc_neg + tw.dS_neg * en)
        sup = fault == 5.0
        mv = ns.where(ns.land(sup, ns.abs(vh) > cfg.v_stop), 1.0, 0.0)
        terms = (1.0, drive, fsh, dh, drive * drive, drive * fsh, fsh * fsh, drive * dh,
                 fsh * dh, dh * dh, ns.abs(drive), ns.abs(dh))
        q = tuple(ns.where(sup, a + mv * b, 0.0) for a, b in zip(q, terms))
        qn, qg, qf, qd, qgg, qgf, qff, qgd, qfd, qdd, qag, qad = q
        det_f = qgg * qff - qgf * qgf + 1e-9
        a_f = (qff * qgd - qgf * qfd) / det_f
        b_f = (qgg * qfd - qgf * qgd) / det_f
        det_l = qgg * qn - qg * qg + 1e-9
        a_l = (qn * qgd - qg * qd) / det_l
        b_l = (qgg * qd - qg * qgd) / det_l
        sse_f = qdd - a_f * qgd - b_f * qfd
        sse_l = qdd - a_l * qgd - b_l * qd
        fric = sse_f <= sse_l
        share = ns.where(fric, a_f, a_l) * qag / (qad + 1e-9)
        checks = ns.lor(ns.lor(qn == cfg.post_ticks, qn == 2.0 * cfg.post_ticks),
                        qn == 3.0 * cfg.post_ticks)
        now = ns.land(ns.land(sup, checks), mv > 0.0)
        resup = ns.land(now, share < cfg.post_share)
        fault = ns.where(resup, ns.where(fric, 3.0, 2.0), fault)
    else:
        q = tuple(0.0 * a for a in q)
    rearm = ns.lor(clear, new)
    gp = ns.where(rearm, 0.0, gp)
    gn = ns.where(rearm, 0.0, gn)
    gip = ns.where(rearm, 0.0, gip)
    gin = ns.where(rearm, 0.0, gin)
    # requested mode
    soft_now = ns.land(new, ns.land(dh * dir0 > cfg.soft_force, ns.lnot(enc_now)))
    mode = ns.where(soft_now, 1.0, S.mode)
    mode = ns.where(decide, ns.where(cls == 1.0, 1.0, ns.where(latch, 2.0, 0.0)), mode)
    mode = ns.where(clear, 0.0, mode)
    mode = ns.where(refric, 0.0, mode)
    mode = ns.where(late_enc, 2.0, mode)
    mode = ns.where(S.mode == 2.0, 2.0, mode)
    # ---- 5. adaptation of the friction offsets (frozen while an abrupt fault is active)
    learn_fault = ns.lor(fault == 2.0, fault == 3.0)
    quiet = ns.land(fault == 0.0, ns.land(ns.abs(z) < cfg.freeze_z,
                                          ns.land(gp < 0.25 * cfg.cusum_h,
                                                  gn < 0.25 * cfg.cusum_h)))
    adapt = ns.land(ok, ns.lor(quiet, learn_fault))
    lam = ns.where(learn_fault, cfg.rls_lambda_fault, cfg.rls_lambda)
    on_p = ns.land(adapt, vh > 2.0 * tw.v_reg)
    on_n = ns.land(adapt, vh < -2.0 * tw.v_reg)
    ap, bp, p11p, p12p, p22p = _rls(ns, on_p, phi_p, vh * wp, dh, S.ap, S.bp, S.p11p, S.p12p,
                                    S.p22p, lam, cfg.rls_p0) if ns.any(on_p) else (
        S.ap, S.bp, S.p11p, S.p12p, S.p22p)
    an, bn, p11n, p12n, p22n = _rls(ns, on_n, phi_n, vh * wn, dh, S.an, S.bn, S.p11n, S.p12n,
                                    S.p22n, lam, cfg.rls_p0) if ns.any(on_n) else (
        S.an, S.bn, S.p11n, S.p12n, S.p22n)
    # a friction change scales the friction of both directions (lubrication, temperature, wear
    # act on the one bearing), so while a friction verdict holds, the direction not yet driven
    # since the verdict takes the relative change of the one that is (until it has
    # prop_ticks of its own data); a load or a wall is not propagated
    fric_now = fault == 3.0
    m_p = ns.where(fric_now, ns.where(S.fault == 3.0, S.m_p, 0.0) + ns.where(on_p, 1.0, 0.0), 0.0)
    m_n = ns.where(fric_now, ns.where(S.fault == 3.0, S.m_n, 0.0) + ns.where(on_n, 1.0, 0.0), 0.0)
    lev_p = tw.Fc_pos + tw.dS_pos
    lev_n = tw.Fc_neg + tw.dS_neg
    an = ns.where(ns.land(ns.land(fric_now, on_p), m_n < cfg.prop_ticks), ap * lev_n / lev_p, an)
    ap = ns.where(ns.land(ns.land(fric_now, on_n), m_p < cfg.prop_ticks), an * lev_p / lev_n, ap)
    # the adapted share leaves the disturbance estimate (d is what the twin does not explain)
    dh = dh - (phi_p * (ap - S.ap) + vh * wp * (bp - S.bp)
               + phi_n * (an - S.an) + vh * wn * (bn - S.bn))
    return KState(xh, vh, dh, ap, bp, an, bn, p11p, p12p, p22p, p11n, p12n, p22n, gp, gn, gip,
                  gin, cc, S.c1, stuck, fault, mode, t_det, n_iso, enc, s_v, s_vv, s_d, s_dd,
                  s_dv, s_ri, s_ii, dir0, x_mid, d_mid, g_mid, n_clear, z, zi,
                  S.n_det + ns.where(new, 1.0, 0.0), s_st, s_av, s_w, s_ww, s_dw, s_zi, jmax,
                  x_det, v_det, v_frz, S.n_tick + 1.0, n_rev, s_x, s_xx, s_dx, s_v2, s_vv2,
                  s_d2, s_dv2, v_min, *q, m_p, m_n)
