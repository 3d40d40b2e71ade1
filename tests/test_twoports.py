"""Transformers and gyrators at the bond-graph level, against hand derivations.

A lossy transformer ``f2 = n f1``, ``e1 = n e2 / eta`` driven from port 1 delivers ``eta`` times
the power it takes, in both causalities:

* effort in at port 1 (a torque-driven screw into a mass): ``e2 = eta e1 / n``, so a mass ``m``
  with damping ``b`` on port 2 obeys ``m dv/dt = eta E / n - b v``;
* flow in at port 1 (a mass on the input side, a damper on port 2): ``e1 = n^2 b f1 / eta``,
  so ``m dv/dt = E - n^2 b v / eta``.

Modulated elements take the ratio from an input; elements name themselves in their errors.
"""

from __future__ import annotations

import math

import pytest
import sympy

from bondgraph import GY, I, MGY, MTF, TF, BondGraph, Input, ModelError, OneJunction, R, Se


def _rhs(sys, x, u, params=None):  # type: ignore[no-untyped-def]
    from bondgraph.numeric import BoundModel
    return [float(v) for v in BoundModel(sys, params).rhs(x, u)]


def _effort_in(tf: TF, m: float = 2.0, b: float = 3.0) -> "object":
    bg = BondGraph("effort_in")
    out = bg.add(OneJunction("out"))
    bg.connect(Se("src", Input("E")), tf)
    bg.connect(tf, out)
    bg.connect(out, I("mass", m))
    bg.connect(out, R("damper", b))
    return bg.compile()


def _flow_in(tf: TF, m: float = 2.0, b: float = 3.0) -> "object":
    bg = BondGraph("flow_in")
    a = bg.add(OneJunction("a"))
    bg.connect(Se("src", Input("E")), a)
    bg.connect(a, I("mass", m))
    bg.connect(a, tf)
    bg.connect(tf, R("damper", b))
    return bg.compile()


@pytest.mark.parametrize("n, eta", [(0.5, 0.8), (4.0, 0.35), (2.0, 1.0)])
@pytest.mark.parametrize("E, v", [(3.0, 0.25), (-7.0, -0.5)])
def test_lossy_tf_effort_in_delivers_eta_times_the_power(n, eta, E, v) -> None:
    sys = _effort_in(TF("tf", ratio=n, efficiency=eta))
    (dp,) = _rhs(sys, [2.0 * v], [E])            # state: momentum of the mass, p = m v
    assert dp == pytest.approx(eta * E / n - 3.0 * v, rel=1e-12)
    # the ideal transformer is exactly power conserving: no efficiency symbol in its equations
    assert ("tf.eta" in sys.parameter_names) == (eta != 1.0)
    # power balance at rest of the mass (dp = 0): out = eta * in
    v_ss = eta * E / (n * 3.0)
    p_in = E * (v_ss / n)
    p_out = 3.0 * v_ss ** 2
    assert p_out == pytest.approx(eta * p_in, rel=1e-12)


@pytest.mark.parametrize("n, eta", [(0.5, 0.8), (4.0, 0.35)])
@pytest.mark.parametrize("E, v", [(3.0, 0.25), (-7.0, -0.5)])
def test_lossy_tf_flow_in_takes_the_loss_at_port_one(n, eta, E, v) -> None:
    sys = _flow_in(TF("tf", ratio=n, efficiency=eta))
    (dp,) = _rhs(sys, [2.0 * v], [E])
    assert dp == pytest.approx(E - n ** 2 * 3.0 * v / eta, rel=1e-12)


def test_tf_efficiency_is_a_named_dimensionless_parameter() -> None:
    sys = _effort_in(TF("tf", ratio=2.0, efficiency=0.5))
    par = {p.name: p for p in sys.parameters}
    assert par["tf.eta"].value == 0.5 and par["tf.n"].value == 2.0
    assert str(par["tf.eta"].unit) in ("", "1")
    (dp,) = _rhs(sys, [0.0], [4.0], {"tf.eta": 0.25})        # overriding it changes the model
    assert dp == pytest.approx(0.25 * 4.0 / 2.0, rel=1e-12)


def test_tf_efficiency_may_be_an_input() -> None:
    sys = _effort_in(TF("tf", ratio=2.0, efficiency=Input("eta")))
    assert set(sys.input_names) == {"E", "eta"}
    u = {"E": 4.0, "eta": 0.6}
    (dp,) = _rhs(sys, [0.0], [u[n] for n in sys.input_names])
    assert dp == pytest.approx(0.6 * 4.0 / 2.0, rel=1e-12)


def test_efficiency_law_parameters_are_named_after_the_element_and_may_be_inputs() -> None:
    def law(P, eta_fwd, eta_back):  # type: ignore[no-untyped-def]
        return sympy.Piecewise((eta_fwd, P >= 0), (eta_back, True))
    sys = _effort_in(TF("tf", ratio=2.0, efficiency_law=law,
                        params={"eta_fwd": 0.9, "eta_back": Input("eb")}))
    assert "tf.eta_fwd" in sys.parameter_names and "eb" in sys.input_names
    u = {"E": 4.0, "eb": 0.5}
    (dp,) = _rhs(sys, [0.0], [u[n] for n in sys.input_names])   # driven: eta_fwd
    assert dp == pytest.approx(0.9 * 4.0 / 2.0, rel=1e-12)


def test_mtf_and_mgy_take_their_ratio_from_an_input() -> None:
    sys = _effort_in(MTF("tf", ratio=Input("n")))
    u = {"E": 3.0, "n": 1.5}
    (dp,) = _rhs(sys, [0.0], [u[k] for k in sys.input_names])
    assert dp == pytest.approx(3.0 / 1.5, rel=1e-12)
    # gyrator, flow in at port 1 (the mass sets f1 = v): e2 = r f1 drives the damper, whose flow
    # f2 = e2 / b gives back e1 = r f2 = r^2 v / b
    bg = BondGraph("gy")
    a = bg.add(OneJunction("a"))
    bg.connect(Se("src", Input("E")), a)
    bg.connect(a, I("mass", 2.0))
    gy = MGY("gy", ratio=Input("r"))
    bg.connect(a, gy)
    bg.connect(gy, R("damper", 3.0))
    sys = bg.compile()
    u = {"E": 3.0, "r": 0.5}
    v = 0.4
    (dp,) = _rhs(sys, [2.0 * v], [u[k] for k in sys.input_names])
    assert dp == pytest.approx(3.0 - 0.5 ** 2 * v / 3.0, rel=1e-12)


@pytest.mark.parametrize("cls, arg", [(TF, "ratio"), (GY, "ratio"), (TF, "efficiency")])
def test_two_ports_name_themselves_in_their_errors(cls, arg) -> None:  # type: ignore[no-untyped-def]
    if arg == "efficiency":
        with pytest.raises(ModelError, match=r"element 'lossy', eta: "):
            cls("lossy", efficiency=object())
        return
    with pytest.raises(ModelError, match=r"element 'fixed': '[nr]' cannot be an Input; use a "
                                         r"modulated element \(MTF, MGY\)"):
        cls("fixed", ratio=Input("u"))
    with pytest.raises(ModelError, match=r"element 'fixed', [nr]: "):
        cls("fixed", ratio=object())


def test_an_efficiency_law_that_fails_names_the_element_and_the_law() -> None:
    with pytest.raises(ModelError, match=r"element 'screw': the efficiency law raised TypeError"):
        TF("screw", ratio=2.0, efficiency_law=lambda P: math.tanh(P))


@pytest.mark.parametrize("cls, attr", [(GY, "r"), (TF, "n")])
def test_a_fixed_ratio_with_units_becomes_a_named_si_parameter(cls, attr) -> None:  # type: ignore[no-untyped-def]
    from bondgraph import Q
    el = cls("k", ratio=Q(50.0, "mN*m/A") if cls is GY else Q(2.0, "mm"))   # undeclared unit
    (par,) = [p for p in el.parameters if p.name == f"k.{attr}"]
    assert par.value == pytest.approx(0.05 if cls is GY else 2e-3, rel=1e-15)  # SI base
    assert str(par.unit) in ("", "1")
