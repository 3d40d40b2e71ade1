"""LossyGear, SpringDamper, tabulated friction and the brake, against hand derivations and
analytic solutions; power balance (passivity) of the new laws as property tests."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph import Input, ParameterError, simulate
from bondgraph.components import (LossyGear, Model, RotationalBrake, RotationalTabulatedFriction,
                                  TabulatedFrictionLaw, TranslationalSpringDamper)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr
from bondgraph.components.friction import FrictionRealisation, RotationalFriction
from bondgraph.friction import FrictionBranch, FrictionLaw
from bondgraph.stickslip import StickSlipStepper

N, ETA_AB, ETA_BA, JA = 5.0, 0.8, 0.6, 0.2


def gear_model(*, eta_ba: float = ETA_BA, bearing: FrictionLaw | None = None,
               realisation: FrictionRealisation = FrictionRealisation.SMOOTH):  # type: ignore[no-untyped-def]
    """torque tau_a -> inertia JA -> lossy gear -> (massless) flange_b with torque tau_b."""
    m = Model("gear")
    src_a = m.add(rot.TorqueSource("src_a", tau=Input("tau_a")))
    ia = m.add(rot.Inertia("ia", J=JA))
    gear = m.add(LossyGear("gear", ratio=N, eta_ab=ETA_AB, eta_ba=eta_ba, bearing=bearing,
                           realisation=realisation))
    src_b = m.add(rot.TorqueSource("src_b", tau=Input("tau_b")))
    m.connect(src_a.flange, ia.flange, gear.flange_a)
    m.connect(gear.flange_b, src_b.flange)
    return m.compile()


@pytest.fixture(scope="module")
def plain_gear():  # type: ignore[no-untyped-def]
    return gear_model()


def final_speed(system, tau_a: float, tau_b: float, t1: float = 0.2,  # type: ignore[no-untyped-def]
                **params: float) -> float:
    res = simulate(system, (0.0, t1), inputs={"tau_a": tau_a, "tau_b": tau_b}, t_eval=[t1],
                   rtol=1e-9, atol=1e-12, params=params)
    return float(res["ia.w"][-1]) / t1  # the mean acceleration over [0, t1]


def test_gear_driven_forward_loses_eta_ab(plain_gear) -> None:  # type: ignore[no-untyped-def]
    """J_a dw_a/dt = tau - T_L / (N eta_ab): the load torque reflected with the driving loss."""
    tau, load = 2.0, 3.0
    w = final_speed(plain_gear, tau, -load)
    assert w == pytest.approx((tau - load / (N * ETA_AB)) / JA, rel=1e-5)


def test_gear_back_driven_loses_eta_ba(plain_gear) -> None:  # type: ignore[no-untyped-def]
    """Driven from flange_b: J_a dw_a/dt = eta_ba T_B / N (not T_B / (N eta), the old bug)."""
    push = 3.0
    w = final_speed(plain_gear, 0.0, push)
    assert w == pytest.approx(ETA_BA * push / (N * JA), rel=1e-5)


def test_self_locking_gear_holds_against_its_load(plain_gear) -> None:  # type: ignore[no-untyped-def]
    w = final_speed(plain_gear, 0.0, 3.0, **{"gear.eta_ba": -0.2}) * 0.2
    # stuck (unlocked it would reach 0.36 rad/s): power_reg = 1e-6 W lets it creep slightly
    assert abs(w) < 1e-4


def test_gear_stuck_below_bearing_loss_released_above() -> None:
    bearing = FrictionLaw.symmetric(0.5)
    # smooth realisation: creeps at v_reg * atanh(tau / tau_bf), essentially stuck
    smooth = gear_model(bearing=bearing)
    w_stuck = final_speed(smooth, 0.3, 0.0) * 0.2
    assert 0 < w_stuck < 1e-4 * math.atanh(0.3 / 0.5) * 1.001
    w_free = final_speed(smooth, 0.8, 0.0)
    assert w_free == pytest.approx((0.8 - 0.5) / JA, rel=1e-3)  # less v_reg-sized breakaway
    # stick-slip realisation: exactly stuck, then the same release
    s = gear_model(bearing=bearing, realisation=FrictionRealisation.INPUT)
    stp = StickSlipStepper(s, "gear.bearing.f", velocity="ia.w", law=bearing, dt=1e-3)
    for tau, expect in ((0.3, 0.0), (0.8, (0.8 - 0.5) / JA)):
        x = s.x0
        u = s.input_vector({"tau_a": tau, "tau_b": 0.0})
        for _ in range(200):
            x = stp.step(x, u)
        assert x[0] == pytest.approx(expect * 0.2, abs=1e-9)


def test_gear_rejects_bad_efficiency() -> None:
    with pytest.raises(ParameterError, match="eta_ab must be in"):
        LossyGear("g", ratio=2.0, eta_ab=1.5)
    with pytest.raises(ParameterError, match="eta_ba must be <= 1"):
        LossyGear("g", ratio=2.0, eta_ba=2.0)


# ------------------------------------------------------------------------------ spring-damper
def test_spring_damper_is_the_damped_oscillator() -> None:
    mass_, c, d, v0 = 1.0, 100.0, 2.0, 1.0
    m = Model("osc")
    mass = m.add(tr.Mass("mass", m=mass_, v0=v0, s0=0.0))
    sd = m.add(TranslationalSpringDamper("sd", c=c, d=d))
    fixed = m.add(tr.Fixed("fixed"))
    m.connect(mass.flange, sd.flange_b)
    m.connect(sd.flange_a, fixed.flange)
    s = m.compile()
    t = np.linspace(0, 1, 201)
    res = simulate(s, (0, 1), t_eval=t, rtol=1e-11, atol=1e-13)
    zeta_w, wd = d / (2 * mass_), math.sqrt(c / mass_ - (d / (2 * mass_)) ** 2)
    x = v0 / wd * np.exp(-zeta_w * t) * np.sin(wd * t)
    np.testing.assert_allclose(res["mass.s"], x, atol=1e-8)
    # the spring-damper's force, and the power balance dE/dt = -lossPower
    np.testing.assert_allclose(res["sd.f"], c * res["sd.deflection"] + d * res["sd.v_rel"],
                               atol=1e-9)
    energy = 0.5 * mass_ * res["mass.v"] ** 2 + 0.5 * c * res["sd.deflection"] ** 2
    dE = np.gradient(energy, t)
    np.testing.assert_allclose(dE[2:-2], -res["sd.lossPower"][2:-2], atol=2e-3)
    assert np.all(res["sd.lossPower"] >= 0)


# ------------------------------------------------------------------------------ tabulated
STRIBECK = FrictionLaw(FrictionBranch(coulomb=1.0, static=1.5, stribeck_velocity=0.05,
                                      viscous=0.4),
                       FrictionBranch(coulomb=1.2, static=1.6, stribeck_velocity=0.05,
                                      viscous=0.5))


def sampled_table() -> TabulatedFrictionLaw:
    v = np.concatenate([np.linspace(0, 0.2, 31), np.linspace(0.25, 2.0, 15)])
    return TabulatedFrictionLaw(v, STRIBECK.sliding(v, direction=1),
                                v, -STRIBECK.sliding(-v, direction=-1))


def test_tabulated_law_equals_the_law_it_samples() -> None:
    tab = sampled_table()
    v = np.linspace(-2.0, 2.0, 2001)
    v = v[v != 0]
    exact = STRIBECK.sliding(v)
    assert np.max(np.abs(tab.sliding(v) - exact)) < 1e-3 * np.ptp(exact)
    assert tab.breakaway(1) == 1.5 and tab.breakaway(-1) == 1.6
    np.testing.assert_allclose(tab.magnitude(tab.positive.v), tab.positive.f, atol=1e-14)


def test_monotone_table_gives_monotone_law() -> None:
    tab = TabulatedFrictionLaw([0.0, 0.1, 0.2, 1.0], [1.0, 1.0, 3.0, 3.1])
    s = np.linspace(0, 1.5, 3001)
    assert np.all(np.diff(tab.magnitude(s)) >= -1e-12)  # no overshoot (PCHIP)


def test_tabulated_friction_simulates_like_the_analytic_law() -> None:
    def spin(fr):  # type: ignore[no-untyped-def]
        m = Model("spin")
        src = m.add(rot.TorqueSource("src", tau=Input("tau")))
        j = m.add(rot.Inertia("j", J=0.1))
        fixed = m.add(rot.Fixed("fixed"))
        m.add(fr)
        m.connect(src.flange, j.flange, fr.flange_b)
        m.connect(fr.flange_a, fixed.flange)
        return m.compile()
    u = {"tau": lambda t: 3.0 * math.sin(2 * math.pi * t)}
    kw = dict(inputs=u, t_eval=np.linspace(0, 1, 101), rtol=1e-8, atol=1e-10)
    a = simulate(spin(RotationalTabulatedFriction("fr", law=sampled_table(), v_reg=1e-3)),
                 (0, 1), **kw)
    b = simulate(spin(RotationalFriction("fr", law=STRIBECK, v_reg=1e-3)), (0, 1), **kw)
    assert np.max(np.abs(a["j.w"] - b["j.w"])) < 1e-3 * np.ptp(b["j.w"])
    assert np.all(a["fr.lossPower"] >= -1e-12)


def test_tabulated_table_checked() -> None:
    with pytest.raises(ParameterError, match="first speed must be 0"):
        TabulatedFrictionLaw([0.1, 0.2], [1.0, 1.0])
    with pytest.raises(ParameterError, match="increase strictly"):
        TabulatedFrictionLaw([0.0, 0.2, 0.2], [1.0, 1.0, 1.0])
    with pytest.raises(ParameterError, match="magnitudes"):
        TabulatedFrictionLaw([0.0, 0.2], [1.0, -1.0])


# ------------------------------------------------------------------------------ brake
def test_brake_with_ramped_normal_force_decelerates_analytically() -> None:
    """J dw/dt = -f_n(t) mu with f_n = k t: w = w0 - mu k t^2 / (2 J) until it stops."""
    J, w0, mu, k = 0.5, 10.0, 0.2, 4.0
    m = Model("brake")
    j = m.add(rot.Inertia("j", J=J, w0=w0))
    br = m.add(RotationalBrake("brake", law=FrictionLaw.symmetric(mu),
                               normal_force=Input("fn")))
    fixed = m.add(rot.Fixed("fixed"))
    m.connect(j.flange, br.flange_b)
    m.connect(br.flange_a, fixed.flange)
    s = m.compile()
    t_stop = math.sqrt(2 * J * w0 / (mu * k))
    t = np.linspace(0, 0.95 * t_stop, 101)
    res = simulate(s, (0, t[-1]), inputs={"fn": lambda tt: k * tt}, t_eval=t, rtol=1e-10,
                   atol=1e-12, method="BDF")
    np.testing.assert_allclose(res["j.w"], w0 - mu * k * t ** 2 / (2 * J), atol=1e-5)
    assert np.all(res["brake.lossPower"] >= 0)
    with pytest.raises(ParameterError, match="normal_force must be >= 0"):
        RotationalBrake("b", law=FrictionLaw.symmetric(mu), normal_force=-1.0)


def test_ideal_gear_efficiency_is_deprecated_for_lossy_gear() -> None:
    from bondgraph.components import IdealGear
    with pytest.warns(DeprecationWarning, match="use LossyGear"):
        IdealGear("g", ratio=2.0, efficiency=0.5)
