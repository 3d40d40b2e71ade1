"""The fault benchmark's engine: units, trajectories, the fault catalogue, runs and metrics.

A *unit* is the stage with every main parameter drawn 10-20 % away from the twin's
(:func:`draw_unit`); the supervisor is fitted to each unit on ``fit_seconds`` of its nominal
running (:func:`fit_unit`), as it would be in the field. Fault runs (:func:`fault_runs`) put one
fault of the catalogue (:data:`CATALOGUE`: three sizes each) at a random onset on a random
trajectory (:func:`trajectories`: 1-cos sine, chirp, trapezoidal moves), with and without current
sensing, in closed loop (the supervisor's requested mode is obeyed); nominal runs
(:func:`nominal_runs`) count false alarms. ``benchmarks/faults.py`` runs it at scale and prints
the table; ``tests/test_supervisor_benchmark.py`` runs a CI-sized subset.

Examples
--------
>>> import numpy as np
>>> ref = trajectories(np.random.default_rng(0), 2, 1000)
>>> ref.shape
(2, 1000)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..params import CALIBRATED, StageParams
from .batch import BatchSupervisor
from .batchsim import FaultSpec, simulate_batch
from .config import SupervisorConfig
from .fitting import fit_supervisor
from .kernel import FAULT_CODES
from .logio import SupervisorLog

__all__ = ["CATALOGUE", "ABRUPT", "EXPECTED", "NO_EFFECT", "draw_unit", "trajectories", "fit_unit", "summarize",
           "fit_units", "fault_specs", "fault_runs", "fault_batch", "nominal_runs", "FaultResult"]

#: fault kind -> (sizes small, medium, large); walls are given as stiffness [N/m]
CATALOGUE: dict[str, tuple[float, float, float]] = {
    "wall_hard": (3e7, 1e8, 3e8),
    "wall_soft": (2e6, 5e6, 1e7),
    "load": (200.0, 400.0, 800.0),
    "friction": (1.2, 1.5, 2.0),
    "friction_drift": (1.2, 1.5, 2.0),
    "encoder_lost": (5.0, 50.0, 500.0),
    "encoder_spike": (50.0, 200.0, 1000.0),
    "encoder_stuck": (1.0, 1.0, 1.0),
    "supply": (20.0, 18.0, 12.0),
    "driver": (1.0, 1.0, 1.0),
}
#: faults that must be detected (medium and large) and isolated
ABRUPT = ("wall_hard", "wall_soft", "load", "friction", "encoder_lost", "encoder_spike",
          "encoder_stuck", "supply", "driver")
#: the outcome of a run where the fault never acted: a wall the carriage never reached, a
#: dead bridge direction never commanded (beyond ``V_ACTS``; left out of the table)
NO_EFFECT = "no effect"
#: a command into a dead bridge direction larger than this acts [V] (3 x the voltage noise)
V_ACTS = 0.15
#: the class each fault should be isolated as
EXPECTED = {"wall_hard": "obstruction", "wall_soft": "obstruction", "load": "load",
            "friction": "friction", "friction_drift": "friction", "encoder_lost": "encoder",
            "encoder_spike": "encoder", "encoder_stuck": "encoder", "supply": "supply",
            "driver": "driver"}


def draw_unit(rng: np.random.Generator, base: StageParams = CALIBRATED) -> StageParams:
    """A unit: R, Kb = Ka, J, m, the friction levels and viscous coefficients each 10-20 % away
    from ``base`` (random sign)."""
    f = {k: 1 + rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 0.2)
         for k in ("R", "Kb", "J", "m", "Fc_pos", "Fc_neg", "b_pos", "b_neg")}
    v = {k: getattr(base, k) * f[k] for k in f}
    v["Ka"] = v["Kb"]
    v["Fs_pos"] = v["Fc_pos"] + (base.Fs_pos - base.Fc_pos) * f["Fc_pos"]
    v["Fs_neg"] = v["Fc_neg"] + (base.Fs_neg - base.Fc_neg) * f["Fc_neg"]
    return base.with_values(v, name="unit")


def trajectories(rng: np.random.Generator, N: int, n: int, dt: float = 1e-3) -> np.ndarray:
    """N references of n ticks [m]: a third 1-cos sines (0.15-0.5 mm, 0.3-1 Hz), a third chirps
    (0.1 -> 1.2 Hz, 0.2-0.4 mm), a third trapezoidal moves (+-0.3-0.8 mm at up to 2 mm/s and
    20 mm/s^2, with dwells)."""
    t = np.arange(n) * dt
    ref = np.empty((N, n))
    for r in range(N):
        kind = r % 3
        if kind == 0:
            A, f = rng.uniform(0.15e-3, 0.5e-3), rng.uniform(0.3, 1.0)
            ref[r] = A * (1 - np.cos(2 * np.pi * f * t))
        elif kind == 1:
            A, T = rng.uniform(0.2e-3, 0.4e-3), max(t[-1], 1.0)
            f0, f1 = 0.1, 1.2
            ph = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / T * t ** 2)
            ref[r] = A * (1 - np.cos(ph))
        else:
            ref[r] = _trapezoids(rng, t)
    return ref


def _trapezoids(rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
    vmax, amax = rng.uniform(1e-3, 2e-3), 20e-3
    x = np.zeros_like(t)
    pos, k, dt = 0.0, 0, t[1] - t[0]
    while k < t.size:
        target = rng.uniform(-0.8e-3, 0.8e-3)
        d = target - pos
        ta = vmax / amax
        da = amax * ta * ta
        tc = max(abs(d) - da, 0.0) / vmax
        if abs(d) < da:
            ta = math.sqrt(abs(d) / amax)
            tc = 0.0
        T = 2 * ta + tc
        m = int(T / dt) + 1
        tau = np.arange(m) * dt
        vp = min(vmax, amax * ta)
        s = np.where(tau < ta, 0.5 * amax * tau ** 2,
                     np.where(tau < ta + tc, 0.5 * amax * ta ** 2 + vp * (tau - ta),
                              abs(d) - 0.5 * amax * np.maximum(T - tau, 0) ** 2))
        seg = pos + np.sign(d) * np.clip(s, 0, abs(d))
        dwell = int(rng.uniform(0.2, 0.6) / dt)
        seg = np.concatenate([seg, np.full(dwell, target)])
        j = min(seg.size, t.size - k)
        x[k:k + j] = seg[:j]
        k += j
        pos = target
    return x


def _fit_reference(seed: int, seconds: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(seconds / 1e-3)
    third = n // 3
    parts = trajectories(rng, 3, third)
    p1 = parts[1] - parts[1][0] + parts[0][-1]                # continuous joins
    p2 = parts[2] - parts[2][0] + p1[-1]
    return np.concatenate([parts[0], p1, p2])


def fit_unit(unit: StageParams, seconds: float = 30.0, seed: int = 0,
             has_current: bool = False) -> SupervisorConfig:
    """The supervisor fitted on ``seconds`` of the unit's nominal running (mixed references)."""
    return fit_units([unit], seconds, seed=seed, sensing=(has_current,), offset=False)[
        (0, has_current)]


def fit_units(units: Sequence[StageParams], seconds: float = 30.0, seed: int = 0,
              sensing: Sequence[bool] = (False, True), offset: bool = True
              ) -> dict[tuple[int, bool], SupervisorConfig]:
    """Supervisors of several units fitted on their nominal running, simulated in one batch:
    ``{(unit index, current sensing): config}`` (unit ``u`` runs the reference of seed
    ``seed + u`` when ``offset``; the same run serves both sensings)."""
    refs = np.stack([_fit_reference(seed + (u if offset else 0), seconds)
                     for u in range(len(units))])
    out = simulate_batch(list(units), refs, seed=seed)
    cfgs = {}
    for u in range(len(units)):
        rng = np.random.default_rng(seed + u)
        noise = 0.01 * rng.standard_normal(out.t.size)
        for cur in sensing:
            log = SupervisorLog(out.t, out.voltage[u], out.counts[u], refs[u],
                                out.current[u] + noise if cur else None, name="fit")
            cfgs[(u, cur)] = fit_supervisor([log])
    return cfgs


@dataclass(frozen=True)
class FaultResult:
    """Per-run outcome of a fault batch."""

    kind: str
    size_index: int
    current: bool
    delay: np.ndarray          # detection delay [s] (nan: missed)
    early: np.ndarray          # detections before the onset (false alarms) [count]
    klass: list[str]           # class 100 ms after the detection
    peak_force: np.ndarray     # largest contact force after the onset [N]
    saturated: np.ndarray      # time at |V| >= 23.9 V after the onset [s]
    adapt_error: np.ndarray    # friction runs: relative error of the adapted change 2 s on
    adapt_total: np.ndarray = field(default_factory=lambda: np.zeros(0))  # ... of the whole


def _true_friction(p: StageParams, v: np.ndarray) -> np.ndarray:
    law = p.friction_law()
    return np.abs(np.asarray(law.smooth(v, p.v_reg)))


def fault_runs(cfg: SupervisorConfig, unit: StageParams, kind: str, size_index: int,
               runs: int, *, has_current: bool, duration: float = 3.0,
               seed: int = 0) -> FaultResult:
    """``runs`` closed-loop runs of one fault of one size on one unit."""
    return fault_batch(cfg, unit, [(kind, size_index)], runs, has_current=has_current,
                       duration=duration, seed=seed)[0]


def fault_batch(cfg: SupervisorConfig, unit: StageParams, cases: Sequence[tuple[str, int]],
                runs: int, *, has_current: bool, duration: float = 3.0, side: int | None = None,
                seed: int = 0, progress: Callable[[int], None] | None = None
                ) -> list[FaultResult]:
    """``runs`` closed-loop runs of each ``(kind, size index)`` case on one unit, all in one
    batch (walls block the motion towards ``side``, drawn at random when ``None``;
    ``progress`` is called with the run-ticks done, see :func:`.batchsim.simulate_batch`)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / 1e-3))
    side = int(rng.choice([-1, 1])) if side is None else side
    ref, faults = fault_specs(rng, cases, runs, duration, side)
    N = len(faults)
    out = simulate_batch([unit] * N, ref, faults=faults, side=side,
                         supervisor=BatchSupervisor(cfg), closed_loop=True,
                         has_current=has_current, seed=seed,
                         record=("fault", "n_det", "t_det", "ap", "an", "bp", "bn", "vh"),
                         progress=None if progress is None else (lambda k: progress(k * N)))
    ex = out.extra
    onsets = np.array([s.t_on for s in faults])
    k_on = np.round(onsets / 1e-3).astype(int)
    results = []
    for j, (kind, si) in enumerate(cases):
        rows = range(j * runs, (j + 1) * runs)
        delay = np.full(runs, np.nan)
        early = np.zeros(runs)
        klass: list[str] = []
        peak = np.zeros(runs)
        sat = np.zeros(runs)
        adapt = np.full(runs, np.nan)
        adapt_w = np.full(runs, np.nan)
        for i, r in enumerate(rows):
            k0 = k_on[r]
            early[i] = ex["n_det"][r, k0 - 1]
            if kind.startswith("wall"):                 # the fault begins at first contact
                touch = np.flatnonzero(out.contact[r, k0:] > 0.0)
                if not touch.size:
                    klass.append(NO_EFFECT)
                    continue
                onsets[r] = (k0 + touch[0]) * 1e-3
            if kind == "driver":            # ... at the first command into the dead direction
                sgn = faults[r].size        # (beyond three times the bridge's voltage noise)
                into = np.flatnonzero(out.voltage[r, k0:] * sgn >= V_ACTS)
                if not into.size:
                    klass.append(NO_EFFECT)
                    continue
                onsets[r] = (k0 + into[0]) * 1e-3
            after = np.flatnonzero(ex["n_det"][r, k0:] > ex["n_det"][r, k0 - 1])
            code = "none"
            if after.size:
                kd = k0 + after[0]
                delay[i] = ex["t_det"][r, kd] - onsets[r]
                c = ex["fault"][r, min(kd + 100, n - 1)]
                code = FAULT_CODES[int(c) - 1] if 1 <= c <= 7 else "unknown"
            klass.append(code)
            peak[i] = float(np.max(out.contact[r, k0:]))
            sat[i] = float(np.sum(np.abs(out.voltage[r, k0:]) >= 23.9)) * 1e-3
            if kind == "friction" and CATALOGUE[kind][si] == 1.5 and k0 + 2000 < n:
                adapt[i], adapt_w[i] = _adapt_error(cfg, unit, ex, r, k0)
        results.append(FaultResult(kind, si, has_current, delay, early, klass, peak, sat, adapt,
                                   adapt_w))
    return results


def fault_specs(rng: np.random.Generator, cases: Sequence[tuple[str, int]], runs: int,
                duration: float, side: int) -> tuple[np.ndarray, list[FaultSpec]]:
    """References and faults of ``runs`` runs of each case (walls where the carriage moves
    towards ``side``; other faults at uniform onsets)."""
    n = int(round(duration / 1e-3))
    N = runs * len(cases)
    ref = trajectories(rng, N, n)
    t = np.arange(n) * 1e-3
    vel = np.gradient(ref, axis=1) / 1e-3
    faults: list[FaultSpec] = []
    for j, (kind, si) in enumerate(cases):
        size = CATALOGUE[kind][si]
        for r in range(j * runs, (j + 1) * runs):
            if kind.startswith("wall"):
                ok = np.flatnonzero((t > 0.8) & (t < duration - 1.0)
                                    & (np.sign(vel[r]) == side) & (np.abs(vel[r]) > 2e-4))
                t_on = float(t[rng.choice(ok)]) if ok.size else 1.5
            else:
                t_on = float(rng.uniform(0.8, duration - 1.2 if kind != "friction" else 0.9))
            sz = size
            if kind == "load":
                sz = size * rng.choice([-1.0, 1.0])
            if kind == "driver":
                sz = float(rng.choice([-1.0, 1.0]))
            spec_kind = {"wall_hard": "wall", "wall_soft": "wall"}.get(kind, kind)
            faults.append(FaultSpec(spec_kind, round(t_on, 3), sz, gap=2e-6))
    return ref, faults


def _adapt_error(cfg: SupervisorConfig, unit: StageParams, ex: dict[str, Any], r: int,
                 k0: int) -> tuple[float, float]:
    """Errors of the adapted friction 1.8-2 s after a 1.5x change, medians over the moving
    ticks of that window [-]:

    * of the *change*: the change of the adapted offsets since the onset against the unit's
      added friction ``0.5 F(v)`` at the same velocity (in the twin's force scale), over the
      new friction ``1.5 F(v)``;
    * of the *whole* adapted friction: the twin's law plus its adapted offsets, back in the
      unit's force scale (``M_unit / M_twin``) less the unit's back-EMF damping, against the
      unit's new friction ``1.5 F(v)`` (this one also carries the fit's own error).
    """
    k2 = k0 + 2000
    w = slice(k2 - 200, k2)
    v = ex["vh"][r, w]
    da = np.where(v > 0, ex["ap"][r, w] - ex["ap"][r, k0 - 1]
                  + (ex["bp"][r, w] - ex["bp"][r, k0 - 1]) * v,
                  ex["an"][r, w] - ex["an"][r, k0 - 1] + (ex["bn"][r, w] - ex["bn"][r, k0 - 1]) * v)
    moving = np.abs(v) > 2e-4
    if moving.sum() <= 20:
        return math.nan, math.nan
    tw = cfg.twin
    scale = _unit_mass(unit) / tw.M
    F0 = _true_friction(unit, v) * tw.M / _unit_mass(unit)
    change = float(np.median(np.abs(da[moving] - 0.5 * F0[moving]) / (1.5 * F0[moving])))
    sg = np.tanh(v / tw.v_reg)
    wp, wn = 0.5 + 0.5 * sg, 0.5 - 0.5 * sg
    Ft = (np.asarray(tw.friction(v)) + sg * wp * ex["ap"][r, w] + v * wp * ex["bp"][r, w]
          + sg * wn * ex["an"][r, w] + v * wn * ex["bn"][r, w])
    N = unit.Kg / unit.screw_ratio
    ce = unit.Ka * unit.Kb * N * N * unit.eta_g * unit.xi / unit.R
    Fu = np.asarray(unit.friction_law().smooth(v, unit.v_reg))
    whole = np.abs(Ft * scale - ce * v - 1.5 * Fu)[moving] / (1.5 * np.abs(Fu[moving]))
    return change, float(np.median(whole))


def _twin_of(p: StageParams) -> Any:
    from .twin import TwinModel
    return TwinModel.from_params(p)


def _unit_mass(p: StageParams) -> float:
    return float(_twin_of(p).M)


def nominal_runs(cfg: SupervisorConfig, unit: StageParams, runs: int, duration: float, *,
                 has_current: bool = False, seed: int = 0,
                 progress: Callable[[int], None] | None = None) -> tuple[float, int]:
    """Nominal runs of one unit: simulated seconds and false alarms (only the supervisor's
    final state is kept, so long batches need little memory; ``progress`` is called with the
    run-ticks done)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / 1e-3))
    out = simulate_batch([unit] * runs, trajectories(rng, runs, n),
                         supervisor=BatchSupervisor(cfg), closed_loop=True,
                         has_current=has_current, seed=seed, store=False,
                         progress=None if progress is None else (lambda k: progress(k * runs)))
    return runs * duration, int(np.sum(out.extra["supervisor_state"].n_det))


def summarize(results: Sequence[FaultResult]) -> dict[str, Any]:
    """Per fault kind and size: detection delay p50/p95 [ms], missed, isolation accuracy."""
    table: dict[str, Any] = {}
    for r in results:
        key = f"{r.kind}[{r.size_index}]{'+i' if r.current else ''}"
        d = r.delay[np.isfinite(r.delay)]
        touched = np.array([k != NO_EFFECT for k in r.klass])
        table[key] = {
            "runs": int(np.sum(touched)),
            "missed": int(np.sum(~np.isfinite(r.delay) & touched)),
            "p50_ms": float(np.median(d) * 1e3) if d.size else math.nan,
            "p95_ms": float(np.quantile(d, 0.95) * 1e3) if d.size else math.nan,
            "isolated_ok": float(np.mean([k == EXPECTED[r.kind] for k in r.klass
                                          if k != NO_EFFECT])),
            "early": int(np.sum(r.early)),
            "peak_force_N": float(np.median(r.peak_force)),
            "saturated_s": float(np.median(r.saturated)),
            "adapt_error": float(np.nanmedian(r.adapt_error)) if np.any(
                np.isfinite(r.adapt_error)) else math.nan,
            "adapt_error_whole": float(np.nanmedian(r.adapt_total)) if np.any(
                np.isfinite(r.adapt_total)) else math.nan}
    return table
