"""Component variables by name (``R1.i``, ``damper.f``, ``inertia.phi`` ...) computed from the
states, checked against ideal sensors placed in the same model (the sensors add no dynamics), in
``simulate``, the fixed-step stepper, ``linearize`` and batch sweeps."""

from __future__ import annotations

import numpy as np
import pytest

from bondgraph import Input, Method, ModelError, Stepper, simulate
from bondgraph.batch import FixedStep, grid, sweep
from bondgraph.components import (AngleSensor, Capacitor, CurrentSensor, ForceSensor, Ground,
                                  IdealGear, Inductor, Model, PositionSensor, RelativeSpeedSensor,
                                  RelativeVelocitySensor, Resistor, TorqueSensor, VoltageSensor,
                                  VoltageSource)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr


def rlc():  # type: ignore[no-untyped-def]
    """src -> current sensor -> R1 -> L1 -> C1 -> ground; a voltage sensor across R1."""
    m = Model("rlc")
    src = m.add(VoltageSource("src", v=Input("V")))
    am = m.add(CurrentSensor("am"))
    r, ind, c = (m.add(Resistor("R1", R=2.0)), m.add(Inductor("L1", L=0.5)),
                 m.add(Capacitor("C1", C=0.1)))
    vm, vl = m.add(VoltageSensor("vm")), m.add(VoltageSensor("vl"))
    g = m.add(Ground("gnd"))
    m.connect(src.p, am.p)
    m.connect(am.n, r.p, vm.p)
    m.connect(r.n, ind.p, vm.n, vl.p)
    m.connect(ind.n, c.p, vl.n)
    m.connect(c.n, src.n, g.p)
    return m.compile()


def first():  # type: ignore[no-untyped-def]
    """MSL Rotational.First with sensors: the spring's torque, the damper's speed, an angle."""
    m = Model("First")
    torque = m.add(rot.TorqueSource("torque", tau=Input("tau")))
    i1 = m.add(rot.Inertia("inertia1", J=0.1))
    gear = m.add(IdealGear("idealGear", ratio=10.0))
    i2 = m.add(rot.Inertia("inertia2", J=2.0))
    spring = m.add(rot.Spring("spring", c=1e4))
    i3 = m.add(rot.Inertia("inertia3", J=2.0, phi0=0.0))
    damper = m.add(rot.Damper("damper", d=10.0))
    fixed = m.add(rot.Fixed("fixed"))
    ts = m.add(TorqueSensor("ts"))
    ws = m.add(RelativeSpeedSensor("ws"))
    ang = m.add(AngleSensor("ang"))
    m.connect(torque.flange, i1.flange, gear.flange_a)
    m.connect(gear.flange_b, i2.flange, spring.flange_a, damper.flange_b, ws.flange_b)
    m.connect(spring.flange_b, ts.flange_a)
    m.connect(ts.flange_b, i3.flange, ang.flange)
    m.connect(damper.flange_a, fixed.flange, ws.flange_a)
    return m.compile()


def oscillator():  # type: ignore[no-untyped-def]
    """Force -> mass (with position state) -> spring || damper -> fixed, with sensors."""
    m = Model("osc")
    f = m.add(tr.ForceSource("force", f=Input("F")))
    mass = m.add(tr.Mass("mass", m=1.0, s0=0.1))
    spring, damper = m.add(tr.Spring("spring", c=1e2)), m.add(tr.Damper("damper", d=3.0))
    fx = m.add(tr.Fixed("fixed"))
    fs, vs, ps = (m.add(ForceSensor("fs")), m.add(RelativeVelocitySensor("vs")),
                  m.add(PositionSensor("ps", start=0.1)))
    m.connect(f.flange, mass.flange, ps.flange, fs.flange_a)
    m.connect(fs.flange_b, spring.flange_b, damper.flange_b, vs.flange_b)
    m.connect(spring.flange_a, damper.flange_a, fx.flange, vs.flange_a)
    return m.compile()


def test_electrical_variables_equal_sensors() -> None:
    s = rlc()
    res = simulate(s, (0.0, 2.0), inputs={"V": lambda t: np.sin(3 * t) + 1.0})
    assert np.max(np.abs(res["am.i"])) > 0.1
    np.testing.assert_allclose(res["R1.i"], res["am.i"], atol=1e-12)
    np.testing.assert_allclose(res["R1.v"], res["vm.v"], atol=1e-12)
    np.testing.assert_allclose(res["L1.v"], res["vl.v"], atol=1e-12)
    np.testing.assert_allclose(res["C1.i"], res["am.i"], atol=1e-12)
    # a source's current is the one into its pin p (Modelica's OnePort): minus what it delivers
    np.testing.assert_allclose(res["src.i"], -res["am.i"], atol=1e-12)
    np.testing.assert_allclose(res["R1.LossPower"], 2.0 * res["am.i"] ** 2, atol=1e-12)


def test_rotational_variables_equal_sensors() -> None:
    s = first()
    res = simulate(s, (0.0, 0.3), inputs={"tau": lambda t: 10 * np.sin(2 * np.pi * 5 * t)})
    # Modelica: spring.flange_b.tau = spring.tau and connect(spring.flange_b, ts.flange_a)
    np.testing.assert_allclose(res["spring.tau"], -res["ts.tau"], atol=1e-9)
    np.testing.assert_allclose(res["spring.f"], res["spring.tau"], atol=0)
    np.testing.assert_allclose(res["damper.w_rel"], res["ws.w_rel"], atol=1e-12)
    np.testing.assert_allclose(res["damper.tau"], 10.0 * res["ws.w_rel"], atol=1e-9)
    np.testing.assert_allclose(res["inertia3.phi"], res["ang.phi"], atol=1e-9)
    np.testing.assert_allclose(res["inertia2.w"], res["inertia1.w"] / 10.0, atol=1e-12)
    # a = dw/dt: the torque balance of inertia3 (only the spring acts on it)
    np.testing.assert_allclose(res["inertia3.a"] * 2.0, -res["spring.tau"], atol=1e-9)


def test_translational_variables_equal_sensors() -> None:
    s = oscillator()
    res = simulate(s, (0.0, 1.0), inputs={"F": lambda t: np.sin(10 * t)})
    total = res["spring.f"] + res["damper.f"]
    np.testing.assert_allclose(total, res["fs.f"], atol=1e-9)
    np.testing.assert_allclose(res["damper.v_rel"], res["vs.v_rel"], atol=1e-12)
    np.testing.assert_allclose(res["mass.s"], res["ps.s"], atol=1e-9)
    np.testing.assert_allclose(res["damper.lossPower"], 3.0 * res["vs.v_rel"] ** 2, atol=1e-9)


def test_angle_without_state_says_how_to_get_it() -> None:
    s = first()
    with pytest.raises(ModelError, match=r"inertia1\.phi.*phi0=.*AngleSensor"):
        s.variable("inertia1.phi")
    res = simulate(s, (0.0, 0.01), inputs={"tau": 0.0})
    with pytest.raises(KeyError, match="did you mean"):
        res["spring.tauu"]


def test_variables_in_stepper_linearize_and_sweep() -> None:
    s = rlc()
    names = ["R1.i", "L1.v", "C1.i"]
    sensors = ["am.i", "vl.v", "am.i"]
    # fixed-step stepper: evaluate the names on its states
    st = Stepper(s, 1e-3, Method.RK4)
    x = s.x0
    for _ in range(200):
        x = st.step(x, [1.0])
    np.testing.assert_allclose(s.evaluate(names, x, [1.0]), s.evaluate(sensors, x, [1.0]),
                               atol=1e-12)
    # as outputs: linearize gives their rows of C and D
    s2 = s.with_variable_outputs(names)
    lin = s2.linearize(x0=x, u0=[1.0])
    a = [s2.output_names.index(n) for n in names]
    b = [s2.output_names.index(n) for n in sensors]
    C, D = np.asarray(lin.C), np.asarray(lin.D)
    np.testing.assert_allclose(C[a], C[b], atol=1e-12)
    np.testing.assert_allclose(D[a], D[b], atol=1e-12)
    # batch sweeps record them by name
    res = sweep(s, grid({"R1.R": [1.0, 2.0]}), (0.0, 0.1), inputs={"V": 1.0},
                integrator=FixedStep(1e-3), signals=["R1.i", "am.i"], progress=False)
    np.testing.assert_allclose(res.final("R1.i").data, res.final("am.i").data, atol=1e-12)


def test_element_effort_and_flow_of_plain_bond_graph() -> None:
    s = rlc()
    res = simulate(s, (0.0, 0.5), inputs={"V": 1.0})
    np.testing.assert_allclose(res["R1.effort"], res["R1.v"], atol=1e-12)
    np.testing.assert_allclose(res["R1.flow"], res["R1.i"], atol=1e-12)
