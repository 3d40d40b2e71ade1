"""The supervisor's twin: the stage's force balance at the carriage, and its observer gains.

The compiled stage (:func:`stages.build_stage`) has three states (current, motor speed, carriage
position). Its electrical time constant ``L/R`` (0.77 ms for the calibrated set) is below the
1 ms control tick and far below the mechanical one ``M / B`` (about 35 ms), so at the control
rate the current is quasi-static, ``i = (V - Kb N v) / R``, and the stage is one mass at the
carriage (the fit, :mod:`.fitting`, still delays the voltage by ``L/R``)::

    M dv/dt = G V - F(v) - d                                               (T1)

    N = Kg / (r_s tan(lam))        motor angle per carriage travel [rad/m]
    M = m + eta_g xi J N^2         inertia seen at the carriage [kg] (rotor ~ 99 %)
    G = Ka N eta_g xi / R          drive force per volt [N/V]
    F(v) = s (w+ (Fc+ + dS+ e+) + w- (Fc- + dS- e-)) + v (w+ B+ + w- B-)

with ``s = tanh(v / v_reg)``, ``w+- = (1 +- s)/2``, ``e+- = g(|v| / vs+-)`` the decay of the
parameter set's friction shape (the same smooth law the compiled stage uses,
:meth:`bondgraph.friction.FrictionLaw.smooth`): the flat static band's
``max(1 - |v|/vs, 0)`` with its rounded corner (``friction_exponent = 0``) or the Stribeck dip
``exp(-(|v|/vs)^d)``; and ``B+- = b+- + Ka Kb N^2 eta_g xi / R`` (viscous friction plus the
back-EMF's electrical damping, which the quasi-static current adds). The efficiencies are the
driving ones: with friction of a thousand newtons the motor drives the screw except under a
load that pushes the carriage along. ``d`` [N] is everything else acting on the carriage: a
wall, an added load, a friction change, a sagging supply, a failed bridge, and the twin's own
error.

(T1) is linear in ``G, Fc+-, dS+-, B+-``, so :meth:`TwinModel.fit` calibrates them to a unit by
least squares on nominal closed-loop logs (velocity and acceleration from a smoothing
differentiator of the counts); ``M`` comes from the parameter set (a scale: it only converts
the estimated acceleration into newtons).

Examples
--------
>>> from stages import CALIBRATED
>>> tw = TwinModel.from_params(CALIBRATED)
>>> round(tw.M), round(tw.G), tw.friction_exponent
(15857, 217, 0.0)
>>> p = CALIBRATED                                   # G = Ka Kg eta_g xi / (R p) [N/V]
>>> round(p.Ka * p.Kg * p.eta_g * p.xi / (p.R * p.screw_ratio))
217
>>> b_emf = tw.B_pos - CALIBRATED.b_pos              # the back-EMF's damping [N*s/m]
>>> round(float(tw.friction(1e-3) - b_emf * 1e-3))  # inside the flat band: the breakaway level
492
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any, Mapping

import numpy as np

from bondgraph.friction import BAND_CORNER

from ..errors import StageParameterError
from ..params import StageParams

__all__ = ["TwinModel", "observer_gains"]


@dataclass(frozen=True)
class TwinModel:
    """Coefficients of the carriage force balance (T1) of the module docstring.

    Attributes
    ----------
    M : float
        Inertia at the carriage [kg].
    G : float
        Drive force per volt [N/V].
    Fc_pos, Fc_neg : float
        Coulomb levels [N] (magnitudes).
    dS_pos, dS_neg : float
        Breakaway minus Coulomb level [N].
    vs_pos, vs_neg : float
        Stribeck velocities [m/s].
    B_pos, B_neg : float
        Viscous plus electrical damping [N*s/m].
    v_reg : float
        Regularisation velocity of the sign [m/s].
    i_per_volt : float
        Quasi-static current per volt, ``1/R`` [A/V].
    i_per_velocity : float
        Quasi-static current per carriage velocity, ``Kb N / R`` [A*s/m].
    counts_per_metre : float
        Encoder resolution [1/m].
    friction_exponent : float
        Shape of the decay from breakaway to Coulomb [-]: 0 the flat static band (linear decay
        ending at ``vs``, rounded corner), ``d > 0`` the Stribeck dip ``exp(-(|v|/vs)^d)``
        (default 2, the shape of files written before the band law).
    """

    M: float
    G: float
    Fc_pos: float
    Fc_neg: float
    dS_pos: float
    dS_neg: float
    vs_pos: float
    vs_neg: float
    B_pos: float
    B_neg: float
    v_reg: float
    i_per_volt: float
    i_per_velocity: float
    counts_per_metre: float
    friction_exponent: float = 2.0

    def __post_init__(self) -> None:
        for k, v in asdict(self).items():
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise StageParameterError(f"TwinModel: {k} must be a finite number, got {v!r}")
        for k in ("M", "G", "vs_pos", "vs_neg", "v_reg", "counts_per_metre"):
            if getattr(self, k) <= 0:
                raise StageParameterError(f"TwinModel: {k} must be > 0, got {getattr(self, k)}; "
                                          "fit the supervisor on logs where the stage moves")
        if self.friction_exponent < 0:
            raise StageParameterError(f"TwinModel: friction_exponent must be >= 0 (0: flat "
                                      f"static band), got {self.friction_exponent}")

    @classmethod
    def from_params(cls, p: StageParams, *, ppr: int = 500, quadrature: int = 4) -> "TwinModel":
        """The coefficients of a parameter set (no fitting)."""
        N = p.Kg / p.screw_ratio
        eff = p.eta_g * p.xi                       # driving efficiencies of gear and screw
        ce = p.Ka * p.Kb * N * N * eff / p.R
        return cls(M=p.m + eff * p.J * N * N, G=p.Ka * N * eff / p.R,
                   Fc_pos=p.Fc_pos, Fc_neg=p.Fc_neg, dS_pos=p.Fs_pos - p.Fc_pos,
                   dS_neg=p.Fs_neg - p.Fc_neg, vs_pos=p.vs_pos, vs_neg=p.vs_neg,
                   B_pos=p.b_pos + ce, B_neg=p.b_neg + ce, v_reg=p.v_reg,
                   i_per_volt=1.0 / p.R, i_per_velocity=p.Kb * N / p.R,
                   counts_per_metre=ppr * quadrature * N / (2 * math.pi),
                   friction_exponent=p.friction_exponent)

    def decay(self, v: Any, ns: Any = np) -> tuple[Any, Any]:
        """``(e+, e-)`` [-]: the decay from breakaway to Coulomb level of each direction at the
        velocity ``v`` [m/s] (1 at rest), for floats or arrays (``ns`` the namespace: a
        ``math``-like one with ``abs``/``sqrt``/``exp``, or numpy)."""
        if self.friction_exponent == 0.0:
            ap = 1.0 - ns.abs(v) / self.vs_pos
            an = 1.0 - ns.abs(v) / self.vs_neg
            e2 = BAND_CORNER * BAND_CORNER
            return (0.5 * (ap + ns.sqrt(ap * ap + e2)), 0.5 * (an + ns.sqrt(an * an + e2)))
        d = self.friction_exponent
        return (ns.exp(-(ns.abs(v) / self.vs_pos) ** d), ns.exp(-(ns.abs(v) / self.vs_neg) ** d))

    def friction(self, v: Any, ns: Any = np) -> Any:
        """``F(v)`` [N] (friction plus electrical damping), for floats (``ns=math``-like) or
        arrays (``ns=numpy``)."""
        s = ns.tanh(v / self.v_reg)
        wp = 0.5 + 0.5 * s
        wn = 0.5 - 0.5 * s
        ep, en = self.decay(v, ns)
        return (s * (wp * (self.Fc_pos + self.dS_pos * ep) + wn * (self.Fc_neg + self.dS_neg * en))
                + v * (wp * self.B_pos + wn * self.B_neg))

    def to_dict(self) -> dict[str, float]:
        """Plain numbers by name (JSON)."""
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TwinModel":
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(**{k: float(d[k]) for k in cls.__dataclass_fields__
                          if k in d or k != "friction_exponent"})
        except KeyError as exc:
            raise StageParameterError(f"TwinModel: the field {exc.args[0]!r} is missing; write "
                                      "the file with save_supervisor()") from None

    def fit(self, x: np.ndarray, v: np.ndarray, a: np.ndarray, V: np.ndarray,
            current: np.ndarray | None = None) -> "TwinModel":
        """Least squares of (T1) (``d = 0``) on samples of velocity ``v`` [m/s], acceleration
        ``a`` [m/s^2] and applied voltage ``V`` [V]; the Stribeck shape and ``M`` are kept.

        With ``current`` [A], the quasi-static current law ``i = V/R - (Kb N / R) v`` is
        fitted too. Parameters that the data cannot determine (no motion in one direction) keep
        their value.
        """
        s = np.tanh(v / self.v_reg)
        wp, wn = 0.5 + 0.5 * s, 0.5 - 0.5 * s
        ep, en = self.decay(v)
        cols = {"G": V, "Fc_pos": -s * wp, "dS_pos": -s * wp * ep, "B_pos": -v * wp,
                "Fc_neg": -s * wn, "dS_neg": -s * wn * en, "B_neg": -v * wn}
        names = list(cols)
        A = np.column_stack([cols[k] for k in names])
        y = self.M * a
        # regularise towards the current values (ridge): undetermined directions stay put
        scale = np.sqrt(np.mean(A ** 2, axis=0)) + 1e-30
        prior = np.array([getattr(self, k) for k in names])
        lam = 1e-3 * len(y)
        An = A / scale
        lhs = An.T @ An + lam * np.eye(len(names))
        rhs = An.T @ y + lam * prior * scale
        theta = np.linalg.solve(lhs, rhs) / scale
        new = dict(zip(names, (float(t) for t in theta)))
        new["G"] = max(new["G"], 1e-3 * self.G)
        for k in ("Fc_pos", "Fc_neg", "B_pos", "B_neg"):
            new[k] = max(new[k], 0.0)
        out = replace(self, **new)
        if current is not None:
            Ai = np.column_stack([V, -v])
            ci, *_ = np.linalg.lstsq(Ai, current, rcond=None)
            if ci[0] > 0:
                out = replace(out, i_per_volt=float(ci[0]), i_per_velocity=float(ci[1]))
        return out


def observer_gains(M: float, dt: float, bandwidth: float) -> tuple[float, float, float]:
    """Gains of the predictor-corrector disturbance observer on ``[x, v, d]``.

    The error dynamics of ``x+ = x- + L (y - x-)`` after the prediction ``x- = A x+`` are
    ``(I - L H) A`` with ``H = [1, 0, 0]``; Ackermann's formula on the pair ``(A, H A)`` puts its
    three eigenvalues at ``exp(-bandwidth dt)``.

    Parameters
    ----------
    M : float
        Inertia [kg].
    dt : float
        Tick [s].
    bandwidth : float
        Observer bandwidth [rad/s].

    Returns
    -------
    tuple of float
        ``(l_x [-], l_v [1/s], l_d [N/m])``: corrections of position, velocity and
        disturbance per metre of innovation.

    Examples
    --------
    >>> lx, lv, ld = observer_gains(16000.0, 1e-3, 200.0)
    >>> 0 < lx < 1 and lv > 0 and ld < 0
    True
    """
    A = np.array([[1.0, dt, -dt * dt / (2 * M)], [0.0, 1.0, -dt / M], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]]) @ A
    O = np.vstack([C, C @ A, C @ A @ A])
    z = math.exp(-bandwidth * dt)
    I3 = np.eye(3)
    phi = (A - z * I3) @ (A - z * I3) @ (A - z * I3)
    L = phi @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))
    return float(L[0]), float(L[1]), float(L[2])
