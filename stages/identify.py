"""Friction identification from constant-voltage runs (Section 3.2 of the paper).

The procedure, as the paper describes it:

1. apply a constant voltage ``V`` to the motor (several levels, both directions; low levels for
   the breakaway, or a slow ramp) and log the motor encoder at 1 kHz;
2. convert counts to carriage position and fit a smoothing spline to it
   (:func:`scipy.interpolate.make_smoothing_spline`, smoothing chosen by generalised
   cross-validation); its derivative is the velocity;
3. compute the torque at the screw with Eq. (5), ``T = Ka Kg (V - Kb Kg dtheta/dt) / R``
   (current assumed constant, so the inductance drops out);
4. at the end of each run the carriage moves steadily, so the friction torque equals ``T``: fit,
   per direction, a straight line ``|T| = Tc + b |v|`` through the terminal points above the
   static band (the viscous slope and Coulomb level), and take the static (breakaway) torque
   from the runs that move but settle inside the band (in a flat band, Fig. 2a, the friction
   there *is* the breakaway level, measured at steady state), else from a slow ramp (its last
   sample at rest: a few per cent late, by the carriage's response time), else from the bracket
   between the runs that stayed at rest and the ones that moved. The band edge
   ``(Ts - Tc) / b`` magnifies an error of the breakaway level by ``Ts / (Ts - Tc)`` (about 5x
   for this stage), so the ramp's few per cent would move it by about 25 %.

Torques are at the screw [N*m] (what Eq. (5) gives: the gear output), velocities at the carriage
[m/s]; plots use mm/s like Fig. 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .errors import StageError
from .logs import StageLog
from .response import rise_and_settling, smooth_velocity

__all__ = ["IdentificationError", "Drive", "RunAnalysis", "DirectionFriction",
           "FrictionIdentification", "smooth_velocity", "analyse_run", "identify_friction",
           "rise_and_settling"]


class IdentificationError(StageError, ValueError):
    """The logs cannot be identified from (too few runs, no motion, wrong drive constants)."""


@dataclass(frozen=True)
class Drive:
    """The drive constants Eq. (5) needs, and the encoder-to-carriage kinematics.

    Parameters
    ----------
    Ka : float
        Motor torque constant [N*m/A].
    Kb : float
        Motor back-EMF constant [V*s/rad].
    Kg : float
        Gear ratio (motor turns per screw turn) [-].
    R : float
        Armature resistance (motor + driver) [Ohm].
    lead : float
        Screw lead, carriage travel per screw turn [m].
    counts_per_rev : int
        Encoder counts per *motor* revolution (500 PPR x 4 = 2000) [-].
    eta_g : float
        Driving efficiency of the gear [-] (Eq. (5) then gives ``eta_g Ka Kg i``); default 1.
    """

    Ka: float
    Kb: float
    Kg: float
    R: float
    lead: float
    counts_per_rev: int = 2000
    eta_g: float = 1.0

    def __post_init__(self) -> None:
        for n in ("Ka", "Kb", "Kg", "R", "lead", "counts_per_rev", "eta_g"):
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise IdentificationError(f"Drive: {n} must be a positive number, got {v!r}")

    @classmethod
    def from_params(cls, params: Any, counts_per_rev: int = 2000) -> "Drive":
        """The drive of a :class:`~stages.params.StageParams` (its Ka, Kb, Kg, R and lead)."""
        return cls(float(params.Ka), float(params.Kb), float(params.Kg), float(params.R),
                   float(params.lead), counts_per_rev, float(getattr(params, "eta_g", 1.0)))

    @property
    def metres_per_count(self) -> float:
        """Carriage travel per encoder count [m]."""
        return self.lead / (self.counts_per_rev * self.Kg)

    @property
    def screw_rad_per_metre(self) -> float:
        """Screw angle per carriage travel, ``2 pi / lead`` [rad/m]."""
        return 2.0 * math.pi / self.lead

    def torque(self, voltage: Any, velocity: Any) -> np.ndarray:
        """Eq. (5): torque at the screw [N*m] from voltage [V] and carriage velocity [m/s]."""
        w_screw = np.asarray(velocity, dtype=float) * self.screw_rad_per_metre
        return self.eta_g * self.Ka * self.Kg * (np.asarray(voltage, dtype=float)
                                    - self.Kb * self.Kg * w_screw) / self.R


@dataclass(frozen=True)
class RunAnalysis:
    """One analysed run.

    Attributes
    ----------
    name : str
    voltage : float
        Mean applied voltage [V] (for a ramp: the voltage at breakaway).
    kind : str
        ``"moving"`` (reached a steady velocity), ``"stationary"`` (stayed within the encoder
        noise) or ``"ramp"`` (voltage swept to find breakaway).
    terminal_velocity : float
        Mean velocity over the steady part [m/s] (0 if stationary).
    terminal_torque : float
        Mean Eq. (5) torque over the steady part [N*m].
    breakaway_torque : float
        For a ramp: the torque when motion started [N*m]; NaN otherwise.
    t_rise : float
        Time to 70 % of the terminal velocity [s].
    t_settle : float
        Settling time into 2 % of the terminal velocity [s].
    t, x, v, torque : ndarray
        Samples: time [s], smoothed position [m], velocity [m/s], Eq. (5) torque [N*m].
    """

    name: str
    voltage: float
    kind: str
    terminal_velocity: float
    terminal_torque: float
    breakaway_torque: float
    t_rise: float
    t_settle: float
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    torque: np.ndarray = field(repr=False)


def _segment(log: StageLog, move_counts: int) -> tuple[int, str]:
    """Start of the constant-voltage part of a run and its kind (``"constant"`` / ``"ramp"``).

    A run may hold any lead-in (typically 0 V at rest) before its voltage step; the constant
    part is the final stretch within ``max(2 %, 0.05 V)`` of the final level. A run whose final
    level holds for less than a third of it is a ramp if its voltage sweeps monotonically,
    otherwise an error naming the run.
    """
    V = np.asarray(log.voltage, dtype=float)
    n = V.size
    v_end = float(np.median(V[-max(3, n // 20):]))
    tol = max(0.02 * abs(v_end), 0.05)
    off = np.flatnonzero(np.abs(V - v_end) > tol)
    k0 = int(off[-1]) + 1 if off.size else 0
    if n - k0 >= max(n // 3, 20):
        lead = log.counts[:k0 + 1] - log.counts[0]
        if k0 > 0 and int(np.max(np.abs(lead))) > move_counts:
            raise IdentificationError(
                f"run {log.name!r}: the carriage moves during the lead-in before the step at "
                f"t = {log.t[k0]:.4g} s; start each constant-voltage run from rest")
        return k0, "constant"
    dV = np.diff(V)
    sgn = 1.0 if V[-1] >= V[0] else -1.0
    span = float(np.ptp(V))
    if span > 0.05 and np.all(sgn * dV >= -tol) and np.sum(np.abs(dV) > 1e-12) > n // 4:
        return 0, "ramp"
    levels = np.unique(np.round(V, 2))
    raise IdentificationError(
        f"run {log.name!r}: the voltage is not constant after its step (it takes "
        f"{levels.size} levels between {V.min():+.3g} and {V.max():+.3g} V; the final level "
        f"{v_end:+.3g} V holds for {n - k0} of {n} samples); a constant-voltage run holds one "
        "level after its lead-in: split the log into runs, or give a slow monotonic ramp")


def analyse_run(log: StageLog, drive: Drive, *, steady_fraction: float = 0.35,
                move_counts: int = 8, lam: float | None = None) -> RunAnalysis:
    """Analyse one constant-voltage (or ramp) run.

    Parameters
    ----------
    log : StageLog
        The run: at rest, any lead-in (e.g. 0 V), then one constant voltage (or a slow ramp).
        The lead-in is cut at the step: times are measured from the step.
    drive : Drive
        Motor, gear and encoder constants.
    steady_fraction : float
        Final fraction of the constant part averaged for the terminal velocity and torque [-].
    move_counts : int
        Counts of travel above which the carriage is taken to have moved (above the noise).
    lam : float, optional
        Spline smoothing parameter (default: see :func:`smooth_velocity`) [-].

    Raises
    ------
    IdentificationError
        The voltage is neither one level after a lead-in nor a monotonic ramp (the message
        names the run), or the carriage moves before the step.
    """
    if not 0 < steady_fraction < 1:
        raise IdentificationError("steady_fraction must be in (0, 1)")
    k0, kind = _segment(log, move_counts)
    tt = log.t[k0:] - log.t[k0]
    c = log.counts[k0:] - log.counts[k0]
    x = c * drive.metres_per_count
    V = log.voltage[k0:]
    moved = int(np.max(np.abs(c))) > move_counts
    if not moved:
        zero = np.zeros_like(tt)
        return RunAnalysis(log.name, float(np.mean(V)), "stationary", 0.0,
                           float(np.mean(drive.torque(V, 0.0))), math.nan, math.nan, math.nan,
                           tt, x, zero, drive.torque(V, zero))
    xs, v = smooth_velocity(tt, x, lam)
    T = drive.torque(V, v)
    if kind == "ramp":
        k_move = int(np.flatnonzero(np.abs(c) > move_counts)[0])
        still = np.flatnonzero(np.abs(c[:k_move]) <= 1)
        k1 = int(still[-1]) if still.size else 0
        t_break = float(tt[k1])
        return RunAnalysis(log.name, float(V[k1]), "ramp", math.nan, math.nan,
                           float(drive.torque(V[k1], 0.0)), math.nan, t_break, tt, xs, v, T)
    n0 = int(round((1 - steady_fraction) * tt.size))
    v_end = float(np.mean(v[n0:]))
    T_end = float(np.mean(T[n0:]))
    t_rise, t_settle = rise_and_settling(tt, v, v_end)
    return RunAnalysis(log.name, float(np.mean(V)), "moving", v_end, T_end, math.nan,
                       t_rise, t_settle, tt, xs, v, T)


@dataclass(frozen=True)
class DirectionFriction:
    """Friction for one direction of motion, as magnitudes at the screw.

    Attributes
    ----------
    static : float
        Breakaway (static) torque [N*m].
    coulomb : float
        Intercept of the viscous line at zero velocity [N*m].
    viscous : float
        Slope of the friction torque with carriage velocity [N*m*s/m].
    static_bracket : (float, float)
        Largest torque that did not move the carriage and smallest that did [N*m]
        (NaN where no such run).
    n_points : int
        Terminal points used for the viscous line.
    static_stderr, coulomb_stderr, viscous_stderr : float
        Standard errors [same units]; NaN where the data give none (then ``notes`` says why).
        For the static level from a bracket it is the bracket's half-width / sqrt(3) (a
        uniform distribution over the bracket).
    coulomb_viscous_correlation : float
        Correlation of the Coulomb intercept and the viscous slope estimates [-].
    notes : tuple of str
        What the data could not determine, and which experiment would.
    """

    static: float
    coulomb: float
    viscous: float
    static_bracket: tuple[float, float] = (math.nan, math.nan)
    n_points: int = 0
    static_stderr: float = math.nan
    coulomb_stderr: float = math.nan
    viscous_stderr: float = math.nan
    coulomb_viscous_correlation: float = math.nan
    notes: tuple[str, ...] = ()

    @property
    def band_edge(self) -> float:
        """Speed where the viscous line reaches the static level, ``(Ts - Tc) / b`` [m/s]
        (the edge of the flat static band of Fig. 2a); NaN if not determined."""
        if not (math.isfinite(self.static) and self.viscous > 0):
            return math.nan
        return (self.static - self.coulomb) / self.viscous

    def torque(self, speed: Any) -> np.ndarray:
        """Friction magnitude at carriage speed ``|v|`` [m/s] above the band [N*m]."""
        return self.coulomb + self.viscous * np.abs(np.asarray(speed, dtype=float))


@dataclass(frozen=True)
class FrictionIdentification:
    """The identified friction curve and the runs it came from.

    Attributes
    ----------
    positive, negative : DirectionFriction
        Magnitudes for motion in the positive and the negative direction.
    band : float
        Static band [m/s]: terminal points below it were not used for the viscous lines.
    runs : tuple of RunAnalysis
    drive : Drive
    """

    positive: DirectionFriction
    negative: DirectionFriction
    band: float
    runs: tuple[RunAnalysis, ...]
    drive: Drive

    def torque(self, v: Any) -> np.ndarray:
        """Friction torque opposing motion at carriage velocity ``v`` [m/s], signed [N*m].

        Inside the static band the curve is flat at the static level, as in Fig. 2a.
        """
        v = np.asarray(v, dtype=float)
        out = np.zeros_like(v)
        for d, sgn in ((self.positive, 1.0), (self.negative, -1.0)):
            sel = sgn * v > 0
            sp = np.abs(v[sel])
            edge = float(d.torque(self.band))
            flat = max(d.static, edge) if math.isfinite(d.static) else edge
            out[sel] = sgn * np.where(sp < self.band, flat, d.torque(sp))
        return out

    def carriage_forces(self, screw_ratio: float, efficiency: float) -> dict[str, float]:
        """The friction as forces at the carriage, in the roles of :class:`StageParams`.

        Eq. (5) gives the torque the gear delivers to the screw; driving a nut force ``F``
        through a screw of ratio ``p = lead / 2 pi`` [m/rad] and efficiency ``xi`` takes
        ``T = p F / xi``, so ``F = xi T / p`` (and a slope ``dT/dv`` becomes ``xi/p dT/dv``).

        Returns
        -------
        dict
            ``Fc_pos, Fs_pos, b_pos, Fc_neg, Fs_neg, b_neg`` [N, N, N*s/m].
        """
        k = efficiency / screw_ratio
        out: dict[str, float] = {}
        for tag, d in (("pos", self.positive), ("neg", self.negative)):
            out[f"Fc_{tag}"] = k * d.coulomb
            out[f"Fs_{tag}"] = k * d.static   # NaN when not determined (see notes)
            out[f"b_{tag}"] = k * d.viscous
        return out

    def carriage_stderr(self, screw_ratio: float, efficiency: float) -> dict[str, float]:
        """Standard errors of :meth:`carriage_forces` [N, N, N*s/m] (NaN: not available)."""
        k = efficiency / screw_ratio
        out: dict[str, float] = {}
        for tag, d in (("pos", self.positive), ("neg", self.negative)):
            out[f"Fc_{tag}"] = k * d.coulomb_stderr
            out[f"Fs_{tag}"] = k * d.static_stderr
            out[f"b_{tag}"] = k * d.viscous_stderr
        return out

    @property
    def notes(self) -> tuple[str, ...]:
        """What the data could not determine and which experiment would, both directions."""
        return self.positive.notes + self.negative.notes

    def identifiability(self, threshold: float = 0.9) -> tuple[str, ...]:
        """Concrete warnings: which identified values correlate strongly, and why."""
        out = []
        for label, tag, d in (("positive", "pos", self.positive),
                              ("negative", "neg", self.negative)):
            r = d.coulomb_viscous_correlation
            if math.isfinite(r) and abs(r) >= threshold:
                sp = sorted(abs(x.terminal_velocity) for x in self.runs if x.kind == "moving"
                            and (x.terminal_velocity > self.band if tag == "pos"
                                 else -x.terminal_velocity > self.band))
                out.append(f"{label} direction: Fc_{tag} and b_{tag} correlate (r = {r:+.3f}): "
                           f"the terminal points span {sp[0] * 1e3:.2f}-{sp[-1] * 1e3:.2f} mm/s, "
                           "far from v = 0; runs ending just beyond the band separate them")
        return tuple(out)

    def report(self, params: Any) -> str:
        """Markdown: the identified values at the carriage with standard errors, band edges,
        correlations, notes, and each run."""
        f = self.carriage_forces(params.screw_ratio, params.xi)
        e = self.carriage_stderr(params.screw_ratio, params.xi)
        lines = [self.table(), "", "At the carriage (screw ratio and efficiency of the "
                 "parameter set):", "", "| value | identified | std. error | unit |",
                 "| --- | --- | --- | --- |"]
        for k in ("Fs_pos", "Fc_pos", "b_pos", "Fs_neg", "Fc_neg", "b_neg"):
            unit = "N*s/m" if k.startswith("b") else "N"
            val = "not determined" if not math.isfinite(f[k]) else f"{f[k]:.4g}"
            se = "n/a" if not math.isfinite(e[k]) else f"{e[k]:.2g}"
            lines.append(f"| {k} | {val} | {se} | {unit} |")
        for label, d in (("positive", self.positive), ("negative", self.negative)):
            be = d.band_edge
            lines.append(f"\n{label} band edge (viscous line meets the breakaway level): "
                         + ("not determined" if not math.isfinite(be) else f"{be * 1e3:.2f} mm/s"))
        for w in self.identifiability() + self.notes:
            lines.append(f"\nnote: {w}")
        lines.append("\nruns:")
        for r in self.runs:
            lines.append(f"  {r.name}: {r.kind}, V = {r.voltage:+.2f} V, v_end = "
                         f"{r.terminal_velocity * 1e3:+.3f} mm/s, t70 = {r.t_rise:.3f} s, "
                         f"settle = {r.t_settle:.3f} s")
        return "\n".join(lines)

    def table(self) -> str:
        """Markdown table of the identified parameters."""
        def pm(v: float, se: float) -> str:
            if not math.isfinite(v):
                return "not determined"
            return f"{v:.4g}" + (f" +- {se:.2g}" if math.isfinite(se) else "")
        rows = ["| direction | static [N*m] | Coulomb [N*m] | viscous [N*m*s/m] | points |",
                "| --- | --- | --- | --- | --- |"]
        for name, d in (("positive", self.positive), ("negative", self.negative)):
            rows.append(f"| {name} | {pm(d.static, d.static_stderr)} | "
                        f"{pm(d.coulomb, d.coulomb_stderr)} | {pm(d.viscous, d.viscous_stderr)} "
                        f"| {d.n_points} |")
        return "\n".join(rows)

    def plot(self, ax: Any = None, *, samples: bool = True) -> Any:
        """Fig. 2a: friction torque against carriage velocity [mm/s]."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4))
        if samples:
            first = True
            for r in self.runs:
                if r.kind != "stationary":
                    ax.plot(r.v * 1e3, r.torque, ".", ms=1, color="0.75", zorder=1,
                            label="Eq. 5 along each run (accelerating)" if first else None)
                    first = False
        mov = [r for r in self.runs if r.kind == "moving"]
        ax.plot([r.terminal_velocity * 1e3 for r in mov], [r.terminal_torque for r in mov], "o",
                color="C0", label="terminal points (Eq. 5)", zorder=3)
        st = [r for r in self.runs if r.kind in ("stationary", "ramp")]
        if st:
            ax.plot([0.0] * len(st), [r.terminal_torque if r.kind == "stationary" else
                                      r.breakaway_torque for r in st], "x", color="C3",
                    label="runs at rest (torque held) / ramp breakaway", zorder=3)
        vmax = max([abs(r.terminal_velocity) for r in mov] + [3 * self.band])
        vv = np.linspace(-1.05 * vmax, 1.05 * vmax, 801)
        vv = vv[vv != 0]
        ax.plot(vv[vv > 0] * 1e3, self.torque(vv[vv > 0]), "-", color="C1",
                label="identified friction", zorder=2)
        ax.plot(vv[vv < 0] * 1e3, self.torque(vv[vv < 0]), "-", color="C1", zorder=2)
        for s in (-1, 1):
            ax.axvline(s * self.band * 1e3, color="0.5", ls=":", lw=0.8,
                       label=f"static band +-{self.band * 1e3:g} mm/s" if s > 0 else None)
        ax.set_xlabel("carriage velocity [mm/s]")
        ax.set_ylabel("torque at the screw [N m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        return ax


def _line(vs: np.ndarray, Ts: np.ndarray, volts: np.ndarray, where: str
          ) -> tuple[float, float, float, float, float, tuple[str, ...]]:
    """Least-squares line ``T = c0 + b v``: values, standard errors, correlation, notes."""
    distinct = np.unique(np.round(volts, 2))
    if distinct.size < 2:
        got = ("no run" if vs.size == 0 else
               f"{vs.size} run(s), all at {distinct[0]:+g} V")
        raise IdentificationError(
            f"{where}: {vs.size} steady run(s) above the static band ({got}); the viscous line "
            "needs runs at 2 or more distinct voltages that end beyond the band (add runs at "
            "other, higher voltages)")
    A = np.column_stack([np.ones_like(vs), vs])
    (c0, b), *_ = np.linalg.lstsq(A, Ts, rcond=None)
    notes: tuple[str, ...] = ()
    n = vs.size
    if n > 2:
        rss = float(np.sum((Ts - A @ np.array([c0, b])) ** 2))
        cov = rss / (n - 2) * np.linalg.inv(A.T @ A)
        se0, seb = float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))
        r = float(cov[0, 1] / (se0 * seb)) if se0 > 0 and seb > 0 else math.nan
    else:
        se0 = seb = math.nan
        d = A / np.linalg.norm(A, axis=0)
        cov_shape = np.linalg.inv(d.T @ d)
        r = float(cov_shape[0, 1] / math.sqrt(cov_shape[0, 0] * cov_shape[1, 1]))
        notes = (f"{where}: 2 terminal points: no standard errors for the viscous line (add a "
                 "run at a third voltage)",)
    return float(c0), float(b), se0, seb, r, notes


def _static(runs: Sequence[RunAnalysis], drive: Drive, sgn: float, label: str,
            band: float = 0.0) -> tuple[float, float, tuple[float, float], tuple[str, ...]]:
    """Breakaway torque of one direction from what the runs hold.

    In order of preference: the terminal torque of runs that move but settle inside the static
    band (``0 < |v| <= band``: in a flat band the friction *is* the breakaway level, measured at
    steady state); the breakaway of slow ramps (the voltage at the last sample at rest: biased
    late by the carriage's response time, a few per cent); the midpoint of the bracket between
    the largest torque at rest and the smallest that moved.
    """
    rest = [sgn * r.terminal_torque for r in runs
            if r.kind == "stationary" and sgn * r.voltage > 0]
    moving0 = [sgn * float(drive.torque(r.voltage, 0.0)) for r in runs
               if r.kind == "moving" and sgn * r.terminal_velocity > 0]
    lo = max(rest) if rest else math.nan
    hi = min(moving0) if moving0 else math.nan
    inband = [sgn * r.terminal_torque for r in runs
              if r.kind == "moving" and 0 < sgn * r.terminal_velocity <= band]
    if inband:
        level = float(np.mean(inband))
        if len(inband) > 1:
            return level, float(np.std(inband, ddof=1) / math.sqrt(len(inband))), (lo, hi), ()
        if math.isfinite(lo) and math.isfinite(hi) and lo <= hi:
            return level, (hi - lo) / (2 * math.sqrt(3)), (lo, hi), ()
        return level, math.nan, (lo, hi), (
            f"{label}: one run settled inside the static band: no standard error for the "
            "breakaway (repeat it, or add a run at rest just below it)",)
    ramps = [sgn * r.breakaway_torque for r in runs if r.kind == "ramp" and sgn * r.voltage > 0]
    if ramps:
        se = float(np.std(ramps, ddof=1) / math.sqrt(len(ramps))) if len(ramps) > 1 else math.nan
        note = () if len(ramps) > 1 else (f"{label}: one ramp: no standard error for the "
                                          "breakaway (repeat the ramp)",)
        return float(np.median(ramps)), se, (lo, hi), note
    if math.isfinite(lo) and math.isfinite(hi):
        if lo > hi:
            raise IdentificationError(
                f"{label}: a run at rest needs more torque ({lo:.4g} N*m) than a run that moved "
                f"({hi:.4g} N*m); the runs contradict each other (check the voltages' signs "
                "and the drive constants)")
        return 0.5 * (lo + hi), (hi - lo) / (2 * math.sqrt(3)), (lo, hi), ()
    if math.isfinite(hi):
        why = (f"{label}: breakaway not determined: every run moved (the lowest, at "
               f"{hi:.4g} N*m, is only an upper bound); add a constant-voltage run that does not "
               "move the carriage, or a slow ramp from rest")
    else:
        why = (f"{label}: breakaway not determined: no run moved that way (the largest torque "
               f"at rest, {lo:.4g} N*m, is only a lower bound); add runs at higher voltages")
    return math.nan, math.nan, (lo, hi), (why,)


def identify_friction(logs: Sequence[StageLog], drive: Drive, *, band: float = 2.5e-3,
                      steady_fraction: float = 0.35, move_counts: int = 8,
                      lam: float | None = None) -> FrictionIdentification:
    """Identify the asymmetric friction curve from constant-voltage (and ramp) runs.

    Parameters
    ----------
    logs : sequence of StageLog
        Runs from rest, in any order, voltages repeated or not: each holds any lead-in (e.g.
        0 V) and then one constant voltage (the paper uses +-24, 19.2, 14.4, 9.6, 4.8, 2.4 V),
        or is a slow ramp. Low voltages that do not move the carriage bracket the breakaway;
        runs that settle inside the static band measure it (the flat band's level).
    drive : Drive
        Motor constants and kinematics for Eq. (5).
    band : float
        Static band [m/s] (2.5 mm/s in the paper): slower terminal points are not used for the
        viscous line.
    steady_fraction, move_counts, lam :
        See :func:`analyse_run`.

    Returns
    -------
    FrictionIdentification
        Per direction the static (breakaway) level, the Coulomb intercept and the viscous slope
        with standard errors; ``notes`` lists what the data could not determine (e.g. a
        breakaway without a run at rest: NaN, never a silent substitute) and the experiment
        that would.

    Raises
    ------
    IdentificationError
        No logs; a run whose voltage is neither constant after its step nor a ramp (named);
        fewer than 2 distinct voltages beyond the band in a direction.

    Examples
    --------
    >>> import numpy as np
    >>> from stages.logs import StageLog
    >>> d = Drive(Ka=0.03, Kb=0.03, Kg=21.0, R=1.0, lead=0.002)
    >>> t = np.arange(0, 0.3, 1e-3)
    >>> runs = [StageLog(t, np.full(t.size, V), np.round(V * 4e-4 * t / d.metres_per_count),
    ...                  name=f"{V:+g} V") for V in (12.0, 24.0, -12.0, -24.0)]
    >>> fid = identify_friction(runs, d)
    >>> [n.split(":")[0] for n in fid.notes]
    ['positive direction', 'positive direction', 'negative direction', 'negative direction']
    """
    if not logs:
        raise IdentificationError("identify_friction: no logs given")
    if not (isinstance(band, (int, float)) and math.isfinite(band) and band >= 0):
        raise IdentificationError(f"band must be a finite number >= 0 [m/s], got {band!r}")
    runs = tuple(analyse_run(lg, drive, steady_fraction=steady_fraction,
                             move_counts=move_counts, lam=lam) for lg in logs)
    dirs = []
    for sgn, label in ((1.0, "positive direction"), (-1.0, "negative direction")):
        mov = [r for r in runs if r.kind == "moving" and sgn * r.terminal_velocity > band]
        vs = np.array([abs(r.terminal_velocity) for r in mov])
        Ts = np.array([sgn * r.terminal_torque for r in mov])
        volts = np.array([r.voltage for r in mov])
        c0, b, se0, seb, rho, notes = _line(vs, Ts, volts, label)
        static, se_s, bracket, snotes = _static(runs, drive, sgn, label, band)
        dirs.append(DirectionFriction(static, c0, b, bracket, len(mov), se_s, se0, seb, rho,
                                      notes + snotes))
    return FrictionIdentification(dirs[0], dirs[1], band, runs, drive)
