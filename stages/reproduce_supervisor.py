"""Reproduce the paper's Section 5 (Fig. 7, Fig. 8, Table 3) and beat it with the supervisor.

:func:`reproduce_supervisor` writes ``fig7_anomaly.png``, ``fig8_switching.png`` and
``report_supervisor.md`` and returns the table paper vs twin, the twin supervised by the
paper's scheme (:class:`~stages.supervisor.baseline.PaperBaseline`: its own closed loop,
compared at 50 Hz against an envelope) and by this project's detector
(:class:`~stages.supervisor.TwinSupervisor`: disturbance observer, CUSUM, isolation) side by
side. ``stage-twin reproduce`` prints it after the Figs. 2-5 table.

Choices the paper leaves open (stated in the report):

* reference ``x_r(t) = A (1 - cos(2 pi f t))`` (starts at rest), ``A = 0.34 mm``: with the stiff
  P controller ``K = 1e5 V/m`` (the paper's K = 0.1 V/um, ``Kd = 0``) the 0.5 Hz sine then lags
  by at most about 0.051 mm, the paper's stiff error. The carriage sticks at every reversal until
  the controller's voltage reaches the breakaway voltage, so the stiff error cannot be below
  ``V_break / K`` (0.031 mm for the calibrated set's 3.11 V backwards); the report states that
  floor;
* soft controller ``K = 16.77 V / 0.535 mm = 3.13e4 V/m``: the paper's soft peak voltage and
  soft error are one P law pressing against the obstruction;
* the obstruction is a rigid wall (``1e8 N/m``) placed at the carriage at 3.3 s (Fig. 8: to the
  end of the run; Fig. 7: 1 Hz, for one cycle), blocking the motion it meets;
* the paper's threshold scheme: the envelope is 1.5 times the largest nominal difference plus a
  0.02 mm floor (here the twin is the plant's own parameter set, so the floor decides);
* the detector is fitted with :func:`~stages.supervisor.fit_supervisor` on 30 s of nominal
  running of each sine (ARL0 1000 h).

Examples
--------
>>> round(K_SOFT)                  # the paper's soft law: 16.77 V at 0.535 mm
31346
>>> rep = SupervisorReport((SupervisorRow("8", "delay [s]", "0.095", "0.040", "0.008"),))
>>> rep.markdown().splitlines()[2]
'| 8 | delay [s] | 0.095 | 0.040 | 0.008 |  |'
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .control import PDController
from .obstruction import Wall
from .params import CALIBRATED, StageParams
from .supervisor import SupervisorLog, TwinSupervisor, fit_supervisor
from .supervisor.base import EventKind
from .supervisor.baseline import PaperBaseline, envelope_from_runs
from .supervisor.loop import SupervisedRun, run_supervised

__all__ = ["SupervisorRow", "SupervisorReport", "reproduce_supervisor", "table3_numbers",
           "stiff_error", "PAPER_TABLE3", "AMPLITUDE", "K_STIFF", "K_SOFT", "WALL_STIFFNESS",
           "BASELINE_FLOOR"]

AMPLITUDE = 0.34e-3            # [m]
K_STIFF = 1e5                  # [V/m]
K_SOFT = 16.77 / 0.535e-3      # [V/m]
WALL_STIFFNESS = 1e8           # [N/m]
BASELINE_FLOOR = 2e-5          # [m]
T_HIT = 3.3                    # [s]
#: the paper's Table 3: detection delay [s], stiff max error [m] and peak voltage [V], soft max
#: error [m] and peak voltage [V]
PAPER_TABLE3 = {"delay": 0.095, "e_stiff": 0.051e-3, "v_stiff": 24.0, "e_soft": 0.535e-3,
                "v_soft": 16.77}


@dataclass(frozen=True)
class SupervisorRow:
    """One compared number: the paper, the paper's scheme on the twin, this detector."""

    figure: str
    quantity: str
    paper: str
    baseline: str
    detector: str
    note: str = ""


@dataclass(frozen=True)
class SupervisorReport:
    """The rows and the figures written."""

    rows: tuple[SupervisorRow, ...]
    figures: dict[str, Path] = field(default_factory=dict)

    def markdown(self) -> str:
        """The table as markdown."""
        lines = ["| figure | quantity | paper | twin, paper's 50 Hz scheme | twin, this detector "
                 "| note |", "| --- | --- | --- | --- | --- | --- |"]
        lines += [f"| {r.figure} | {r.quantity} | {r.paper} | {r.baseline} | {r.detector} | "
                  f"{r.note} |" for r in self.rows]
        return "\n".join(lines)


def _ref(f: float) -> Callable[[float], float]:
    return lambda t: AMPLITUDE * (1.0 - math.cos(2 * math.pi * f * t))


def _first(run: SupervisedRun, kind: EventKind, after: float) -> float:
    return next((e.t for e in run.events if e.kind is kind and e.t >= after), math.nan)


def stiff_error(nominal: SupervisedRun, t_hit: float = T_HIT) -> float:
    """Table 3's stiff error: the largest ``|reference - position|`` [m] of the nominal run from
    1 s (after the start-up) to ``t_hit`` [s]."""
    dt = float(nominal.t[1] - nominal.t[0])
    return float(np.max(np.abs(nominal.error[int(round(1.0 / dt)):int(round(t_hit / dt))])))


def table3_numbers(run: SupervisedRun, t_hit: float = T_HIT) -> dict[str, float]:
    """Table 3's numbers of an obstructed, switched run (the wall appears at ``t_hit`` [s]).

    Returns
    -------
    dict
        ``delay`` (first detection after ``t_hit``) [s], ``switch`` (first mode switch after
        ``t_hit``) [s], ``v_stiff`` (peak ``|V|`` from ``t_hit`` to the switch) [V], ``e_soft``
        (largest ``|error|`` over the 1.5 s after the switch) [m], ``v_soft`` (peak ``|V|``
        over that time, from 5 ticks after the switch) [V], ``force`` (peak contact force until
        the switch) [N]; ``nan`` where there was no detection or switch.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0.0, 0.01, 1e-3)
    >>> run = SupervisedRun(t, t * 0, t * 0, t * 0, t * 0, t * 0, t * 0, ("stiff",) * 10, ())
    >>> table3_numbers(run, 0.005)["delay"]
    nan
    """
    dt = float(run.t[1] - run.t[0])
    k_hit = int(round(t_hit / dt))
    t_sw = _first(run, EventKind.SWITCH, t_hit)
    k_sw = int(round(t_sw / dt)) if math.isfinite(t_sw) else run.t.size - 1
    k_end = k_sw + int(round(1.5 / dt))

    def peak(a: np.ndarray) -> float:
        return float(np.max(np.abs(a))) if a.size else math.nan

    return {"delay": _first(run, EventKind.DETECTION, t_hit) - t_hit,
            "switch": t_sw - t_hit,
            "v_stiff": peak(run.voltage[k_hit:k_sw + 1]),
            "e_soft": peak(run.error[k_sw:k_end]),
            "v_soft": peak(run.voltage[k_sw + 5:k_end]),
            "force": peak(run.contact[k_hit:k_sw + 1])}


def _detectors(p: StageParams, f: float, stiff: PDController, soft: PDController
               ) -> tuple[Any, Any, SupervisedRun]:
    nom = run_supervised(p, _ref(f), 30.0, stiff=stiff, soft=soft)
    cfg = fit_supervisor([SupervisorLog(nom.t, nom.voltage, nom.counts, nom.reference,
                                        name=f"nominal {f:g} Hz")], params=p)
    env = envelope_from_runs([np.zeros(nom.t.size)], nom.t, period=1.0 / f,
                             floor=BASELINE_FLOOR)
    return PaperBaseline(p, stiff, _ref(f), env, 1.0 / f), TwinSupervisor(cfg), nom


def reproduce_supervisor(outdir: str | Path = "out/reproduce", params: StageParams = CALIBRATED,
                         *, figures: bool = True) -> SupervisorReport:
    """Fig. 7, Fig. 8 and Table 3 with the paper's scheme and with the detector.

    Parameters
    ----------
    outdir : path-like
        Folder for the figures and ``report_supervisor.md`` (created).
    params : StageParams
        The plant (and the twin).
    figures : bool
        Write the figures and the report.

    Returns
    -------
    SupervisorReport
    """
    stiff = PDController(kp=K_STIFF, v_max=params.V_supply)
    soft = PDController(kp=K_SOFT, v_max=params.V_supply)
    rows: list[SupervisorRow] = []
    # ---- Fig. 8 / Table 3: 0.5 Hz, wall at 3.3 s, switching
    base8, det8, nom8 = _detectors(params, 0.5, stiff, soft)
    k_hit = int(round(T_HIT / stiff.dt))
    wall8 = Wall(position=float(nom8.position[k_hit]),
                 side=1 if nom8.position[k_hit + 1] > nom8.position[k_hit] else -1,
                 stiffness=WALL_STIFFNESS, t_on=T_HIT)
    runs8 = {name: run_supervised(params, _ref(0.5), 6.0, stiff=stiff, soft=soft,
                                  supervisor=sup, wall=wall8)
             for name, sup in (("baseline", base8), ("detector", det8))}
    e_stiff = stiff_error(nom8, T_HIT)
    res = {name: table3_numbers(run, T_HIT) for name, run in runs8.items()}
    b, d = res["baseline"], res["detector"]
    rows += [
        SupervisorRow("8 / Table 3", "detection delay [s]", "0.095", f"{b['delay']:.3f}",
                      f"{d['delay']:.3f}", "obstruction at 3.3 s"),
        SupervisorRow("8 / Table 3", "stiff: max error before the obstruction [mm]", "0.051",
                      f"{e_stiff * 1e3:.3f}", f"{e_stiff * 1e3:.3f}",
                      f"K = 1e5 V/m, A = {AMPLITUDE * 1e3:g} mm; breakaway floor "
                      f"{params.breakaway_voltage(-1) / K_STIFF * 1e3:.3f} mm"),
        SupervisorRow("8 / Table 3", "stiff: peak voltage until the switch [V]", "24",
                      f"{b['v_stiff']:.2f}", f"{d['v_stiff']:.2f}",
                      f"switch after {b['switch']:.3f} s / {d['switch']:.3f} s"),
        SupervisorRow("8 / Table 3", "soft: max error [mm]", "0.535", f"{b['e_soft'] * 1e3:.3f}",
                      f"{d['e_soft'] * 1e3:.3f}", "K_soft = 3.13e4 V/m, 1.5 s after the switch"),
        SupervisorRow("8 / Table 3", "soft: peak voltage [V] (of 24 V)", "16.77 (69.86 %)",
                      f"{b['v_soft']:.2f} ({b['v_soft'] / 24 * 100:.2f} %)",
                      f"{d['v_soft']:.2f} ({d['v_soft'] / 24 * 100:.2f} %)"),
        SupervisorRow("8", "peak contact force until the switch [N]", "-", f"{b['force']:.0f}",
                      f"{d['force']:.0f}", "wall 1e8 N/m"),
        SupervisorRow("8", "isolated class", "-", "(none: threshold only)",
                      next((e.fault.value for e in runs8["detector"].events
                            if e.kind is EventKind.ISOLATION and e.fault), "-"))]
    # ---- Fig. 7: 1 Hz, wall for one cycle, monitor mode
    base7, det7, nom7 = _detectors(params, 1.0, stiff, soft)
    t7 = 2.3
    k7 = int(round(t7 / stiff.dt))
    wall7 = Wall(position=float(nom7.position[k7]),
                 side=1 if nom7.position[k7 + 1] > nom7.position[k7] else -1,
                 stiffness=WALL_STIFFNESS, t_on=t7, t_off=t7 + 1.0)
    runs7 = {name: run_supervised(params, _ref(1.0), 5.0, stiff=stiff, soft=soft,
                                  supervisor=sup, wall=wall7, monitor=True)
             for name, sup in (("baseline", base7), ("detector", det7))}
    e7 = float(np.max(np.abs(runs7["detector"].error[k7:k7 + 1000])))
    rows += [
        SupervisorRow("7", "detection delay [s] (monitor)", "(visible)",
                      f"{_first(runs7['baseline'], EventKind.DETECTION, t7) - t7:.3f}",
                      f"{_first(runs7['detector'], EventKind.DETECTION, t7) - t7:.3f}",
                      "1 Hz, wall for one cycle"),
        SupervisorRow("7", "max error while obstructed [mm]", "(visible)", f"{e7 * 1e3:.3f}",
                      f"{e7 * 1e3:.3f}", "stiff throughout (monitor)"),
        SupervisorRow("7", "back to normal (cleared) after the hit [s]", "back to normal",
                      f"{_first(runs7['baseline'], EventKind.CLEAR, t7) - t7:.3f}",
                      f"{_first(runs7['detector'], EventKind.CLEAR, t7) - t7:.3f}",
                      "the carriage leaves the wall within the cycle; hysteresis"),
        SupervisorRow("7", "isolated class", "-", "(none: threshold only)",
                      next((e.fault.value for e in runs7["detector"].events
                            if e.kind is EventKind.ISOLATION and e.fault), "-"))]
    rep = SupervisorReport(tuple(rows))
    if figures:
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        figs = {"fig7": _plot(runs7, wall7, out / "fig7_anomaly.png", "Fig. 7: 1 Hz, obstruction "
                              "for one cycle (monitor)"),
                "fig8": _plot(runs8, wall8, out / "fig8_switching.png", "Fig. 8: 0.5 Hz, "
                              "obstruction at 3.3 s, stiff -> soft")}
        rep = SupervisorReport(tuple(rows), figs)
        (out / "report_supervisor.md").write_text(
            "# Fig. 7, Fig. 8 and Table 3: paper vs twin\n\n" + (__doc__ or "").split(
                "Choices the paper leaves open (stated in the report):")[1].split("Examples")[0]
            + "\n" + rep.markdown() + "\n")
    return rep


def _plot(runs: dict[str, SupervisedRun], wall: Wall, path: Path, title: str) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for name, run in runs.items():
        lab = "paper's 50 Hz scheme" if name == "baseline" else "this detector"
        ax[0].plot(run.t, run.position * 1e3, label=f"position ({lab})")
        ax[1].plot(run.t, run.error * 1e3, label=lab)
        ax[2].plot(run.t, run.voltage, label=lab)
        td = _first(run, EventKind.DETECTION, wall.t_on)
        for a in ax:
            if math.isfinite(td):
                a.axvline(td, ls=":", color="C0" if name == "baseline" else "C1")
    ax[0].plot(runs["detector"].t, runs["detector"].reference * 1e3, "k--", lw=0.8,
               label="reference")
    for a in ax:
        a.axvline(wall.t_on, color="r", lw=0.8)
        a.grid(True, alpha=0.3)
    ax[0].set_ylabel("x [mm]")
    ax[1].set_ylabel("error [mm]")
    ax[2].set_ylabel("voltage [V]")
    ax[2].set_xlabel("time [s]  (red: obstruction; dotted: detections)")
    ax[0].legend(fontsize=7)
    ax[1].legend(fontsize=7)
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path
