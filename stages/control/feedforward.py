"""PD plus the twin's inverse model as feed-forward: the voltage the reference motion needs.

The calibrated carriage has a large, asymmetric friction (about 400 N Coulomb and up to
1.1e5 N*s/m viscous at the carriage) and the motor a large back-EMF at the screw's high
reduction, so a PD alone tracks a sine with a lag. This controller adds the steady-state
voltage of the twin's Eqs. (1)-(4) along the reference (inductance neglected: ``L/R`` is
0.1 ms)::

    V_ff = R / (Ka Kg) * ( J_eq a_r / p + p F_f(v_r) / xi ) + Kb Kg v_r / p,
    J_eq = J Kg**2 + m p**2 / xi,   p = lead / (2 pi)

with ``F_f`` the twin's smooth friction law (:meth:`stages.params.StageParams.friction_law`,
tanh-regularised over ``v_reg``, so the feed-forward is continuous through a reversal) and the
driving efficiency ``xi`` of the screw. Output: ``u = clip(kp e + kd de/dt + V_ff, +-v_max)``.

Velocity estimates: the carriage velocity enters only through the PD's backward difference of
the error (as :class:`~stages.control.PDController`); the reference velocity and acceleration
are the backward first and second differences of the reference over one sample (exact for the
smooth references of :mod:`stages.control.references` to O(dt)). A step reference makes a
one-tick spike of ``a_r``: use feed-forward on smooth trajectories (sine, chirp, trapezoid).

Examples
--------
>>> from stages import CALIBRATED
>>> ff = FeedforwardPD.from_params(CALIBRATED, kp=1e5, kd=3800.0)
>>> round(ff.steady_voltage(1e-3, 0.0), 3)            # 1 mm/s: friction + back-EMF [V]
3.915

Inside the flat static band the friction is the breakaway level Fs+ (492 N for CALIBRATED), so
this is the breakaway voltage ``Fs R p / (Ka Kg eta_g xi)`` plus the back-EMF ``Kb Kg v / p``:

>>> p = CALIBRATED
>>> round(p.breakaway_voltage(+1) + p.Kb * p.Kg * 1e-3 / p.screw_ratio, 3)
3.915
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from bondgraph.friction import BAND_CORNER, FrictionShape

from ..errors import StageSignalError
from .base import Handover, Measurement, carry_pending, check_timing

__all__ = ["FeedforwardPD", "FeedforwardState"]


class FeedforwardState(NamedTuple):
    """Memory: previous error [m], the two previous references [m], the delay line [V]."""

    previous_error: float | None = None
    r1: float | None = None
    r2: float | None = None
    pending: tuple[float, ...] = ()


@dataclass(frozen=True)
class FeedforwardPD:
    """PD with the twin's inverse steady-state model as feed-forward.

    Build it with :meth:`from_params`. Fields (all floats) are the coefficients of ``V_ff``.

    Parameters
    ----------
    kp, kd : float
        PD gains [V/m], [V*s/m].
    k_force : float
        Voltage per carriage force ``R p / (Ka Kg xi)`` [V/N].
    k_emf : float
        Voltage per carriage velocity of the back-EMF, ``Kb Kg / p`` [V*s/m].
    k_accel : float
        Voltage per carriage acceleration, ``R J_eq / (Ka Kg p)`` [V*s^2/m].
    friction : tuple of float
        ``(Fc+, Fs+, vs+, b+, Fc-, Fs-, vs-, b-, d, band)`` of the friction law [N, m/s, N*s/m,
        -, -]; ``band`` is 1 for the flat static band shape (``FrictionShape.BAND``), 0 for the
        Stribeck dip with exponent ``d``.
    v_reg : float
        Regularisation velocity of the friction's tanh [m/s].
    acceleration : bool
        Include the inertia term (default True).
    dt, v_max, delay_samples
        As :class:`~stages.control.PDController`.
    """

    kp: float
    kd: float
    k_force: float
    k_emf: float
    k_accel: float
    friction: tuple[float, ...]
    v_reg: float
    acceleration: bool = True
    dt: float = 1e-3
    v_max: float = 24.0
    delay_samples: int = 1

    def __post_init__(self) -> None:
        for role, v in (("kp", self.kp), ("kd", self.kd), ("k_force", self.k_force),
                        ("k_emf", self.k_emf), ("k_accel", self.k_accel)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise StageSignalError(f"FeedforwardPD: {role} must be a finite number >= 0, "
                                       f"got {v!r}")
        if len(self.friction) != 10:
            raise StageSignalError("FeedforwardPD: friction must be the 10 numbers (Fc+, Fs+, "
                                   "vs+, b+, Fc-, Fs-, vs-, b-, d, band); build it with "
                                   "from_params")
        if not self.v_reg > 0:
            raise StageSignalError(f"FeedforwardPD: v_reg must be > 0 [m/s], got {self.v_reg!r}")
        check_timing("FeedforwardPD", self.dt, self.v_max, self.delay_samples)

    @classmethod
    def from_params(cls, params: Any, *, kp: float = 1e5, kd: float = 3800.0,
                    acceleration: bool = True, dt: float = 1e-3, v_max: float | None = None,
                    delay_samples: int = 1) -> "FeedforwardPD":
        """The feed-forward of a parameter set (:class:`~stages.params.StageParams`).

        Parameters
        ----------
        params : StageParams
            The twin's parameters (motor, gear, screw, carriage, friction).
        kp, kd : float
            PD gains [V/m], [V*s/m] (default: the stiff preset).
        acceleration : bool
            Include the inertia term.
        dt : float
            Sample time [s].
        v_max : float, optional
            Saturation [V]; default the set's ``V_supply``.
        delay_samples : int
            Transport delay [samples].
        """
        p = params.screw_ratio
        j_eq = params.J * params.Kg ** 2 + params.m * p ** 2 / params.xi
        law = params.friction_law()
        band = 1.0 if law.positive.shape is FrictionShape.BAND else 0.0
        fr = (*law.positive.values(), *law.negative.values(), float(law.positive.exponent), band)
        eta_g = float(getattr(params, "eta_g", 1.0))
        return cls(kp=float(kp), kd=float(kd),
                   k_force=params.R * p / (params.Ka * params.Kg * eta_g * params.xi),
                   k_emf=params.Kb * params.Kg / p,
                   k_accel=params.R * j_eq / (params.Ka * params.Kg * p),
                   friction=tuple(float(v) for v in fr), v_reg=float(params.v_reg),
                   acceleration=acceleration, dt=dt,
                   v_max=float(params.V_supply if v_max is None else v_max),
                   delay_samples=delay_samples)

    def friction_force(self, v: float) -> float:
        """The twin's smooth friction force at the carriage velocity ``v`` [N] (the formula of
        :meth:`bondgraph.friction.FrictionLaw.smooth`, scalar)."""
        fcp, fsp, vsp, bp, fcn, fsn, vsn, bn, d, band = self.friction
        s = math.tanh(v / self.v_reg)
        a = abs(v)
        if band:        # FrictionBranch.smooth_magnitude of the flat band: rounded corner
            gp, gn = 1.0 - a / vsp, 1.0 - a / vsn
            gp = (gp + math.sqrt(gp * gp + BAND_CORNER ** 2)) / 2
            gn = (gn + math.sqrt(gn * gn + BAND_CORNER ** 2)) / 2
        else:
            gp, gn = math.exp(-(a / vsp) ** d), math.exp(-(a / vsn) ** d)
        mp = fcp + (fsp - fcp) * gp
        mn = fcn + (fsn - fcn) * gn
        wp, wn = 0.5 * (1 + s), 0.5 * (1 - s)
        return s * (wp * mp + wn * mn) + v * (wp * bp + wn * bn)

    def steady_voltage(self, v: float, a: float) -> float:
        """The feed-forward voltage for a reference velocity ``v`` [m/s] and acceleration
        ``a`` [m/s^2] (unclipped) [V]."""
        return (self.k_force * self.friction_force(v) + self.k_emf * v
                + (self.k_accel * a if self.acceleration else 0.0))

    def init(self) -> FeedforwardState:
        """No history, zeros in the delay line."""
        return FeedforwardState(None, None, None, (0.0,) * self.delay_samples)

    def handover(self, state: FeedforwardState) -> Handover:
        """The previous error, reference and delay line."""
        last = state.pending[-1] if state.pending else 0.0
        return Handover(state.previous_error, state.r1, last, state.pending)

    def resume(self, handover: Handover) -> FeedforwardState:
        """Continue from another controller: its previous error and reference (the
        acceleration estimate restarts), its voltages in flight."""
        return FeedforwardState(handover.previous_error, handover.previous_reference, None,
                                carry_pending(handover.pending, handover.last_command,
                                              self.delay_samples))

    def step(self, state: FeedforwardState, t: float, measurement: Measurement,
             reference: float) -> tuple[float, FeedforwardState]:
        """One tick: the voltage to apply now [V] and the new state."""
        dt = self.dt
        e = reference - measurement.position
        prev, r1, r2 = state.previous_error, state.r1, state.r2
        u = self.kp * e + (0.0 if prev is None else self.kd * (e - prev) / dt)
        if r1 is not None:
            v_r = (reference - r1) / dt
            a_r = 0.0 if r2 is None else (reference - 2.0 * r1 + r2) / (dt * dt)
            u += self.steady_voltage(v_r, a_r)
        lim = self.v_max
        u = lim if u > lim else (-lim if u < -lim else u)
        if not self.delay_samples:
            return u, FeedforwardState(e, reference, r1, state.pending)
        line = state.pending + (u,)
        return line[0], FeedforwardState(e, reference, r1, line[1:])
