"""Derived equations against hand derivations.

Each test builds a model, maps our parameter/state symbols onto hand-picked symbols, and checks
``simplify(ours - hand) == 0`` for every state equation. The hand equations are written here from
the physics (Kirchhoff, Newton, the paper's Eq. (1)-(5) with the energy-consistent lead screw of
TARGETS.md), never copied from the library's output.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from bondgraph import C, I, Input, OneJunction, R, Se, BondGraph
from bondgraph.components import (DCMotor, Capacitor, Ground, IdealGear, Inductor, LeadScrew,
                                  Model, PositionSensor, Resistor, SpeedSensor, VoltageSensor,
                                  VoltageSource)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr



# ------------------------------------------------------------------------------ helpers
def hand_map(sys, *, params, states, inputs):  # type: ignore[no-untyped-def]
    """Substitution from our symbols (looked up by name) to the hand derivation's symbols.

    Every parameter, state and input of ``sys`` must be mapped, so a stray parameter fails."""
    assert set(params) == set(sys.parameter_names), sys.parameter_names
    assert set(states) == set(sys.state_names), sys.state_names
    assert set(inputs) == set(sys.input_names), sys.input_names
    sub = {sys.parameter(n).symbol: v for n, v in params.items()}
    sub.update({sys.states[sys.state_index(n)].symbol: v for n, v in states.items()})
    sub.update({sys.inputs[sys.input_index(n)].symbol: v for n, v in inputs.items()})
    return sub


def rhs_of(sys, sub):  # type: ignore[no-untyped-def]
    """The state equations, by state name, in the hand derivation's symbols."""
    return {s.name: f.xreplace(sub) for s, f in zip(sys.states, sys.rhs)}


def assert_exact(sys) -> None:  # type: ignore[no-untyped-def]
    """Only states, inputs and parameters appear (no bond variables left) and no floats."""
    allowed = set(sys.state_symbols) | set(sys.input_symbols) | set(sys.parameter_symbols)
    for s, f in zip(sys.states, sys.rhs):
        assert f.free_symbols <= allowed, (s.name, f.free_symbols - allowed)
        assert not f.atoms(sympy.Float), (s.name, f.atoms(sympy.Float))
    for o in sys.outputs:
        assert o.expr.free_symbols <= allowed, (o.name, o.expr.free_symbols - allowed)
        assert not o.expr.atoms(sympy.Float), (o.name, o.expr)


# ------------------------------------------------------------------------------ series RLC
def test_series_rlc_bond_graph_front_end() -> None:
    """Se - 1 - (R, C, I): dq/dt = p/L, dp/dt = V - R p/L - q/C (energy states)."""
    bg = BondGraph("rlc")
    loop = bg.add(OneJunction("loop"))
    bg.connect(Se("src", Input("V")), loop)
    bg.connect(loop, R("R", 10.0))
    bg.connect(loop, C("C", 1e-3))
    bg.connect(loop, I("L", 0.1))
    sys = bg.compile()

    Rh, Ch, Lh, V, q, p = sympy.symbols("R C L V q p", real=True)
    sub = hand_map(sys, params={"R.r": Rh, "C.c": Ch, "L.i": Lh}, states={"C.q": q, "L.p": p},
                   inputs={"V": V})
    f = rhs_of(sys, sub)
    assert_exact(sys)
    assert sympy.simplify(f["C.q"] - p / Lh) == 0
    assert sympy.simplify(f["L.p"] - (V - Rh * p / Lh - q / Ch)) == 0
    assert len(sys.causality.integral) == 2 and not sys.causality.derivative


def _rlc_components(R_: float = 10.0, L_: float = 0.1, C_: float = 1e-3) -> Model:
    m = Model("rlc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(Resistor("R", R=R_))
    ind = m.add(Inductor("L", L=L_))
    cap = m.add(Capacitor("C", C=C_))
    vs = m.add(VoltageSensor("vc"))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, r.p)
    m.connect(r.n, ind.p)
    m.connect(ind.n, cap.p, vs.p)
    m.connect(cap.n, vs.n, src.n, gnd.p)
    return m


def test_series_rlc_component_front_end() -> None:
    """Kirchhoff: L di/dt = V - R i - v_C, C dv_C/dt = i (co-energy states)."""
    sys = _rlc_components().compile()
    Rh, Ch, Lh, V, v, i = sympy.symbols("R C L V v i", real=True)
    sub = hand_map(sys, params={"R.R": Rh, "C.C": Ch, "L.L": Lh}, states={"C.v": v, "L.i": i},
                   inputs={"V": V})
    f = rhs_of(sys, sub)
    assert_exact(sys)
    assert set(f) == {"C.v", "L.i"}
    assert sympy.simplify(f["C.v"] - i / Ch) == 0
    assert sympy.simplify(f["L.i"] - (V - Rh * i - v) / Lh) == 0
    # the voltage sensor reads the capacitor voltage
    out = dict((o.name, o.expr.xreplace(sub)) for o in sys.outputs)
    assert sympy.simplify(out["vc.v"] - v) == 0


def test_rlc_poles_match_analytic_roots() -> None:
    """Poles are the roots of L C s^2 + R C s + 1 (under- and overdamped via params=)."""
    sys = _rlc_components(R_=10.0, L_=0.1, C_=1e-3).compile()
    for R_ in (10.0, 30.0):
        lin = sys.linearize(params={"R.R": R_})
        L_, C_ = 0.1, 1e-3
        disc = complex((R_ / L_) ** 2 - 4.0 / (L_ * C_))
        roots = np.array([(-R_ / L_ - np.sqrt(disc)) / 2, (-R_ / L_ + np.sqrt(disc)) / 2])
        got = lin.poles()
        key = lambda z: (round(z.real, 6), z.imag)  # noqa: E731
        np.testing.assert_allclose(sorted(got, key=key), sorted(roots, key=key), rtol=1e-12)


def test_rc_symbolic_transfer_function() -> None:
    """G(s) = V_C(s) / V(s) = 1 / (R C s + 1)."""
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(Resistor("R", R=1e3))
    cap = m.add(Capacitor("C", C=1e-6))
    vs = m.add(VoltageSensor("vc"))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, r.p)
    m.connect(r.n, cap.p, vs.p)
    m.connect(cap.n, vs.n, src.n, gnd.p)
    sys = m.compile()
    Rh, Ch = sympy.symbols("R C", positive=True)
    s = sympy.Symbol("s")
    G = sys.linearize_symbolic().transfer_function(sys.output_names.index("vc.v"), 0)
    G = G.xreplace({sys.parameter("R.R").symbol: Rh, sys.parameter("C.C").symbol: Ch})
    assert sympy.simplify(G - 1 / (Rh * Ch * s + 1)) == 0


# ------------------------------------------------------------------------------ DC motor
def test_dc_motor_paper_eq_1_2_5() -> None:
    """Eq. (1) L di/dt = V - R i - Kb w, Eq. (2) J dw/dt = Ka i (Ka = Kb = k, no gear, no load);
    Eq. (5): at di/dt = 0 the torque is Ka (V - Kb w) / R."""
    m = Model("dcm")
    src = m.add(VoltageSource("src", v=Input("V")))
    gnd = m.add(Ground("gnd"))
    mot = m.add(DCMotor("motor", R=0.399, L=0.556e-3, k=0.03525, J=46.1e-7))
    tach = m.add(SpeedSensor("tach"))
    m.connect(src.p, mot.p)
    m.connect(mot.n, src.n, gnd.p)
    m.connect(mot.shaft, tach.flange)
    sys = m.compile()
    assert_exact(sys)

    Rh, Lh, k, J, V, i, w = sympy.symbols("R L k J V i w", real=True)
    sub = hand_map(sys, params={"motor.R.R": Rh, "motor.L.L": Lh, "motor.emf.k": k,
                                "motor.rotor.J": J},
                   states={"motor.L.i": i, "motor.rotor.w": w}, inputs={"V": V})
    f = rhs_of(sys, sub)
    assert sympy.simplify(f["motor.L.i"] - (V - Rh * i - k * w) / Lh) == 0
    assert sympy.simplify(f["motor.rotor.w"] - k * i / J) == 0
    # Eq. (5): steady-state current from di/dt = 0, torque = Ka * i
    i_ss = sympy.solve(sympy.Eq(f["motor.L.i"], 0), i)
    assert len(i_ss) == 1
    assert sympy.simplify(k * i_ss[0] - k * (V - k * w) / Rh) == 0


# ------------------------------------------------------------------------------ gear
@pytest.mark.parametrize("first", ["J1", "J2"])
def test_two_inertias_through_gear_reduce_to_one_state(first: str) -> None:
    """Rigid gear (w1 = N w2): one integral and one derivative storage; the survivor sees the
    reflected inertia, (J1 N^2 + J2) dw2/dt = N tau, i.e. dw1/dt = N^2 tau / (J1 N^2 + J2)."""
    m = Model("gear2")
    j1 = rot.Inertia("J1", J=0.1)
    j2 = rot.Inertia("J2", J=2.0)
    m.add(*((j1, j2) if first == "J1" else (j2, j1)))
    tq = m.add(rot.TorqueSource("tq", tau=Input("tau")))
    g = m.add(IdealGear("gear", ratio=10.0))
    m.connect(tq.flange, j1.flange, g.flange_a)
    m.connect(g.flange_b, j2.flange)
    sys = m.compile()
    assert_exact(sys)

    caus = sys.causality
    assert len(caus.integral) == 1 and len(caus.derivative) == 1
    assert caus.integral[0].name == first
    assert sys.n_states == 1

    J1, J2, N, tau, w = sympy.symbols("J1 J2 N tau w", positive=True)
    state = sys.state_names[0]
    sub = hand_map(sys, params={"J1.J": J1, "J2.J": J2, "gear.ratio": N},
                   states={state: w}, inputs={"tau": tau})
    f = rhs_of(sys, sub)[state]
    J_reflected = J1 * N**2 + J2
    hand = N**2 * tau / J_reflected if first == "J1" else N * tau / J_reflected
    assert sympy.simplify(f - hand) == 0


# ------------------------------------------------------------------------------ the stage
def test_stage_motor_gear_screw_carriage_paper_eq_1_to_5() -> None:
    """The paper's plant with the energy-consistent lead screw (TARGETS.md).

    In the paper's variables (theta the screw angle, omega = dtheta/dt, Kg the gear ratio,
    p = r_s tan(lambda) = lead / 2 pi per screw radian, P the load force resisting motion,
    T_f = b omega a viscous friction torque at the screw):

    (1) L di/dt = V - R i - Kb Kg omega
    (2) T = Ka Kg i
    (3) x = p theta
    (4) (J Kg^2 + m p^2 / xi) domega/dt = T - T_f - p P / xi
    (5) T = Ka Kg (V - Kb Kg omega) / R  at di/dt = 0

    Our states are the motor speed w = Kg omega, the current and the encoder position x.
    """
    m = Model("stage")
    src = m.add(VoltageSource("hbridge", v=Input("V")))
    gnd = m.add(Ground("gnd"))
    mot = m.add(DCMotor("motor", R=0.399, L=0.556e-3, k=0.03525, J=46.1e-7))
    gear = m.add(IdealGear("gear", ratio=21.0))
    screw = m.add(LeadScrew("screw", lead=0.002, efficiency=0.79))
    fric = m.add(rot.Damper("friction", d=1e-3))
    housing = m.add(rot.Fixed("housing"))
    cart = m.add(tr.Mass("carriage", m=1.37))
    load = m.add(tr.ForceSource("load", f=Input("F")))  # F pushes the carriage forward: F = -P
    enc = m.add(PositionSensor("encoder"))
    m.connect(src.p, mot.p)
    m.connect(mot.n, src.n, gnd.p)
    m.connect(mot.shaft, gear.flange_a)
    m.connect(gear.flange_b, screw.shaft, fric.flange_b)
    m.connect(fric.flange_a, housing.flange)
    m.connect(screw.nut, cart.flange, load.flange, enc.flange)
    sys = m.compile()
    assert_exact(sys)
    assert set(sys.state_names) == {"motor.L.i", "motor.rotor.w", "encoder.s"}
    assert [e.name for e in sys.causality.derivative] == ["carriage"]

    Rh, Lh, k, J, Kg, lead, xi, mh, b = sympy.symbols("R L k J K_g lead xi m b", positive=True)
    V, P, i, w, x = sympy.symbols("V P i w x", real=True)
    sub = hand_map(sys, params={"motor.R.R": Rh, "motor.L.L": Lh, "motor.emf.k": k,
                                "motor.rotor.J": J, "gear.ratio": Kg, "screw.lead": lead,
                                "screw.efficiency": xi, "carriage.m": mh, "friction.d": b},
                   states={"motor.L.i": i, "motor.rotor.w": w, "encoder.s": x},
                   inputs={"V": V, "F": -P})
    f = rhs_of(sys, sub)
    p = lead / (2 * sympy.pi)
    Ka = Kb = k
    omega = w / Kg
    T = Ka * Kg * i                                                       # (2)
    domega = (T - b * omega - p * P / xi) / (J * Kg**2 + mh * p**2 / xi)  # (4)
    assert sympy.simplify(f["motor.L.i"] - (V - Rh * i - Kb * Kg * omega) / Lh) == 0  # (1)
    assert sympy.simplify(f["motor.rotor.w"] - Kg * domega) == 0
    assert sympy.simplify(f["encoder.s"] - p * omega) == 0               # (3), differentiated
    i_ss = sympy.solve(sympy.Eq(f["motor.L.i"], 0), i)                   # (5)
    assert len(i_ss) == 1
    assert sympy.simplify(Ka * Kg * i_ss[0] - Ka * Kg * (V - Kb * Kg * omega) / Rh) == 0
