"""Everything a fitted supervisor knows, as one immutable, JSON-serialisable value.

:class:`SupervisorConfig` holds the twin (:class:`~stages.supervisor.twin.TwinModel`), the
observer bandwidth, the residual band ``sigma(v)``, the CUSUM design (drift ``k``, threshold
``h`` and the mean time between false alarms it was designed for), the encoder plausibility
bounds, the isolation window and the switching hysteresis. :func:`save_supervisor` /
:func:`load_supervisor` write and read it (``"format": "stage-twin supervisor v1"``).

Examples
--------
>>> from stages import CALIBRATED
>>> cfg = SupervisorConfig.from_params(CALIBRATED)
>>> cfg.fitted
False
>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "sup.json"
>>> _ = save_supervisor(cfg, path)
>>> load_supervisor(path) == cfg
True
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

from ..errors import StageError, StageParameterError
from ..params import StageParams
from .kernel import KConfig
from .learn import Forests
from .twin import TwinModel, observer_gains

__all__ = ["SupervisorConfig", "SupervisorFileError", "save_supervisor", "load_supervisor",
           "FORMAT"]

FORMAT = "stage-twin supervisor v1"

# numbers that must be > 0 (name -> unit); the others are checked in __post_init__
_POSITIVE = {"dt": "s", "bandwidth": "rad/s", "sigma_lo": "N", "sigma_hi": "N", "v_sigma": "m/s",
             "cusum_k": "sigma", "cusum_h": "sigma", "sigma_i": "A", "cusum_h_i": "sigma",
             "enc_jump": "counts", "stuck_ticks": "ticks", "stuck_volts": "V",
             "iso_ticks": "ticks", "clear_z": "sigma", "clear_ticks": "ticks",
             "freeze_z": "sigma", "rls_p0": "N^2", "soft_force": "N", "k_wall": "N/m",
             "v_stop": "m/s", "arl0": "s", "rev_ticks": "ticks", "post_ticks": "ticks",
             "post_share": "-", "prop_ticks": "ticks"}


class SupervisorFileError(StageError, ValueError):
    """A supervisor file is malformed, or the supervisor is used before it was fitted."""


@dataclass(frozen=True)
class SupervisorConfig:
    """A supervisor's numbers (see :mod:`stages.supervisor.kernel` for their roles).

    Attributes
    ----------
    twin : TwinModel
        The carriage force balance of the unit.
    dt : float
        Control tick [s].
    bandwidth : float
        Disturbance-observer bandwidth [rad/s].
    sigma_lo, sigma_hi, v_sigma : float
        Residual band: ``sigma(v) = sigma_hi + (sigma_lo - sigma_hi) exp(-(v / v_sigma)^2)``
        [N] (wider near standstill, where the friction turns).
    cusum_k, cusum_h : float
        CUSUM drift and threshold [sigma].
    sigma_i, cusum_h_i : float
        Electrical residual scale [A] and its CUSUM threshold [sigma].
    enc_jump : float
        Largest plausible second difference of the counts [counts].
    stuck_ticks, stuck_volts : float
        Counts frozen this many ticks while the applied voltage changed by more than
        ``stuck_volts`` [V]: stuck (fitted above the largest such change in nominal running).
    iso_ticks : float
        Length of the isolation window [ticks].
    clear_z, clear_ticks : float
        Hysteresis of the clearing: every CUSUM (capped at its threshold while a fault lasts)
        below ``clear_z`` [sigma] for ``clear_ticks``.
    freeze_z : float
        Adaptation frozen while ``|z| >= freeze_z`` [-].
    rls_lambda, rls_lambda_fault : float
        RLS forgetting factors in nominal running and after a friction/load change [-].
    rls_p0 : float
        RLS initial covariance of the friction offsets [N^2].
    soft_force : float
        Disturbance opposing the motion above which a detection switches to soft at once [N].
    k_wall : float
        Smallest stiffness read as an obstruction [N/m].
    v_stop : float
        Speed below which the carriage counts as stopped [m/s].
    arl0 : float
        Mean time between false alarms the thresholds were designed for [s].
    rev_ticks : float
        Re-isolation [ticks]: an obstruction or load verdict becomes a friction change after
        this many ticks of the carriage moving back against a disturbance that opposes that
        motion too (friction turns with the velocity; a wall or a load does not).
    post_ticks, post_share : float
        Re-isolation of a supply verdict without current sensing: after ``post_ticks`` ticks of
        motion [ticks] the disturbance is fitted on the drive force ``G V`` and the twin's
        friction shape (or a constant); when the drive explains less than ``post_share`` [-]
        of it, the verdict becomes a friction (or load) change and the twin adapts.
    prop_ticks : float
        While a friction verdict holds, a direction of motion not yet driven since the verdict
        takes the relative friction change adapted in the other one, until it has had this many
        ticks of its own [ticks] (a friction change acts on the one bearing, both ways).
    settle_ticks : float
        Start-up hold-off [ticks]: the residual CUSUMs are held at zero while the observer
        converges from its first reading (the encoder tests run from the first tick).
    classifier : Forests or None
        The learned isolation (:mod:`stages.supervisor.learn`: decision forests on the window's
        features, trained on simulated faults); ``None``: the signature table of
        :mod:`stages.supervisor.isolation`.
    fitted : bool
        Whether the numbers come from :func:`~stages.supervisor.fitting.fit_supervisor`.
    notes : mapping
        What the fit saw (logs, seconds, residual statistics).
    """

    twin: TwinModel
    dt: float = 1e-3
    bandwidth: float = 250.0
    sigma_lo: float = 150.0
    sigma_hi: float = 60.0
    v_sigma: float = 5e-4
    cusum_k: float = 2.0
    cusum_h: float = 30.0
    sigma_i: float = 0.05
    cusum_h_i: float = 30.0
    enc_jump: float = 40.0
    stuck_ticks: float = 25.0
    stuck_volts: float = 2.0
    iso_ticks: float = 60.0
    clear_z: float = 2.0
    clear_ticks: float = 200.0
    freeze_z: float = 2.5
    rls_lambda: float = 0.9995
    rls_lambda_fault: float = 0.99
    rls_p0: float = 1e4
    soft_force: float = 1500.0
    k_wall: float = 1.5e6
    v_stop: float = 3e-4
    arl0: float = 3.6e6
    settle_ticks: float = 500.0
    rev_ticks: float = 30.0
    post_ticks: float = 400.0
    post_share: float = 0.1
    prop_ticks: float = 50.0
    classifier: Forests | None = field(default=None, compare=False)
    fitted: bool = False
    notes: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.classifier is not None and not isinstance(self.classifier, Forests):
            raise StageParameterError(f"SupervisorConfig: classifier must be a Forests or None, "
                                      f"got {type(self.classifier).__name__}")
        if not isinstance(self.twin, TwinModel):
            raise StageParameterError(f"SupervisorConfig: twin must be a TwinModel, got "
                                      f"{type(self.twin).__name__}")
        for name, unit in _POSITIVE.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise StageParameterError(f"supervisor {name} must be a finite number [{unit}], "
                                          f"got {v!r}")
            if v <= 0:
                raise StageParameterError(f"supervisor {name} = {v} [{unit}] has the wrong sign: "
                                          f"it must be > 0 (a threshold or scale); refit with "
                                          f"'stage-twin supervisor fit' or give a positive value")
        st = self.settle_ticks
        if isinstance(st, bool) or not isinstance(st, (int, float)) or not 0 <= st < 1e9:
            raise StageParameterError(f"supervisor settle_ticks must be a number of ticks >= 0, "
                                      f"got {st!r}")
        for name in ("rls_lambda", "rls_lambda_fault"):
            v = getattr(self, name)
            if not 0 < v <= 1:
                raise StageParameterError(f"supervisor {name} = {v} must be in (0, 1] (a "
                                          f"forgetting factor)")
        if self.clear_z >= self.cusum_h:
            raise StageParameterError(f"supervisor clear_z = {self.clear_z} must be below "
                                      f"cusum_h = {self.cusum_h} (the clearing hysteresis)")

    @classmethod
    def from_params(cls, params: StageParams, **overrides: Any) -> "SupervisorConfig":
        """An unfitted configuration with the twin of ``params`` and default thresholds."""
        return cls(TwinModel.from_params(params), **overrides)

    def replace(self, **changes: Any) -> "SupervisorConfig":
        """A copy with fields replaced (checked again)."""
        return replace(self, **changes)

    def kernel(self) -> KConfig:
        """The numbers of :func:`stages.supervisor.kernel.tick`."""
        lx, lv, ld = observer_gains(self.twin.M, self.dt, self.bandwidth)
        return KConfig(
            dt=self.dt, twin=self.twin, lx=lx, lv=lv, ld=ld, sigma_lo=self.sigma_lo,
            sigma_hi=self.sigma_hi, v_sigma=self.v_sigma, cusum_k=self.cusum_k,
            cusum_h=self.cusum_h, sigma_i=self.sigma_i, cusum_h_i=self.cusum_h_i,
            enc_jump=self.enc_jump, stuck_ticks=self.stuck_ticks, stuck_volts=self.stuck_volts,
            iso_ticks=self.iso_ticks, clear_z=self.clear_z, clear_ticks=self.clear_ticks,
            freeze_z=self.freeze_z, rls_lambda=self.rls_lambda,
            rls_lambda_fault=self.rls_lambda_fault, rls_p0=self.rls_p0,
            soft_force=self.soft_force, k_wall=self.k_wall, v_stop=self.v_stop,
            settle_ticks=float(self.settle_ticks), classifier=self.classifier,
            rev_ticks=float(self.rev_ticks), post_ticks=float(self.post_ticks),
            post_share=float(self.post_share), prop_ticks=float(self.prop_ticks))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data."""
        out: dict[str, Any] = {"format": FORMAT}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.to_dict() if isinstance(v, (TwinModel, Forests)) else (
                dict(v) if f.name == "notes" else v)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "supervisor") -> "SupervisorConfig":
        """Inverse of :meth:`to_dict` (checks the format tag and every number)."""
        if not isinstance(d, Mapping) or d.get("format") != FORMAT:
            raise SupervisorFileError(f"{where}: not a supervisor file (no 'format': '{FORMAT}'); "
                                      "write it with 'stage-twin supervisor fit'")
        known = {f.name for f in fields(cls)}
        bad = sorted(set(d) - known - {"format"})
        if bad:
            raise SupervisorFileError(f"{where}: unknown field(s) {', '.join(bad)}")
        if "twin" not in d:
            raise SupervisorFileError(f"{where}: the field 'twin' is missing")
        kw = {k: v for k, v in d.items() if k in known and k != "twin"}
        if kw.get("classifier") is not None:
            kw["classifier"] = Forests.from_dict(kw["classifier"], where)
        return cls(TwinModel.from_dict(d["twin"]), **kw)

    def require_fitted(self, what: str) -> None:
        """Raise :class:`SupervisorFileError` unless the configuration was fitted."""
        if not self.fitted:
            raise SupervisorFileError(f"{what}: the supervisor is not fitted; fit it first with "
                                      "'stage-twin supervisor fit NOMINAL.csv... --out "
                                      "supervisor.json' (or fit_supervisor(logs))")


def save_supervisor(cfg: SupervisorConfig, path: str | os.PathLike[str]) -> Path:
    """Write ``cfg`` as JSON (atomically: a temporary file renamed into place)."""
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(json.dumps(cfg.to_dict(), indent=2, sort_keys=False) + "\n")
    os.replace(tmp, p)
    return p


def load_supervisor(path: str | os.PathLike[str]) -> SupervisorConfig:
    """Read a supervisor file written by :func:`save_supervisor`.

    Raises
    ------
    SupervisorFileError
        When the file cannot be read or is not a supervisor file.
    StageParameterError
        When a number is missing its sign or is not finite.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except OSError as exc:
        raise SupervisorFileError(f"{p}: cannot read the supervisor file: {exc.strerror}") \
            from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SupervisorFileError(f"{p}: not JSON ({exc}); write it with 'stage-twin supervisor "
                                  "fit'") from None
    return SupervisorConfig.from_dict(data, str(p))


