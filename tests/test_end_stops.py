"""End stops against analytic mechanics: elastic gaps (contact time, rebound, energy, no pull)
and hard stops with restitution (impact times and speeds of a bouncing body, rest, lift-off),
plus event location in ``simulate``.

Analytic results used (m mass, c stiffness, g gravity, e restitution):

* an undamped linear gap holds a body for half a period, ``pi sqrt(m / c)``, and returns it at
  its impact speed (energy ``m v^2 / 2`` is conserved);
* a body dropped from height ``h`` first hits the floor at ``t0 = sqrt(2 h / g)`` with speed
  ``v0 = g t0``; after impact ``k`` it leaves at ``e^k v0`` and flies ``2 e^k v0 / g``, so the
  bounces end at ``t0 + 2 e v0 / (g (1 - e))`` (a geometric series);
* resting on the floor the contact force balances the weight; under an extra upward force
  ``F(t) = 2 m g t`` the body lifts off at ``t = 0.5`` s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph import Event, InputError, ModelError, ParameterError, simulate
from bondgraph.components import (Model, RotationalElastoGap, RotationalHardStop,
                                  TranslationalElastoGap, TranslationalHardStop)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr

G = 9.81


def _gap_model(c: float, d: float, m: float = 2.0, v0: float = -1.0, n: float = 1.0):
    model = Model("gap")
    mass = model.add(tr.Mass("mass", m=m, v0=v0))
    gap = model.add(TranslationalElastoGap("gap", c=c, d=d, s_rel0=0.0, n=n, s_rel_start=0.01))
    model.connect(mass.flange, gap.flange_b)
    model.connect(gap.flange_a, model.add(tr.Fixed("wall")).flange)
    return model.compile()


@pytest.fixture(scope="module")
def gap_system():
    return _gap_model(c=1e4, d=0.0)


def _contact(res):
    touch = [e.t for e in res.events if e.name == "touch"]
    leave = [e.t for e in res.events if e.name == "leave"]
    return touch, leave


CONTACT = [Event("touch", "gap.s_rel", direction=-1), Event("leave", "gap.s_rel", direction=1)]


def test_undamped_gap_contact_time_and_rebound(gap_system):
    m, c = 2.0, 1e4
    res = simulate(gap_system, (0.0, 0.08), events=CONTACT, t_eval=np.linspace(0, 0.08, 801))
    touch, leave = _contact(res)
    assert touch == pytest.approx([0.01], abs=1e-9)  # 10 mm at 1 m/s
    assert leave[0] - touch[0] == pytest.approx(math.pi * math.sqrt(m / c), rel=1e-6)
    assert res["mass.v"][-1] == pytest.approx(1.0, rel=1e-6)  # elastic: back at 1 m/s
    # energy m v^2/2 + c delta^2/2 conserved at every output instant
    delta = np.maximum(-res["gap.s_rel"], 0.0)
    energy = 0.5 * m * res["mass.v"] ** 2 + 0.5 * c * delta ** 2
    assert np.ptp(energy) < 1e-6 * energy[0]
    # the force on the mass is the spring force of the overlap, never a pull
    assert np.allclose(res["gap.f"], -c * delta, atol=1e-9)


def test_damped_gap_never_pulls_and_balances_energy():
    m, c, d = 2.0, 1e4, 150.0
    system = _gap_model(c=c, d=d, m=m)
    t = np.linspace(0.0, 0.08, 16001)
    res = simulate(system, (0.0, 0.08), t_eval=t, events=CONTACT)
    f = res["gap.f"]
    assert f.max() <= 0.0  # pushes only
    assert f.min() < -50.0  # and does push
    # the damper force is bounded by the spring force: 2 f_c <= f <= 0
    assert np.all(f >= 2 * res["gap.f_c"] - 1e-9)
    # energy balance: kinetic energy lost = energy dissipated by the damper (trapezoid rule)
    loss = np.sum(0.5 * (res["gap.lossPower"][1:] + res["gap.lossPower"][:-1]) * np.diff(t))
    ke0, ke1 = 0.5 * m * 1.0, 0.5 * m * res["mass.v"][-1] ** 2
    assert res["gap.contact"][-1] == 0.0
    assert ke0 - ke1 == pytest.approx(loss, rel=2e-3)
    assert 0.0 < res["mass.v"][-1] < 1.0  # it rebounds, slower


def test_rotational_gap_contact_time():
    J, c = 0.5, 2e3
    model = Model("backlash")
    body = model.add(rot.Inertia("body", J=J, w0=2.0))
    gap = model.add(RotationalElastoGap("gap", c=c, s_rel0=0.05, s_rel_start=0.1))
    model.connect(gap.flange_a, body.flange)  # phi_rel = phi_wall - phi_body shrinks
    model.connect(gap.flange_b, model.add(rot.Fixed("wall")).flange)
    system = model.compile()
    assert "gap.phi_rel" in system.state_names
    res = simulate(system, (0.0, 0.2), events=[
        Event("touch", system.variable("gap.phi_rel") - 0.05, direction=-1),
        Event("leave", system.variable("gap.phi_rel") - 0.05, direction=1)])
    touch, leave = _contact(res)
    assert touch[0] == pytest.approx(0.025, abs=1e-9)  # 0.05 rad at 2 rad/s
    assert leave[0] - touch[0] == pytest.approx(math.pi * math.sqrt(J / c), rel=1e-6)
    assert res["body.w"][-1] == pytest.approx(-2.0, rel=1e-6)


def test_hertz_gap_conserves_energy():
    m, c = 2.0, 1e6
    system = _gap_model(c=c, d=0.0, m=m, n=1.5)
    res = simulate(system, (0.0, 0.03), t_eval=np.linspace(0, 0.03, 301))
    delta = np.maximum(-res["gap.s_rel"], 0.0)
    energy = 0.5 * m * res["mass.v"] ** 2 + c * delta ** 2.5 / 2.5
    assert delta.max() > 0
    assert np.ptp(energy) < 1e-6 * energy[0]


def test_gap_rejects_bad_parameters():
    with pytest.raises(ParameterError, match="'g'.*exponent n must be a number >= 1"):
        TranslationalElastoGap("g", n=0.5)
    with pytest.raises(ParameterError, match="'g'.*c must be > 0"):
        TranslationalElastoGap("g", c=0.0)
    with pytest.raises(ParameterError, match="'g'.*d must be >= 0"):
        RotationalElastoGap("g", d=-1.0)


# ------------------------------------------------------------------------------- hard stops
def _ball(e: float, h: float = 1.0, m: float = 2.0, force=None, v_rest: float = 1e-6):
    model = Model("ball")
    mass = model.add(tr.Mass("mass", m=m, v0=0.0))
    weight = model.add(tr.ForceSource("weight", f=-m * G))
    floor = model.add(TranslationalHardStop("floor", s_min=0.0, e=e, s_rel_start=h,
                                            v_rest=v_rest))
    model.connect(mass.flange, weight.flange, floor.flange_b)
    model.connect(floor.flange_a, model.add(tr.Fixed("ground")).flange)
    if force is not None:
        from bondgraph import Input
        push = model.add(tr.ForceSource("push", f=Input("F", "N")))
        model.connect(push.flange, mass.flange)
    return model.compile()


@pytest.fixture(scope="module")
def ball():
    return _ball(0.5)


def test_bouncing_ball_restitution(ball):
    e, h = 0.5, 1.0
    res = simulate(ball, (0.0, 2.0))
    t0 = math.sqrt(2 * h / G)
    v0 = G * t0
    impacts = [ev for ev in res.events if ev.name == "floor.impact"]
    assert len(impacts) >= 10
    for k, ev in enumerate(impacts[:10]):
        v_in, v_out = ev.x[0], ev.x_after[0]
        assert v_in == pytest.approx(-v0 * e ** k, rel=1e-6)
        assert v_out == pytest.approx(-e * v_in, rel=1e-12)  # Newton's restitution law
        t_k = t0 + sum(2 * e ** j * v0 / G for j in range(1, k + 1))
        assert ev.t == pytest.approx(t_k, abs=1e-8)
        # the kinetic energy lost at the impact is (1 - e^2) of the impact energy
        assert ev.x_after[0] ** 2 == pytest.approx(e ** 2 * v_in ** 2, rel=1e-12)
    rest = [ev for ev in res.events if ev.name == "floor.rest"]
    assert len(rest) == 1
    assert rest[0].t == pytest.approx(t0 + 2 * e * v0 / (G * (1 - e)), abs=1e-6)
    after = res.t > rest[0].t + 1e-9
    assert np.all(res["floor.s_rel"][after] == 0.0)
    assert np.allclose(res["mass.v"][after], 0.0, atol=1e-12)
    assert np.allclose(res["floor.f"][after], -2.0 * G)  # holds the weight, pushing
    assert np.all(res["floor.s_rel"] >= -1e-12)  # never penetrates


def test_elastic_and_plastic_stops():
    h = 1.0
    t0 = math.sqrt(2 * h / G)
    res = simulate(_ball(1.0), (0.0, 2.0))
    assert [ev.t for ev in res.events] == pytest.approx([t0, 3 * t0], abs=1e-8)
    assert res.events[0].x_after[0] == pytest.approx(G * t0, rel=1e-12)
    res = simulate(_ball(0.0), (0.0, 1.0))
    assert [ev.name for ev in res.events] == ["floor.rest"]
    assert res.events[0].t == pytest.approx(t0, abs=1e-8)


def test_lift_off_when_the_contact_force_would_pull():
    m = 2.0
    system = _ball(0.0, h=0.0, m=m, force=True)
    res = simulate(system, (0.0, 1.0), inputs={"F": lambda t: 2 * m * G * t},
                   t_eval=np.linspace(0, 1, 101))
    assert [ev.name for ev in res.events] == ["floor.release"]
    assert res.events[0].t == pytest.approx(0.5, abs=1e-7)
    before = res.t < 0.5
    assert np.allclose(res["floor.f"][before], -(m * G - 2 * m * G * res.t[before]))
    after = res.t > 0.5
    # free flight after lift-off: m a = 2 m g t - m g  ->  v = g (t - 1/2)^2
    assert np.allclose(res["mass.v"][after], G * (res.t[after] - 0.5) ** 2, atol=1e-7)


def test_two_sided_rotational_stop():
    model = Model("shuttle")
    body = model.add(rot.Inertia("body", J=0.1, w0=1.0))
    stop = model.add(RotationalHardStop("stop", s_min=-0.1, s_max=0.1, e=1.0))
    model.connect(stop.flange_b, body.flange)
    model.connect(stop.flange_a, model.add(rot.Fixed("frame")).flange)
    res = simulate(model.compile(), (0.0, 1.0))
    times = [ev.t for ev in res.events]
    assert times == pytest.approx([0.1, 0.3, 0.5, 0.7, 0.9], abs=1e-8)
    assert np.all(np.abs(res["stop.phi_rel"]) <= 0.1 + 1e-12)
    assert [round(float(ev.x_after[0]), 12) for ev in res.events] == [-1.0, 1.0, -1.0, 1.0, -1.0]


def test_hard_stop_errors(ball):
    with pytest.raises(InputError, match="'floor.f' is the contact force of a hard stop"):
        simulate(ball, (0.0, 1.0), inputs={"floor.f": 0.0})
    with pytest.raises(ParameterError, match="'s'.*restitution e must be in \\[0, 1\\]"):
        TranslationalHardStop("s", s_min=0.0, e=1.5)
    with pytest.raises(ParameterError, match="'s'.*s_rel_start = -1.0.*outside the stops"):
        TranslationalHardStop("s", s_min=0.0, s_rel_start=-1.0)
    with pytest.raises(ParameterError, match="'s'.*s_min = 1.0 must be below s_max = 0.0"):
        RotationalHardStop("s", s_min=1.0, s_max=0.0)


# --------------------------------------------------------------------------- event location
def test_events_direction_terminal_and_errors(gap_system):
    both = simulate(gap_system, (0.0, 0.08), events=[Event("cross", "gap.s_rel")])
    assert [e.t for e in both.events] == pytest.approx(
        [0.01, 0.01 + math.pi * math.sqrt(2.0 / 1e4)], abs=1e-8)
    stop = simulate(gap_system, (0.0, 0.08), events=[
        Event("touch", "gap.s_rel", direction=-1, terminal=True)])
    assert stop.t[-1] == pytest.approx(0.01, abs=1e-9)
    assert "terminated by event 'touch'" in stop.message
    called = simulate(gap_system, (0.0, 0.05), events=[
        Event("half", lambda t, x: t - 0.0123)])
    assert [e.t for e in called.events] == pytest.approx([0.0123], abs=1e-10)
    with pytest.raises(ModelError, match="no variable 'gap.nope'"):
        simulate(gap_system, (0.0, 0.01), events=[Event("x", "gap.nope")])
    with pytest.raises(ModelError, match="Event 'x': direction must be -1, 0 or \\+1"):
        Event("x", "gap.s_rel", direction=2)
    with pytest.raises(ModelError, match="two events are named 'x'"):
        simulate(gap_system, (0.0, 0.01), events=[Event("x", "gap.s_rel")] * 2)


def test_gap_through_the_c_backend(gap_system):
    """The gap's piecewise laws (and their Jacobian) survive code generation."""
    pytest.importorskip("cffi")
    from bondgraph.codegen.backends import Backend, make_backend
    from bondgraph.codegen.cffi_build import compiler_available
    from bondgraph.numeric import BoundModel
    if not compiler_available():
        pytest.skip("no C compiler")
    system = _gap_model(c=1e4, d=20.0)
    c_backend, py = make_backend(system, Backend.C), BoundModel(system)
    for x in ([-1.0, -0.001], [0.5, -0.002], [1.0, 0.01], [2.0, -0.0001]):
        xa = np.array(x)
        assert np.allclose(c_backend.rhs(xa, np.zeros(0)), py.rhs(xa, np.zeros(0)), rtol=1e-14)
        assert np.allclose(c_backend.jacobian(xa, np.zeros(0)), py.jacobian(xa, np.zeros(0)),
                           rtol=1e-14)
    # by hand at 2 mm overlap, separating at 0.5 m/s: f = -20 N (spring) + 10 N (damper, within
    # the 20 N bound) = -10 N, so the mass gets +10 N: a = 5 m/s^2
    assert c_backend.rhs(np.array([0.5, -0.002]), np.zeros(0))[0] == pytest.approx(5.0)
