"""Fault isolation: the signature table, evaluated at the end of the isolation window.

Over the window that a detection opens (``iso_ticks``, 60 ms by default) the kernel sums the
disturbance force ``d`` [N], the predicted drive force ``G V`` [N], their products, and with
current sensing the electrical residual ``r_i = i - i_twin`` against ``V/R``. The decision is a
table read top to bottom (first match wins):

================  ===========================================================================
class             signature
================  ===========================================================================
encoder           a reading the carriage's inertia cannot produce (second difference of the
                  counts beyond ``enc_jump``), counts frozen while the bridge drives, or a
                  non-finite reading
driver            (current) ``r_i ~ -V/R``: the bridge delivers no current in the commanded
                  direction (``rho = <r_i, V/R> / <V/R, V/R> < -0.7``); (no current) the carriage
                  stopped, the counts frozen over the second half-window while the commanded
                  drive force changed, and ``d`` followed that change one for one (the
                  drive force is missing; against a wall the carriage would move with it)
supply            (current) ``-0.7 <= rho < -0.1``: the current is a fraction of the twin's;
                  (no current) ``d = beta G V`` through the origin (``R^2 > 0.7``,
                  ``0.08 < beta < 0.6``): a gain loss of the drive, i.e. a lower supply
obstruction       ``d`` opposes the motion at detection and grows with the carriage's travel
                  into it over the second half-window (``Delta d / Delta x > k_wall``), or the
                  carriage stopped (``|v| < v_stop``) against a force of more than a quarter of
                  the friction levels
friction          ``d`` opposes the motion and is less than 1.5 times the twin's friction at
                  this velocity (a friction increase up to 2.5x)
load              anything else (a force that assists the motion, or a large constant one)
================  ===========================================================================

Friction and load changes are told apart by the direction dependence of ``d``: a friction
force turns with the velocity, a load does not. Within one window the velocity rarely turns,
so a load that opposes the motion and is of the size of the friction reads as a friction change
(see ``docs/anomaly.md`` for the confusion matrix).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["classify", "window_features", "FEATURES"]


def classify(ns: Any, cfg: Any, n: Any, s_v: Any, s_vv: Any, s_d: Any, s_dd: Any, s_dv: Any,
             s_ri: Any, s_ii: Any, has_i: bool, enc: Any, dir0: Any, x_mid: Any, d_mid: Any,
             g_mid: Any, drive: Any, xh: Any, dh: Any, vh: Any, ok: Any) -> Any:
    """The fault code (1..7 of :data:`~stages.supervisor.kernel.FAULT_CODES`, as floats) of the
    window sums; ``ns`` is the float or array namespace."""
    tw = cfg.twin
    nn = ns.maximum(n, 1.0)
    mv = s_v / nn
    md = s_d / nn
    var_v = ns.maximum(s_vv / nn - mv * mv, 0.0)
    var_d = ns.maximum(s_dd / nn - md * md, 0.0)
    cov = s_dv / nn - md * mv
    beta = cov / (var_v + 1e-9)
    r2 = cov * cov / (var_v * var_d + 1e-9)
    icpt = md - beta * mv
    opp = dh * dir0 > 0.0
    travel = (xh - x_mid) * dir0 * tw.counts_per_metre        # counts, into the obstruction
    kest = (dh - d_mid) * dir0 / ns.maximum(travel, 1.0) * tw.counts_per_metre
    stopped = ns.abs(vh) < cfg.v_stop
    frozen = ns.abs(travel) < 2.0
    fric_level = tw.Fc_pos + tw.dS_pos + tw.Fc_neg + tw.dS_neg
    pressed = ns.land(stopped, dh * dir0 > 0.25 * fric_level)
    wall = ns.land(opp, ns.lor(ns.land(kest > cfg.k_wall, travel > 1.5), pressed))
    small = ns.abs(dh) < 0.75 * fric_level
    code = ns.where(ns.land(opp, small), 3.0, 2.0)
    supply = ns.land(ns.land(r2 > 0.7, beta > 0.08),
                     ns.land(beta < 0.6, ns.abs(icpt) < 0.3 * ns.abs(md)))
    dg = drive - g_mid
    follows = ns.land(ns.abs(dg) > 0.1 * ns.abs(drive) + 50.0,
                      ns.abs((dh - d_mid) - dg) < 0.3 * ns.abs(dg))
    driver = ns.land(ns.land(stopped, frozen), follows)
    if has_i:
        rho = s_ri / (s_ii + 1e-12)
        elec = rho < -0.1
        supply = ns.land(elec, rho >= -0.7)
        driver = ns.land(elec, rho < -0.7)
        wall = ns.land(wall, ns.lnot(elec))
    code = ns.where(supply, 5.0, code)
    code = ns.where(wall, 1.0, code)
    code = ns.where(driver, 6.0, code)
    code = ns.where(ns.lor(enc > 0.0, ns.lnot(ok)), 4.0, code)
    return code


#: names of :func:`window_features` (the learned classifier's inputs), in order
FEATURES = ("d_mean", "d_end", "d_mid", "d_rise", "drive_mean", "drive_end", "drive_mid",
            "drive_abs", "beta", "r2", "intercept", "travel_half", "travel", "v_end", "v_det",
            "d_per_v", "frozen_share", "jump_max", "rho_i", "zi_mean",
            "d_per_travel", "r2_travel", "beta0", "r2_beta0", "beta_half", "v_min",
            "travel_ratio")


def _clip(ns: Any, a: Any, lim: float) -> Any:
    return ns.maximum(ns.minimum(a, lim), -lim)


def window_features(ns: Any, cfg: Any, n: Any, s_v: Any, s_vv: Any, s_d: Any, s_dd: Any,
                    s_dv: Any, s_ri: Any, s_ii: Any, s_st: Any, s_av: Any, s_w: Any, s_ww: Any,
                    s_dw: Any, s_zi: Any, jmax: Any, dir0: Any, x_mid: Any, d_mid: Any,
                    g_mid: Any, x_det: Any, v_det: Any, drive: Any, xh: Any, dh: Any, vh: Any,
                    has_i: bool, more: tuple[Any, ...]) -> tuple[Any, ...]:
    """The isolation window as :data:`FEATURES` (dimensionless, in the direction of motion at
    detection ``dir0``; forces over the twin's mean breakaway level, velocities in mm/s,
    travels in counts): what the learned classifier of :mod:`.learn` reads. ``more`` holds the
    window sums of the last seven features: the travel since detection [counts], its square
    and its product with ``d``; over the second half-window ``G V``, its square, ``d`` and
    ``d G V``; and the least velocity in the direction of motion [m/s]."""
    tw = cfg.twin
    fs = 0.25 * (tw.Fc_pos + tw.dS_pos + tw.Fc_neg + tw.dS_neg)
    nn = ns.maximum(n, 1.0)
    mv, md, mw = s_v / nn, s_d / nn, s_w / nn
    var_v = ns.maximum(s_vv / nn - mv * mv, 0.0)
    var_d = ns.maximum(s_dd / nn - md * md, 0.0)
    var_w = ns.maximum(s_ww / nn - mw * mw, 0.0)
    cov = s_dv / nn - md * mv
    beta = cov / (var_v + 1e-9)
    r2 = cov * cov / (var_v * var_d + 1e-9)
    cpm = tw.counts_per_metre
    rho = s_ri / (s_ii + 1e-12) if has_i else 0.0 * dh
    zi = s_zi / nn if has_i else 0.0 * dh
    s_x, s_xx, s_dx, s_v2, s_vv2, s_d2, s_dv2, v_min = more
    # d against the travel since detection (counts): a wall's stiffness, and how well it fits
    mx = s_x / nn
    var_x = ns.maximum(s_xx / nn - mx * mx, 0.0)
    cdx = s_dx / nn - md * mx
    kx = cdx / (var_x + 1e-9)
    # d through the origin on G V: a supply sag scales the drive (d = (1 - Vs/24) G V)
    b0 = s_dv / (s_vv + 1e-9)
    r20 = 1.0 - (s_dd - 2.0 * b0 * s_dv + b0 * b0 * s_vv) / (s_dd + 1e-9)
    # the second half-window's slope of d on G V
    n2 = ns.maximum(nn - math.floor(cfg.iso_ticks / 2), 1.0)
    m2v, m2d = s_v2 / n2, s_d2 / n2
    b2 = (s_dv2 / n2 - m2d * m2v) / (ns.maximum(s_vv2 / n2 - m2v * m2v, 0.0) + 1e-9)
    first = ns.maximum((x_mid - x_det) * dir0 * cpm, 1.0)
    return (md * dir0 / fs, dh * dir0 / fs, d_mid * dir0 / fs, (dh - d_mid) * dir0 / fs,
            mv * dir0 / fs, drive * dir0 / fs, g_mid * dir0 / fs, s_av / nn / fs,
            _clip(ns, beta, 10.0), r2, (md - beta * mv) * dir0 / fs,
            _clip(ns, (xh - x_mid) * dir0 * cpm, 1e5), _clip(ns, (xh - x_det) * dir0 * cpm, 1e5),
            vh * dir0 * 1e3, v_det * dir0 * 1e3,
            _clip(ns, (s_dw / nn - md * mw) / (var_w + 1e-12) * 1e-3 / fs, 1e3),
            s_st / nn, ns.minimum(jmax, 1e3), _clip(ns, rho, 10.0), _clip(ns, zi, 1e3),
            _clip(ns, kx * dir0 * 1e3 / fs, 1e3), cdx * cdx / (var_x * var_d + 1e-9),
            _clip(ns, b0, 10.0), ns.maximum(r20, -1.0), _clip(ns, b2, 10.0), v_min * 1e3,
            _clip(ns, (xh - x_mid) * dir0 * cpm / first, 100.0))
