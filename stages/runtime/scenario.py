"""Run settings shared by ``stage-twin run`` and ``stage-twin demo``: trajectories, controller
presets, the paper's Fig. 8 scenario and its Table 3 figures from a run's log.

The controllers of ``stage-twin run`` are the presets of :mod:`stages.control`
(:meth:`~stages.control.PDController.stiff`: ``kp = 1e5 V/m``, ``kd = 3800 V*s/m``;
:meth:`~stages.control.PDController.soft`: half of both), switched bumplessly
(:class:`~stages.control.ModeSwitch`); Fig. 8 (:class:`Fig8`) makes the choices of
:mod:`stages.reproduce_supervisor`, so the demo and ``stage-twin reproduce`` agree.

Examples
--------
>>> ref = parse_trajectory("sine:amplitude=1e-3,frequency=0.5")
>>> round(ref(0.5) * 1e3, 6)
1.0
>>> parse_trajectory("step:amplitude=2e-3,t0=0.1")(0.2)
0.002
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ..control import Chirp, PDController, Reference, Sine, Step, Trapezoid
from ..errors import StageError
from ..faults import WallFault
from ..logs import read_table
from ..obstruction import Wall
from ..reproduce_supervisor import AMPLITUDE, K_SOFT, K_STIFF, T_HIT
from .errors import RuntimeConfigError

__all__ = ["parse_trajectory", "parse_options", "presets", "Fig8", "table3", "read_columns",
           "Table3"]

_TRAJ = {
    "hold": {"position": 0.0},
    "step": {"amplitude": 1e-3, "t0": 0.0, "initial": 0.0},
    "sine": {"amplitude": 1e-3, "frequency": 0.5, "phase": 0.0, "offset": 0.0},
    "chirp": {"amplitude": 1e-3, "f0": 0.5, "f1": 2.0, "duration": 25.0},
    "trapezoid": {"distance": 2e-3, "v_max": 5e-3, "a_max": 0.05, "start": 0.0},
}


def parse_options(spec: str, allowed: Mapping[str, float], what: str) -> dict[str, float]:
    """``"key=value,key=value"`` -> floats, keys checked against ``allowed`` (never evaluated)."""
    out = dict(allowed)
    if not spec:
        return out
    for item in spec.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in allowed:
            raise RuntimeConfigError(f"{what}: {item!r} is not one of "
                                     f"{', '.join(f'{k}=...' for k in allowed)}")
        try:
            v = float(value)
        except ValueError:
            raise RuntimeConfigError(f"{what}: {key}={value!r} is not a number (SI units: m, "
                                     "Hz, s)") from None
        if not math.isfinite(v):
            raise RuntimeConfigError(f"{what}: {key} must be finite, got {value!r}")
        out[key] = v
    return out


def parse_trajectory(spec: str) -> Reference:
    """A reference of :mod:`stages.control.references` from ``NAME[:key=value,...]`` (SI units).

    ``hold:position=0``, ``step:amplitude=1e-3,t0=0,initial=0``,
    ``sine:amplitude=1e-3,frequency=0.5,phase=0,offset=0``,
    ``chirp:amplitude=1e-3,f0=0.5,f1=2,duration=25`` (Fig. 4's sweep),
    ``trapezoid:distance=2e-3,v_max=5e-3,a_max=0.05,start=0``.
    """
    name, _, opts = spec.partition(":")
    name = name.strip()
    if name not in _TRAJ:
        raise RuntimeConfigError(f"trajectory {name!r} is unknown; use one of "
                                 f"{', '.join(_TRAJ)} (e.g. 'sine:amplitude=1e-3,frequency=0.5')")
    o = parse_options(opts, _TRAJ[name], f"trajectory {name}")
    try:
        if name == "hold":
            return Step(amplitude=0.0, initial=o["position"])
        if name == "step":
            return Step(**o)
        if name == "sine":
            return Sine(**o)
        if name == "chirp":
            return Chirp(**o)
        return Trapezoid(**o)
    except StageError as exc:
        raise RuntimeConfigError(f"trajectory {spec!r}: {exc}") from None


def presets(dt: float = 1e-3) -> dict[str, PDController]:
    """The stiff and soft controllers: :meth:`PDController.stiff` and :meth:`PDController.soft`."""
    return {"stiff": PDController.stiff(dt=dt), "soft": PDController.soft(dt=dt)}


@dataclass(frozen=True)
class Fig8:
    """The paper's Fig. 8: 0.5 Hz sine, stiff tracking, obstruction at 3.3 s, switch to soft.

    The choices are those of :mod:`stages.reproduce_supervisor` (``stage-twin reproduce``): the
    reference ``A (1 - cos(2 pi f t))`` with ``A = 0.34 mm``, the stiff P law ``K = 1e5 V/m``,
    the soft P law ``K = 16.77 V / 0.535 mm``, a rigid wall placed at the carriage at 3.3 s
    (blocking the motion it meets) and, for the recovery, removed at ``t_off`` = 6 s; the
    supervisor is
    :class:`~stages.supervisor.TwinSupervisor` fitted on ``nominal`` seconds of nominal running of
    the simulated stage. SI units.
    """

    amplitude: float = AMPLITUDE
    frequency: float = 0.5
    t_on: float = T_HIT
    t_off: float = 6.0
    duration: float = 9.0
    nominal: float = 25.0

    def reference(self) -> Reference:
        return Sine(amplitude=self.amplitude, frequency=self.frequency, phase=-math.pi / 2,
                    offset=self.amplitude)

    def controllers(self, dt: float = 1e-3) -> dict[str, PDController]:
        return {"stiff": PDController(kp=K_STIFF, dt=dt), "soft": PDController(kp=K_SOFT, dt=dt)}

    def fault(self) -> WallFault:
        # at 3.3 s the carriage moves towards -x: the wall blocks that side
        side = -1 if self.reference().velocity(self.t_on) < 0 else 1
        return WallFault(Wall(gap=0.0, side=side, t_on=self.t_on, t_off=self.t_off))


def read_columns(path: str | Path) -> dict[str, np.ndarray]:
    """All columns of a runtime log by name (units dropped), as float arrays.

    Read by the project's one log reader, :func:`stages.logs.read_table` (every cell checked;
    a malformed log raises :class:`~stages.logs.LogFormatError` naming the line and column).
    """
    return dict(read_table(path).columns)


@dataclass(frozen=True)
class Table3:
    """Table 3 of a run: max tracking error [m] and peak voltage [V] per mode, detection delay."""

    stiff_error: float
    stiff_peak: float
    soft_error: float
    soft_peak: float
    detection_delay: float
    supply: float = 24.0

    def markdown(self) -> str:
        # the paper's 69.86 % is 16.77 V of its stiff peak, which is the 24 V supply; the
        # stiff peak here stops at the switch (often before saturation), so the ratio is taken
        # of the supply, as the paper's numbers are
        ratio = self.soft_peak / self.supply * 100
        rows = [("stiff: max tracking error [mm]", "0.051", f"{self.stiff_error * 1e3:.3f}"),
                ("stiff: peak voltage [V]", "24", f"{self.stiff_peak:.2f}"),
                ("soft: max tracking error [mm]", "0.535", f"{self.soft_error * 1e3:.3f}"),
                ("soft: peak voltage [V]", "16.77", f"{self.soft_peak:.2f}"),
                (f"soft: peak of the {self.supply:g} V supply [%]", "69.86", f"{ratio:.2f}"),
                ("detection delay [s]", "0.095", f"{self.detection_delay:.3f}")]
        w = max(len(r[0]) for r in rows)
        out = [f"| {'Table 3':<{w}} | paper | this run |", f"|{'-' * (w + 2)}|-------|----------|"]
        out += [f"| {a:<{w}} | {b:>5} | {c:>8} |" for a, b, c in rows]
        return "\n".join(out)


def table3(cols: Mapping[str, np.ndarray], counts_per_metre: float, t_obstruction: float,
           t_settle: float = 1.0) -> Table3:
    """Table 3's figures from a log: stiff error before the obstruction (after ``t_settle``),
    stiff peak voltage until the first switch, soft error and peak voltage while soft (the first
    tick of each soft stretch applies the stiff law's voltage still in the one-tick delay line and
    is left out)."""
    t, mode = cols["time"], cols["mode"]
    err = np.abs(cols["reference"] - cols["counts"] / counts_per_metre)
    v = np.abs(cols["voltage"])
    soft = np.flatnonzero(mode == 1)
    t_switch = t[soft[0]] if soft.size else math.inf
    # the first soft tick applies the voltage still in the delay line, computed by the stiff law
    first = soft[np.r_[True, np.diff(soft) > 1]] if soft.size else soft
    soft = np.setdiff1d(soft, first)
    pre = (t >= t_settle) & (t < t_obstruction) & (mode == 0)
    stiff = (mode == 0) & (t < t_switch)
    return Table3(float(err[pre].max()) if pre.any() else math.nan,
                  float(v[stiff].max()) if stiff.any() else math.nan,
                  float(err[soft].max()) if soft.size else math.nan,
                  float(v[soft].max()) if soft.size else math.nan,
                  float(t_switch - t_obstruction))
