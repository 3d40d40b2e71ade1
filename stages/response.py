"""Response analysis of measured runs: smoothing-spline velocity, rise and settling times.

Used by the identification (:mod:`stages.identify`), the calibration (:mod:`stages.calibrate`)
and the reproduction of the paper's figures.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["smooth_velocity", "rise_and_settling"]


def smooth_velocity(t: Any, x: Any, lam: float | None = None, *, window: float = 3.16e-3
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Smoothing-spline position and velocity.

    Parameters
    ----------
    t : array_like
        Time [s], increasing.
    x : array_like
        Position [m] (quantised, noisy).
    lam : float, optional
        Smoothing parameter of :func:`scipy.interpolate.make_smoothing_spline` [s^3]; default
        ``window**4 / dt``, a spline whose equivalent kernel is about ``window`` wide.
        Generalised cross-validation (``make_smoothing_spline(lam=None)``) is slow and, on
        quantised data with count jitter, sometimes picks far too little smoothing, so a fixed
        bandwidth is the default.
    window : float
        Smoothing bandwidth [s] (default 3.16 ms: much shorter than the ~30 ms mechanical time
        constant, much longer than the 1 ms sample interval).

    Returns
    -------
    x_smooth, v : ndarray
        Smoothed position [m] and its derivative [m/s] at ``t``.

    Examples
    --------
    A carriage at a constant 10 mm/s, sampled at 1 kHz and quantised to 1 um:

    >>> import numpy as np
    >>> t = np.arange(0.0, 0.2, 1e-3)
    >>> x = np.round(10e-3 * t / 1e-6) * 1e-6
    >>> _, v = smooth_velocity(t, x)
    >>> bool(np.all(np.abs(v[20:-20] - 10e-3) < 1e-4))
    True
    """
    from scipy.interpolate import make_smoothing_spline

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if lam is None:
        lam = window ** 4 / float(np.median(np.diff(t)))
    # positions are ~1e-3 m: fit in micrometres so the GCV criterion is well scaled
    spl = make_smoothing_spline(t, x * 1e6, lam=lam)
    return spl(t) * 1e-6, spl.derivative()(t) * 1e-6


def rise_and_settling(t: np.ndarray, v: np.ndarray, v_final: float, *, rise: float = 0.7,
                      band: float = 0.02) -> tuple[float, float]:
    """Time to reach ``rise`` of ``v_final``, and the settling time into ``+-band * |v_final|``.

    Parameters
    ----------
    t : ndarray
        Time [s], increasing; the times returned are measured from ``t[0]``.
    v : ndarray
        Velocity [m/s] (or any signal, in its unit).
    v_final : float
        Final value [same unit as ``v``]; 0 gives NaN for both.
    rise : float
        Fraction of ``v_final`` that counts as risen [-].
    band : float
        Settling band as a fraction of ``|v_final|`` [-] (0.02: the 2 % settling time).

    Returns
    -------
    t_rise, t_settle : float
        [s]; NaN when the level is never reached, or the signal has not settled by ``t[-1]``.

    Examples
    --------
    A first-order rise with time constant 20 ms reaches 70 % at ``-tau ln 0.3`` = 24.1 ms and
    stays within 2 % from ``-tau ln 0.02`` = 78.2 ms:

    >>> import numpy as np
    >>> t = np.arange(0.0, 0.3, 1e-5)
    >>> t_rise, t_settle = rise_and_settling(t, 1.0 - np.exp(-t / 0.02), 1.0)
    >>> round(t_rise * 1e3, 1), round(t_settle * 1e3, 1)
    (24.1, 78.2)
    """
    t = np.asarray(t, dtype=float) - float(t[0])
    v = np.asarray(v, dtype=float)
    if v_final == 0:
        return math.nan, math.nan
    frac = v / v_final
    hit = np.flatnonzero(frac >= rise)
    t_rise = float(t[hit[0]]) if hit.size else math.nan
    outside = np.flatnonzero(np.abs(v - v_final) > band * abs(v_final))
    if outside.size == 0:
        t_settle = 0.0
    elif outside[-1] == t.size - 1:
        t_settle = math.nan
    else:
        t_settle = float(t[outside[-1] + 1])
    return t_rise, t_settle
