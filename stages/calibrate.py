"""Calibration of the twin to the numbers the paper reports (produces a ``calibrated.json``).

Table 2 cannot be used literally (see ``docs/stage.md``): its back-EMF constant caps the speed at
10.3 mm/s although the paper measures +12.2 mm/s, and its resistance makes the velocity settle in
~6 ms instead of 0.05-0.15 s. The paper gives no raw logs, only scalar results; the calibration
therefore fits a few parameters to those scalars with :func:`stages.fit.least_squares_fit`:

========================  =========================================================
fitted (default)          ``Kb`` (and ``Ka = Kb``), ``R``, ``Fs_pos``, ``b_pos``, ``Fs_neg``,
                          ``b_neg``
held (Table 2 / chosen)   ``L, Kg, J, lam, m, r_s, xi, mu_s``, ``eta_g = 1``; the flat static
                          band of Fig. 2a (``friction_exponent = 0``, band edge
                          ``vs = 2.5 mm/s``, ``Fc = Fs - b * 2.5 mm/s``)
targets                   :data:`PAPER_TARGETS`: terminal velocity at +24 V / -24 V
                          (+12.2 / -10.3 mm/s); open-loop settling of every run that leaves the
                          band in 0.05-0.15 s (a band); the +-2.4 / +-4.8 V runs barely move
                          (below 1 mm/s); Fig. 3 step: peak velocity 11 mm/s, overshoot
                          16.25 %, settling 0.24 s, leaving saturation at about 0.08 s
physical bound            :data:`stages.plausible.PHYSICAL_BOUND` (band targets): steady
                          electrical input at +-24 V <= 2 x 15 W = 30 W (the paper's 15 W
                          motor, short-time overload), stall current ``24 V / R`` <= 12 A
                          (the VNH5019 bridge's continuous rating), ``Ka = Kb`` in SI units
========================  =========================================================

The bound exists because the scalar targets alone admit sets no real stage has (a fit once met
them all with ``R = 0.72 Ohm``, ``Kb = 3.1e-3 V s/rad``, drawing 30 A / 712 W at 24 V from the
15 W motor); see :mod:`stages.plausible` for its sources.

Mutually inconsistent targets (``docs/stage.md``, "Calibration"): with a DC motor whose damping is
electrical plus non-negative viscous friction, P control at ``K = 1e5 V/m`` and the +12.2 mm/s
terminal velocity, leaving saturation at 0.08 s needs a velocity time constant near 0.02 s, and
then the loop's damping ratio is at least ``0.5 sqrt((24 V - V_break) / (tau v K))`` (about 0.45):
the overshoot stays below about 9 %, not 16.25 %; TARGETS.md's own check of the gain
("leaves saturation around 0.1 s") is the consistent reading. ``benchmarks/calibration_frontier.py``
maps the bound over the whole structure (any R and Kb inside the physical bound, no Coulomb
friction, which is the most overshoot any friction law allows, 1-3 samples of delay, ``L / R``
up to 1 ms, other readings of K): leaving saturation by 0.088 s allows at most 10.6 %
overshoot; only an electrical lag near 10 ms, which no 15 W motor has, would reach 15 %.
The conflict is the averaged bridge's: the paper's VNH5019, driven on its PWM pin, cannot
regenerate, so the carriage coasts into the target (``build_stage(..., bridge=
BridgeMode.ONE_QUADRANT)``); with it and the Fig. 3 gain fitted, the proposed set
:func:`load_proposed` meets every target (``benchmarks/calibration_mechanisms.py``,
``docs/stage.md``, "What it takes to meet every Sec. 3-4 number").

Only a few combinations of the parameters are seen by these numbers (the thrust per volt
``Ka Kg xi / (R p)`` against the carriage's inertia and friction, the back-EMF ``Kb Kg / p``):
``J`` and a common scale of all forces trade off exactly, so ``J`` is held; the report lists the
fitted parameters with their standard errors, the strongly correlated pairs, every target with
its twin value and residual, and whether each target is met (:attr:`CalibrationReport.met`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import StageError
from .fit import FitResult, FreeParameter, least_squares_fit
from .response import rise_and_settling
from .plausible import PHYSICAL_BOUND, PhysicalBound
from .results import StepMetrics, step_metrics

__all__ = ["CalibrationError", "Target", "PAPER_TARGETS", "OPEN_LOOP_VOLTAGES",
           "open_loop_runs", "OpenLoopRun", "ClosedLoopRun", "closed_loop", "StepMetrics",
           "step_metrics", "step_response", "twin_features", "calibrate", "CalibrationReport",
           "STEP_GAIN", "BAND", "LOW_VOLTAGES", "write_calibration", "FREE_DEFAULT",
           "PROPOSED_PATH", "PROPOSED_STEP_GAIN", "PROPOSED_STIFF_KD", "load_proposed",
           "PhysicalBound", "PHYSICAL_BOUND"]

#: The 12 open-loop voltages of Fig. 2b [V].
OPEN_LOOP_VOLTAGES = (24.0, 19.2, 14.4, 9.6, 4.8, 2.4, -2.4, -4.8, -9.6, -14.4, -19.2, -24.0)
#: Proportional gain of the Fig. 3 step: K = 0.1 read as 0.1 V/um [V/m].
STEP_GAIN = 1e5
#: The proposed set (not the shipped one): ``stages/data/calibrated_proposed.json``, to be run
#: with the one-quadrant bridge (``build_stage(p, bridge=BridgeMode.ONE_QUADRANT)``), the Fig. 3
#: gain and the stiff PD's derivative gain below; ``docs/stage.md``, "What it takes to meet
#: every Sec. 3-4 number".
PROPOSED_PATH = "data/calibrated_proposed.json"
#: Fig. 3 gain K fitted with the proposed set [V/m].
PROPOSED_STEP_GAIN = 64986.52056974814
#: Derivative gain of the stiff PD (Figs. 4-5) with the proposed set [V*s/m].
PROPOSED_STIFF_KD = 3400.0
#: Static band of Fig. 2a [m/s].
BAND = 2.5e-3
#: The runs of Fig. 2b that barely move [V].
LOW_VOLTAGES = (4.8, 2.4, -2.4, -4.8)
#: "Barely moves": terminal speed below this [m/s] (under 10 % of the 24 V speed).
LOW_SPEED = 1e-3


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
        If given, any value inside the band has zero residual [the target's unit].
    """

    name: str
    paper: float
    unit: str
    sigma: float
    where: str
    band: tuple[float, float] | None = None

    def met(self, value: float, tol: float = 0.1) -> bool:
        """Within ``tol`` (relative) of the paper's value; for a band: inside the band."""
        if not math.isfinite(value):
            return False
        if self.band is not None:
            return self.band[0] <= value <= self.band[1]
        return abs(value - self.paper) <= tol * abs(self.paper)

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
    Target("ol_low_speed", LOW_SPEED / 2, "m/s", 0.1e-3,
           "Fig. 2b: +-2.4 / +-4.8 V barely move (below 1 mm/s)", band=(0.0, LOW_SPEED)),
    Target("step_peak_velocity", 11e-3, "m/s", 0.3e-3, "Fig. 3"),
    Target("step_overshoot", 0.1625, "1", 0.01, "Fig. 3"),
    Target("step_settling", 0.24, "s", 0.01, "Fig. 3"),
    Target("step_leaves_saturation", 0.08, "s", 0.004,
           "Fig. 3: second-order (unsaturated) from about 0.08 s"),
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
    from .sim import make_plant_stepper

    p = stage.params if params is None else params
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    names = stage.system.input_names
    k_v = stage.system.state_names.index("motor.rotor.w")
    to_v = p.screw_ratio / p.Kg
    out = []
    for V in voltages:
        # the compiled RK4 ticker of the closed loop (8 substeps per ms), open loop
        st = make_plant_stepper(stage, dt, 8, p)
        u = [float(V) if nm == stage.voltage_input else 0.0 for nm in names]
        x = list(stage.initial_state(0.0, p))
        v = np.empty(n + 1)
        v[0] = 0.0
        for k in range(n):
            x = st.step_list(x, u)
            v[k + 1] = x[k_v] * to_v
        if not np.all(np.isfinite(v)):
            raise CalibrationError(f"open-loop run at {V} V diverged; check the parameter set")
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
        Encoder counts the controller saw [counts].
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
                  step: Any = None, kp: float = STEP_GAIN) -> dict[str, float]:
    """The twin's values of every :data:`PAPER_TARGETS` quantity (and a few more); ``kp`` is
    the Fig. 3 gain [V/m] (used when ``step`` is not given)."""
    runs = open_loop_runs(stage, params) if runs is None else runs
    by_v = {r.voltage: r for r in runs}
    feats = {"v_term_+24": by_v[24.0].terminal, "v_term_-24": by_v[-24.0].terminal}
    # runs that stay inside the static band only creep: their settling is not meaningful
    settles = [r.settle for r in runs if abs(r.terminal) > BAND] or [math.nan]
    feats["ol_settle_max"] = max(settles) if all(map(math.isfinite, settles)) else math.nan
    feats["ol_settle_min"] = min(settles)
    low = [abs(by_v[V].terminal) for V in LOW_VOLTAGES if V in by_v]
    feats["ol_low_speed"] = max(low) if low else math.nan
    feats.update(PHYSICAL_BOUND.features(stage.params if params is None else params,
                                         {r.voltage: r.terminal for r in runs}))
    m = step_metrics(*_step_arrays(stage, params, step, kp), step=1e-3)
    feats.update({"step_peak_velocity": m.peak_velocity, "step_overshoot": m.overshoot,
                  "step_settling": m.settling, "step_sse": m.steady_state_error,
                  "step_leaves_saturation": m.leaves_saturation})
    return feats


def _step_arrays(stage: Any, params: Any, step: Any, kp: float = STEP_GAIN
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    res = step_response(stage, params, kp=kp) if step is None else step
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

    @property
    def missed(self) -> tuple[str, ...]:
        """Names of the targets the calibrated twin does not meet (10 %, or outside a band)."""
        return tuple(t.name for t in self.targets if not t.met(self.features[t.name]))

    @property
    def met(self) -> bool:
        """True when every target is met."""
        return not self.missed

    def table(self) -> str:
        """Markdown: the fitted parameters, correlated pairs, then every target with its twin
        value before and after, its residual (in tolerances) and whether it is met."""
        lines = ["### Fitted parameters", "", self.fit.table(), ""]
        pairs = self.fit.correlated_pairs(0.9)
        if pairs:
            lines += ["Strongly correlated (not separately determined by these targets): "
                      + ", ".join(f"{a} ~ {b} (r = {r:+.3f})" for a, b, r in pairs), ""]
        lines += ["### Targets", "",
                  "| target | where | paper | twin before | twin after | residual | met |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for tg in self.targets:
            after = self.features[tg.name]
            before = self.initial_features[tg.name]
            paper = (f"{tg.band[0]:g}-{tg.band[1]:g}" if tg.band else f"{tg.paper:.4g}")
            lines.append(f"| {tg.name} | {tg.where} | {paper} {tg.unit} | {before:.4g} | "
                         f"{after:.4g} | {tg.residual(after):+.2f} | "
                         f"{'yes' if tg.met(after) else 'no'} |")
        lines.append("")
        lines.append("all targets met" if self.met else
                     f"targets missed: {', '.join(self.missed)}")
        return "\n".join(lines)


#: Parameters fitted by default (``Ka`` follows ``Kb``: equal in SI for a DC motor).
FREE_DEFAULT = ("Kb", "R", "Fs_pos", "b_pos", "Fs_neg", "b_neg")

#: Bounds of the parameters :func:`calibrate` can fit [their units].
BOUNDS: Mapping[str, tuple[float, float]] = {
    "Kb": (1e-3, 0.1), "Ka": (1e-3, 0.1), "R": (0.05, 30.0), "J": (1e-7, 1e-4),
    "L": (1e-5, 1e-2), "Fs_pos": (1.0, 2e4), "Fs_neg": (1.0, 2e4), "b_pos": (0.0, 5e6),
    "b_neg": (0.0, 5e6), "eta_g": (0.05, 1.0), "v_reg": (1e-6, 1e-3)}


def flat_band(p: Any, band: float = BAND) -> Any:
    """``p`` with the flat static band of Fig. 2a: ``friction_exponent = 0``, band edge
    ``vs = band`` and ``Fc = Fs - b * band`` per direction (``b`` lowered if that would make
    ``Fc`` negative)."""
    upd: dict[str, float] = {"friction_exponent": 0.0}
    for tag in ("pos", "neg"):
        fs, b = getattr(p, f"Fs_{tag}"), getattr(p, f"b_{tag}")
        b = min(b, fs / band)
        upd.update({f"vs_{tag}": band, f"b_{tag}": b, f"Fc_{tag}": fs - b * band})
    return p.with_values(upd)


def calibrate(initial: Any = None, *, free: Sequence[str] = FREE_DEFAULT,
              targets: Sequence[Target] = PAPER_TARGETS, max_nfev: int = 40,
              progress: bool = True, bound: PhysicalBound | None = PHYSICAL_BOUND,
              bridge: Any = None, step_gain: float = STEP_GAIN) -> CalibrationReport:
    """Fit the twin to the paper's reported numbers.

    Parameters
    ----------
    initial : StageParams, optional
        Starting set (default :data:`stages.params.CALIBRATED`); it is given the flat static
        band of Fig. 2a first (:func:`flat_band`).
    free : sequence of str
        Parameter names to fit (from :data:`BOUNDS`); a fitted ``Fs_*`` or ``b_*`` keeps the
        band flat by setting ``Fc_* = Fs_* - b_* * 2.5 mm/s``; a fitted ``Kb`` sets ``Ka = Kb``
        unless ``Ka`` is fitted too.
    targets : sequence of Target
        Numbers to fit (default :data:`PAPER_TARGETS`).
    max_nfev : int
        Budget of optimiser steps (each: 12 open-loop runs and one closed-loop step, plus one
        per free parameter for the Jacobian).
    progress : bool
        Show a progress bar.
    bound : PhysicalBound or None
        Physical plausibility bound added to the targets (default
        :data:`stages.plausible.PHYSICAL_BOUND`: <= 30 W at +-24 V, stall <= 12 A, Ka = Kb);
        ``None`` fits the paper's numbers alone.
    bridge : stages.model.BridgeMode, optional
        H-bridge structure of the fitted twin (default ``AVERAGED``; ``ONE_QUADRANT``: the
        VNH5019's PWM-pin drive, see ``docs/stage.md``, "What it takes to meet every Sec. 3-4
        number").
    step_gain : float
        The Fig. 3 gain K [V/m] (default :data:`STEP_GAIN`, 0.1 V/um).

    Returns
    -------
    CalibrationReport
        ``report.met`` says whether every target is met; ``report.table()`` prints them.

    Examples
    --------
    >>> from stages.calibrate import PAPER_TARGETS, Target
    >>> [t.name for t in PAPER_TARGETS][:2]
    ['v_term_+24', 'v_term_-24']
    >>> Target("x", 1.0, "s", 0.1, "here").met(1.05)
    True
    """
    from .model import BridgeMode, build_stage
    from .params import CALIBRATED

    bridge = BridgeMode.AVERAGED if bridge is None else bridge
    if not isinstance(bridge, BridgeMode):
        raise CalibrationError(f"calibrate: bridge must be a stages.model.BridgeMode, got "
                               f"{bridge!r}")
    if not (isinstance(step_gain, (int, float)) and math.isfinite(step_gain) and step_gain > 0):
        raise CalibrationError(f"calibrate: step_gain must be a positive number [V/m], got "
                               f"{step_gain!r}")
    if not (isinstance(max_nfev, int) and not isinstance(max_nfev, bool) and max_nfev >= 1):
        raise CalibrationError(f"calibrate: max_nfev must be a positive integer, got "
                               f"{max_nfev!r}")
    bad = [n for n in free if n not in BOUNDS]
    if bad or not free:
        raise CalibrationError(f"calibrate: cannot fit {', '.join(map(repr, bad)) or 'nothing'};"
                               f" choose from {', '.join(BOUNDS)}")
    p0 = flat_band(CALIBRATED if initial is None else initial)
    stage = build_stage(p0, bridge=bridge)
    specs = []
    for n in free:
        lo, hi = BOUNDS[n]
        v0 = float(getattr(p0, n))
        specs.append(FreeParameter(n, min(max(v0, lo), hi), lo, hi, p0.info[n].unit,
                                   p0.info[n].description))
    targets = tuple(targets) + (bound.targets() if bound is not None else ())
    tie_ka = "Kb" in free and "Ka" not in free

    def params_of(vals: Mapping[str, float]) -> Any:
        upd = dict(vals)
        if tie_ka:
            upd["Ka"] = upd["Kb"]
        for tag in ("pos", "neg"):
            fs = upd.get(f"Fs_{tag}", getattr(p0, f"Fs_{tag}"))
            b = upd.get(f"b_{tag}", getattr(p0, f"b_{tag}"))
            b = min(b, fs / BAND)
            upd[f"b_{tag}"] = b
            upd[f"Fc_{tag}"] = fs - b * BAND
        return p0.with_values(upd)

    def residuals(vals: dict[str, float]) -> np.ndarray:
        try:
            feats = twin_features(stage, params_of(vals), kp=step_gain)
        except StageError:
            return np.full(len(targets), 1e3)
        return np.array([tg.residual(feats[tg.name]) for tg in targets])

    before = twin_features(stage, p0, kp=step_gain)
    fit = least_squares_fit(residuals, specs, sigma_known=True, max_nfev=max_nfev,
                            progress=progress, labels=[t.name for t in targets], diff_step=1e-3)
    pf = params_of(fit.values)
    after = twin_features(stage, pf, kp=step_gain)
    note = ("stage-twin calibrate: least squares to " + ", ".join(
        f"{t.name}={t.paper:g} {t.unit}" if t.band is None else
        f"{t.name} in {t.band[0]:g}-{t.band[1]:g} {t.unit}" for t in targets)
        + f" (residual RMS {fit.residual_rms:.3g} tolerances)"
        + ("" if bridge is BridgeMode.AVERAGED and step_gain == STEP_GAIN else
           f"; twin with the {bridge.value} bridge, Fig. 3 gain K = {step_gain:.6g} V/m"))
    pf_named = pf.with_values(fit.values, name="calibrated", fitted_to=note)
    if tie_ka:
        pf_named = pf_named.with_values({"Ka": pf_named.Kb}, fitted_to="equal to the fitted Kb "
                                        "(a DC motor's Ka = Kb in SI units)")
    fc = {f"Fc_{t}": getattr(pf_named, f"Fc_{t}") for t in ("pos", "neg")}
    pf_named = pf_named.with_values(fc, fitted_to="stage-twin calibrate: Fs - b * 2.5 mm/s, so "
                                    "the curve is flat for |v| < 2.5 mm/s (Fig. 2a)")
    return CalibrationReport(pf_named, fit, targets, after, before)


def load_proposed() -> Any:
    """The proposed set :data:`PROPOSED_PATH` (a :class:`~stages.params.StageParams`).

    Examples
    --------
    >>> load_proposed().name
    'calibrated_proposed'
    """
    from .params import load_params

    return load_params(Path(__file__).with_name("data") / Path(PROPOSED_PATH).name)


def write_calibration(report: CalibrationReport, path: str | Path) -> Path:
    """Write the calibrated set as JSON (the format of ``stages/calibrated.json``)."""
    path = Path(path)
    report.params.to_json(path)
    return path
