"""Friction laws and components, both realisations, and the power-direction lead screw.

Expected values are hand derivations: the Stribeck formula, Newton's law for a block, terminal
velocities (F - Fc) / b, thread efficiencies tan(lam)/tan(lam+rho) (which must give the paper's
xi = 0.79 for mu = 0.02, see TARGETS.md).
"""

import math

import numpy as np
import pytest
import sympy

from bondgraph import Input, ParameterError, Stepper
from bondgraph.components import Model, PositionSensor, TorqueSensor
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr
from bondgraph.components.friction import (FrictionRealisation, RotationalFriction,
                                           TranslationalFriction)
from bondgraph.components.leadscrew import LossyLeadScrew, thread_efficiencies
from bondgraph.friction import FrictionBranch, FrictionLaw
from bondgraph.stickslip import StickSlipStepper

LAW = FrictionLaw(FrictionBranch(2.0, 3.0, 0.01, 10.0), FrictionBranch(1.0, 1.5, 0.02, 5.0))


def _block(real, law=LAW, v_reg=1e-3):
    m = Model("blk")
    mass = m.add(tr.Mass("mass", m=1.0))
    fx = m.add(tr.Fixed("frame"))
    push = m.add(tr.ForceSource("push", f=Input("F")))
    fr = m.add(TranslationalFriction("fr", law=law, v_reg=v_reg, realisation=real))
    ps = m.add(PositionSensor("pos"))
    m.connect(mass.flange, push.flange, fr.flange_b, ps.flange)
    m.connect(fr.flange_a, fx.flange)
    return m.compile()


@pytest.fixture(scope="module")
def smooth():
    return _block(FrictionRealisation.SMOOTH)


@pytest.fixture(scope="module")
def karnopp():
    return _block(FrictionRealisation.INPUT)


# ------------------------------------------------------------------------------ the law
def test_sliding_law_is_the_stribeck_formula_per_direction():
    v = 0.015
    hand = 2.0 + (3.0 - 2.0) * math.exp(-(v / 0.01) ** 2) + 10.0 * v
    assert LAW.sliding(v) == pytest.approx(hand, rel=1e-14)
    hand_neg = -(1.0 + 0.5 * math.exp(-(v / 0.02) ** 2)) + 5.0 * (-v)
    assert LAW.sliding(-v) == pytest.approx(hand_neg, rel=1e-14)
    assert LAW.breakaway(1) == 3.0 and LAW.breakaway(-1) == 1.5
    assert LAW.sliding(0.0, direction=-1) == -1.5  # breaking away backwards


def test_friction_only_dissipates_and_smooth_tends_to_sliding():
    v = np.linspace(-0.5, 0.5, 2001)
    assert np.all(LAW.sliding(v) * v >= 0)
    assert np.all(LAW.smooth(v, 1e-3) * v >= 0)
    far = v[np.abs(v) > 0.05]
    assert np.allclose(LAW.smooth(far, 1e-3), LAW.sliding(far), rtol=1e-12, atol=0)


def test_smooth_expression_matches_numeric_law():
    v = sympy.Symbol("v", real=True)
    syms = {k: sympy.Float(x) for k, x in LAW.values().items()}
    ex = LAW.smooth_expr(v, syms, sympy.Float(1e-3))
    f = sympy.lambdify(v, ex)
    for vv in (-0.2, -1e-3, 0.0, 4e-4, 0.3):
        assert f(vv) == pytest.approx(LAW.smooth(vv, 1e-3), rel=1e-12, abs=1e-15)


def test_with_values_changes_by_role_and_rejects_unknown():
    new = LAW.with_values({"b_neg": 7.0})
    assert new.negative.viscous == 7.0 and new.positive == LAW.positive
    with pytest.raises(ParameterError, match="unknown role"):
        LAW.with_values({"b_backwards": 1.0})


@pytest.mark.parametrize("kwargs, match", [
    (dict(coulomb=2.0, static=1.0), "below coulomb"),
    (dict(coulomb=-1.0), "coulomb must be >= 0"),
    (dict(coulomb=1.0, stribeck_velocity=0.0), "stribeck_velocity must be > 0"),
    (dict(coulomb=1.0, viscous=math.nan), "not finite"),
])
def test_bad_branch_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        FrictionBranch(**kwargs)


def test_bad_component_arguments():
    with pytest.raises(ParameterError, match="v_reg must be a positive"):
        TranslationalFriction("fr", law=LAW, v_reg=0.0)
    with pytest.raises(ParameterError, match="law must be a"):
        TranslationalFriction("fr", law=None)


# ------------------------------------------------------------------------------ smooth component
def test_smooth_component_is_newtons_law_with_tunable_parameters(smooth):
    assert "fr.Fc_pos" in smooth.parameter_names and "fr.v_reg" in smooth.parameter_names
    st = Stepper(smooth, 1e-3)
    rhs = st.model.rhs_list
    for v in (-0.1, 2e-4, 0.05):
        assert rhs([v, 0.0], [4.0])[0] == pytest.approx(4.0 - LAW.smooth(v, 1e-3), rel=1e-12)
    # a parameter change needs no recompilation
    st2 = Stepper(smooth, 1e-3, params={"fr.b_pos": 20.0})
    v = 0.05
    assert st2.model.rhs_list([v, 0.0], [4.0])[0] == pytest.approx(
        4.0 - LAW.with_values({"b_pos": 20.0}).smooth(v, 1e-3), rel=1e-12)


def test_rotational_friction_decelerates_a_flywheel_at_the_coulomb_rate():
    law = FrictionLaw.symmetric(0.5)  # Coulomb only [N*m]
    m = Model("fly")
    J = m.add(rot.Inertia("J", J=2.0, w0=10.0))
    fr = m.add(RotationalFriction("fr", law=law, v_reg=1e-3))
    fx = m.add(rot.Fixed("housing"))
    m.connect(J.flange, fr.flange_b)
    m.connect(fr.flange_a, fx.flange)
    s = m.compile()
    st = Stepper(s, 1e-3, substeps=2)
    x = [10.0]
    for _ in range(4000):  # 4 s at -0.25 rad/s^2
        x = st.step_list(x, [])
    assert x[0] == pytest.approx(10.0 - 0.25 * 4.0, rel=1e-6)


# ------------------------------------------------------------------------------ Karnopp vs smooth
def _run(step, F, n=1000):
    x = [0.0, 0.0]
    for _ in range(n):
        x = step(x, F)
    return x


@pytest.mark.parametrize("F", [2.5, -1.4])
def test_stiction_holds_below_breakaway_without_creep(karnopp, smooth, F):
    ks = StickSlipStepper(karnopp, "fr.f", velocity="mass.v", law=LAW, dt=1e-3)
    iF = karnopp.input_names.index("F")

    def kstep(x, F):
        u = [0.0, 0.0]
        u[iF] = F
        return ks.step_list(x, u)
    v, s = _run(kstep, F)
    assert abs(s) < 1e-12 and abs(v) < 1e-12            # stuck: no creep in 1 s
    ss = Stepper(smooth, 1e-3)
    v2, s2 = _run(lambda x, F: ss.step_list(x, [F]), F)
    assert abs(s2) > 1e-4                                  # the regularised law creeps
    assert np.sign(s2) == np.sign(F)


@pytest.mark.parametrize("F, v_end", [(5.0, (5.0 - 2.0) / 10.0), (-3.0, -(3.0 - 1.0) / 5.0)])
def test_both_realisations_agree_while_sliding(karnopp, smooth, F, v_end):
    ks = StickSlipStepper(karnopp, "fr.f", velocity="mass.v", law=LAW, dt=1e-3)
    iF = karnopp.input_names.index("F")

    def kstep(x, F):
        u = [0.0, 0.0]
        u[iF] = F
        return ks.step_list(x, u)
    vk, sk = _run(kstep, F, 2000)
    ss = Stepper(smooth, 1e-3)
    vs, s_s = _run(lambda x, F: ss.step_list(x, [F]), F, 2000)
    # terminal velocity (F - Fc) / b: time constants m/b = 0.1 s and 0.2 s, 2 s of run
    assert vk == pytest.approx(v_end, rel=1e-3)
    assert vs == pytest.approx(v_end, rel=1e-3)
    assert sk == pytest.approx(s_s, rel=2e-3)


def test_breakaway_above_static_level(karnopp):
    ks = StickSlipStepper(karnopp, "fr.f", velocity="mass.v", law=LAW, dt=1e-3)
    iF = karnopp.input_names.index("F")
    u = [0.0, 0.0]
    u[iF] = 3.2  # > Fs_pos = 3.0
    x, (stuck, _) = ks.step_info([0.0, 0.0], u)
    assert not stuck and x[0] > 0


def test_stickslip_rejects_a_model_without_the_friction_input(smooth):
    from bondgraph import InputError
    with pytest.raises(InputError, match="realisation=FrictionRealisation.INPUT"):
        StickSlipStepper(smooth, "fr.f", velocity="mass.v", law=LAW, dt=1e-3)


# ------------------------------------------------------------------------------ lead screw
def test_thread_efficiencies_give_the_papers_xi():
    lam, mu = 0.0794, 0.02
    rho = math.atan(mu / math.cos(math.radians(15)))
    d, b = thread_efficiencies(lam, mu)
    assert d == pytest.approx(math.tan(lam) / math.tan(lam + rho), rel=1e-14)
    assert d == pytest.approx(0.79, abs=0.005)          # TARGETS.md: mu_s explains xi
    assert b == pytest.approx(math.tan(lam - rho) / math.tan(lam), rel=1e-14)
    assert thread_efficiencies(0.01, 0.1)[1] < 0         # lam < rho: self-locking


def _screw_rig(eta_back):
    m = Model("rig")
    w = m.add(rot.SpeedSource("motor", w=Input("w")))
    ts = m.add(TorqueSensor("tau"))
    sc = m.add(LossyLeadScrew("screw", lead=0.002, eta_drive=0.8, eta_back=eta_back,
                              power_reg=1e-6))
    load = m.add(tr.ForceSource("load", f=Input("f")))
    m.connect(w.flange, ts.flange_a)
    m.connect(ts.flange_b, sc.shaft)
    m.connect(sc.nut, load.flange)
    return m.compile(), sc


@pytest.mark.parametrize("eta_back", [0.6, -0.2])
def test_lead_screw_efficiency_follows_the_power_direction(eta_back):
    s, sc = _screw_rig(eta_back)
    p = 0.002 / (2 * math.pi)
    out = sympy.lambdify([s.input_symbols, s.parameter_symbols],
                         s.outputs[s.output_names.index("tau.tau")].expr)
    pv = s.parameter_vector()
    iw, i_f = s.input_names.index("w"), s.input_names.index("f")

    def tau(w, f):
        u = [0.0, 0.0]
        u[iw], u[i_f] = w, f
        return out(u, pv)
    # driving: the load pushes against the motion (f < 0 at w > 0): tau = p |f| / eta_drive
    assert tau(10.0, -100.0) == pytest.approx(p * 100.0 / 0.8, rel=1e-9)
    # back-driven: the load pushes along the motion: the shaft receives p f eta_back (or 0)
    assert tau(10.0, 100.0) == pytest.approx(-p * 100.0 * max(eta_back, 0.0), rel=1e-9,
                                             abs=1e-12)
    assert sc.self_locking == (eta_back <= 0)


def test_lead_screw_argument_errors():
    with pytest.raises(ParameterError, match="either lead"):
        LossyLeadScrew("s", lead=0.002, r_s=0.004, lead_angle=0.08)
    with pytest.raises(ParameterError, match="eta_drive must be in"):
        LossyLeadScrew("s", lead=0.002, eta_drive=1.2)
