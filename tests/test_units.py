"""Units end to end: quantities converted at build time, dimension mismatches named, and the
dimensional check of the derived equations (issue 12).

Physics references: an RC circuit charges with ``tau = R*C`` (1 kOhm * 1 uF = 1 ms); unit
conversions are checked against the SI definitions of the prefixes (1 mOhm = 1e-3 Ohm,
1 g*cm^2 = 1e-7 kg*m^2)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from bondgraph import (BondGraph, DimensionError, I, Input, OneJunction, Parameter,
                       ParameterError, Q, R, Se, StorageState, UnitError, simulate)
from bondgraph.components import (Capacitor, DCMotor, Ground, Model, Resistor, VoltageSensor,
                                  VoltageSource)
from bondgraph.dimensions import check_dimensions, equation_dimensions
from bondgraph.units import conversion_factor, parse_quantity, to_unit


def _rc(R_, C_):  # type: ignore[no-untyped-def]
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(Resistor("R1", R=R_))
    c = m.add(Capacitor("C1", C=C_))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    return m


def test_quantities_are_converted_to_si_at_build() -> None:
    sys_ = _rc(Q(470, "mohm"), Q(2.2, "mF")).compile()
    assert sys_.parameter("R1.R").value == pytest.approx(0.47, rel=1e-12)
    assert sys_.parameter("C1.C").value == pytest.approx(2.2e-3, rel=1e-12)


def test_rc_with_quantities_charges_with_tau_rc() -> None:
    """1 kOhm and 1 uF: v_C(t) = V (1 - exp(-t / 1 ms))."""
    sys_ = _rc(Q(1, "kohm"), Q(1, "uF")).compile()
    t = np.linspace(0, 5e-3, 11)
    res = simulate(sys_, (0, 5e-3), inputs={"V": 1.0}, t_eval=t, rtol=1e-9, atol=1e-12)
    assert np.allclose(res["C1.v"], 1 - np.exp(-t / 1e-3), atol=1e-7)


def test_text_quantities_and_conversions() -> None:
    assert to_unit("470 mOhm", "Ohm", what="R") == pytest.approx(0.47)
    assert to_unit(Q("4.61e-6 kg m^2"), "kg*m^2", what="J") == pytest.approx(4.61e-6)
    assert conversion_factor("g*cm^2", "kg*m^2", what="J") == pytest.approx(1e-7)
    assert conversion_factor("mm/s", "m/s", what="v") == pytest.approx(1e-3)
    assert conversion_factor("rpm", "rad/s", what="w") == pytest.approx(2 * np.pi / 60)
    motor = DCMotor("motor", R=Q(400, "mOhm"), L=Q(0.5, "mH"), k=0.035, J=Q(46.1, "g*cm^2"))
    m = Model("m")
    src, gnd = m.add(VoltageSource("src", v=Input("V"))), m.add(Ground("gnd"))
    from bondgraph.components import rotational as rot
    load, fix = m.add(rot.Damper("load", d=1e-5)), m.add(rot.Fixed("housing"))
    m.connect(src.p, motor.p); m.connect(src.n, motor.n, gnd.p)
    m.connect(motor.shaft, load.flange_b); m.connect(load.flange_a, fix.flange)
    s = m.compile()
    assert s.parameter("motor.rotor.J").value == pytest.approx(4.61e-6)
    assert s.parameter("motor.R.R").value == pytest.approx(0.4)


def test_dimension_mismatch_names_component_parameter_and_both_units() -> None:
    with pytest.raises(UnitError, match=r"Capacitor 'C1': parameter C: got 470 \[ohm\].*\[F\]"):
        Capacitor("C1", C=Q(470, "ohm"))
    with pytest.raises(UnitError, match=r"parameter 'screw.lead': got 2 \[second\].*\[m\]"):
        Parameter("screw.lead", Q(2, "s"), "m")


@pytest.mark.parametrize("text", ["__import__('os').system('true')", "1 kg; import os",
                                  "lambda: 0", "470 Ohm" + "m" * 200, "470 parsecs_of_doom"])
def test_unit_text_is_parsed_never_evaluated(text: str) -> None:
    with pytest.raises(UnitError, match="unit"):
        parse_quantity(text, what="R1.R")


def test_strings_are_still_refused_by_component_constructors() -> None:
    with pytest.raises(ParameterError, match="string"):
        Resistor("R1", R="470 mOhm")


# ------------------------------------------------------------------ the dimensional check
def _slider(law, params):  # type: ignore[no-untyped-def]
    """A pushed mass [kg] with a friction element obeying ``law`` (a user-written R law)."""
    bg = BondGraph("slider")
    j = bg.add(OneJunction("j"))
    bg.connect(Se("push", Input("F", "N"), unit="N"), j)
    bg.connect(j, I("mass", i=Parameter("mass.m", 1.0, "kg"), state=StorageState.COENERGY,
                    state_unit="m/s"))
    bg.connect(j, R("fr", effort_law=law, params=params, unit="N"))
    return bg


def test_consistent_user_law_compiles() -> None:
    sys_ = _slider(lambda v, Fc, vreg, b: Fc * sympy.tanh(v / vreg) + b * v,
                   {"Fc": Parameter("fr.Fc", 2.0, "N"), "vreg": Parameter("fr.vreg", 1e-3, "m/s"),
                    "b": Parameter("fr.b", 3.0, "N*s/m")}).compile()
    assert equation_dimensions(sys_)["mass.f"] == "m*s^-2"


def test_a_velocity_inside_tanh_is_an_error() -> None:
    """tanh(v) with v in [m/s]: the argument of a transcendental function must be a pure number."""
    bg = _slider(lambda v, Fc: Fc * sympy.tanh(v), {"Fc": Parameter("fr.Fc", 2.0, "N")})
    with pytest.raises(DimensionError, match=r"d/dt mass.f.*argument of tanh must be "
                       r"dimensionless.*m\*s\^-1.*element\(s\) fr"):
        bg.compile()
    assert bg.compile(check_units=False).n_states == 1  # the escape hatch


def test_a_float_literal_carries_the_unit_its_place_needs() -> None:
    """tanh(v / 1e-3) and a table's polynomial coefficients: measured constants, as numeric
    literals are in Modelica's unit checking; the check of the state derivative still holds."""
    sys_ = _slider(lambda v, Fc: Fc * sympy.tanh(v / 1e-3) + 0.5 * v + 3.0 * v**3,
                   {"Fc": Parameter("fr.Fc", 2.0, "N")}).compile()
    assert equation_dimensions(sys_)["mass.f"] == "m*s^-2"


def test_law_adding_unlike_terms_is_an_error() -> None:
    """b * v**2 with b in N*s/m is N*m/s, not a force."""
    bg = _slider(lambda v, Fc, b: Fc + b * v ** 2,
                 {"Fc": Parameter("fr.Fc", 2.0, "N"), "b": Parameter("fr.b", 3.0, "N*s/m")})
    with pytest.raises(DimensionError, match=r"sum adds.*\[kg\*m\*s\^-2 \(N\)\].*"
                       r"\[kg\*m\^2\*s\^-3 \(W\)\].*element\(s\) fr"):
        bg.compile()


def test_derivative_must_have_the_state_unit_per_second() -> None:
    """A state declared in [m] whose derivative is an acceleration."""
    bg = BondGraph("wrong")
    j = bg.add(OneJunction("j"))
    bg.connect(Se("push", Input("F", "N"), unit="N"), j)
    bg.connect(j, I("mass", i=Parameter("mass.m", 1.0, "kg"), state=StorageState.COENERGY,
                    state_unit="m"))
    with pytest.raises(DimensionError, match=r"d/dt mass.f \(the state of element 'mass'\).*\[m\] must be "
                       r"\[m\*s\^-1 \(m/s\)\]"):
        bg.compile()


def test_output_must_have_its_declared_unit() -> None:
    m = _rc(1e3, 1e-6)
    vs = m.add(VoltageSensor("vc"))
    m.connect(vs.p, m.components[2].p); m.connect(vs.n, m.components[3].p)
    sys_ = m.compile()
    check_dimensions(sys_)
    bad = sys_.with_outputs({"x": sys_.parameter("R1.R").symbol})
    check_dimensions(bad)  # an output without a declared unit is not checked
    from dataclasses import replace
    from bondgraph import Output
    wrong = replace(sys_, outputs=(Output("vc.v", sys_.outputs[0].expr, "A"),))
    with pytest.raises(DimensionError, match=r"output vc.v.*declared in \[A\]"):
        check_dimensions(wrong)


def test_undeclared_units_are_not_checked() -> None:
    """A bond graph written without units compiles as before."""
    bg = BondGraph("plain")
    j = bg.add(OneJunction("j"))
    bg.connect(Se("push", Input("F")), j)
    bg.connect(j, I("mass", i=1.0))
    bg.connect(j, R("fr", effort_law=lambda v: sympy.tanh(v / 1e-3)))
    assert bg.compile().n_states == 1


def test_an_unknown_declared_unit_names_the_variable() -> None:
    bg = BondGraph("typo")
    j = bg.add(OneJunction("j"))
    bg.connect(Se("push", Input("F", "Newtonz")), j)
    bg.connect(j, I("mass", i=Parameter("mass.m", 1.0, "kg"), state=StorageState.COENERGY,
                    state_unit="m/s"))
    with pytest.raises(UnitError, match=r"system 'typo': the input 'F' has the unit 'Newtonz', "
                       r"which is not a unit"):
        bg.compile()
