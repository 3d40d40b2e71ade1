"""Reproduce the paper's Sections 3-4 with the twin: figures and a table paper vs twin.

``reproduce(outdir)`` writes ``fig2a_friction.png``, ``fig2b_open_loop.png``, ``fig3_step.png``,
``fig4_sweep.png``, ``fig5_soft_stiff.png``, ``fig5b_roots.png`` and ``report.md`` into
``outdir`` and returns a :class:`ReproductionReport`.

Choices the paper leaves open (stated in the report):

* ``K = 0.1`` is read as 0.1 V/um = 1e5 V/m: then a 1 mm step saturates at 24 V and leaves
  saturation near 0.09 s, as the paper describes; per encoder count it would be bang-bang, per mm
  it would barely move the stage.
* Fig. 3 is P only (the paper: "high gain proportional controller"); the stiff controller of
  Fig. 4/5 is a PD with ``Kp = 1e5 V/m`` and ``Kd = 3400 V*s/m`` (enough derivative action for real dominant roots); "soft" scales
  both by 0.5 (where the linearised loop has its complex pair).
* Sine amplitude 1 mm for Fig. 4 and 5 (at 2 Hz it needs 12.6 mm/s: more than the stage can
  do, so zone III saturates, as the paper's growing effort suggests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .calibrate import BAND, LOW_SPEED, LOW_VOLTAGES, STEP_GAIN, open_loop_runs, step_metrics, \
    step_response
from .reproduce_checks import (asymmetric_slopes, band_edges_ok, barely_move, inside, mark,
                               roots_trend, soft_stiff_tradeoff, within, zones_grow)
from .control import SOFT_SCALE as _SOFT, STIFF_KD, PDController
from .errors import StageError
from .sim import run_closed_loop

__all__ = ["ReproductionRow", "ReproductionReport", "reproduce", "KD_STIFF", "SOFT_SCALE",
           "SINE_AMPLITUDE", "closed_loop_roots", "ReproductionError", "identification_logs"]


class ReproductionError(StageError, ValueError):
    """A reproduction option is out of range (the message names it and the fix)."""

KD_STIFF = STIFF_KD       # [V*s/m] (stages.control: 3800)
SOFT_SCALE = _SOFT           # soft = 0.5 x stiff gains (stages.control)
SINE_AMPLITUDE = 1e-3   # [m]


@dataclass(frozen=True)
class ReproductionRow:
    """One compared number: the paper's value, the twin's, and whether they agree within 10 %."""

    figure: str
    quantity: str
    paper: str
    twin: str
    ok: str
    note: str = ""


@dataclass(frozen=True)
class ReproductionReport:
    """Rows of the comparison and the figures written.

    Attributes
    ----------
    rows : tuple of ReproductionRow
    figures : dict of str to Path
    outdir : Path
    """

    rows: tuple[ReproductionRow, ...]
    figures: dict[str, Path] = field(default_factory=dict)
    outdir: Path = Path(".")

    def markdown(self) -> str:
        lines = ["| figure | quantity | paper | twin | within 10 % | note |",
                 "| --- | --- | --- | --- | --- | --- |"]
        for r in self.rows:
            lines.append(f"| {r.figure} | {r.quantity} | {r.paper} | {r.twin} | {r.ok} | "
                         f"{r.note} |")
        return "\n".join(lines)


def _ok(twin: float, paper: float, tol: float = 0.1) -> str:
    return mark(within(twin, paper, tol))


def _sweep_reference(A: float, f0: float = 0.5, f1: float = 2.0, T: float = 25.0) -> Any:
    k = (f1 - f0) / T
    return lambda t: A * np.sin(2 * np.pi * (f0 * t + 0.5 * k * t ** 2))


def _pd(p: Any, kp: float, kd: float) -> PDController:
    """The loop of Figs. 3-5: discrete PD at 1 kHz, saturating at the supply, one-sample delay."""
    return PDController(kp=kp, kd=kd, dt=1e-3, v_max=float(p.V_supply), delay_samples=1)


def _on_ticks(ref: Any, duration: float, dt: float = 1e-3) -> np.ndarray:
    """A vectorised reference ``ref(t)`` sampled at the ticks ``0, dt, ..., duration``."""
    return np.asarray(ref(np.arange(int(round(duration / dt)) + 1) * dt), dtype=float)


def closed_loop_roots(stage: Any, params: Any, kp: float, kd: float, *, v0: float = 5e-3,
                      dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop poles [1/s] of the linearised stage under PD control.

    The plant is linearised with :meth:`bondgraph.ODESystem.linearize` while sliding at ``v0``
    (so the smooth friction contributes its viscous slope ``b``, not the stiction band). Returns
    the continuous PD poles and the poles of the discrete loop (zero-order hold at ``dt``, one
    sample of delay, derivative by backward difference) mapped to ``s = ln(z) / dt``.
    """
    import scipy.linalg
    from bondgraph import simulate

    p = stage.params if params is None else params
    pv = stage.parameter_values(p)
    sysm = stage.system
    # find the voltage that holds v0 and the state there
    runs = open_loop_runs(stage, p, voltages=(6.0,), duration=0.5)
    V = 6.0 * v0 / runs[0].terminal
    res = simulate(sysm, (0, 0.6), inputs={stage.voltage_input: V, stage.load_input: 0.0},
                   params=pv, t_eval=[0.6])
    lin = sysm.linearize(res.x[:, -1], {stage.voltage_input: V, stage.load_input: 0.0}, pv)
    A, B = lin.A, lin.B[:, [sysm.input_names.index(stage.voltage_input)]]
    c = np.zeros((1, sysm.n_states))
    c[0, sysm.state_names.index(stage.position_state)] = 1.0
    # continuous PD on the measured position: u = -kp x - kd dx/dt = -(kp c + kd c A) x
    Kc = kp * c + kd * (c @ A)
    cont = np.linalg.eigvals(A - B @ Kc)
    # discrete: x+ = Ad x + Bd ua; ua+ = -(kp y + kd (y - y_prev)/dt); y_prev+ = y
    n = A.shape[0]
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * dt)
    Ad, Bd = M[:n, :n], M[:n, n:]
    F = np.zeros((n + 2, n + 2))
    F[:n, :n], F[:n, n:n + 1] = Ad, Bd
    F[n, :n] = -(kp + kd / dt) * c[0]
    F[n, n + 1] = kd / dt
    F[n + 1, :n] = c[0]
    z = np.linalg.eigvals(F)
    z = z[np.abs(z) > 1e-9]
    disc = np.log(z.astype(complex)) / dt
    return cont, disc


def _dominant(poles: np.ndarray, k: int = 2) -> np.ndarray:
    """The ``k`` slowest non-trivial poles (largest real part, excluding |s| > 3000 1/s)."""
    pl = poles[np.abs(poles) < 3000]
    return pl[np.argsort(-pl.real)][:k]


def identification_logs(p: Any, *, ramp_to: float = 10.0, ramp_time: float = 1.5,
                        seed: int = 0) -> list[Any]:
    """Twin runs for Fig. 2a as the paper's procedure logs them: the twelve constant-voltage
    runs and, per direction, a slow ramp from rest ("low voltage applied continuously"), all
    with Karnopp stick-slip friction (a carriage below breakaway stays put) and encoder counts
    with +-1 count of jitter."""
    from bondgraph.stickslip import StickSlipStepper

    from .calibrate import OPEN_LOOP_VOLTAGES
    from .logs import StageLog
    from .model import FrictionModel, build_stage

    stage = build_stage(p, friction=FrictionModel.STICK_SLIP)
    pv = stage.parameter_values(p)
    assert stage.friction_input is not None
    names = stage.system.input_names
    k_x = stage.system.state_names.index(stage.position_state)
    rng = np.random.default_rng(seed)
    runs: list[tuple[str, np.ndarray]] = [
        (f"{V:+g} V", np.full(401, V)) for V in OPEN_LOOP_VOLTAGES]
    n_ramp = int(round(ramp_time / 1e-3)) + 1
    for sgn in (1.0, -1.0):
        runs.append((f"ramp {'+' if sgn > 0 else '-'}{ramp_to:g} V",
                     sgn * np.linspace(0.0, ramp_to, n_ramp)))
    logs = []
    for label, volts in runs:
        st = StickSlipStepper(stage.system, stage.friction_input, stage.velocity_output,
                              p.friction_law(), 1e-3, 8, pv)
        x = list(stage.initial_state())
        pos = np.zeros(volts.size)
        for k in range(volts.size - 1):
            u = [float(volts[k]) if n == stage.voltage_input else 0.0 for n in names]
            x = st.step_list(x, u)
            pos[k + 1] = x[k_x]
        t = np.arange(volts.size) * 1e-3
        counts = stage.counts(pos) + rng.integers(-1, 2, t.size)
        logs.append(StageLog(t, volts, counts, name=label))
    return logs


def reproduce(outdir: str | Path = "out/reproduce", params: Any = None, *,
              progress: bool = True, sweep_duration: float = 25.0, bridge: Any = None,
              step_gain: float = STEP_GAIN, stiff_kd: float = KD_STIFF) -> ReproductionReport:
    """Reproduce Figs. 2-5 of the paper; write figures and ``report.md`` into ``outdir``.

    Parameters
    ----------
    outdir : path-like
        Output folder (created).
    params : StageParams, optional
        Parameter set (default :data:`stages.params.CALIBRATED`).
    progress : bool
        Show a progress bar over the figures.
    sweep_duration : float
        Length of the Fig. 4 sweep [s] (25 s in the paper; shorter for quick checks).
    bridge : stages.model.BridgeMode, optional
        The H-bridge structure (default ``AVERAGED``, the shipped twin; ``ONE_QUADRANT`` for
        the proposed set ``stages/data/calibrated_proposed.json``).
    step_gain : float
        The Fig. 3 gain K [V/m] (default :data:`stages.calibrate.STEP_GAIN`, 0.1 V/um; the
        stiff PD of Figs. 4-5 keeps ``STEP_GAIN``).
    stiff_kd : float
        The stiff PD's derivative gain [V*s/m] for Figs. 4-5 (default :data:`KD_STIFF`).

    Returns
    -------
    ReproductionReport

    Examples
    --------
    The whole run takes minutes of CPU (``stage-twin reproduce --out out/reproduce`` or
    ``make reproduce``); its arguments are checked before any work starts:

    >>> reproduce("out", sweep_duration=float("nan"))
    Traceback (most recent call last):
    ...
    stages.reproduce.ReproductionError: reproduce: sweep_duration must be a finite number in (0, 600] [s] (the paper's sweep is 25 s), got nan

    and the report is a table of rows like this one, whose check is computed, never written:

    >>> from stages.reproduce_checks import mark, within
    >>> row = ReproductionRow("3", "overshoot", "16.25 %", "14.72 %", mark(within(0.1472, 0.1625)))
    >>> print(ReproductionReport((row,)).markdown().splitlines()[-1])
    | 3 | overshoot | 16.25 % | 14.72 % | yes |  |
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    from .identify import Drive, identify_friction
    from .model import BridgeMode, build_stage
    from .params import CALIBRATED

    if not (isinstance(sweep_duration, (int, float)) and math.isfinite(sweep_duration)
            and 0 < sweep_duration <= 600):
        raise ReproductionError(f"reproduce: sweep_duration must be a finite number in (0, 600]"
                                f" [s] (the paper's sweep is 25 s), got {sweep_duration!r}")
    bridge = BridgeMode.AVERAGED if bridge is None else bridge
    if not isinstance(bridge, BridgeMode):
        raise ReproductionError(f"reproduce: bridge must be a stages.model.BridgeMode, got "
                                f"{bridge!r}")
    if not (isinstance(step_gain, (int, float)) and math.isfinite(step_gain) and step_gain > 0):
        raise ReproductionError(f"reproduce: step_gain must be a positive number [V/m] (the "
                                f"paper's K = 0.1 read as 0.1 V/um is 1e5), got {step_gain!r}")
    if not (isinstance(stiff_kd, (int, float)) and math.isfinite(stiff_kd) and stiff_kd >= 0):
        raise ReproductionError(f"reproduce: stiff_kd must be a number >= 0 [V*s/m] (default "
                                f"{KD_STIFF:g}), got {stiff_kd!r}")
    p = CALIBRATED if params is None else params
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    stage = build_stage(p, bridge=bridge)
    rows: list[ReproductionRow] = []
    figs: dict[str, Path] = {}
    n_scales = 40
    # work units: 12 open-loop runs, 14 identification runs, the step, the sweep (one unit per
    # 5 s), the two Fig. 5a runs, the root locus scales
    n_sweep = max(1, int(math.ceil(sweep_duration / 5.0)))
    bar = tqdm(total=12 + 1 + 1 + n_sweep + 2 + n_scales, desc="reproduce", unit="run",
               disable=not progress)

    # ---- Fig. 2b: open loop at the 12 voltages
    runs = open_loop_runs(stage, p, duration=0.4)
    bar.update(12)
    fig, ax = plt.subplots(figsize=(7.2, 4.6))
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, 20))[:len(runs)]
    for r, col in zip(runs, colours):
        ax.plot(r.t, r.v * 1e3, lw=1.2, color=col, label=f"{r.voltage:+g} V")
        if math.isfinite(r.t70):
            ax.plot(r.t70, 0.7 * r.terminal * 1e3, "v", color="k", ms=5)
    ax.plot([], [], "v", color="k", ms=5, label="70 % of terminal")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("carriage velocity [mm/s]")
    ax.set_title("Fig. 2b: open loop, constant voltage from rest")
    ax.legend(fontsize=7, ncol=2, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(True, alpha=0.3)
    figs["fig2b"] = _save(fig, out / "fig2b_open_loop.png")
    by_v = {r.voltage: r for r in runs}
    rows.append(ReproductionRow("2b", "terminal velocity at +24 V", "+12.2 mm/s",
                                f"{by_v[24.0].terminal * 1e3:+.2f} mm/s",
                                _ok(by_v[24.0].terminal, 12.2e-3)))
    rows.append(ReproductionRow("2b", "terminal velocity at -24 V", "-10.3 mm/s",
                                f"{by_v[-24.0].terminal * 1e3:+.2f} mm/s",
                                _ok(by_v[-24.0].terminal, -10.3e-3)))
    moving = [r for r in runs if abs(r.terminal) > BAND]
    st = [r.settle for r in moving]
    rows.append(ReproductionRow("2b / 4.1", "open-loop settling (2 %), runs beyond the band",
                                "0.05-0.15 s",
                                f"{min(st):.3f}-{max(st):.3f} s" if st else "no run moves",
                                mark(inside(st, 0.05, 0.15)),
                                f"{len(moving)} of 12 runs leave the +-2.5 mm/s band"))
    low = [by_v[V] for V in LOW_VOLTAGES if V in by_v]
    rows.append(ReproductionRow("2b", "low-voltage runs (+-2.4, +-4.8 V)", "barely move",
                                ", ".join(f"{r.voltage:+.1f} V: {r.terminal * 1e3:+.2f} mm/s"
                                          for r in low),
                                mark(barely_move([r.terminal for r in low], LOW_SPEED)),
                                f"below {LOW_SPEED * 1e3:g} mm/s (under 10 % of the 24 V "
                                "speed); runs inside the band creep, their settling is not "
                                "meaningful"))
    t70 = [r.t70 for r in moving]
    rows.append(ReproductionRow("2b", "70 % rise marks", "(triangles, no numbers)",
                                f"{min(t70):.3f}-{max(t70):.3f} s", "-"))

    # ---- Fig. 2a: the identification procedure on twin logs (stick-slip, counts + jitter)
    logs = identification_logs(p)
    bar.update(1)
    fid = identify_friction(logs, Drive.from_params(p))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    fid.plot(ax)
    ax.set_title("Fig. 2a: friction identified from twin runs (Eq. 5)")
    figs["fig2a"] = _save(fig, out / "fig2a_friction.png")
    band_edges = (fid.positive.band_edge, fid.negative.band_edge)
    slopes = (fid.positive.viscous, fid.negative.viscous)
    flat_ok = band_edges_ok(band_edges, BAND, 0.2)
    asym = asymmetric_slopes(slopes, 0.05)
    rows.append(ReproductionRow(
        "2a", "static band edges (viscous line meets the breakaway level)", "+-2.5 mm/s",
        f"+{band_edges[0] * 1e3:.2f} / -{band_edges[1] * 1e3:.2f} mm/s", mark(flat_ok),
        "within 20 % of 2.5 mm/s (read off a figure)"))
    rows.append(ReproductionRow(
        "2a", "viscous slopes beyond the band (at the screw)", "linear, asymmetric",
        f"+ {slopes[0]:.4g} / - {slopes[1]:.4g} N*m*s/m", mark(asym),
        f"ratio - / + = {slopes[1] / slopes[0]:.2f}; identified at the carriage b = "
        f"{fid.carriage_forces(p.screw_ratio, p.xi)['b_pos']:.3g} / "
        f"{fid.carriage_forces(p.screw_ratio, p.xi)['b_neg']:.3g} N*s/m vs set "
        f"{p.b_pos:.3g} / {p.b_neg:.3g}"))

    # ---- Fig. 3: closed-loop 1 mm step, K = 1e5 V/m (or step_gain), P only
    stp = step_response(stage, p, step=1e-3, kp=step_gain, duration=0.6)
    bar.update(1)
    m = step_metrics(stp.t, stp.x, stp.v, stp.u, 1e-3, v_supply=p.V_supply)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5))
    a1.plot(stp.t, stp.u, label="applied voltage")
    a1.axhline(p.V_supply, color="0.5", ls=":", lw=0.8, label="supply (saturation)")
    a1.set_ylabel("voltage [V]")
    a1.legend(fontsize=7, loc="upper right")
    a2.plot(stp.t, stp.x * 1e3, label="position")
    a2.plot(stp.t, stp.r * 1e3, "--", color="k", label="reference (1 mm step)")
    a2b = a2.twinx()
    a2b.plot(stp.t, stp.v * 1e3, color="C2", lw=0.8, label="velocity")
    a2b.set_ylabel("velocity [mm/s]", color="C2")
    h1, l1 = a2.get_legend_handles_labels()
    h2, l2 = a2b.get_legend_handles_labels()
    a2.legend(h1 + h2, l1 + l2, fontsize=7, loc="lower right")
    a2.set_ylabel("position [mm]")
    a2.set_xlabel("time [s]")
    a1.set_title(f"Fig. 3: 1 mm step, K = {step_gain * 1e-6:.3g} V/um, saturating at "
                 f"{p.V_supply:g} V")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    figs["fig3"] = _save(fig, out / "fig3_step.png")
    rows += [
        ReproductionRow("3", "peak velocity", "11 mm/s", f"{m.peak_velocity * 1e3:.2f} mm/s",
                        _ok(m.peak_velocity, 11e-3)),
        ReproductionRow("3", "overshoot", "16.25 %", f"{m.overshoot * 100:.2f} %",
                        _ok(m.overshoot, 0.1625)),
        ReproductionRow("3", "settling time (2 %)", "0.24 s", f"{m.settling:.3f} s",
                        _ok(m.settling, 0.24)),
        ReproductionRow("3", "steady-state error", "near zero",
                        f"{m.steady_state_error * 1e6:.2f} um",
                        mark(inside([abs(m.steady_state_error)], 0.0, 1e-5)),
                        "< 1 % of the step"),
        ReproductionRow("3", "leaves saturation", "about 0.08 s", f"{m.leaves_saturation:.3f} s",
                        _ok(m.leaves_saturation, 0.08)),
    ]

    # ---- Fig. 4: sine sweep 0.5 -> 2 Hz over 25 s, stiff PD
    ref = _sweep_reference(SINE_AMPLITUDE, T=sweep_duration)
    sw = run_closed_loop(stage, _on_ticks(ref, sweep_duration), sweep_duration,
                         _pd(p, STEP_GAIN, stiff_kd), params=p)
    bar.update(n_sweep)
    err = sw.error
    fig, (a1, a2, a3) = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    a1.plot(sw.t, sw.reference * 1e3, lw=0.8, label="reference")
    a1.plot(sw.t, sw.position * 1e3, lw=0.8, label="twin")
    a1.set_ylabel("position [mm]")
    a2.plot(sw.t, err * 1e3, lw=0.6)
    a2.set_ylabel("error [mm]")
    a3.plot(sw.t, sw.voltage, lw=0.6)
    a3.set_ylabel("voltage [V]")
    a3.set_xlabel("time [s]")
    zone_rows = []
    edges = np.linspace(0, sweep_duration, 4)
    for zi, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        sel = (sw.t >= lo) & (sw.t < hi)
        e_max = float(np.max(np.abs(err[sel])))
        u_max = float(np.max(np.abs(sw.voltage[sel])))
        zone_rows.append((e_max, u_max))
        for a in (a1, a2, a3):
            a.axvline(hi, color="0.5", ls=":", lw=0.8)
        a2.text(0.5 * (lo + hi), 0.92, f"zone {['I', 'II', 'III'][zi]}", ha="center",
                va="top", transform=a2.get_xaxis_transform(), fontsize=9,
                bbox={"facecolor": "white", "edgecolor": "0.7", "pad": 2})
    a1.set_ylim(-1.6 * SINE_AMPLITUDE * 1e3, 1.6 * SINE_AMPLITUDE * 1e3)
    a1.legend(fontsize=7, loc="lower left", ncol=2)
    a1.set_title(f"Fig. 4: sine sweep 0.5 -> 2 Hz, {SINE_AMPLITUDE * 1e3:g} mm, stiff PD")
    figs["fig4"] = _save(fig, out / "fig4_sweep.png")
    zones_ok = zones_grow([z[0] for z in zone_rows], [z[1] for z in zone_rows])
    for zi, (e_max, u_max) in enumerate(zone_rows):
        rows.append(ReproductionRow("4", f"zone {['I', 'II', 'III'][zi]} max error / effort",
                                    ["tracks; fluctuation at reversals", "error grows",
                                     "error and effort grow"][zi],
                                    f"{e_max * 1e3:.3f} mm / {u_max:.1f} V",
                                    mark(zones_ok),
                                    "qualitative: no numbers in the paper"))

    # ---- Fig. 5a: 1 Hz tracking, soft vs stiff
    ref1 = lambda t: SINE_AMPLITUDE * np.sin(2 * np.pi * t)  # noqa: E731
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    res5 = {}
    err5: dict[str, float] = {}
    for label, s in (("stiff", 1.0), ("soft", SOFT_SCALE)):
        run = run_closed_loop(stage, _on_ticks(ref1, 3.0), 3.0,
                              _pd(p, STEP_GAIN * s, stiff_kd * s), params=p)
        e = run.error
        res5[label] = run
        bar.update(1)
        a1.plot(run.t, e * 1e3, lw=0.8, label=f"{label}: Kp={STEP_GAIN * s:.0e} V/m")
        a2.plot(run.t, run.voltage, lw=0.8, label=label)
        sel = run.t > 1.0
        err5[label] = float(np.max(np.abs(e[sel])))
        rows.append(ReproductionRow("5a", f"{label} 1 Hz: max error / max effort",
                                    "stiff: small error, fluctuation; soft: larger error",
                                    f"{err5[label] * 1e3:.3f} mm / "
                                    f"{np.max(np.abs(run.voltage[sel])):.1f} V",
                                    mark(soft_stiff_tradeoff(err5.get("stiff", math.nan),
                                                             err5[label]))
                                    if label == "soft" else "-",
                                    "qualitative; the soft row checks soft error > stiff error"))
    a1.set_ylabel("tracking error [mm]")
    a2.set_ylabel("voltage [V]")
    a2.set_xlabel("time [s]")
    a1.legend(fontsize=7)
    a1.set_title("Fig. 5a: 1 Hz sine, soft vs stiff")
    figs["fig5a"] = _save(fig, out / "fig5_soft_stiff.png")

    # ---- Fig. 5b: dominant closed-loop roots vs stiffness (linearize)
    scales = np.geomspace(0.01, 3.0, n_scales)
    dom = []
    for s in scales:
        _, disc = closed_loop_roots(stage, p, STEP_GAIN * s, stiff_kd * s)
        dom.append(_dominant(disc))
        bar.update(1)
    dom_a = np.array(dom)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    sc = ax.scatter(dom_a.real.ravel(), dom_a.imag.ravel(),
                    c=np.repeat(np.log10(scales), dom_a.shape[1]), cmap="viridis", s=14)
    fig.colorbar(sc, ax=ax, label="log10(stiffness scale)  (1 = stiff)")
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s [1/s]")
    ax.set_title("Fig. 5b: dominant closed-loop roots (discrete PD, 1-sample delay)")
    ax.grid(True, alpha=0.3)
    figs["fig5b"] = _save(fig, out / "fig5b_roots.png")
    soft_complex = bool(np.any(np.abs(dom_a[(scales > 0.2) & (scales < 0.8)].imag) > 1e-3))
    k1 = int(np.argmin(np.abs(scales - 1.0)))
    k05 = int(np.argmin(np.abs(scales - 0.5)))
    rows.append(ReproductionRow("5b", "dominant roots vs stiffness",
                                "real (stiff) -> move right -> complex pair (too soft)",
                                f"stiff: {_fmt(dom_a[k1])}; x0.5 (soft): {_fmt(dom_a[k05])}",
                                mark(roots_trend(dom_a[k1], dom_a[k05], soft_complex))))
    bar.close()
    rep = ReproductionReport(tuple(rows), figs, out)
    (out / "report.md").write_text(_report_text(rep, p, step_gain, stiff_kd, bridge.value))
    return rep


def _fmt(roots: Sequence[complex]) -> str:
    return ", ".join(f"{r.real:.1f}{r.imag:+.1f}j" if abs(r.imag) > 1e-6 else f"{r.real:.1f}"
                     for r in roots)


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def _report_text(rep: ReproductionReport, p: Any, step_gain: float = STEP_GAIN,
                 stiff_kd: float = KD_STIFF, bridge: str = "averaged") -> str:
    return "\n".join([
        "# Reproduction of the paper with the twin", "",
        f"Parameter set: `{p.name}` (R = {p.R:.4g} Ohm, Kb = {p.Kb:.4g} V*s/rad, "
        f"Ka = {p.Ka:.4g} N*m/A, "
        f"b = {p.b_pos:.4g} / {p.b_neg:.4g} N*s/m).", "",
        ("Choices: K = 0.1 read as 0.1 V/um = 1e5 V/m (a 1 mm step then saturates at 24 V "
         "as described)" if step_gain == STEP_GAIN else
         f"Choices: Fig. 3 gain K = {step_gain:.6g} V/m (fitted with the set)")
        + f"; H-bridge {bridge}; Fig. 3 P only; stiff PD "
        f"Kp = 1e5 V/m, Kd = {stiff_kd:g} V*s/m, soft = {SOFT_SCALE:g} x stiff; sine amplitude "
        f"{SINE_AMPLITUDE * 1e3:g} mm; settling band 2 %; control 1 kHz with one sample of "
        "delay and encoder counts (500 PPR x4).", "",
        rep.markdown(), "",
        "Figures: " + ", ".join(f"[{k}]({v.name})" for k, v in rep.figures.items()), ""])
