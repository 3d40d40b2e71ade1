"""Calibration of the twin to the numbers the paper reports (produces ``calibrated.json``).

Table 2 cannot be used literally (see ``docs/stage.md``): its back-EMF constant caps the speed at
10.3 mm/s although the paper measures +12.2 mm/s, and its resistance makes the velocity settle in
~6 ms instead of 0.05-0.15 s. The paper gives no raw logs, only scalar results; the calibration
therefore fits a *few* parameters to those scalars with :func:`stages.fit.least_squares_fit`:

========================  =========================================================
fitted                    ``Kb`` (= ``Ka``), ``R``, ``b_pos``, ``b_neg``
held (Table 2 / chosen)   ``L, Kg, J, lam, m, r_s, xi, mu_s``; ``Fc_pos = Fc_neg`` (the
                          Coulomb level), ``vs``; ``Fs = Fc + b * 2.5 mm/s`` (flat static band
                          of Fig. 2a)
targets                   terminal velocity at +24 V / -24 V (+12.2 / -10.3 mm/s); open-loop
                          settling of the 12 runs in 0.05-0.15 s (a band, not a point);
                          Fig. 3 step: peak velocity 11 mm/s, overshoot 16.25 %, settling 0.24 s
========================  =========================================================

The Coulomb/viscous split, ``J`` and ``R`` trade off against each other (only the time constant
``J R / (Kb Kg)^2`` and the friction *at* the two terminal speeds are seen), so they are not all
fitted: the report lists the fitted parameters with their standard errors, every target with its
twin value, and the conditioning of the fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import StageError
from .fit import FitResult, FreeParameter, least_squares_fit
from .identify import rise_and_settling
from .results import StepMetrics, step_metrics

__all__ = ["CalibrationError", "Target", "PAPER_TARGETS", "OPEN_LOOP_VOLTAGES",
           "open_loop_runs", "OpenLoopRun", "ClosedLoopRun", "closed_loop", "StepMetrics",
           "step_metrics", "step_response", "twin_features", "calibrate", "CalibrationReport",
           "STEP_GAIN", "BAND"]

#: The 12 open-loop voltages of Fig. 2b [V].
OPEN_LOOP_VOLTAGES = (24.0, 19.2, 14.4, 9.6, 4.8, 2.4, -2.4, -4.8, -9.6, -14.4, -19.2, -24.0)
#: Proportional gain of the Fig. 3 step: K = 0.1 read as 0.1 V/um [V/m].
STEP_GAIN = 1e5
#: Static band of Fig. 2a [m/s].
BAND = 2.5e-3


class CalibrationError(StageError, ValueError):
    """The calibration was set up wrongly or its simulations failed."""


@dataclass(frozen=True)
class Target:
    """A number the paper reports, and how closely the calibration should meet it.

    Parameters
    ----------
    name : str
        Key in :func:`twin_features`.
    paper : float
        The paper's value [unit]; for a band, its centre.
    unit : str
    sigma : float
        Tolerance used as the residual's scale [unit].
    where : str
        Where the paper reports it.
    band : (float, float) or None
        If given, any value inside the band has zero residual.
    """

    name: str
    paper: float
    unit: str
    sigma: float
    where: str
    band: tuple[float, float] | None = None

    def residual(self, value: float) -> float:
        if not math.isfinite(value):
            return 1e3
        if self.band is not None:
            lo, hi = self.band
            return (min(value - lo, 0.0) + max(value - hi, 0.0)) / self.sigma
        return (value - self.paper) / self.sigma


PAPER_TARGETS: tuple[Target, ...] = (
    Target("v_term_+24", 12.2e-3, "m/s", 0.05e-3, "Fig. 2b / Sec. 3.2"),
    Target("v_term_-24", -10.3e-3, "m/s", 0.05e-3, "Fig. 2b / Sec. 3.2"),
    Target("ol_settle_max", 0.10, "s", 0.005, "Sec. 4.1: 0.05-0.15 s (runs beyond 2.5 mm/s)",
           band=(0.05, 0.15)),
    Target("ol_settle_min", 0.10, "s", 0.005, "Sec. 4.1: 0.05-0.15 s (runs beyond 2.5 mm/s)",
           band=(0.05, 0.15)),
    Target("step_peak_velocity", 11e-3, "m/s", 0.3e-3, "Fig. 3"),
    Target("step_overshoot", 0.1625, "1", 0.01, "Fig. 3"),
    Target("step_settling", 0.24, "s", 0.01, "Fig. 3"),
)


# ---------------------------------------------------------------------------- simulations
@dataclass(frozen=True)
class OpenLoopRun:
    """A simulated constant-voltage run from rest (Fig. 2b).

    Attributes
    ----------
    voltage : float [V]
    t, v : ndarray
        Time [s] and carriage velocity [m/s].
    terminal : float
        Final velocity [m/s].
    t70 : float
        Time to 70 % of the terminal velocity [s] (the triangles of Fig. 2b).
    settle : float
        Settling time into 2 % of the terminal velocity [s].
    """

    voltage: float
    t: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    terminal: float
    t70: float
    settle: float


def open_loop_runs(stage: Any, params: Any = None, *, voltages: Sequence[float] =
                   OPEN_LOOP_VOLTAGES, duration: float = 0.4, dt: float = 1e-3
                   ) -> list[OpenLoopRun]:
    """Simulate the constant-voltage runs of Fig. 2b with the smooth-friction twin.

    Parameters
    ----------
    stage : StageModel
        From :func:`stages.model.build_stage`.
    params : StageParams, optional
        Parameter set (default: the stage's).
    voltages : sequence of float
        Applied voltages [V].
    duration, dt : float
        Length and output interval of each run [s].
    """
    from bondgraph import simulate

    pv = stage.parameter_values(params)
    t = np.arange(0.0, duration + dt / 2, dt)
    out = []
    for V in voltages:
        res = simulate(stage.system, (0.0, duration), inputs={stage.voltage_input: float(V),
                                                              stage.load_input: 0.0},
                       params=pv, t_eval=t, rtol=1e-7, atol=1e-10)
        if res.t.size != t.size:
            raise CalibrationError(f"open-loop run at {V} V failed: {res.message}")
        v = res[stage.velocity_output]
        v_end = float(np.mean(v[-20:]))
        t70, ts = rise_and_settling(t, v, v_end, rise=0.7, band=0.02)
        out.append(OpenLoopRun(float(V), t, v, v_end, t70, ts))
    return out


@dataclass(frozen=True)
class ClosedLoopRun:
    """A closed-loop run at 1 kHz (the arrays of a :class:`stages.sim.ClosedLoopResult`).

    Attributes
    ----------
    t : ndarray
        Control instants [s].
    r, x, v, u : ndarray
        Reference [m], carriage position [m], velocity [m/s] and applied voltage [V] at ``t``.
    counts : ndarray of int
        Encoder counts the controller saw.
    """

    t: np.ndarray = field(repr=False)
    r: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    counts: np.ndarray = field(repr=False)


def closed_loop(stage: Any, params: Any, reference: Callable[[np.ndarray], np.ndarray], *,
                kp: float, kd: float = 0.0, duration: float, dt: float = 1e-3,
                substeps: int = 8) -> ClosedLoopRun:
    """Discrete PD control of the smooth-friction twin: 1 kHz, encoder counts, saturation at
    the supply, one sample of computation delay.

    A thin wrapper of the stage's one closed loop, :func:`stages.sim.run_closed_loop` with a
    :class:`stages.control.PDController` (``v_max`` = the set's ``V_supply``, one sample of
    delay) on its default, compiled plant stepper.

    Parameters
    ----------
    stage : StageModel
    params : StageParams or None
    reference : callable
        ``r(t)`` [m] for an array of times [s].
    kp : float
        Proportional gain [V/m].
    kd : float
        Derivative gain [V*s/m].
    duration, dt : float
        Length of the run and control period [s].
    substeps : int
        RK4 steps per control period.
    """
    from .control import PDController
    from .errors import StageSimulationError
    from .sim import run_closed_loop

    p = stage.params if params is None else params
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    r = np.asarray(reference(t), dtype=float)
    ctl = PDController(kp=float(kp), kd=float(kd), dt=float(dt), v_max=float(p.V_supply),
                       delay_samples=1)
    try:
        res = run_closed_loop(stage, r, (n - 1) * dt, ctl, dt=dt, substeps=substeps, params=p)
    except StageSimulationError as exc:
        raise CalibrationError(f"closed-loop run diverged (kp={kp}, kd={kd}): {exc}; reduce the "
                               "gains or raise substeps") from None
    return ClosedLoopRun(res.t, res.reference, res.position, res.velocity, res.voltage,
                         res.counts)


def step_response(stage: Any, params: Any = None, *, step: float = 1e-3,
                  kp: float = STEP_GAIN, kd: float = 0.0, duration: float = 0.6
                  ) -> ClosedLoopRun:
    """The Fig. 3 closed-loop step: P control ``K = 0.1 V/um`` saturating at 24 V."""
    return closed_loop(stage, params, lambda t: np.where(t >= 0, step, 0.0), kp=kp, kd=kd,
                       duration=duration)


def twin_features(stage: Any, params: Any = None, *, runs: list[OpenLoopRun] | None = None,
                  step: Any = None) -> dict[str, float]:
    """The twin's values of every :data:`PAPER_TARGETS` quantity (and a few more)."""
    runs = open_loop_runs(stage, params) if runs is None else runs
    by_v = {r.voltage: r for r in runs}
    feats = {"v_term_+24": by_v[24.0].terminal, "v_term_-24": by_v[-24.0].terminal}
    # runs that stay inside the static band only creep: their settling is not meaningful
    settles = [r.settle for r in runs if abs(r.terminal) > BAND] or [math.nan]
    feats["ol_settle_max"] = max(settles) if all(map(math.isfinite, settles)) else math.nan
    feats["ol_settle_min"] = min(settles)
    m = step_metrics(*_step_arrays(stage, params, step), step=1e-3)
    feats.update({"step_peak_velocity": m.peak_velocity, "step_overshoot": m.overshoot,
                  "step_settling": m.settling, "step_sse": m.steady_state_error,
                  "step_leaves_saturation": m.leaves_saturation})
    return feats


def _step_arrays(stage: Any, params: Any, step: Any
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    res = step_response(stage, params) if step is None else step
    return res.t, res.x, res.v, res.u


# ---------------------------------------------------------------------------- the fit
@dataclass(frozen=True)
class CalibrationReport:
    """What was fitted, to which numbers, and how well.

    Attributes
    ----------
    params : StageParams
        The calibrated set (fitted values with their provenance).
    fit : FitResult
        Per-parameter value, initial value, standard error; residual RMS.
    targets : tuple of Target
    features : dict
        Twin value of each target after the fit.
    initial_features : dict
        Twin value of each target before the fit.
    """

    params: Any
    fit: FitResult
    targets: tuple[Target, ...]
    features: Mapping[str, float]
    initial_features: Mapping[str, float]

    def table(self) -> str:
        """Markdown: the fitted parameters, then paper vs twin for every target."""
        lines = ["### Fitted parameters", "", self.fit.table(), "",
                 "### Targets", "",
                 "| target | where | paper | twin before | twin after | within 10 % |",
                 "| --- | --- | --- | --- | --- | --- |"]
        for tg in self.targets:
            after = self.features[tg.name]
            before = self.initial_features[tg.name]
            paper = (f"{tg.band[0]:g}-{tg.band[1]:g}" if tg.band else f"{tg.paper:.4g}")
            ok = (tg.band[0] * 0.9 <= after <= tg.band[1] * 1.1) if tg.band else (
                abs(after - tg.paper) <= 0.1 * abs(tg.paper))
            lines.append(f"| {tg.name} | {tg.where} | {paper} {tg.unit} | {before:.4g} | "
                         f"{after:.4g} | {'yes' if ok else 'no'} |")
        return "\n".join(lines)


FREE_DEFAULT = ("Kb", "R", "b_pos", "b_neg")


def calibrate(initial: Any = None, *, free: Sequence[str] = FREE_DEFAULT,
              targets: Sequence[Target] = PAPER_TARGETS, max_nfev: int = 40,
              progress: bool = True) -> CalibrationReport:
    """Fit the twin to the paper's reported numbers.

    Parameters
    ----------
    initial : StageParams, optional
        Starting set (default :data:`stages.params.CALIBRATED`, i.e. the last calibration or
        the hand estimate).
    free : sequence of str
        Parameter names to fit (``Kb`` also sets ``Ka``; a fitted ``b_*`` keeps the static band
        flat by setting ``Fs_* = Fc_* + b_* * 2.5 mm/s``).
    targets : sequence of Target
        Numbers to fit (default :data:`PAPER_TARGETS`).
    max_nfev : int
        Budget of twin evaluations (each: 12 open-loop runs and one closed-loop step).
    progress : bool
        Show a progress bar.

    Returns
    -------
    CalibrationReport
    """
    from .model import build_stage
    from .params import CALIBRATED

    p0 = CALIBRATED if initial is None else initial
    stage = build_stage(p0)
    bounds = {"Kb": (0.01, 0.05), "R": (0.2, 30.0), "b_pos": (0.0, 1e6), "b_neg": (0.0, 1e6),
              "Fc_pos": (0.0, 5e3), "Fc_neg": (0.0, 5e3), "J": (1e-7, 1e-4), "L": (1e-5, 1e-2)}
    specs = []
    for n in free:
        if n not in bounds:
            raise CalibrationError(f"calibrate: cannot fit {n!r}; choose from "
                                   f"{', '.join(bounds)}")
        lo, hi = bounds[n]
        v0 = float(getattr(p0, n))
        specs.append(FreeParameter(n, min(max(v0, lo), hi), lo, hi, p0.info[n].unit,
                                   p0.info[n].description))
    targets = tuple(targets)

    def params_of(vals: Mapping[str, float]) -> Any:
        upd = dict(vals)
        if "Kb" in upd:
            upd["Ka"] = upd["Kb"]
        for tag in ("pos", "neg"):
            fc = upd.get(f"Fc_{tag}", getattr(p0, f"Fc_{tag}"))
            upd[f"Fs_{tag}"] = fc + upd.get(f"b_{tag}", getattr(p0, f"b_{tag}")) * BAND
        return p0.with_values(upd)

    def residuals(vals: dict[str, float]) -> np.ndarray:
        try:
            feats = twin_features(stage, params_of(vals))
        except StageError:
            return np.full(len(targets), 1e3)
        return np.array([tg.residual(feats[tg.name]) for tg in targets])

    before = twin_features(stage, p0)
    fit = least_squares_fit(residuals, specs, sigma_known=True, max_nfev=max_nfev,
                            progress=progress, labels=[t.name for t in targets], diff_step=1e-3)
    pf = params_of(fit.values)
    after = twin_features(stage, pf)
    note = ("stage-twin calibrate: least squares to " + ", ".join(
        f"{t.name}={t.paper:g} {t.unit}" if t.band is None else
        f"{t.name} in {t.band[0]:g}-{t.band[1]:g} {t.unit}" for t in targets)
        + f" (residual RMS {fit.residual_rms:.3g} tolerances)")
    upd: dict[str, float] = {}
    for fp in fit.parameters:
        upd[fp.name] = fp.value
    pf_named = pf.with_values(upd, name="calibrated", fitted_to=note)
    info_extra: dict[str, float] = {}
    if "Kb" in upd:
        info_extra["Ka"] = upd["Kb"]
    pf_named = pf_named.with_values(info_extra, fitted_to="stage-twin calibrate: equal to the "
                                    "fitted Kb (energy-consistent motor)") if info_extra else pf_named
    fs = {f"Fs_{t}": getattr(pf_named, f"Fs_{t}") for t in ("pos", "neg")}
    pf_named = pf_named.with_values(fs, fitted_to="stage-twin calibrate: Fc + b * 2.5 mm/s, so "
                                    "the curve is flat for |v| < 2.5 mm/s (Fig. 2a)")
    return CalibrationReport(pf_named, fit, targets, after, before)


def write_calibration(report: CalibrationReport, path: str | Path) -> Path:
    """Write the calibrated set as JSON (the format of ``stages/calibrated.json``)."""
    path = Path(path)
    report.params.to_json(path)
    return path
