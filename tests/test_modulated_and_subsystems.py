"""Modulated two-ports and sources, and subsystems (a group of components used as a component),
against hand derivations."""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from bondgraph import (MGY, MTF, TF, BondGraph, I, Input, ModelError, OneJunction, Parameter,
                       PortConnectionError, R, Se, StorageState, simulate)
from bondgraph.components import Capacitor, Ground, Model, Resistor, VoltageSensor, VoltageSource


def test_modulated_transformer_reflects_a_variable_ratio() -> None:
    """Force u on mass m1, coupled by a lever of ratio n*r(t) to a damper b:
    m1 dv/dt = u - b (n r)^2 v."""
    u, r = Input("u"), Input("r")
    n = Parameter("lever.n", 2.0)
    bg = BondGraph("lever")
    j1, j2 = OneJunction("j1"), OneJunction("j2")
    bg.connect(Se("push", u), j1)
    bg.connect(j1, I("m1", 3.0, state=StorageState.COENERGY, state_name="v"))
    lever = MTF("lever", ratio=n * r, uses=(n, r))  # an expression declares what it uses
    bg.connect(j1, lever)
    bg.connect(lever, j2)
    bg.connect(j2, R("b", 5.0))
    s = bg.compile()
    v, m1, b = s.state_symbols[0], s.parameter("m1.i").symbol, s.parameter("b.r").symbol
    hand = (u.symbol - b * (n.symbol * r.symbol) ** 2 * v) / m1
    assert sympy.simplify(s.rhs[0] - hand) == 0
    assert set(s.input_names) == {"u", "r"}


def test_unmodulated_transformer_refuses_an_input_ratio() -> None:
    with pytest.raises(ModelError, match=r"cannot be an Input; use a modulated element"):
        TF("t", ratio=Input("r"))


def test_modulated_gyrator_is_a_field_controlled_machine() -> None:
    """Armature L, R driven by V; EMF constant k*phi(t); rotor J with viscous d:
    L di/dt = V - R i - k phi w,  J dw/dt = k phi i - d w."""
    V, phi = Input("V"), Input("phi")
    k = Parameter("machine.k", 0.05)
    bg = BondGraph("field_controlled")
    je, jm = OneJunction("armature"), OneJunction("rotor_speed")
    bg.connect(Se("V", V), je)
    bg.connect(je, R("Ra", 0.5))
    bg.connect(je, I("La", 1e-3, state=StorageState.COENERGY, state_name="i"))
    gy = MGY("machine", ratio=k * phi, uses=(k, phi))
    bg.connect(je, gy)
    bg.connect(gy, jm)
    bg.connect(jm, I("J", 1e-4, state=StorageState.COENERGY, state_name="w"))
    bg.connect(jm, R("d", 1e-5))
    s = bg.compile()
    i, w = s.state_symbols
    p = {n: s.parameter(n).symbol for n in ("Ra.r", "La.i", "J.i", "d.r")}
    kk = k.symbol * phi.symbol
    hand_i = (V.symbol - p["Ra.r"] * i - kk * w) / p["La.i"]
    hand_w = (kk * i - p["d.r"] * w) / p["J.i"]
    assert sympy.simplify(s.rhs[0] - hand_i) == 0
    assert sympy.simplify(s.rhs[1] - hand_w) == 0


def test_modulated_source_with_a_gain_parameter() -> None:
    gain = Parameter("amp.gain", 4.0)
    cmd = Input("cmd")
    bg = BondGraph("amp_rc")
    j = OneJunction("loop")
    bg.connect(Se("amp", gain * cmd, uses=(gain, cmd)), j)
    bg.connect(j, R("R", 2.0))
    bg.connect(j, I("L", 0.5, state=StorageState.COENERGY, state_name="i"))
    s = bg.compile()
    res = simulate(s, (0, 2.0), inputs={"cmd": 1.5}, params={"amp.gain": 2.0})
    tau = 0.5 / 2.0
    expect = 2.0 * 1.5 / 2.0 * (1 - np.exp(-res.t / tau))
    np.testing.assert_allclose(res["i"], expect, atol=1e-7)


def _rc_section(R_: float, C_: float) -> Model:
    m = Model("rc_section")
    r = m.add(Resistor("R", R=R_))
    c = m.add(Capacitor("C", C=C_))
    g = m.add(Ground("gnd"))
    m.connect(r.n, c.p)
    m.connect(c.n, g.p)
    return m


def test_subsystems_compose_into_a_ladder_matching_the_hand_derivation() -> None:
    """Two RC sections in cascade: C1 dv1/dt = (V - v1)/R1 - (v1 - v2)/R2, C2 dv2/dt = (v1 - v2)/R2."""
    top = Model("ladder")
    src = top.add(VoltageSource("src", v=Input("V")))
    gnd = top.add(Ground("gnd"))
    stages = []
    for k, (Rk, Ck) in enumerate([(1e3, 1e-6), (2e3, 0.5e-6)], start=1):
        inner = _rc_section(Rk, Ck)
        parts = {c.name: c for c in inner.components}
        stages.append(top.add(inner.as_subsystem(f"s{k}", {"inp": parts["R"].p,
                                                             "out": parts["C"].p})))
    vs = top.add(VoltageSensor("vout"))
    top.connect(src.p, stages[0].inp)
    top.connect(stages[0].out, stages[1].inp)
    top.connect(stages[1].out, vs.p)
    top.connect(src.n, gnd.p, vs.n)
    s = top.compile()
    assert s.state_names == ("s1.C.v", "s2.C.v")
    v1, v2 = s.state_symbols
    P = {n: s.parameter(n).symbol for n in ("s1.R.R", "s1.C.C", "s2.R.R", "s2.C.C")}
    V = s.inputs[0].symbol
    h1 = ((V - v1) / P["s1.R.R"] - (v1 - v2) / P["s2.R.R"]) / P["s1.C.C"]
    h2 = ((v1 - v2) / P["s2.R.R"]) / P["s2.C.C"]
    assert sympy.simplify(s.rhs[0] - h1) == 0
    assert sympy.simplify(s.rhs[1] - h2) == 0
    assert sympy.simplify(s.outputs[0].expr - v2) == 0


def test_subsystem_port_must_belong_to_the_model() -> None:
    inner = _rc_section(1.0, 1.0)
    stranger = Resistor("x", R=1.0)
    with pytest.raises(PortConnectionError, match=r"exposed port 'inp' \(x.p\) belongs to no"):
        inner.as_subsystem("bad", {"inp": stranger.p})


def test_an_unconnected_subsystem_port_is_reported_with_its_inner_path() -> None:
    top = Model("top")
    inner = _rc_section(1.0, 1.0)
    parts = {c.name: c for c in inner.components}
    sub = top.add(inner.as_subsystem("sec", {"inp": parts["R"].p}))
    src = top.add(VoltageSource("src", v=1.0))
    gnd = top.add(Ground("g"))
    top.connect(src.n, gnd.p)
    top.connect(src.p, gnd.p)  # short: sub.inp stays unconnected
    with pytest.raises(PortConnectionError, match=r"sec.R.p"):
        top.compile()
    del sub


def test_an_expression_must_declare_the_quantities_it_uses() -> None:
    gain, cmd = Parameter("g", 2.0), Input("cmd")
    bg = BondGraph("undeclared")
    j = OneJunction("loop")
    bg.connect(Se("amp", gain * cmd, uses=(gain,)), j)
    bg.connect(j, R("R", 1.0))
    with pytest.raises(ModelError, match=r"element 'amp' uses cmd, which is neither one of its "
                                         r"parameters nor an input; pass .* \(uses=\.\.\.\)"):
        bg.compile()
