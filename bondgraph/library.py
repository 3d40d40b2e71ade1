"""Ready-made models: the circuits and machines of the teaching examples, tests and benchmarks.

Each function returns an uncompiled :class:`~bondgraph.components.Model`, so it can be extended
(add a sensor, a load) before :meth:`~bondgraph.components.Model.compile`.

Examples
--------
>>> from bondgraph.library import series_rlc
>>> series_rlc().compile().state_names
('L.i', 'C.v')
"""

from __future__ import annotations

from .components import (Capacitor, CurrentSensor, DCMotor, Ground, IdealGear, Inductor,
                         LeadScrew, Model, PositionSensor, Resistor, SpeedSensor, VoltageSensor,
                         VoltageSource)
from .components import rotational as rot
from .components import translational as tr
from .symbols import Input

__all__ = ["rc_circuit", "series_rlc", "dc_motor", "motor_gear_screw_carriage",
           "mass_spring_damper_chain"]


def rc_circuit(R: float = 1e3, C: float = 1e-6) -> Model:
    """Voltage input ``V`` [V] -> resistor ``R`` [Ohm] -> capacitor ``C`` [F]; output ``vC.v``."""
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V", "V")))
    r = m.add(Resistor("R", R=R))
    c = m.add(Capacitor("C", C=C))
    gnd = m.add(Ground("gnd"))
    vs = m.add(VoltageSensor("vC"))
    m.connect(src.p, r.p)
    m.connect(r.n, c.p, vs.p)
    m.connect(c.n, src.n, gnd.p, vs.n)
    return m


def series_rlc(R: float = 10.0, L: float = 1e-3, C: float = 1e-6) -> Model:
    """Voltage input ``V`` [V] driving ``R`` [Ohm], ``L`` [H] and ``C`` [F] in series."""
    m = Model("rlc")
    src = m.add(VoltageSource("src", v=Input("V", "V")))
    r = m.add(Resistor("R", R=R))
    ind = m.add(Inductor("L", L=L))
    cap = m.add(Capacitor("C", C=C))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, r.p)
    m.connect(r.n, ind.p)
    m.connect(ind.n, cap.p)
    m.connect(cap.n, src.n, gnd.p)
    return m


def dc_motor(R: float = 0.4, L: float = 0.5e-3, k: float = 0.035, J: float = 4.6e-6,
             d: float = 1e-5) -> Model:
    """A PMDC motor (``R`` [Ohm], ``L`` [H], ``k`` [V*s/rad], rotor ``J`` [kg*m^2]) driving a
    viscous load ``d`` [N*m*s/rad]; input ``V`` [V], output ``tacho.w`` [rad/s]."""
    m = Model("dc_motor")
    src = m.add(VoltageSource("src", v=Input("V", "V")))
    gnd = m.add(Ground("gnd"))
    motor = m.add(DCMotor("motor", R=R, L=L, k=k, J=J))
    load = m.add(rot.Damper("load", d=d))
    fix = m.add(rot.Fixed("housing"))
    speed = m.add(SpeedSensor("tacho"))
    m.connect(src.p, motor.p)
    m.connect(src.n, motor.n, gnd.p)
    m.connect(motor.shaft, load.flange_b, speed.flange)
    m.connect(load.flange_a, fix.flange)
    return m


def motor_gear_screw_carriage(R: float = 0.399, L: float = 0.556e-3, k: float = 0.03525,
                              J: float = 46.1e-7, ratio: float = 21.0, lead: float = 0.002,
                              efficiency: float = 0.79, m: float = 1.37,
                              d: float = 100.0) -> Model:
    """The linear stage's drive train with viscous bearing friction (paper Eq. (1)-(4)).

    H-bridge voltage input ``V`` [V], load force input ``P`` [N] (pushing the carriage forward),
    outputs ``encoder.s`` (carriage position [m]) and ``ammeter.i`` (motor current [A]).
    Defaults: the paper's Table 2 and a viscous bearing ``d`` [N*s/m]. The full twin, with
    asymmetric friction and calibrated parameters, is :func:`stages.model.build_stage`.
    """
    mo = Model("stage")
    src = mo.add(VoltageSource("hbridge", v=Input("V", "V")))
    g = mo.add(Ground("gnd"))
    mot = mo.add(DCMotor("motor", R=R, L=L, k=k, J=J))
    gear = mo.add(IdealGear("gear", ratio=ratio))
    screw = mo.add(LeadScrew("screw", lead=lead, efficiency=efficiency))
    cart = mo.add(tr.Mass("carriage", m=m))
    load = mo.add(tr.ForceSource("load", f=Input("P", "N")))
    fric = mo.add(tr.Damper("bearing", d=d))
    fix = mo.add(tr.Fixed("frame"))
    ps = mo.add(PositionSensor("encoder"))
    cs = mo.add(CurrentSensor("ammeter"))
    mo.connect(src.p, cs.p)
    mo.connect(cs.n, mot.p)
    mo.connect(mot.n, src.n, g.p)
    mo.connect(mot.shaft, gear.flange_a)
    mo.connect(gear.flange_b, screw.shaft)
    mo.connect(screw.nut, cart.flange, load.flange, fric.flange_b, ps.flange)
    mo.connect(fric.flange_a, fix.flange)
    return mo


def mass_spring_damper_chain(n: int, m: float = 1.0, c: float = 100.0, d: float = 0.5) -> Model:
    """Wall - (spring || damper) - mass - (spring || damper) - mass ... <- force input ``F``.

    ``n`` cells of mass ``m`` [kg], stiffness ``c`` [N/m] and damping ``d`` [N*s/m]; the states
    per cell are ``m<k>.v`` and ``k<k>.deflection``.
    """
    mo = Model(f"chain{n}")
    wall = mo.add(tr.Fixed("wall"))
    src = mo.add(tr.ForceSource("F", f=Input("F", "N")))
    prev = wall.flange
    for k in range(n):
        mass = mo.add(tr.Mass(f"m{k}", m=m))
        sp = mo.add(tr.Spring(f"k{k}", c=c))
        da = mo.add(tr.Damper(f"d{k}", d=d))
        mo.connect(prev, sp.flange_a, da.flange_a)
        mo.connect(sp.flange_b, da.flange_b, mass.flange)
        prev = mass.flange
    mo.connect(prev, src.flange)
    return mo
