"""Fit the supervisor to one stage unit from about a minute of its nominal closed-loop logs.

:func:`fit_supervisor` calibrates, in this order:

1. **the twin** (:meth:`~stages.supervisor.twin.TwinModel.fit`): drive gain, friction levels
   and damping per direction by least squares of the carriage force balance, with velocity and
   acceleration from a Savitzky-Golay differentiator of the counts (cubic, over a third of the
   mechanical time constant ``M / B``: 13 ms for the calibrated set, whose friction of a
   thousand newtons changes the velocity within tens of milliseconds; a longer window blurs
   the stick-slip transitions and biases every coefficient low), against the applied voltage
   passed through the electrical lag ``L / R`` (0.77 ms, most of a tick); with current logged,
   the quasi-static current law too;
2. **the residual band** ``sigma(v)``: the nominal logs are replayed through the observer (with
   its friction adaptation on, as in service); ``sigma_hi`` is the RMS of the disturbance force
   while moving (``|v| > 2 v_sigma``), ``sigma_lo`` near standstill (``|v| < v_sigma``), where
   the friction turns (both at least :data:`SIGMA_FLOOR`);
3. **the CUSUM drift** ``k``: 1.5 times the 99.9 % quantile of ``|z|`` in the nominal logs
   (at least 2), so the slowly varying model error of the twin does not accumulate; **the
   CUSUM thresholds**, for a target mean time between false alarms ``arl0`` (ARL0): the
   two-sided CUSUM of the normalised residual is run over the nominal logs; its excursions (from
   0 back to 0) occur at a rate ``nu`` [1/s], and the tail of their maxima above the 80 %
   quantile ``u`` is exponential (Siegmund's approximation for a CUSUM), with mean excess
   ``beta``. Then ``P(max > h) = p_u exp(-(h - u) / beta)`` and the false-alarm rate is ``nu``
   times that, so ``h = u + beta ln(nu p_u arl0)``; ``h`` is at least twice the largest nominal
   excursion and at least 10. The same for the electrical residual. The design and the numbers
   the fit saw are kept in ``config.notes``.
4. **the encoder plausibility bound**: three times the largest nominal second difference of the
   counts, at least 20 counts.

Examples
--------
>>> from stages.supervisor import SupervisorConfig
>>> fit_supervisor([])
Traceback (most recent call last):
...
stages.errors.StageSignalError: fit_supervisor: no logs; give about one minute of nominal closed-loop logs of the unit (stage-twin supervisor fit NOMINAL.csv...)
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..errors import StageSignalError
from ..params import CALIBRATED, StageParams
from .learn import shipped_forests
from .config import SupervisorConfig
from .logio import SupervisorLog
from .replay import check_rate, trace

__all__ = ["fit_supervisor", "cusum_threshold", "MIN_SECONDS"]

#: shortest total nominal time a fit accepts [s]
MIN_SECONDS = 20.0
#: smallest residual band [N] (the model error of a well-fitted twin, with margin)
SIGMA_FLOOR = 15.0


def cusum_threshold(z: np.ndarray, k: float, dt: float, arl0: float, *, safety: float = 2.0,
                    h_min: float = 10.0) -> tuple[float, dict[str, float]]:
    """The CUSUM threshold ``h`` [sigma] of the normalised residual ``z`` for a mean time
    between false alarms ``arl0`` [s] (see the module docstring), and the design numbers.

    ``h`` is at least ``safety`` times the largest excursion seen and at least ``h_min``.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> h, info = cusum_threshold(rng.standard_normal(60000), 0.5, 1e-3, 3.6e6)
    >>> 10 <= h < 40
    True
    """
    maxima: list[float] = []
    for sgn in (1.0, -1.0):
        g, m = 0.0, 0.0
        for v in (sgn * z).tolist():
            g = g + v - k
            if g <= 0.0:
                if m > 0.0:
                    maxima.append(m)
                g, m = 0.0, 0.0
            elif g > m:
                m = g
        if m > 0.0:
            maxima.append(m)
    T = len(z) * dt
    mx = np.asarray(maxima) if maxima else np.zeros(1)
    u = float(np.quantile(mx, 0.8))
    tail = mx[mx > u]
    beta = float(np.mean(tail - u)) if tail.size >= 5 else max(float(np.max(mx)), 1.0) / 3
    nu = len(maxima) / (2 * T)                      # excursions per second and side
    p_u = tail.size / max(len(maxima), 1)
    arg = max(nu * p_u * arl0 * 2, 1.0)              # two sides
    h = u + beta * math.log(arg)
    h = max(h, safety * float(np.max(mx)), h_min)
    return h, {"excursions_per_s": nu, "tail_quantile_u": u, "tail_mean_excess": beta,
               "largest_nominal_excursion": float(np.max(mx)), "h": h}


def _window(tau_m: float, dt: float) -> int:
    """Odd Savitzky-Golay window [samples] spanning about a third of ``tau_m`` [s], 7..41."""
    n = int(round(tau_m / (3.0 * dt)))
    return min(max(n + 1 - n % 2, 7), 41)


def _derivatives(log: SupervisorLog, cpm: float, win: int, tau_e: float
                 ) -> tuple[np.ndarray, ...]:
    # scipy.signal costs ~0.75 s to import: loaded when a supervisor is fitted, not with stages
    from scipy.signal import lfilter, savgol_filter

    x = log.counts / cpm
    dt = log.dt
    win = min(win, (log.n // 2) * 2 - 1)
    v = savgol_filter(x, win, 3, deriv=1, delta=dt)
    a = savgol_filter(x, win, 3, deriv=2, delta=dt)
    # the drive force follows the applied voltage through the electrical lag L/R
    al = math.exp(-dt / tau_e) if tau_e > 0 else 0.0
    Ve = lfilter([1.0 - al], [1.0, -al], log.applied)
    return x, v, a, Ve


def fit_supervisor(logs: Sequence[SupervisorLog], *, params: StageParams = CALIBRATED,
                   arl0: float = 3.6e6, fit_twin: bool = True, isolation: str = "learned",
                   **overrides: Any) -> SupervisorConfig:
    """Fit a supervisor to a unit from its nominal closed-loop logs.

    Parameters
    ----------
    logs : sequence of SupervisorLog
        About one minute (at least :data:`MIN_SECONDS`) of nominal running at the control
        tick, any controller, any trajectory that moves both ways.
    params : StageParams
        The nominal parameter set the twin starts from (inertia, Stribeck shape).
    arl0 : float
        Target mean time between false alarms [s] (default 1000 h).
    fit_twin : bool
        Fit the twin's force balance to the logs (otherwise keep ``params``' values).
    isolation : {"learned", "table"}
        ``"learned"``: the decision forests shipped with the package
        (:func:`~stages.supervisor.learn.shipped_forests`, trained on simulated faults; the
        signature table when none is shipped); ``"table"``: the signature table of
        :mod:`stages.supervisor.isolation`.
    **overrides
        Fixed :class:`SupervisorConfig` fields (e.g. ``bandwidth=300.0``).

    Returns
    -------
    SupervisorConfig
        Fitted (``fitted=True``), with the design numbers in ``notes``.

    Raises
    ------
    StageSignalError
        No logs, a log at another rate than the tick, too little nominal time, or no motion.
    """
    if not logs:
        raise StageSignalError("fit_supervisor: no logs; give about one minute of nominal "
                               "closed-loop logs of the unit (stage-twin supervisor fit "
                               "NOMINAL.csv...)")
    if isolation not in ("learned", "table"):
        raise StageSignalError(f"fit_supervisor: isolation must be 'learned' or 'table', got "
                               f"{isolation!r}")
    if not (isinstance(arl0, (int, float)) and arl0 > 0):
        raise StageSignalError(f"fit_supervisor: arl0 must be a positive time [s], got {arl0!r}")
    base = SupervisorConfig.from_params(params, **overrides)
    for log in logs:
        check_rate(log, base.dt)
    total = sum(log.duration for log in logs)
    if total < MIN_SECONDS:
        raise StageSignalError(f"fit_supervisor: {total:.1f} s of logs "
                               f"({', '.join(log.name for log in logs)}) is too short to fit; "
                               f"give at least {MIN_SECONDS:g} s (about one minute is best) of "
                               "nominal running")
    tw = base.twin
    cpm = tw.counts_per_metre
    win = _window(tw.M / max(tw.B_pos, tw.B_neg, 1e-9), base.dt)
    parts = [_derivatives(log, cpm, win, params.L / params.R) for log in logs]
    v_all = np.concatenate([p[1] for p in parts])
    if np.max(np.abs(v_all)) < 10 * tw.v_reg:
        raise StageSignalError("fit_supervisor: the carriage hardly moves in the logs "
                               f"(|v| < {10 * tw.v_reg * 1e3:g} mm/s); log runs that move both "
                               "ways")
    has_i = all(log.current is not None for log in logs)
    if fit_twin:
        cut = [slice(25, -25) for _ in parts]        # filter edges
        x = np.concatenate([p[0][c] for p, c in zip(parts, cut)])
        v = np.concatenate([p[1][c] for p, c in zip(parts, cut)])
        a = np.concatenate([p[2][c] for p, c in zip(parts, cut)])
        V = np.concatenate([p[3][c] for p, c in zip(parts, cut)])
        cur = np.concatenate([log.current[c] for log, c in zip(logs, cut)]) if has_i else None
        tw = tw.fit(x, v, a, V, cur)
    cfg = base.replace(twin=tw, cusum_h=1e12, cusum_h_i=1e12, fitted=True)
    # 2. the residual band
    traces = [trace(cfg, log, fields=("dh", "vh", "zi", "c1"), use_current=has_i)[0]
              for log in logs]
    skip = int(round(0.5 / cfg.dt))                  # observer and adaptation start-up
    dh = np.concatenate([tr["dh"][skip:] for tr in traces])
    vh = np.concatenate([tr["vh"][skip:] for tr in traces])
    moving = np.abs(vh) > 2 * cfg.v_sigma
    still = np.abs(vh) < cfg.v_sigma
    rms = lambda a: float(np.sqrt(np.mean(a ** 2))) if a.size else 0.0  # noqa: E731
    s_hi = max(rms(dh[moving]), SIGMA_FLOOR)
    s_lo = max(rms(dh[still]), s_hi)
    cfg = cfg.replace(sigma_hi=s_hi, sigma_lo=s_lo)
    # 3. the CUSUM design (replay with the band, the CUSUM still disarmed)
    traces = [trace(cfg, log, fields=("z", "zi"), use_current=has_i)[0] for log in logs]
    z = np.concatenate([tr["z"][skip:] for tr in traces])
    k = overrides.get("cusum_k", max(base.cusum_k, 1.5 * float(np.quantile(np.abs(z), 0.999))))
    h, info = cusum_threshold(z, k, cfg.dt, arl0, h_min=max(10.0, 2.0 * k))
    cfg = cfg.replace(cusum_k=k, clear_z=overrides.get("clear_z", max(base.clear_z, k)),
                      freeze_z=overrides.get("freeze_z", max(base.freeze_z, k)))
    notes: dict[str, Any] = {"logs": [log.name for log in logs], "seconds": total,
                             "current": has_i, "arl0_s": arl0, "sigma_hi_N": s_hi,
                             "sigma_lo_N": s_lo, "cusum": info}
    h_i = 1e12
    if has_i:
        zi_raw = np.concatenate([tr["zi"][skip:] for tr in traces]) * cfg.sigma_i
        s_i = max(rms(zi_raw), 1e-3)
        zi = zi_raw / s_i
        h_i, info_i = cusum_threshold(zi, cfg.cusum_k, cfg.dt, arl0)
        notes["cusum_current"] = info_i
        notes["sigma_i_A"] = s_i
        cfg = cfg.replace(sigma_i=s_i)
    ddc = np.concatenate([np.abs(np.diff(log.counts, 2)) for log in logs])
    jump = max(20.0, 3.0 * float(np.max(ddc)))
    notes["largest_count_second_difference"] = float(np.max(ddc))
    dv = max(_frozen_voltage_change(log, int(base.stuck_ticks)) for log in logs)
    notes["largest_voltage_change_while_frozen_V"] = dv
    stuck_v = overrides.get("stuck_volts", max(1.5, 1.5 * dv))
    clf = shipped_forests() if isolation == "learned" else None
    notes["isolation"] = "learned" if clf is not None else "table"
    return cfg.replace(cusum_h=h, cusum_h_i=h_i if has_i else base.cusum_h_i, enc_jump=jump,
                       stuck_volts=stuck_v, classifier=clf, notes=notes)


def _frozen_voltage_change(log: SupervisorLog, ticks: int) -> float:
    """Largest change of the applied voltage [V] over a stretch of at least ``ticks`` ticks
    of unchanged counts (the stuck-counter test must stay above it)."""
    c = log.counts
    V = np.concatenate([[0.0], log.voltage[:-1]])     # applied over the tick ending at row k
    best, start = 0.0, 0
    for k in range(1, c.size + 1):
        if k == c.size or c[k] != c[k - 1]:
            if k - start > ticks:
                seg = V[start:k]
                best = max(best, float(np.max(np.abs(seg[ticks:] - seg[0]))))
            start = k
    return best
