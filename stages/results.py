"""The one result of a closed-loop run of the stage, its step metrics and its plot.

:func:`stages.sim.run_closed_loop` returns a :class:`ClosedLoopResult`: one row per control
tick, with the reference, the true and the measured position, the velocity, the commanded and
the applied voltage, the current, the wall's contact force, the controller mode and the
supervisor's events. :func:`step_metrics` (also :meth:`ClosedLoopResult.step_metrics`) gives
the step-response figures of Fig. 3 with the overshoot as a fraction (0.1625 = 16.25 %).

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 1001)
>>> x = 1e-3 * (1 - np.exp(-t / 0.05))          # a first-order step: no overshoot
>>> m = step_metrics(t, x, np.gradient(x, t), np.zeros_like(t), 1e-3)
>>> round(m.overshoot, 6), round(m.settling, 3)   # 2 % band: 0.05 * ln(50) = 0.196 s
(-0.0, 0.196)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import StageSignalError
from .supervisor.base import Mode, SupervisorEvent

__all__ = ["StepMetrics", "step_metrics", "ClosedLoopResult"]


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of a position step response (Fig. 3).

    Attributes
    ----------
    step : float
        Step size [m].
    peak_velocity : float
        Largest carriage velocity in the step's direction [m/s] (signed as the step).
    overshoot : float
        ``(max x - step) / step`` [-] (a fraction: 0.1625 is 16.25 %; negative when the
        response stays below the step, which keeps it a smooth objective for fits).
    settling : float
        Time after which ``|x - step|`` stays within ``band * |step|`` [s] (NaN if it never
        settles within the record).
    steady_state_error : float
        ``step - x`` averaged over the last 10 samples [m].
    leaves_saturation : float
        First time the voltage drops below the supply after saturating [s] (NaN if never).
    band : float
        The settling band [-].
    """

    step: float
    peak_velocity: float
    overshoot: float
    settling: float
    steady_state_error: float
    leaves_saturation: float
    band: float = 0.02


def step_metrics(t: Any, x: Any, v: Any, u: Any, step: float, *, band: float = 0.02,
                 v_supply: float = 24.0) -> StepMetrics:
    """Peak velocity, overshoot, settling time, steady-state error of a step response.

    Parameters
    ----------
    t, x, v, u : array_like
        Time [s], position [m], velocity [m/s], applied voltage [V].
    step : float
        Reference step [m] (applied at ``t[0]``; non-zero).
    band : float
        Settling band as a fraction of the step [-].
    v_supply : float
        Saturation level [V].

    Returns
    -------
    StepMetrics
    """
    if not (math.isfinite(step) and step != 0):
        raise StageSignalError(f"step_metrics: step must be a non-zero number [m], got {step!r}")
    t, x, v, u = (np.asarray(a, dtype=float) for a in (t, x, v, u))
    e = np.abs(x - step)
    out = np.flatnonzero(e > band * abs(step))
    settle = math.nan if out.size and out[-1] == t.size - 1 else (
        float(t[out[-1] + 1] - t[0]) if out.size else 0.0)
    sat = np.abs(u) >= v_supply * (1 - 1e-9)
    k = np.flatnonzero(sat)
    leave = math.nan
    if k.size:
        after = np.flatnonzero(~sat[k[0]:])
        leave = float(t[k[0] + after[0]] - t[0]) if after.size else math.nan
    sgn = 1.0 if step >= 0 else -1.0
    over = float((np.max(sgn * x) - abs(step)) / abs(step))
    return StepMetrics(step, float(np.max(sgn * v)) * sgn, over, settle,
                       float(step - np.mean(x[-10:])), leave, band)


@dataclass(frozen=True)
class ClosedLoopResult:
    """Sampled trajectories of a closed-loop run (one row per control tick ``t_k = k dt``).

    Attributes
    ----------
    t : ndarray
        Tick times [s].
    reference : ndarray
        Reference position [m].
    position : ndarray
        True carriage position [m] at the tick.
    counts : ndarray of int64
        Encoder counts the controller read at the tick (after encoder faults) [counts].
    voltage : ndarray
        Voltage commanded by the controller at the tick [V] (after its saturation and delay),
        held over ``[t_k, t_k + dt)``.
    applied : ndarray
        Voltage the H-bridge applied over ``[t_k, t_k + dt)`` [V] (after supply sag, bridge
        faults and the bridge's saturation at the supply).
    current : ndarray
        Motor current [A] at the tick.
    velocity : ndarray
        Carriage velocity [m/s] at the tick.
    contact_force : ndarray
        Push of the wall on the carriage [N], positive away from the wall whichever its side
        (0 without a wall or off it; briefly negative when the contact's damper pulls on a
        carriage leaving the wall).
    mode : ndarray of str
        Controller mode at the tick (``"stiff"``, ``"soft"``, ``"stop"``) [-].
    events : tuple of SupervisorEvent
        The supervisor's events, in time order.
    load : ndarray
        External load force [N] over the tick (obstruction, ``load=`` and faults).
    driver_fault : ndarray of bool
        The driver's fault pin at the tick [-].
    """

    t: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    counts: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    velocity: np.ndarray
    applied: np.ndarray = field(default=None)  # type: ignore[arg-type]
    contact_force: np.ndarray = field(default=None)  # type: ignore[arg-type]
    mode: np.ndarray = field(default=None)  # type: ignore[arg-type]
    events: tuple[SupervisorEvent, ...] = ()
    load: np.ndarray = field(default=None)  # type: ignore[arg-type]
    driver_fault: np.ndarray = field(default=None)  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        n = np.shape(self.t)
        for name, default in (("applied", None), ("contact_force", 0.0), ("load", 0.0)):
            if getattr(self, name) is None:
                value = self.voltage.copy() if default is None else np.full(n, default)
                object.__setattr__(self, name, value)
        if self.mode is None:
            object.__setattr__(self, "mode", np.full(n, Mode.STIFF.value))
        if self.driver_fault is None:
            object.__setattr__(self, "driver_fault", np.zeros(n, dtype=bool))

    @property
    def dt(self) -> float:
        """The tick [s]."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else math.nan

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``reference - position`` [m]."""
        return self.reference - self.position

    def step_metrics(self, target: float, band: float = 0.02) -> StepMetrics:
        """:func:`step_metrics` of this run for a step to ``target`` [m] (at ``t[0]``),
        saturation taken at the largest applied voltage."""
        if target == 0:
            raise StageSignalError("step_metrics: target must be non-zero [m]")
        vs = float(np.max(np.abs(self.applied))) if self.applied.size else 24.0
        return step_metrics(self.t, self.position, self.velocity, self.applied, target,
                            band=band, v_supply=vs if vs > 0 else 24.0)

    def time_in_mode(self, mode: Mode | str) -> float:
        """Time spent in ``mode`` [s]."""
        value = mode.value if isinstance(mode, Mode) else str(mode)
        return float(np.count_nonzero(self.mode == value)) * self.dt

    def plot(self, axes: Any = None) -> Any:
        """Position and reference [mm], error [mm], voltages [V], current [A] and contact
        force [N] against time; modes other than stiff shaded, supervisor events marked.

        Returns the array of axes (five rows, shared time axis).
        """
        import matplotlib.pyplot as plt
        if axes is None:
            _, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 9))
        t = self.t
        axes[0].plot(t, self.reference * 1e3, "--", label="reference")
        axes[0].plot(t, self.position * 1e3, label="position")
        axes[0].set_ylabel("x [mm]")
        axes[0].legend(loc="upper right", fontsize="small")
        axes[1].plot(t, self.error * 1e3)
        axes[1].set_ylabel("error [mm]")
        axes[2].plot(t, self.voltage, label="commanded")
        axes[2].plot(t, self.applied, "--", label="applied")
        axes[2].set_ylabel("V [V]")
        axes[2].legend(loc="upper right", fontsize="small")
        axes[3].plot(t, self.current)
        axes[3].set_ylabel("i [A]")
        axes[4].plot(t, self.contact_force)
        axes[4].set_ylabel("contact [N]")
        axes[4].set_xlabel("time [s]")
        colours = {Mode.SOFT.value: "tab:orange", Mode.STOP.value: "tab:red"}
        for value, colour in colours.items():
            on = np.asarray(self.mode == value, dtype=int)
            edges = np.flatnonzero(np.diff(np.concatenate(([0], on, [0]))))
            for a, b in zip(edges[::2], edges[1::2]):
                for ax in axes:
                    ax.axvspan(t[a], t[min(b, t.size - 1)], color=colour, alpha=0.15, lw=0,
                               label=None)
        for ev in self.events:
            for ax in axes:
                ax.axvline(ev.t, color="k", lw=0.6, ls=":")
            axes[0].annotate(ev.kind.value + (f" ({ev.fault.value})" if ev.fault else ""),
                             (ev.t, 1.0), xycoords=("data", "axes fraction"), fontsize=7,
                             rotation=90, va="top", ha="right")
        for a in axes:
            a.grid(True, alpha=0.3)
        return axes
