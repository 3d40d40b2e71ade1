"""Parameter sets of the linear stage: the paper's Table 2 literally, and the calibrated twin.

A :class:`StageParams` is an immutable value: every number has a unit, a description and a note of
where it comes from (``fitted_to``). Changing a parameter never needs a code change::

    p = CALIBRATED.replace(R=4.0, b_pos=3.0e4)
    p = CALIBRATED.with_values({"Kb": 0.027, "Ka": 0.027})

``TABLE2`` is the paper's Table 2 as printed (it cannot reproduce the paper's own numbers, see
``docs/paper-targets.md``); ``CALIBRATED`` is read from the package file ``calibrated.json``,
which the identification tools rewrite (:meth:`StageParams.to_json`).

Friction numbers are forces at the carriage [N] (the paper plots the equivalent torque); the load
force ``P`` opposes positive motion, as in the paper's Eq. (4).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, replace as _dc_replace
from pathlib import Path
from typing import Any, Mapping

from bondgraph.friction import FrictionBranch, FrictionLaw, FrictionShape

from bondgraph.components.leadscrew import thread_efficiencies

from .errors import StageParameterError
from .units import parameter_value

__all__ = ["ParamInfo", "StageParams", "TABLE2", "CALIBRATED", "load_params", "PARAM_INFO",
           "screw_efficiencies"]


@dataclass(frozen=True)
class ParamInfo:
    """What a parameter is: unit, one-line description, and what its value was fitted to."""

    unit: str
    description: str
    fitted_to: str = ""


# unit, description, lower bound kind ("pos" > 0, "nonneg" >= 0, "eff" in (0, 1], "any")
_SPEC: dict[str, tuple[str, str, str]] = {
    "L": ("H", "armature inductance", "pos"),
    "R": ("Ohm", "armature resistance (effective: includes driver and brushes)", "pos"),
    "Kb": ("V*s/rad", "back-EMF (velocity) constant of the motor", "pos"),
    "Ka": ("N*m/A", "torque constant of the motor (Ka < Kb: motor losses; = Kb ideal)", "pos"),
    "Kg": ("1", "gear ratio motor speed / screw speed", "pos"),
    "J": ("kg*m^2", "rotor inertia on the motor shaft (Table 2's 'J': a rotor inertia; referred "
                    "to the screw it is J*Kg^2)", "pos"),
    "lam": ("rad", "lead (helix) angle of the screw", "pos"),
    "m": ("kg", "carriage mass", "pos"),
    "r_s": ("m", "screw (pitch) radius; lead = 2*pi*r_s*tan(lam)", "pos"),
    "xi": ("1", "lead-screw efficiency when driven from the shaft", "eff"),
    "xi_back": ("1", "lead-screw efficiency when back-driven from the nut (<= 0: self-locking)",
                "any"),
    "mu_s": ("1", "thread friction coefficient (explains xi; not an extra friction term)",
             "nonneg"),
    "V_supply": ("V", "H-bridge supply voltage (saturation of the command)", "pos"),
    "Fc_pos": ("N", "Coulomb friction level, positive motion (at the carriage)", "nonneg"),
    "Fs_pos": ("N", "breakaway friction level, positive motion", "nonneg"),
    "vs_pos": ("m/s", "Stribeck velocity, positive motion", "pos"),
    "b_pos": ("N*s/m", "viscous friction coefficient, positive motion", "nonneg"),
    "Fc_neg": ("N", "Coulomb friction level, negative motion (a magnitude)", "nonneg"),
    "Fs_neg": ("N", "breakaway friction level, negative motion (a magnitude)", "nonneg"),
    "vs_neg": ("m/s", "Stribeck velocity, negative motion", "pos"),
    "b_neg": ("N*s/m", "viscous friction coefficient, negative motion", "nonneg"),
    "eta_g": ("1", "gear efficiency when driven from the motor", "eff"),
    "eta_g_back": ("1", "gear efficiency when back-driven from the screw (<= 0: self-locking)",
                   "any"),
    "friction_exponent": ("1", "Stribeck shape exponent d; 0 selects the flat static band "
                               "(F = max(Fs, Fc + b|v|), structural: changing it recompiles)",
                          "nonneg"),
    "v_reg": ("m/s", "regularisation velocity of the smooth friction law", "pos"),
}

#: Parameters a file may omit (added later; their defaults keep older files valid).
_OPTIONAL = {"eta_g": 1.0, "eta_g_back": 1.0}

PARAM_INFO: dict[str, tuple[str, str]] = {k: (u, d) for k, (u, d, _) in _SPEC.items()}


def screw_efficiencies(lead_angle: float, mu: float, thread_half_angle: float = math.radians(15)
                       ) -> tuple[float, float]:
    """Driving and back-driven efficiency of the screw thread [-] (see
    :func:`bondgraph.components.leadscrew.thread_efficiencies`).

    Examples
    --------
    >>> d, b = screw_efficiencies(0.0794, 0.02)
    >>> round(d, 2), round(b, 2)
    (0.79, 0.74)
    """
    return thread_efficiencies(lead_angle, mu, thread_half_angle)


def _check(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise StageParameterError(f"stage parameter {name!r}: value {value!r} is not a number "
                                  f"[{_SPEC[name][0]}]") from None
    if not math.isfinite(v):
        raise StageParameterError(f"stage parameter {name!r}: value {v} is not finite")
    kind = _SPEC[name][2]
    unit = _SPEC[name][0]
    if kind == "pos" and not v > 0:
        raise StageParameterError(f"stage parameter {name!r} must be > 0 [{unit}], got {v}")
    if kind == "nonneg" and v < 0:
        raise StageParameterError(f"stage parameter {name!r} must be >= 0 [{unit}], got {v}")
    if kind == "eff" and not 0 < v <= 1:
        raise StageParameterError(f"stage parameter {name!r} is an efficiency and must be in "
                                  f"(0, 1], got {v}")
    if kind == "any" and v > 1:
        raise StageParameterError(f"stage parameter {name!r} is an efficiency and must be <= 1, "
                                  f"got {v}")
    return v


@dataclass(frozen=True)
class StageParams:
    """One complete parameter set of the stage (SI units; see :data:`PARAM_INFO`).

    Parameters
    ----------
    L : float
        Armature inductance [H].
    R : float
        Armature resistance [Ohm].
    Kb : float
        Back-EMF constant [V*s/rad].
    Ka : float
        Torque constant [N*m/A].
    Kg : float
        Gear ratio [-].
    J : float
        Rotor inertia on the motor shaft [kg*m^2].
    lam : float
        Lead angle [rad].
    m : float
        Carriage mass [kg].
    r_s : float
        Screw radius [m].
    xi : float
        Driving efficiency of the screw [-].
    xi_back : float
        Back-driven efficiency of the screw [-] (<= 0: self-locking).
    mu_s : float
        Thread friction coefficient [-].
    V_supply : float
        Supply voltage [V].
    Fc_pos, Fs_pos, Fc_neg, Fs_neg : float
        Coulomb and breakaway friction at the carriage, per direction [N] (magnitudes).
    vs_pos, vs_neg : float
        Stribeck velocities [m/s]; with ``friction_exponent = 0`` the edges of the static band.
    b_pos, b_neg : float
        Viscous friction coefficients [N*s/m].
    eta_g, eta_g_back : float
        Gear efficiency driven from the motor [-] in (0, 1], and back-driven from the screw
        [-] <= 1 (<= 0: self-locking); default 1 (ideal gear).
    friction_exponent : float
        Stribeck exponent [-] (> 0, :attr:`~bondgraph.friction.FrictionShape.STRIBECK`), or 0
        for the flat static band (:attr:`~bondgraph.friction.FrictionShape.BAND`: flat at
        ``Fs`` for ``|v| < vs``, ``Fc + b |v|`` beyond; flat exactly when ``Fs = Fc + b vs``).
    v_reg : float
        Regularisation velocity of the smooth friction law [m/s].
    name : str
        Name of the set.
    info : mapping of str to ParamInfo
        Unit, description and provenance of each value.

    Examples
    --------
    >>> from stages.params import TABLE2
    >>> round(TABLE2.lead * 1e3, 3)     # [mm] per screw revolution
    2.0
    >>> TABLE2.replace(R=2.0).R
    2.0
    """

    L: float
    R: float
    Kb: float
    Ka: float
    Kg: float
    J: float
    lam: float
    m: float
    r_s: float
    xi: float
    xi_back: float
    mu_s: float
    V_supply: float
    Fc_pos: float
    Fs_pos: float
    vs_pos: float
    b_pos: float
    Fc_neg: float
    Fs_neg: float
    vs_neg: float
    b_neg: float
    eta_g: float = 1.0
    eta_g_back: float = 1.0
    friction_exponent: float = 2.0
    v_reg: float = 1e-4
    name: str = "custom"
    info: Mapping[str, ParamInfo] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for n in _SPEC:
            object.__setattr__(self, n, _check(n, getattr(self, n)))
        for tag in ("pos", "neg"):
            fc, fs = getattr(self, f"Fc_{tag}"), getattr(self, f"Fs_{tag}")
            if fs < fc:
                raise StageParameterError(
                    f"stage parameters Fs_{tag} = {fs} N is below Fc_{tag} = {fc} N; the "
                    "breakaway force must be >= the Coulomb force")
        full = {n: ParamInfo(_SPEC[n][0], _SPEC[n][1],
                             "default: ideal gear (the paper gives no gear efficiency)"
                             if n in _OPTIONAL else "") for n in _SPEC}
        for n, i in dict(self.info).items():
            if n not in _SPEC:
                raise StageParameterError(f"stage parameter info for unknown name {n!r}; known: "
                                          f"{', '.join(_SPEC)}")
            full[n] = i
        object.__setattr__(self, "info", full)

    # ------------------------------------------------------------------ derived quantities
    @property
    def lead(self) -> float:
        """Advance of the carriage per screw revolution, ``2 pi r_s tan(lam)`` [m]."""
        return 2 * math.pi * self.r_s * math.tan(self.lam)

    @property
    def screw_ratio(self) -> float:
        """``p = lead / (2 pi) = r_s tan(lam)``: carriage velocity per screw speed [m/rad]."""
        return self.r_s * math.tan(self.lam)

    @property
    def self_locking(self) -> bool:
        """True when the screw cannot be back-driven (``xi_back <= 0``)."""
        return self.xi_back <= 0

    @property
    def friction_shape(self) -> FrictionShape:
        """``BAND`` when ``friction_exponent == 0`` (flat static band), else ``STRIBECK``."""
        return FrictionShape.BAND if self.friction_exponent == 0 else FrictionShape.STRIBECK

    def friction_law(self) -> FrictionLaw:
        """The carriage friction as a :class:`bondgraph.friction.FrictionLaw` [N, m/s]."""
        shape = self.friction_shape
        d = 2.0 if shape is FrictionShape.BAND else self.friction_exponent
        return FrictionLaw(
            FrictionBranch(self.Fc_pos, self.Fs_pos, self.vs_pos, self.b_pos, d, shape),
            FrictionBranch(self.Fc_neg, self.Fs_neg, self.vs_neg, self.b_neg, d, shape))

    def breakaway_voltage(self, direction: int = 1) -> float:
        """Smallest constant voltage that starts the carriage from rest (no load) [V].

        At rest there is no back-EMF and the current is ``V / R``; the motor torque
        ``Ka i`` reaches the nut through the gear and the screw with their *driving* efficiencies
        (the motor side is the active one at rest), so the thrust is
        ``Ka Kg eta_g xi V / (R p)`` and breakaway needs it to exceed ``Fs`` of that direction:
        ``V = Fs R p / (Ka Kg eta_g xi)`` (magnitude; ``direction`` +1 / -1).
        """
        fs = self.Fs_pos if direction >= 0 else self.Fs_neg
        return fs * self.R * self.screw_ratio / (self.Ka * self.Kg * self.eta_g * self.xi)

    # ------------------------------------------------------------------ changing values
    def values(self) -> dict[str, float]:
        """All numbers by name."""
        return {n: getattr(self, n) for n in _SPEC}

    def replace(self, *, name: str | None = None, fitted_to: str | None = None,
                **values: float) -> "StageParams":
        """A copy with some values replaced (keywords are field names, e.g. ``R=4.0``).

        ``fitted_to`` (optional) is recorded as the provenance of every replaced value.
        """
        return self.with_values(values, name=name, fitted_to=fitted_to)

    def with_values(self, values: Mapping[str, float], *, name: str | None = None,
                    fitted_to: str | None = None) -> "StageParams":
        """A copy with the values of a mapping ``{field name: number}`` replaced."""
        bad = sorted(set(values) - set(_SPEC))
        if bad:
            import difflib
            hints = [difflib.get_close_matches(b, list(_SPEC), n=1) for b in bad]
            hint = "; ".join(f"{b!r} (did you mean {h[0]!r}?)" if h else repr(b)
                             for b, h in zip(bad, hints))
            raise StageParameterError(f"unknown stage parameter(s) {hint}; known: "
                                      f"{', '.join(_SPEC)}")
        info = dict(self.info)
        if fitted_to is not None:
            for n in values:
                info[n] = ParamInfo(info[n].unit, info[n].description, fitted_to)
        # checked and made floats by __post_init__ (a bad value names the parameter there)
        return _dc_replace(self, **dict(values),
                           name=self.name if name is None else name, info=info)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the format of ``calibrated.json``)."""
        return {"name": self.name, "parameters": {
            n: {"value": getattr(self, n), "unit": self.info[n].unit,
                "description": self.info[n].description, "fitted_to": self.info[n].fitted_to}
            for n in _SPEC}}

    def to_json(self, path: str | Path) -> None:
        """Write the set to ``path`` as JSON (values, units, descriptions, provenance)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "<dict>") -> "StageParams":
        """Read the format written by :meth:`to_dict`.

        A value may be given in any unit convertible to the one of :data:`PARAM_INFO`, either
        as a number with a ``"unit"`` entry (``{"value": 470, "unit": "mOhm"}``) or as text
        (``{"value": "470 mOhm"}``); it is converted to that unit (see :mod:`stages.units`).
        """
        if not isinstance(data, Mapping) or not isinstance(data.get("parameters"), Mapping):
            raise StageParameterError(f"{source}: expected an object with a 'parameters' "
                                      "mapping {name: {value, unit, description, fitted_to}}")
        ps = data["parameters"]
        missing = [n for n in _SPEC if n not in ps and n not in _OPTIONAL]
        unknown = [n for n in ps if n not in _SPEC]
        if missing or unknown:
            raise StageParameterError(f"{source}: missing parameter(s) {missing}, unknown "
                                      f"parameter(s) {unknown}")
        vals: dict[str, float] = {}
        info: dict[str, ParamInfo] = {}
        for n, entry in ps.items():
            if not isinstance(entry, Mapping) or "value" not in entry:
                raise StageParameterError(f"{source}: parameter {n!r} needs a 'value'")
            unit = _SPEC[n][0]  # a value in a convertible unit is converted (stages.units)
            vals[n] = parameter_value(entry["value"], entry.get("unit"), unit,
                                      what=f"{source}: parameter {n!r}",
                                      error=StageParameterError)
            info[n] = ParamInfo(unit, str(entry.get("description", _SPEC[n][1])),
                                str(entry.get("fitted_to", "")))
        return cls(**vals, name=str(data.get("name", "unnamed")), info=info)

    @classmethod
    def from_json(cls, path: str | Path) -> "StageParams":
        """Read a set written by :meth:`to_json`."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise StageParameterError(f"cannot read stage parameters from {path}: {exc}") from None
        return cls.from_dict(data, source=str(path))

    def table(self) -> list[tuple[str, float, str, str]]:
        """Rows ``(name, value, unit, fitted_to)`` for reports."""
        return [(n, getattr(self, n), self.info[n].unit, self.info[n].fitted_to) for n in _SPEC]


# ---------------------------------------------------------------------- the paper's Table 2
_LAM, _MU = 0.0794, 0.02
_XI_BACK = screw_efficiencies(_LAM, _MU)[1]
_T2 = "Table 2 of the paper (literal)"
_NOT_T2 = ("not in Table 2: hand estimate with the shape of Fig. 2a (flat static band law, "
           "friction_exponent 0: Fs = Fc + b * 2.5 mm/s, flat for |v| < 2.5 mm/s, viscous beyond)")

TABLE2 = StageParams(
    L=0.556e-3, R=0.399, Kb=0.03525, Ka=0.03525, Kg=21.0, J=46.1e-7, lam=_LAM, m=1.37,
    r_s=4e-3, xi=0.79, xi_back=_XI_BACK, mu_s=_MU, V_supply=24.0,
    Fc_pos=400.0, Fs_pos=470.0, vs_pos=2.5e-3, b_pos=2.8e4,
    Fc_neg=400.0, Fs_neg=700.0, vs_neg=2.5e-3, b_neg=1.2e5,
    friction_exponent=0.0, v_reg=1e-4, name="table2",
    info={**{n: ParamInfo(_SPEC[n][0], _SPEC[n][1], _T2)
             for n in ("L", "R", "Kb", "Ka", "Kg", "lam", "m", "r_s", "xi", "mu_s")},
          "J": ParamInfo("kg*m^2", _SPEC["J"][1], _T2 + ": 46.1 g*cm^2, a rotor inertia"),
          "xi_back": ParamInfo("1", _SPEC["xi_back"][1],
                               "not in Table 2: from lam and mu_s, 30 deg trapezoidal thread"),
          "V_supply": ParamInfo("V", _SPEC["V_supply"][1], "Section 2 of the paper (24 V)"),
          **{n: ParamInfo(_SPEC[n][0], _SPEC[n][1], _NOT_T2)
             for n in _SPEC if n.split("_")[0] in ("Fc", "Fs", "vs", "b")},
          "friction_exponent": ParamInfo("1", _SPEC["friction_exponent"][1], _NOT_T2),
          "v_reg": ParamInfo("m/s", _SPEC["v_reg"][1], "numerical choice"),
          })


def load_params(path: str | Path | None = None) -> StageParams:
    """Load a parameter set; default the packaged ``calibrated.json``."""
    if path is not None:
        return StageParams.from_json(path)
    text = Path(__file__).with_name("calibrated.json").read_text(encoding="utf-8")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise StageParameterError(f"stages/calibrated.json is not valid JSON: {exc}") from None
    return StageParams.from_dict(data, source="stages/calibrated.json")


#: The calibrated twin, read from ``stages/calibrated.json`` at import time.
CALIBRATED = load_params()
