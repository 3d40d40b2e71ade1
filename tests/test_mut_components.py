"""Gear, lead screws, motor and end stops where the nominal tests do not look (the survivors of
the mutation run of ``bondgraph/components/``): the direction-dependent lead screw driven and
back-driven (by lead and by radius and lead angle), the thread efficiencies over the whole
range of lead and flank angles, the self-locking flags for numbers, parameters and symbols,
and every construction error with its whole message (component, name, parameter, unit)."""

from __future__ import annotations

import math
import re

import pytest
import sympy

from bondgraph import Input, ParameterError, simulate
from bondgraph.components import (DCMotor, EMF, IdealGear, LeadScrew, LossyGear, Model,
                                  RotationalElastoGap, RotationalHardStop,
                                  TranslationalElastoGap, TranslationalHardStop)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr
from bondgraph.components.friction import FrictionRealisation
from bondgraph.components.leadscrew import LossyLeadScrew, thread_efficiencies
from bondgraph.friction import FrictionLaw
from bondgraph.symbols import Parameter


def _full(text: str) -> str:
    return "^" + re.escape(text) + "$"


# ------------------------------------------------------- the lossy lead screw, both directions
J, ED, EB = 2e-4, 0.7, 0.4


def screw_model(**geometry: float):  # type: ignore[no-untyped-def]
    """torque tau -> inertia J -> lossy lead screw -> (massless) nut with force F."""
    m = Model("screw")
    src = m.add(rot.TorqueSource("src", tau=Input("tau")))
    ia = m.add(rot.Inertia("ia", J=J))
    screw = m.add(LossyLeadScrew("screw", eta_drive=ED, eta_back=EB, **geometry))
    load = m.add(tr.ForceSource("load", f=Input("F")))
    m.connect(src.flange, ia.flange, screw.shaft)
    m.connect(screw.nut, load.flange)
    return m.compile()


@pytest.fixture   # per test: mutmut attributes a module fixture's calls to its first test
def by_lead():  # type: ignore[no-untyped-def]
    return screw_model(lead=2e-3)


def mean_acceleration(system, tau: float, F: float, **params: float) -> float:  # type: ignore[no-untyped-def]
    """dw/dt from 0.1 s to 0.2 s: after the first microseconds, in which the regularised
    direction switch (power_reg = 1 uW) still moves from driving to back-driven."""
    res = simulate(system, (0.0, 0.2), inputs={"tau": tau, "F": F}, t_eval=[0.1, 0.2],
                   rtol=1e-10, atol=1e-12, params=params)
    w = res["ia.w"]
    return float(w[-1] - w[0]) / 0.1


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lead_screw_driven_from_the_shaft_needs_p_F_over_eta_drive(by_lead, sign: float) -> None:  # type: ignore[no-untyped-def]
    """J dw/dt = tau - p F_load / eta_drive, p = lead / (2 pi), both senses of rotation."""
    p = 2e-3 / (2 * math.pi)
    tau, load = 0.02, 20.0
    a = mean_acceleration(by_lead, sign * tau, -sign * load)
    assert a == pytest.approx(sign * (tau - p * load / ED) / J, rel=1e-7)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lead_screw_back_driven_from_the_nut_delivers_eta_back(by_lead, sign: float) -> None:  # type: ignore[no-untyped-def]
    """J dw/dt = eta_back p F: the nut force drives the shaft, losing 1 - eta_back."""
    p = 2e-3 / (2 * math.pi)
    a = mean_acceleration(by_lead, 0.0, sign * 30.0)
    assert a == pytest.approx(sign * EB * p * 30.0 / J, rel=1e-7)
    a2 = mean_acceleration(by_lead, 0.0, sign * 30.0, **{"screw.eta_back": 0.25})
    assert a2 == pytest.approx(sign * 0.25 * p * 30.0 / J, rel=1e-7)


def test_lead_screw_by_radius_and_lead_angle() -> None:
    """p = r_s tan(lam) (the paper's Eq. 3): r_s = 4 mm, lam = 0.08 rad."""
    s = screw_model(r_s=4e-3, lead_angle=0.08)
    assert [n for n in s.parameter_names if n.startswith("screw.")] == [
        "screw.r_s", "screw.lead_angle", "screw.eta_drive", "screw.eta_back", "screw.power_reg"]
    got = {q.name: (q.unit, q.description) for q in s.parameters if q.name.startswith("screw.")}
    assert got == {"screw.r_s": ("m", "screw radius"), "screw.lead_angle": ("rad", "lead angle"),
                   "screw.eta_drive": ("1", "efficiency driven from the shaft"),
                   "screw.eta_back": ("1", "efficiency back-driven from the nut (<= 0: "
                                           "self-locking)"),
                   "screw.power_reg": ("W", "width of the regularised power-direction switch")}
    by = screw_model(lead=2e-3)
    assert (by.parameter("screw.lead").unit, by.parameter("screw.lead").description) == \
        ("m", "advance per screw revolution")
    p = 4e-3 * math.tan(0.08)
    a = mean_acceleration(s, 0.02, -20.0)
    assert a == pytest.approx((0.02 - p * 20.0 / ED) / J, rel=1e-7)
    a = mean_acceleration(s, 0.0, 30.0, **{"screw.lead_angle": 0.1})
    assert a == pytest.approx(EB * 4e-3 * math.tan(0.1) * 30.0 / J, rel=1e-7)


def test_thread_efficiencies_over_the_whole_range_of_angles() -> None:
    """Steep leads (up to pi/2) and flank half-angles up to pi/2 are valid; pi/2 itself and
    beyond are not."""
    for lam, mu, alpha in ((1.2, 0.05, math.radians(15.0)), (0.3, 0.1, 1.2), (1.5, 0.0, 0.0)):
        rho = math.atan(mu / math.cos(alpha))
        d, b = thread_efficiencies(lam, mu, alpha)
        assert d == pytest.approx(math.tan(lam) / math.tan(lam + rho), rel=1e-12)
        assert b == pytest.approx(math.tan(lam - rho) / math.tan(lam), rel=1e-12)
    for alpha in (math.pi / 2, 2.0):
        with pytest.raises(ParameterError, match=_full(
                f"thread_efficiencies: thread_half_angle must be in [0, pi/2) [rad], got "
                f"{alpha!r}")):
            thread_efficiencies(0.3, 0.1, alpha)
    with pytest.raises(ParameterError, match=_full(
            "thread_efficiencies: lead_angle must be in (0, pi/2) [rad], got 'x'")):
        thread_efficiencies("x", 0.1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=_full(
            "thread_efficiencies: mu must be >= 0 [-], got nan")):
        thread_efficiencies(0.3, math.nan)


def test_self_locking_flags_for_numbers_parameters_and_symbols() -> None:
    eb = sympy.Symbol("eb")
    for value, locking in ((0.0, True), (-0.2, True), (0.3, False),
                           (Parameter("e", 0.0), True), (Parameter("e", 0.5), False),
                           (eb, False)):
        assert LossyLeadScrew("s", lead=2e-3, eta_back=value).self_locking is locking
        assert LossyGear("g", ratio=2.0, eta_ba=value).self_locking is locking
    # a symbolic efficiency is checked only once it has a value
    assert LossyLeadScrew("s", lead=2e-3, eta_drive=sympy.Symbol("ed")).eta_drive == \
        sympy.Symbol("ed")


# ----------------------------------------------------------------- construction errors, whole
# (factory, owner text, role, unit, constraint: "positive", "nonnegative" or None)
ROLES = [
    (lambda **k: LossyLeadScrew("s", **{"lead": 2e-3, **k}), "LossyLeadScrew 's'", "lead", "m",
     "positive"),
    (lambda **k: LossyLeadScrew("s", **{"r_s": 4e-3, "lead_angle": 0.1, **k}),
     "LossyLeadScrew 's'", "r_s", "m", "positive"),
    (lambda **k: LossyLeadScrew("s", **{"r_s": 4e-3, "lead_angle": 0.1, **k}),
     "LossyLeadScrew 's'", "lead_angle", "rad", "positive"),
    (lambda **k: LossyLeadScrew("s", **{"lead": 2e-3, **k}), "LossyLeadScrew 's'", "eta_drive",
     "1", "positive"),
    (lambda **k: LossyLeadScrew("s", **{"lead": 2e-3, **k}), "LossyLeadScrew 's'", "eta_back",
     "1", None),
    (lambda **k: LossyLeadScrew("s", **{"lead": 2e-3, **k}), "LossyLeadScrew 's'", "power_reg",
     "W", "positive"),
    (lambda **k: LossyGear("g", **k), "LossyGear 'g'", "ratio", "1", "positive"),
    (lambda **k: LossyGear("g", **k), "LossyGear 'g'", "eta_ab", "1", "positive"),
    (lambda **k: LossyGear("g", **k), "LossyGear 'g'", "eta_ba", "1", None),
    (lambda **k: LossyGear("g", **k), "LossyGear 'g'", "power_reg", "W", "positive"),
    (lambda **k: LossyGear("g", **k), "LossyGear 'g'", "v_reg", "rad/s", "positive"),
    (lambda **k: EMF("emf", **k), "EMF 'emf'", "k", "V*s/rad", "positive"),
    (lambda **k: DCMotor("m", **k), "DCMotor 'm'", "R", "Ohm", "nonnegative"),
    (lambda **k: DCMotor("m", **k), "DCMotor 'm'", "L", "H", "positive"),
    (lambda **k: DCMotor("m", **k), "DCMotor 'm'", "k", "V*s/rad", "positive"),
    (lambda **k: DCMotor("m", **k), "DCMotor 'm'", "J", "kg*m^2", "nonnegative"),
    (lambda **k: IdealGear("g", **k), "IdealGear 'g'", "ratio", "1", "positive"),
    (lambda **k: LeadScrew("s", **k), "LeadScrew 's'", "lead", "m", "positive"),
    (lambda **k: LeadScrew("s", **k), "LeadScrew 's'", "efficiency", "1", "positive"),
    (lambda **k: TranslationalElastoGap("gap", **k), "TranslationalElastoGap 'gap'", "c", "N/m",
     "positive"),
    (lambda **k: TranslationalElastoGap("gap", **k), "TranslationalElastoGap 'gap'", "d",
     "N*s/m", "nonnegative"),
    (lambda **k: TranslationalElastoGap("gap", **k), "TranslationalElastoGap 'gap'", "s_rel0",
     "m", None),
    (lambda **k: RotationalElastoGap("gap", **k), "RotationalElastoGap 'gap'", "c", "N*m/rad",
     "positive"),
    (lambda **k: RotationalElastoGap("gap", **k), "RotationalElastoGap 'gap'", "d",
     "N*m*s/rad", "nonnegative"),
]
FIELD = {"phi_rel0": "s_rel0"}


@pytest.mark.parametrize("make, owner, role, unit, kind", ROLES,
                         ids=[f"{o.split()[0]}.{r}" for _, o, r, _, _ in ROLES])
def test_every_parameter_error_names_the_component_the_parameter_and_the_unit(
        make, owner, role, unit, kind) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError, match=_full(
            f"{owner}: {role} = 'abc' is a string, not a number [{unit}]; give a float or a "
            "Parameter")):
        make(**{role: "abc"})
    with pytest.raises(ParameterError, match=_full(f"{owner}: {role} = inf [{unit}] is not "
                                                   "finite")):
        make(**{role: math.inf})
    if kind == "positive":
        with pytest.raises(ParameterError, match=_full(f"{owner}: {role} must be > 0 [{unit}], "
                                                       "got 0.0")):
            make(**{role: 0.0})
        make(**{role: 0.5})
    elif kind == "nonnegative":
        with pytest.raises(ParameterError, match=_full(
                f"{owner}: {role} must be >= 0 [{unit}], got -1.0")):
            make(**{role: -1.0})
        make(**{role: 0.0})
    else:
        make(**{role: -0.5})


def test_rotational_gap_names_its_angle() -> None:
    with pytest.raises(ParameterError, match=_full(
            "RotationalElastoGap 'gap': phi_rel0 = 'abc' is a string, not a number [rad]; give "
            "a float or a Parameter")):
        RotationalElastoGap("gap", s_rel0="abc")
    with pytest.raises(ParameterError, match=_full(
            "RotationalElastoGap 'gap': phi_rel_start must be a finite number [rad], got nan")):
        RotationalElastoGap("gap", s_rel_start=math.nan)
    with pytest.raises(ParameterError, match=_full(
            "TranslationalElastoGap 'gap': s_rel_start must be a finite number [m], got 'x'")):
        TranslationalElastoGap("gap", s_rel_start="x")  # type: ignore[arg-type]
    for n in (0.5, math.inf, True, "1"):
        with pytest.raises(ParameterError, match=_full(
                f"TranslationalElastoGap 'gap': the exponent n must be a number >= 1 (1: linear "
                f"contact, 1.5: Hertz), got {n!r}")):
            TranslationalElastoGap("gap", n=n)  # type: ignore[arg-type]
    assert TranslationalElastoGap("gap", n=1.0).stiffness_unit == "N/m"
    assert RotationalElastoGap("gap", n=2.0).stiffness_unit == "N*m/rad**2"


def test_efficiency_and_type_errors_of_gears_and_screws() -> None:
    for eta in (1.5, Parameter("e", 1.5)):
        with pytest.raises(ParameterError,
                           match=_full("LossyGear 'g': eta_ab must be in (0, 1], got 1.5")):
            LossyGear("g", eta_ab=eta)
        with pytest.raises(ParameterError, match=_full(
                "LossyGear 'g': eta_ba must be <= 1 (<= 0 means self-locking), got 1.5")):
            LossyGear("g", eta_ba=eta)
        with pytest.raises(ParameterError,
                           match=_full("IdealGear 'g': efficiency must be in (0, 1], got 1.5")):
            IdealGear("g", efficiency=eta)
        with pytest.raises(ParameterError,
                           match=_full("LeadScrew 's': efficiency must be in (0, 1], got 1.5")):
            LeadScrew("s", efficiency=eta)
    LossyGear("g", eta_ab=1.0, eta_ba=1.0)
    with pytest.raises(ParameterError, match=_full(
            "LossyGear 'g': bearing must be a bondgraph.friction.FrictionLaw, got 3.0")):
        LossyGear("g", bearing=3.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=_full(
            "LossyGear 'g': realisation must be a FrictionRealisation, got 'smooth'")):
        LossyGear("g", realisation="smooth")  # type: ignore[arg-type]
    LossyGear("g", bearing=FrictionLaw.symmetric(0.01), realisation=FrictionRealisation.INPUT)
    geometry = "LossyLeadScrew 's': give either lead [m] or both r_s [m] and lead_angle [rad]"
    for kw in ({}, {"r_s": 4e-3}, {"lead_angle": 0.1}, {"lead": 2e-3, "lead_angle": 0.1},
               {"lead": 2e-3, "r_s": 4e-3, "lead_angle": 0.1}):
        with pytest.raises(ParameterError, match=_full(geometry)):
            LossyLeadScrew("s", **kw)
    with pytest.warns(DeprecationWarning, match=re.escape(
            "IdealGear 'g': efficiency < 1 is applied only while the gear is driven from "
            "flange_a (back-driven it would create energy); use LossyGear(ratio, eta_ab=..., "
            "eta_ba=...) for losses in both directions")):
        IdealGear("g", efficiency=0.5)


@pytest.mark.parametrize("cls, unit, speed", [(TranslationalHardStop, "m", "m/s"),
                                              (RotationalHardStop, "rad", "rad/s")])
def test_hard_stop_errors_whole(cls, unit: str, speed: str) -> None:  # type: ignore[no-untyped-def]
    who = f"{cls.__name__} 'end'"
    for role in ("s_min", "s_max", "e", "s_rel_start", "v_rest"):
        for bad in ("x", True, math.nan):
            with pytest.raises(ParameterError,
                               match=_full(f"{who}: {role} must be a number, got {bad!r}")):
                cls("end", **{"s_min": 0.0, "s_max": 1.0, role: bad})
    for lo, hi in ((1.0, 0.0), (0.5, 0.5)):
        with pytest.raises(ParameterError, match=_full(
                f"{who}: s_min = {lo} must be below s_max = {hi} [{unit}]")):
            cls("end", s_min=lo, s_max=hi, s_rel_start=0.5)
    for e in (-0.1, 1.5):
        with pytest.raises(ParameterError, match=_full(
                f"{who}: the coefficient of restitution e must be in [0, 1], got {e}")):
            cls("end", e=e)
    cls("end", e=0.0), cls("end", e=1.0)
    for start, lo, hi in ((2.0, 0.0, 1.0), (-0.5, 0.0, 1.0), (math.inf, -math.inf, math.inf)):
        with pytest.raises(ParameterError, match=_full(
                f"{who}: s_rel_start = {start} [{unit}] lies outside the stops [{lo}, {hi}]")):
            cls("end", s_min=lo, s_max=hi, s_rel_start=start)
    cls("end", s_min=0.0, s_max=1.0, s_rel_start=0.0), cls("end", s_min=0.0, s_max=1.0,
                                                           s_rel_start=1.0)
    for v in (0.0, -1.0, math.inf):
        with pytest.raises(ParameterError, match=_full(
                f"{who}: v_rest must be > 0 [{speed}], got {v}")):
            cls("end", v_rest=v)


# ---------------------------------------- DC motor -> ideal gear -> lead screw -> carriage
def drive_model(*, eta_g: float, eta_s: float, J_rotor: float):  # type: ignore[no-untyped-def]
    import warnings

    from bondgraph.components import electrical as el
    m = Model("drive")
    v = m.add(el.VoltageSource("V", v=Input("u")))
    gnd = m.add(el.Ground("gnd"))
    mot = m.add(DCMotor("motor", R=0.4, L=5e-4, k=0.035, J=J_rotor))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)      # IdealGear efficiency < 1
        gear = m.add(IdealGear("gear", ratio=21.0, efficiency=eta_g))
    ia = m.add(rot.Inertia("ia", J=1e-5))
    screw = m.add(LeadScrew("screw", lead=2e-3, efficiency=eta_s))
    cart = m.add(tr.Mass("cart", m=3.0))
    m.connect(v.p, mot.p)
    m.connect(v.n, mot.n, gnd.p)
    m.connect(mot.shaft, ia.flange, gear.flange_a)
    m.connect(gear.flange_b, screw.shaft)
    m.connect(screw.nut, cart.flange)
    return m.compile()


@pytest.mark.parametrize("eta_g, eta_s, J_rotor, V", [(0.8, 0.7, 0.0, 12.0),
                                                      (1.0, 1.0, 4e-6, -5.0),
                                                      (1.0, 0.6, 0.0, 3.0)])
def test_motor_gear_screw_carriage_against_the_hand_derived_linear_ode(
        eta_g: float, eta_s: float, J_rotor: float, V: float) -> None:
    """The carriage is rigidly coupled to the motor: one mechanical state. With p = lead /
    (2 pi) and the efficiencies of the (driven) gear and screw,
    L di/dt = V - R i - k w,  J_eq dw/dt = k i,  J_eq = J_rotor + J_a + m (p/N)^2/(eta_g eta_s);
    solved exactly with the matrix exponential."""
    import numpy as np
    from scipy.linalg import expm
    s = drive_model(eta_g=eta_g, eta_s=eta_s, J_rotor=J_rotor)
    R, L, k, N, p, m = 0.4, 5e-4, 0.035, 21.0, 2e-3 / (2 * math.pi), 3.0
    j_eq = J_rotor + 1e-5 + m * (p / N) ** 2 / (eta_g * eta_s)
    A = np.array([[-R / L, -k / L, 1 / L], [k / j_eq, 0.0, 0.0], [0.0, 0.0, 0.0]])
    t1 = 0.02
    want = expm(A * t1) @ np.array([0.0, 0.0, V])
    res = simulate(s, (0.0, t1), inputs={"u": V}, t_eval=[t1], rtol=1e-11, atol=1e-13)
    names = list(s.state_names)
    w_name = "motor.rotor.w" if "motor.rotor.w" in names else "ia.w"
    assert float(res["motor.L.i"][-1]) == pytest.approx(want[0], rel=1e-7)
    assert float(res[w_name][-1]) == pytest.approx(want[1], rel=1e-7)
    assert ("motor.rotor.J" in s.parameter_names) is (J_rotor > 0)
    if J_rotor > 0:
        assert s.parameter("motor.rotor.J").value == J_rotor


def test_drive_parameters_carry_value_unit_description_and_range() -> None:
    """Every parameter of the built components: its value, SI unit, description and
    admissible range (checked again for every override at simulate time)."""
    s = drive_model(eta_g=0.8, eta_s=0.7, J_rotor=0.0)
    got = {p.name: (p.value, p.unit, p.description, p.minimum, p.maximum, p.exclusive_minimum)
           for p in s.parameters}
    assert got == {
        "motor.R.R": (0.4, "Ohm", "resistance", 0.0, None, False),
        "motor.L.L": (5e-4, "H", "inductance", 0.0, None, True),
        "motor.emf.k": (0.035, "V*s/rad", "EMF constant", 0.0, None, True),
        "gear.ratio": (21.0, "1", "gear ratio w_a/w_b", 0.0, None, True),
        "gear.efficiency": (0.8, "1", "efficiency while driven from the input", 0.0, 1.0, True),
        "ia.J": (1e-5, "kg*m^2", "inertia", 0.0, None, True),
        "screw.lead": (2e-3, "m", "advance per revolution", 0.0, None, True),
        "screw.efficiency": (0.7, "1", "efficiency while driven from the input", 0.0, 1.0,
                             True),
        "cart.m": (3.0, "kg", "inertia", 0.0, None, True),
    }
    ideal = drive_model(eta_g=1.0, eta_s=1.0, J_rotor=1e-6)
    assert "gear.efficiency" not in ideal.parameter_names
    assert "screw.efficiency" not in ideal.parameter_names
    with pytest.raises(ParameterError, match=_full(
            "parameter 'gear.efficiency': value 1.5 [1] must be <= 1.0")):
        simulate(s, (0.0, 1e-3), inputs={"u": 1.0}, params={"gear.efficiency": 1.5})
    with pytest.raises(ParameterError, match=_full(
            "parameter 'motor.emf.k': value 0.0 [V*s/rad] must be > 0.0")):
        simulate(s, (0.0, 1e-3), inputs={"u": 1.0}, params={"motor.emf.k": 0.0})


@pytest.mark.parametrize("cls", [IdealGear, LossyGear])
def test_a_ratio_given_as_an_expression_is_refused_at_compile(cls) -> None:  # type: ignore[no-untyped-def]
    from bondgraph import ModelError
    m = Model("g")
    src = m.add(rot.TorqueSource("src", tau=1.0))
    ia = m.add(rot.Inertia("ia", J=1e-5))
    gear = m.add(cls("gear", ratio=2 * Parameter("n", 10.5)))
    ib = m.add(rot.Inertia("ib", J=1e-3))
    m.connect(src.flange, ia.flange, gear.flange_a)
    m.connect(gear.flange_b, ib.flange)
    with pytest.raises(ModelError, match=_full(
            "element 'gear' uses n, which is neither one of its parameters nor an input; pass "
            "the Parameter objects it uses (uses=...) or the Input")):
        m.compile()


# ---------------------------------------------------------------------------------- end stops
def _ball_below(m: float = 2.0, h: float = 0.3):  # type: ignore[no-untyped-def]
    """The ball of tests/test_end_stops.py wired the other way round: the ball on flange_a,
    the ground on flange_b, so s_rel = s_ground - s_ball <= 0 (s_max = 0)."""
    G = 9.81
    model = Model("ball")
    mass = model.add(tr.Mass("mass", m=m, v0=0.0))
    weight = model.add(tr.ForceSource("weight", f=-m * G))
    floor = model.add(TranslationalHardStop("floor", s_max=0.0, e=0.0, s_rel_start=-h))
    model.connect(mass.flange, weight.flange, floor.flange_a)
    model.connect(floor.flange_b, model.add(tr.Fixed("ground")).flange)
    return model.compile()


def test_hard_stop_force_on_flange_b_whichever_flange_the_body_is_on() -> None:
    """Resting on the stop, the ball's weight m g is held. ``f`` is Modelica's cut force at
    flange_b (the force on the body there is -f): with the ball on flange_b resting on s_min it
    is -m g (tests/test_end_stops.py); with the ball on flange_a resting on s_max it is +m g
    (the ground at flange_b is pushed down, so it pushes the stop up)."""
    import numpy as np
    s = _ball_below()
    res = simulate(s, (0.0, 1.0), t_eval=np.linspace(0.0, 1.0, 11))
    assert [ev.name for ev in res.events] == ["floor.rest"]
    after = res.t > res.events[0].t + 1e-9
    assert np.allclose(res["floor.f"][after], 2.0 * 9.81, rtol=1e-12)
    assert np.allclose(res["floor.v_rel"][after], 0.0, atol=1e-12)
    before = res.t < res.events[0].t
    assert np.allclose(res["floor.f"][before], 0.0)
    assert np.allclose(res["floor.v_rel"][before], 9.81 * res.t[before], rtol=1e-9)
    # s_rel = s_ground - s_ball grows as the ball falls: v_rel = g t


@pytest.mark.parametrize("cls, force, pos", [(TranslationalHardStop, "N", "m"),
                                             (RotationalHardStop, "N*m", "rad")])
def test_hard_stop_declares_its_force_input_and_position_output(cls, force: str, pos: str) -> None:  # type: ignore[no-untyped-def]
    from bondgraph.components import rotational as r_, translational as t_
    dom = t_ if cls is TranslationalHardStop else r_
    model = Model("m")
    body = model.add(dom.Mass("body", m=1.0) if dom is t_ else dom.Inertia("body", J=1.0))
    stop = model.add(cls("stop", s_min=-1.0, s_max=1.0))
    model.connect(stop.flange_b, body.flange)
    model.connect(stop.flange_a, model.add(dom.Fixed("ground")).flange)
    s = model.compile()
    p = "s" if cls is TranslationalHardStop else "phi"
    assert [(i.name, i.unit, i.description) for i in s.inputs] == [
        ("stop.f", force, "contact force of the hard stop on flange_b (set by simulate)")]
    assert [(o.name, o.unit) for o in s.outputs] == [(f"stop.{p}_rel", pos)]


@pytest.mark.parametrize("n, s0", [(1.0, 0.0), (1.5, 2e-3), (2.0, 1e-3)])
def test_elastic_gap_variables_pointwise_by_hand(n: float, s0: float) -> None:
    """Every variable of a damped gap from the state by hand: delta = max(s0 - s_rel, 0),
    f_c = -c delta^n, f_d = clip(d v_rel, f_c, -f_c), f = f_c + f_d, contact = [s_rel < s0],
    lossPower = f_d v_rel >= 0 (mass on flange_b, wall on flange_a: v_rel = v)."""
    import numpy as np
    m, c, d = 2.0, {1.0: 1e4, 1.5: 4e5, 2.0: 1e7}[n], 150.0
    model = Model("gap")
    mass = model.add(tr.Mass("mass", m=m, v0=-1.0))
    gap = model.add(TranslationalElastoGap("gap", c=c, d=d, s_rel0=s0, n=n,
                                           s_rel_start=s0 + 0.01))
    model.connect(mass.flange, gap.flange_b)
    model.connect(gap.flange_a, model.add(tr.Fixed("wall")).flange)
    s = model.compile()
    got = {p.name: (p.unit, p.description, p.minimum, p.exclusive_minimum) for p in s.parameters}
    unit = "N/m" if n == 1.0 else f"N/m**{n:g}"
    assert [(st.name, st.unit) for st in s.states] == [("mass.v", "m/s"), ("gap.s_rel", "m")]
    assert got["gap.c"] == (unit, "contact stiffness", 0.0, True)
    assert got["gap.d"] == ("N*s/m", "contact damping", 0.0, False)
    assert got["gap.s_rel0"] == ("m", "relative position at first contact", None, False)
    t = np.linspace(0.0, 0.06, 3001)
    res = simulate(s, (0.0, 0.06), t_eval=t, rtol=1e-10, atol=1e-12)
    x, v = res["gap.s_rel"], res["mass.v"]
    delta = np.maximum(s0 - x, 0.0)
    fc = -c * delta ** n
    fd = np.clip(d * v, fc, -fc)
    assert np.array_equal(res["gap.contact"], (x < s0).astype(float))
    assert res["gap.contact"].any() and not res["gap.contact"].all()
    assert np.allclose(res["gap.v_rel"], v, rtol=0, atol=1e-15)
    assert np.allclose(res["gap.f_c"], fc, rtol=1e-12, atol=1e-12)
    assert np.allclose(res["gap.f_d"], fd, rtol=1e-12, atol=1e-12)
    assert np.allclose(res["gap.f"], fc + fd, rtol=1e-12, atol=1e-12)
    assert np.allclose(res["gap.lossPower"], fd * v, rtol=1e-12, atol=1e-12)
    assert (res["gap.lossPower"] >= -1e-12).all()
    clipped = np.abs(d * v) > -fc
    assert (clipped & (delta > 0)).any()         # the clip is exercised in compression...
    assert ((~clipped) & (delta > 0)).any()      # ...and the plain damper too
    # Newton: m dv/dt = -f (f is the cut force at flange_b; the gap pushes the mass by -f)
    a = np.gradient(v, t)
    inner = slice(5, -5)
    assert np.allclose(m * a[inner], -res["gap.f"][inner], rtol=0, atol=2e-2 * np.abs(fc).max())


# ------------------------------------------------------------------------ the lossy gear again
def _gear(**kw):  # type: ignore[no-untyped-def]
    """torque tau_a -> inertia 0.2 -> LossyGear(5, 0.8, 0.6) -> massless flange_b with tau_b,
    built in each test (so each test exercises the mesh law it checks)."""
    m = Model("gear")
    src_a = m.add(rot.TorqueSource("src_a", tau=Input("tau_a")))
    ia = m.add(rot.Inertia("ia", J=0.2))
    gear = m.add(LossyGear("gear", ratio=5.0, eta_ab=0.8, eta_ba=0.6, **kw))
    src_b = m.add(rot.TorqueSource("src_b", tau=Input("tau_b")))
    m.connect(src_a.flange, ia.flange, gear.flange_a)
    m.connect(gear.flange_b, src_b.flange)
    return m.compile()


def _gear_accel(s, tau_a: float, tau_b: float, **params: float) -> float:  # type: ignore[no-untyped-def]
    res = simulate(s, (0.0, 0.2), inputs={"tau_a": tau_a, "tau_b": tau_b}, t_eval=[0.1, 0.2],
                   rtol=1e-10, atol=1e-12, params=params)
    w = res["ia.w"]
    return float(w[-1] - w[0]) / 0.1


def test_lossy_gear_both_power_directions_and_self_locking_in_one_model() -> None:
    """Driven from a: J dw/dt = tau_a - T_L / (N eta_ab); back-driven from b: J dw/dt =
    eta_ba tau_b / N (also for another eta_ba); eta_ba <= 0 locks: no torque gets through."""
    s = _gear()
    assert _gear_accel(s, 2.0, -3.0) == pytest.approx((2.0 - 3.0 / (5.0 * 0.8)) / 0.2, rel=1e-7)
    assert _gear_accel(s, -2.0, 3.0) == pytest.approx(-(2.0 - 3.0 / (5.0 * 0.8)) / 0.2,
                                                      rel=1e-7)
    assert _gear_accel(s, 0.0, 3.0) == pytest.approx(0.6 * 3.0 / (5.0 * 0.2), rel=1e-7)
    assert _gear_accel(s, 0.0, -3.0, **{"gear.eta_ba": 0.3}) == \
        pytest.approx(-0.3 * 3.0 / (5.0 * 0.2), rel=1e-7)
    for eta_ba in (0.0, -0.3):
        res = simulate(s, (0.0, 0.2), inputs={"tau_a": 0.0, "tau_b": 3.0}, t_eval=[0.2],
                       rtol=1e-10, atol=1e-12, params={"gear.eta_ba": eta_ba})
        assert abs(float(res["ia.w"][-1])) < 1e-4          # unlocked: 0.6 * 3 / 1 * 0.2 = 0.36


def test_lossy_gear_parameters_and_its_bearing_input() -> None:
    s = _gear(bearing=FrictionLaw.symmetric(0.5), v_reg=2e-6)
    got = {p.name: (p.value, p.unit, p.description, p.minimum, p.exclusive_minimum)
           for p in s.parameters if p.name.startswith("gear.")}
    assert got["gear.ratio"] == (5.0, "1", "gear ratio w_a/w_b", 0.0, True)
    assert got["gear.eta_ab"] == (0.8, "1", "mesh efficiency driven from flange_a", 0.0, True)
    assert got["gear.eta_ba"] == (0.6, "1", "mesh efficiency back-driven from flange_b (<= 0: "
                                            "locking)", None, False)
    assert got["gear.power_reg"] == (1e-6, "W", "width of the smooth power-direction switch",
                                     0.0, True)
    assert got["gear.bearing.v_reg"] == (2e-6, "rad/s",
                                         "regularisation speed of the bearing friction", None,
                                         False)
    assert {k for k in got if k.startswith("gear.bearing.")} >= {"gear.bearing.v_reg"}
    si = _gear(bearing=FrictionLaw.symmetric(0.5), realisation=FrictionRealisation.INPUT)
    assert [(i.name, i.unit, i.description) for i in si.inputs
            if i.name.startswith("gear.")] == [
        ("gear.bearing.f", "N*m", "bearing friction torque opposing w_a")]
    # the smooth bearing: tau_a = 0.8 against tau_bf = 0.5, no load: (0.8 - 0.5) / J
    assert _gear_accel(s, 0.8, 0.0) == pytest.approx((0.8 - 0.5) / 0.2, rel=1e-6)


def test_directional_efficiency_in_the_switch_by_hand() -> None:
    """eta = 1 / ((1 - w) / eta_drive + w max(eta_back, 0)), w = tanh(max(-P, 0) / P_reg)^2:
    at P = -P_reg atanh(0.6), w = 0.36 exactly (also for a self-locking eta_back < 0)."""
    from bondgraph.components.leadscrew import directional_efficiency
    P = sympy.Symbol("P", real=True)
    pr = 0.01
    p_mid = -pr * math.atanh(0.6)
    for eb, want in ((0.5, 1 / (0.64 / 0.8 + 0.36 * 0.5)), (-0.3, 1 / (0.64 / 0.8))):
        e = directional_efficiency(P, 0.8, eb, pr)
        assert float(e.subs(P, p_mid)) == pytest.approx(want, rel=1e-12)
        assert float(e.subs(P, 0.3)) == 0.8 and float(e.subs(P, 0)) == 0.8


def test_ideal_gear_deprecation_points_at_the_callers_line_and_only_below_one() -> None:
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        IdealGear("g", ratio=2.0)
        IdealGear("g", ratio=2.0, efficiency=1.0)
    with pytest.warns(DeprecationWarning) as rec:
        IdealGear("g", ratio=2.0, efficiency=0.9)
    import sys
    # under mutmut every method is wrapped in a trampoline (more frames), so the stack level that
    # names the caller's line here names a wrapper there: checked on plain runs only
    if "mutmut.mutation.trampoline" not in sys.modules:
        assert rec[0].filename == __file__


def test_rotational_hard_stop_holds_a_torque_and_reports_it() -> None:
    """A body pushed by -T onto s_min = 0 rests there; the stop's torque ``tau`` (Modelica's cut
    torque at flange_b, as ``f``) is -T, and equals its input ``stop.f``; mirrored (body on
    flange_a, resting on s_max = 0) it is +T."""
    import numpy as np
    T = 0.5
    for mirrored in (False, True):
        model = Model("r")
        body = model.add(rot.Inertia("body", J=0.1))
        push = model.add(rot.TorqueSource("push", tau=-T))
        stop = model.add(RotationalHardStop("stop", s_min=-math.inf if mirrored else 0.0,
                                            s_max=0.0 if mirrored else math.inf,
                                            s_rel_start=-0.01 if mirrored else 0.01))
        model.connect(body.flange, push.flange, stop.flange_a if mirrored else stop.flange_b)
        model.connect(stop.flange_b if mirrored else stop.flange_a,
                      model.add(rot.Fixed("ground")).flange)
        res = simulate(model.compile(), (0.0, 1.0), t_eval=np.linspace(0.0, 1.0, 11))
        rest = [ev.t for ev in res.events if ev.name == "stop.rest"]
        assert len(rest) == 1
        after = res.t > rest[0] + 1e-9
        assert np.allclose(res["stop.tau"][after], T if mirrored else -T, rtol=1e-12)
        assert np.array_equal(res["stop.tau"], res["stop.f"])


def test_mesh_torque_factor_by_hand() -> None:
    """kappa = 1 + t ((1/eta_ab - 1) w + (1 - max(eta_ba, 0)) (1 - w)), t = tanh(P / P_reg),
    w = (1 + t) / 2: 1 at rest, 1/eta_ab driven, eta_ba back-driven, 0 when self-locking
    (eta_ba <= 0), and in the switch at t = 0.5 by hand."""
    from bondgraph.components.gears import mesh_torque_factor
    k = lambda P, eb: float(mesh_torque_factor(P, 0.8, eb, 1e-3))  # noqa: E731
    assert k(0.0, 0.6) == 1.0
    assert k(1.0, 0.6) == pytest.approx(1.25, rel=1e-15)
    assert k(-1.0, 0.6) == pytest.approx(0.6, rel=1e-15)
    assert k(-1.0, -0.3) == pytest.approx(0.0, abs=1e-15)
    P = 1e-3 * math.atanh(0.5)                            # t = 0.5, w = 0.75
    assert k(P, 0.6) == pytest.approx(1 + 0.5 * (0.25 * 0.75 + 0.4 * 0.25), rel=1e-12)
    assert k(-P, -0.3) == pytest.approx(1 - 0.5 * (0.25 * 0.25 + 1.0 * 0.75), rel=1e-12)


def test_rotational_gap_reports_tau_and_its_alias_f() -> None:
    import numpy as np
    model = Model("bl")
    body = model.add(rot.Inertia("body", J=0.5, w0=-2.0))
    gap = model.add(RotationalElastoGap("gap", c=2e3, d=5.0, s_rel0=0.0, s_rel_start=0.05))
    model.connect(body.flange, gap.flange_b)
    model.connect(gap.flange_a, model.add(rot.Fixed("ground")).flange)
    s = model.compile()
    assert [(st.name, st.unit) for st in s.states] == [("body.w", "rad/s"), ("gap.phi_rel", "rad")]
    res = simulate(s, (0.0, 0.1), t_eval=np.linspace(0.0, 0.1, 501), rtol=1e-10, atol=1e-12)
    tau = res["gap.f_c"] + res["gap.f_d"]
    assert (res["gap.f_c"] < 0).any()
    assert np.allclose(res["gap.tau"], tau, rtol=1e-12, atol=1e-12)
    assert np.array_equal(res["gap.f"], res["gap.tau"])
    assert np.allclose(res["gap.w_rel"], res["body.w"], rtol=0, atol=1e-15)



@pytest.mark.parametrize("name, value, bound", [
    ("gear.eta_ab", 1.5, "must be <= 1.0"), ("gear.eta_ab", 0.0, "must be > 0.0"),
    ("gear.eta_ba", 1.2, "must be <= 1.0")])
def test_a_gear_efficiency_override_above_one_is_refused_at_simulate_time(
        name: str, value: float, bound: str) -> None:
    """An efficiency above 1 would create energy (the construction check only sees the value
    given to the component; the parameter's range is checked again for every override)."""
    with pytest.raises(ParameterError, match=re.escape(f"parameter '{name}': value {value} [1] "
                                                       f"{bound}")):
        simulate(_gear(), (0.0, 0.01), inputs={"tau_a": 1.0, "tau_b": 0.0},
                 params={name: value})


@pytest.mark.parametrize("name, value, bound", [
    ("screw.eta_drive", 1.3, "must be <= 1.0"), ("screw.eta_drive", -0.1, "must be > 0.0"),
    ("screw.eta_back", 1.1, "must be <= 1.0")])
def test_a_lead_screw_efficiency_override_above_one_is_refused_at_simulate_time(
        name: str, value: float, bound: str) -> None:
    s = screw_model(lead=2e-3)
    with pytest.raises(ParameterError, match=re.escape(f"parameter '{name}': value {value} [1] "
                                                       f"{bound}")):
        simulate(s, (0.0, 0.01), inputs={n: 0.0 for n in s.input_names}, params={name: value})
