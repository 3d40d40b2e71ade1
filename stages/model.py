"""The linear stage, composed from bond-graph components (not written as equations).

::

    H-bridge --- ammeter --- DC motor (R, L, emf, rotor J) === gear 21:1 === lead screw ---+
                                                                                           |
        carriage mass m  +  friction (asymmetric, to the frame)  +  load P  [+ wall]  -----+
        position sensor (x [m], encoder counts)  velocity sensor (v [m/s])

Compiled, the ODE has the states ``motor.L.i`` (current [A]), ``motor.rotor.w`` (motor speed
[rad/s]) and ``position.s`` (carriage position [m]); the carriage mass is dependent storage,
reflected onto the rotor exactly. With ``theta`` the screw angle (``motor.rotor.w = Kg dtheta/dt``)
and ``p = lead / (2 pi) = r_s tan(lam)``, the equations read as the paper's Eq. (1)-(4) with the
energy-consistent lead-screw terms::

    L di/dt = V - R i - Kb Kg dtheta/dt                                  (1)
    T = Ka Kg eta_g i                                                    (2)
    x = p theta                                                          (3)
    (J Kg^2 eta_g + m p^2 / xi) d2theta/dt2 = T - p F_f(v) / xi - p P / xi     (4)

(written for the driving direction; back-driven, the gear and the screw use their back-driven
efficiencies ``eta_g_back`` and ``xi_back``, and at rest their driving ones, see
:func:`bondgraph.components.leadscrew.directional_efficiency`). The torque constant ``Ka`` and
the back-EMF constant ``Kb`` are separate: the EMF is a gyrator of modulus ``Kb`` followed by a
torque factor ``Ka / Kb`` (a transformer of ratio 1; ``Ka < Kb`` dissipates the difference, like
an efficiency of the motor's conversion).

Examples
--------
>>> from stages import CALIBRATED
>>> stage = build_stage(CALIBRATED)
>>> stage.system.state_names
('motor.L.i', 'motor.rotor.w', 'position.s')
"""

from __future__ import annotations

import dataclasses
import functools
import os
from dataclasses import dataclass, field, fields
from enum import Enum
from pathlib import Path
from typing import Any, ClassVar, Mapping

import numpy as np
import sympy

from bondgraph import ODESystem
from bondgraph.components.rotational import Inertia
from bondgraph.components import (EMF, CurrentSensor, Ground, Inductor, Model,
                                  PositionSensor, Resistor, VelocitySensor)
from bondgraph.components import translational as tr
from bondgraph.components.base import BuildContext, Component, Domain, Port, Subsystem
from bondgraph.components.friction import (FrictionRealisation, TranslationalFriction,
                                           friction_parameter_names)
from bondgraph.components.leadscrew import LossyLeadScrew, directional_efficiency
from bondgraph.elements import TF, Se
from bondgraph.friction import FrictionLaw
from bondgraph.symbols import Input, Parameter

from .encoder import Encoder
from .errors import StageModelError
from .obstruction import WALL_INPUT, Obstruction, WallContact, close_contact
from .params import CALIBRATED, StageParams

__all__ = ["FrictionModel", "BridgeMode", "StageModel", "build_stage", "HBridge", "bridge_voltage"]


class FrictionModel(Enum):
    """Realisation of the carriage friction."""

    SMOOTH = "smooth"            # tanh-regularised law inside the ODE (any solver)
    STICK_SLIP = "stick_slip"    # Karnopp: friction force as an input, fixed-step stepper


class BridgeMode(Enum):
    """How the H-bridge turns the command into the motor's terminal voltage (structural).

    ``AVERAGED`` (default): the motor sees the saturated command at any current (a synchronous
    bridge: it regenerates, so the back-EMF brakes whenever it exceeds the command).
    ``ONE_QUADRANT``: the VNH5019 driven as the paper's hardware drives it, the direction on
    INA/INB and the duty on the PWM pin. "A 0 on the PWM pin turns off both LS switches"
    (VNH5019A-E datasheet, Sec. 2.4): in the off-time the current freewheels through the other
    high side's body diode, so the bridge conducts only in the direction of the command's sign.
    While the back-EMF ``E`` exceeds a command ``u`` of the same sign the current decays to zero
    and the terminals float at ``E`` (the carriage coasts against friction); a command of the
    other sign plugs (brakes) as in the averaged bridge. Averaged over the 20 kHz period:
    ``V = max(u, E)`` for ``u >= 0`` and ``min(u, E)`` for ``u < 0``
    (:func:`bridge_voltage`).
    """

    AVERAGED = "averaged"
    ONE_QUADRANT = "one_quadrant"


def bridge_voltage(command: Any, emf: Any, mode: BridgeMode = BridgeMode.AVERAGED) -> Any:
    """Terminal voltage [V] of the bridge for a saturated ``command`` [V] and back-EMF ``emf``
    [V] (numbers, arrays or sympy expressions).

    Examples
    --------
    >>> bridge_voltage(10.0, 18.0), bridge_voltage(10.0, 18.0, BridgeMode.ONE_QUADRANT)
    (10.0, 18.0)
    >>> bridge_voltage(-5.0, 18.0, BridgeMode.ONE_QUADRANT)  # reversed command: plugs
    -5.0
    """
    if mode is BridgeMode.AVERAGED:
        return command
    if isinstance(command, sympy.Basic) or isinstance(emf, sympy.Basic):
        return sympy.Piecewise((sympy.Max(command, emf), command >= 0),
                               (sympy.Min(command, emf), True))
    u, e = np.asarray(command, dtype=float), np.asarray(emf, dtype=float)
    out = np.where(u >= 0, np.maximum(u, e), np.minimum(u, e))
    return float(out) if out.ndim == 0 else out


#: Input of the one-quadrant bridge that :func:`_close_bridge` replaces by ``Kb * w``.
_EMF_INPUT = "hbridge.emf"


@dataclass(frozen=True, eq=False, repr=False)
class HBridge(Component):
    """H-bridge as a controlled voltage source saturating at the supply voltage.

    ``v(p) - v(n) = min(max(V, -V_supply), V_supply)``. Connectors: ``p``, ``n``.
    Inputs: ``command`` (the commanded voltage [V]); with ``mode = ONE_QUADRANT`` also ``emf``
    (the motor's back-EMF [V], see :class:`BridgeMode`). Parameters: ``V_supply`` [V] (> 0).
    The switched 20 kHz bridge, for fidelity studies, is :mod:`stages.pwm` (a duty command ->
    switched voltage, its exact mean and ripple; :func:`stages.pwm.run_pwm`).
    """

    name: str
    command: Input = None  # type: ignore[assignment]
    V_supply: float = 24.0
    mode: BridgeMode = BridgeMode.AVERAGED
    emf: Input | None = None
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL))

    def check(self) -> None:
        if not isinstance(self.command, Input):
            raise StageModelError(f"HBridge {self.name!r}: command must be an Input (the "
                                  f"commanded voltage), got {self.command!r}")
        if not (isinstance(self.V_supply, (int, float)) and self.V_supply > 0):
            raise StageModelError(f"HBridge {self.name!r}: V_supply must be > 0 [V], got "
                                  f"{self.V_supply!r}")
        if not isinstance(self.mode, BridgeMode):
            raise StageModelError(f"HBridge {self.name!r}: mode must be a BridgeMode, got "
                                  f"{self.mode!r}")
        if self.mode is BridgeMode.ONE_QUADRANT and not isinstance(self.emf, Input):
            raise StageModelError(f"HBridge {self.name!r}: a ONE_QUADRANT bridge needs emf, an "
                                  "Input for the motor's back-EMF [V]")

    def build(self, ctx: BuildContext) -> None:
        q = ctx.qual(self)
        vs = Parameter(f"{q}.V_supply", float(self.V_supply), "V", "supply voltage")
        v = sympy.Min(sympy.Max(self.command.symbol, -vs.symbol), vs.symbol)
        uses: tuple[Any, ...] = (vs, self.command)
        if self.mode is BridgeMode.ONE_QUADRANT:
            assert self.emf is not None
            v = bridge_voltage(v, self.emf.symbol, self.mode)
            uses += (self.emf,)
        ctx.bg.connect(ctx.branch(self, self.p, self.n),  # type: ignore[attr-defined]
                       Se(q, v, unit="V", uses=uses))


@dataclass(frozen=True, eq=False, repr=False)
class _TorqueFactor(Component):
    """``tau_out = ratio * tau_in`` at equal speed (a transformer of modulus 1, efficiency
    ``ratio`` = Ka / Kb): the motor's torque constant apart from its back-EMF constant."""

    name: str
    ratio: float = 1.0
    PORTS: ClassVar = (("flange_a", Domain.ROTATIONAL), ("flange_b", Domain.ROTATIONAL))

    def build(self, ctx: BuildContext) -> None:
        r = ctx.param(self, "ratio", self.ratio, "1", "torque constant / back-EMF constant")
        ctx.bg.connect(ctx.node(self.flange_a),  # type: ignore[attr-defined]
                       (tf := TF(ctx.qual(self), ratio=sympy.Integer(1), efficiency=r.symbol,
                                 uses=(r,))).port(0))
        ctx.bg.connect(tf.port(1), ctx.node(self.flange_b))  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False, repr=False)
class _StageMotor(Subsystem):
    """DC motor with separate back-EMF (``Kb``) and torque (``Ka``) constants.

    States: ``L.i`` [A], ``rotor.w`` [rad/s]. Parameters ``R.R`` [Ohm], ``L.L`` [H], ``emf.k``
    (= Kb) [V*s/rad], ``torque.ratio`` (= Ka / Kb) [-], ``rotor.J`` [kg*m^2].
    """

    name: str
    R: float = 1.0
    L: float = 1e-3
    Kb: float = 0.01
    Ka: float = 0.01
    J: float = 1e-6
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL),
                       ("shaft", Domain.ROTATIONAL))

    def contents(self) -> tuple[Model, Mapping[str, Port]]:
        m = Model(self.name)
        r = m.add(Resistor("R", R=self.R))
        ind = m.add(Inductor("L", L=self.L))
        emf = m.add(EMF("emf", k=self.Kb))
        tq = m.add(_TorqueFactor("torque", ratio=self.Ka / self.Kb))
        rotor = m.add(Inertia("rotor", J=self.J))
        m.connect(r.n, ind.p)
        m.connect(ind.n, emf.p)
        m.connect(emf.flange, tq.flange_a)
        m.connect(tq.flange_b, rotor.flange)
        return m, {"p": r.p, "n": emf.n, "shaft": rotor.flange}


@dataclass(frozen=True, eq=False, repr=False)
class _LossyGear(Component):
    """Gear ``w_a = ratio * w_b`` with a driving (``eta_drive``, from ``flange_a``) and a
    back-driven (``eta_back``) efficiency, switched by the power direction like the lead screw
    (:func:`bondgraph.components.leadscrew.directional_efficiency`; at rest: driving)."""

    name: str
    ratio: float = 1.0
    eta_drive: float = 1.0
    eta_back: float = 1.0
    power_reg: float = 1e-2
    PORTS: ClassVar = (("flange_a", Domain.ROTATIONAL), ("flange_b", Domain.ROTATIONAL))

    def build(self, ctx: BuildContext) -> None:
        ratio = ctx.param(self, "ratio", self.ratio, "1", "gear ratio w_a / w_b")
        params = {"eta_drive": ctx.param(self, "eta_drive", self.eta_drive, "1",
                                         "efficiency driven from the motor"),
                  "eta_back": ctx.param(self, "eta_back", self.eta_back, "1",
                                        "efficiency back-driven from the screw"),
                  "power_reg": ctx.param(self, "power_reg", self.power_reg, "W",
                                         "width of the power-direction switch")}
        tf = TF(ctx.qual(self), ratio=1 / ratio.symbol, uses=(ratio,),
                efficiency_law=directional_efficiency, params=params)
        ctx.bg.connect(ctx.node(self.flange_a), tf.port(0))  # type: ignore[attr-defined]
        ctx.bg.connect(tf.port(1), ctx.node(self.flange_b))  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False, repr=False)
class _Load(Component):
    """External load force ``P`` [N] on ``flange``, opposing positive motion (Eq. (4))."""

    name: str
    P: Input = None  # type: ignore[assignment]
    PORTS: ClassVar = (("flange", Domain.TRANSLATIONAL),)

    def build(self, ctx: BuildContext) -> None:
        ctx.bg.connect(Se(ctx.qual(self), -self.P.symbol, unit="N", uses=(self.P,)),
                       ctx.node(self.flange))  # type: ignore[attr-defined]


@dataclass(frozen=True)
class StageModel:
    """The compiled stage and the names needed to drive it.

    Attributes
    ----------
    system : ODESystem
        The compiled model; its parameter defaults are the values of ``params``.
    params : StageParams
        The parameter set it was built with.
    friction : FrictionModel
        The friction realisation.
    encoder : Encoder
        Counts conversion (``encoder.counts(x)``).
    voltage_input, load_input : str
        Names of the commanded voltage [V] and load force [N] inputs.
    friction_input : str or None
        Name of the friction-force input [N] (STICK_SLIP only).
    wall_input : str or None
        Name of the wall gate input (with a wall obstruction).
    position_output, velocity_output, current_output : str
        Outputs: carriage position [m], carriage velocity [m/s], motor current [A].
    position_state : str
        State holding the carriage position [m].
    obstruction : Obstruction or None
        The obstruction it was built for.
    bridge : BridgeMode
        The H-bridge's structure (default ``AVERAGED``).
    """

    system: ODESystem
    params: StageParams
    friction: FrictionModel
    encoder: Encoder
    voltage_input: str = "V"
    load_input: str = "P"
    friction_input: str | None = None
    wall_input: str | None = None
    position_output: str = "position.s"
    velocity_output: str = "velocity.v"
    current_output: str = "ammeter.i"
    position_state: str = "position.s"
    obstruction: Obstruction | None = field(default=None, compare=False)
    bridge: BridgeMode = BridgeMode.AVERAGED

    def parameter_values(self, params: StageParams | None = None) -> dict[str, float]:
        """ODE parameter values (by name) for a parameter set; no recompilation needed.

        Pass the result as ``params=`` to ``simulate``, ``Stepper`` or ``linearize``.
        """
        p = self.params if params is None else params
        _check_structure(self.params, p)
        vals = _ode_values(p, self.friction)
        wall = self.obstruction.wall if self.obstruction is not None else None
        if wall is not None:
            vals.update(wall.parameter_values())
        names = set(self.system.parameter_names)
        return {k: v for k, v in vals.items() if k in names}

    def friction_law(self, params: StageParams | None = None) -> FrictionLaw:
        """The carriage friction law of a parameter set (default: the model's)."""
        return (self.params if params is None else params).friction_law()

    def initial_state(self, position: float = 0.0, params: StageParams | None = None
                      ) -> np.ndarray:
        """State at rest at carriage ``position`` [m] (zero current and speed)."""
        x = {self.position_state: float(position)}
        if self.wall_input is not None:
            x["wall.q"] = float(position)
        return self.system.state_vector(x)

    def counts(self, position: Any) -> Any:
        """Encoder counts of a carriage position [m] (integers)."""
        return self.encoder.counts(position)


def _ode_values(p: StageParams, friction: FrictionModel) -> dict[str, float]:
    vals = {
        "hbridge.V_supply": p.V_supply,
        "motor.R.R": p.R, "motor.L.L": p.L, "motor.emf.k": p.Kb, "motor.rotor.J": p.J,
        "motor.torque.ratio": p.Ka / p.Kb,
        "gear.ratio": p.Kg, "gear.eta_drive": p.eta_g, "gear.eta_back": p.eta_g_back,
        "screw.r_s": p.r_s, "screw.lead_angle": p.lam,
        "screw.eta_drive": p.xi, "screw.eta_back": p.xi_back,
        "carriage.m": p.m,
    }
    if friction is FrictionModel.SMOOTH:
        law = p.friction_law().values()
        for role, name in friction_parameter_names("bearing").items():
            vals[name] = p.v_reg if role == "v_reg" else law[role]
    return vals


def _check_structure(built: StageParams, p: StageParams) -> None:
    if p.friction_exponent != built.friction_exponent:
        raise StageModelError(f"friction_exponent is structural (it shapes the compiled law; "
                              f"built with {built.friction_exponent:g}, given "
                              f"{p.friction_exponent:g}); call build_stage(params) again to "
                              "change it")


def _close_bridge(system: ODESystem) -> ODESystem:
    """Feed the motor's back-EMF ``Kb * w`` into the one-quadrant bridge's ``emf`` input."""
    w = system.state_symbols[system.state_index("motor.rotor.w")]
    emf = system.parameter("motor.emf.k").symbol * w
    sig = system.input_symbols[system.input_index(_EMF_INPUT)]
    sub = {sig: emf}
    with sympy.evaluate(False):     # as close_contact: no re-evaluation of the Min/Max above
        return dataclasses.replace(
            system, inputs=tuple(u for u in system.inputs if u.symbol != sig),
            rhs=tuple(e.xreplace(sub) for e in system.rhs),
            outputs=tuple(dataclasses.replace(o, expr=o.expr.xreplace(sub))
                          for o in system.outputs),
            bond_values=tuple((e.xreplace(sub), f.xreplace(sub)) for e, f in system.bond_values))


def _stage_model(friction: FrictionModel, exponent: float, wall_side: int | None,
                 bridge: BridgeMode = BridgeMode.AVERAGED) -> Model:
    """The stage's component model for one structural choice (its defaults: CALIBRATED)."""
    p = CALIBRATED.replace(friction_exponent=exponent)
    V = Input("V", "V", "commanded motor voltage (before the H-bridge saturation)")
    P = Input("P", "N", "load force on the carriage, opposing positive motion")
    m = Model("stage")
    emf = (Input(_EMF_INPUT, "V", "back-EMF seen by the bridge")
           if bridge is BridgeMode.ONE_QUADRANT else None)
    src = m.add(HBridge("hbridge", command=V, V_supply=p.V_supply, mode=bridge, emf=emf))
    gnd = m.add(Ground("gnd"))
    amm = m.add(CurrentSensor("ammeter"))
    mot = m.add(_StageMotor("motor", R=p.R, L=p.L, Kb=p.Kb, Ka=p.Ka, J=p.J))
    gear = m.add(_LossyGear("gear", ratio=p.Kg, eta_drive=p.eta_g, eta_back=p.eta_g_back))
    screw = m.add(LossyLeadScrew("screw", r_s=p.r_s, lead_angle=p.lam, eta_drive=p.xi,
                                 eta_back=p.xi_back, power_reg=1e-2))  # the stage's value
    cart = m.add(tr.Mass("carriage", m=p.m))
    real = (FrictionRealisation.SMOOTH if friction is FrictionModel.SMOOTH
            else FrictionRealisation.INPUT)
    fric = m.add(TranslationalFriction("bearing", law=p.friction_law(), v_reg=p.v_reg,
                                       realisation=real))
    load = m.add(_Load("load", P=P))
    frame = m.add(tr.Fixed("frame"))
    pos = m.add(PositionSensor("position"))
    vel = m.add(VelocitySensor("velocity"))
    m.connect(src.p, amm.p)
    m.connect(amm.n, mot.p)
    m.connect(mot.n, src.n, gnd.p)
    m.connect(mot.shaft, gear.flange_a)
    m.connect(gear.flange_b, screw.shaft)
    nut = [screw.nut, cart.flange, fric.flange_b, load.flange, pos.flange, vel.flange]
    ground = [fric.flange_a, frame.flange]
    if wall_side is not None:
        wall = m.add(WallContact("wall", side=wall_side))
        nut.append(wall.flange_b)
        ground.append(wall.flange_a)
    m.connect(*nut)
    m.connect(*ground)
    return m


def _derive(friction: FrictionModel, exponent: float, wall_side: int | None,
            bridge: BridgeMode = BridgeMode.AVERAGED) -> ODESystem:
    system = _stage_model(friction, exponent, wall_side, bridge).compile()
    if bridge is BridgeMode.ONE_QUADRANT:
        system = _close_bridge(system)
    return system if wall_side is None else close_contact(system, "wall", wall_side)


def _causality(friction: FrictionModel, exponent: float, wall_side: int | None,
               bridge: BridgeMode = BridgeMode.AVERAGED) -> Any:
    """The causal bond graph of a stage loaded from the system cache (rebuilt on first use;
    the wall's contact closure changes equations only, not the graph)."""
    return _stage_model(friction, exponent, wall_side, bridge).bond_graph().causality()


# the modules whose code shapes the stage's equations (bondgraph's own are always hashed)
_SOURCES = tuple(str(Path(__file__).resolve().parent / f)
                 for f in ("model.py", "obstruction.py", "params.py"))


@functools.lru_cache(maxsize=16)
def _compile(friction: FrictionModel, exponent: float, wall_side: int | None,
             bridge: BridgeMode = BridgeMode.AVERAGED,
             cache: str | bool | None = None) -> ODESystem:
    """Compile the stage structure once per structural choice (values are parameters), or load
    it from the persistent system cache (:mod:`bondgraph.syscache`).

    ``exponent`` is the set's ``friction_exponent``: 0 compiles the flat static band law."""
    from bondgraph.syscache import cached_system
    key = {"model": "stages.model", "friction": friction.value, "exponent": exponent,
           "wall_side": wall_side, "bridge": bridge.value,
           "defaults": {f.name: getattr(CALIBRATED, f.name) for f in fields(CALIBRATED)
                        if f.name != "info"}}  # info: provenance texts, not the model
    return cached_system(key, functools.partial(_derive, friction, exponent, wall_side, bridge),
                         cache=cache, sources=_SOURCES,
                         causality=functools.partial(_causality, friction, exponent, wall_side,
                                                     bridge))


def build_stage(params: StageParams = CALIBRATED, *, friction: FrictionModel = FrictionModel.SMOOTH,
                obstruction: Obstruction | None = None, ppr: int = 500,
                quadrature: int = 4, bridge: BridgeMode = BridgeMode.AVERAGED,
                cache: str | os.PathLike[str] | bool | None = None) -> StageModel:
    """Build (compile) the linear stage.

    Parameters
    ----------
    params : StageParams
        Parameter set (default :data:`~stages.params.CALIBRATED`); it becomes the defaults of the
        compiled system. Other sets are applied without recompiling via
        :meth:`StageModel.parameter_values`.
    friction : FrictionModel
        ``SMOOTH`` (in the ODE) or ``STICK_SLIP`` (friction force as an input, for
        :func:`stages.sim.run_closed_loop` / :class:`bondgraph.stickslip.StickSlipStepper`).
    obstruction : Obstruction, optional
        With a :class:`~stages.obstruction.Wall`, the contact element and its gate input are
        added.
    ppr, quadrature : int
        Encoder lines per revolution [1/rev] and edges per line [-].
    bridge : BridgeMode
        ``AVERAGED`` (default, the shipped twin) or ``ONE_QUADRANT`` (opt-in: the VNH5019's
        PWM-pin drive, no regenerative current; see :class:`BridgeMode`).
    cache : path or bool, optional
        Directory of the persistent cache of derived systems (:mod:`bondgraph.syscache`;
        default ``$BONDGRAPH_SYSTEM_CACHE`` or ``systems/`` under ``$BONDGRAPH_CACHE`` /
        ``$XDG_CACHE_HOME/bondgraph`` / ``~/.cache/bondgraph``); ``False`` derives the
        equations without it. A first build derives them (about 0.3-1 s of sympy) and stores
        them; later processes load them in milliseconds. The numbers are bit-identical.

    Returns
    -------
    StageModel

    Examples
    --------
    >>> stage = build_stage()
    >>> sorted(stage.parameter_values())[:3]
    ['bearing.Fc_neg', 'bearing.Fc_pos', 'bearing.Fs_neg']
    """
    if not isinstance(params, StageParams):
        raise StageModelError(f"build_stage: params must be a StageParams (e.g. "
                              f"stages.CALIBRATED), got {type(params).__name__}")
    if not isinstance(friction, FrictionModel):
        raise StageModelError(f"build_stage: friction must be a FrictionModel (SMOOTH or "
                              f"STICK_SLIP), got {friction!r}")
    if obstruction is not None and not isinstance(obstruction, Obstruction):
        raise StageModelError(f"build_stage: obstruction must be an Obstruction, got "
                              f"{obstruction!r}")
    if not isinstance(bridge, BridgeMode):
        raise StageModelError(f"build_stage: bridge must be a BridgeMode (AVERAGED or "
                              f"ONE_QUADRANT), got {bridge!r}")
    _check_structure(params, params)
    wall = obstruction.wall if obstruction is not None else None
    if cache is not None and not isinstance(cache, (bool, str, os.PathLike)):
        raise StageModelError(f"build_stage: cache must be a directory, True or False, got "
                              f"{cache!r}")
    where = cache if cache is None or isinstance(cache, bool) else os.fspath(cache)
    base = _compile(friction, params.friction_exponent, None if wall is None else wall.side,
                    bridge, where)
    probe = StageModel(base, params, friction, Encoder.for_params(params, ppr, quadrature),
                       obstruction=obstruction, bridge=bridge)
    system = base.with_parameters(probe.parameter_values(params))
    # the lambdified functions take the parameters as arguments, so the new defaults can share
    # those of the structure (a cache of bondgraph.numeric; it saves seconds per build)
    from bondgraph.numeric import numeric_functions
    object.__setattr__(system, "_numeric_functions", numeric_functions(base))
    return StageModel(
        system, params, friction, probe.encoder,
        friction_input="bearing.f" if friction is FrictionModel.STICK_SLIP else None,
        wall_input=WALL_INPUT if wall is not None else None, obstruction=obstruction,
        bridge=bridge)
