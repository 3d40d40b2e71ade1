"""
Units: quantities in, SI inside, and equations that must add up
===============================================================

Every parameter, input, state and output carries a unit. Values may be given as quantities
(:func:`bondgraph.Q`, backed by pint); they are converted to the model's SI unit when it is
built, and a quantity of the wrong dimension is refused with the component, the parameter and
both units named. After derivation, every equation is checked: each state derivative must have
its state's unit per second, and a user-written law whose terms do not add up is refused.
"""

import sympy

from bondgraph import (BondGraph, DimensionError, I, Input, OneJunction, Parameter, Q, R, Se,
                       StorageState, UnitError)
from bondgraph.components import Capacitor, Resistor
from bondgraph.dimensions import equation_dimensions

print(Resistor("R1", R=Q(470, "mohm")).R)
try:
    Capacitor("C1", C=Q(470, "ohm"))
except UnitError as exc:
    print("UnitError:", exc)

# %%
# A pushed mass with a friction law ``Fc tanh(v / v_reg)``: with the regularisation velocity a
# Parameter in [m/s] the law is consistent. Forgetting the width, ``Fc tanh(v)``, puts a
# velocity inside ``tanh``: refused, naming the element. (A float literal such as ``1e-3`` is a
# measured constant that takes whatever unit its place needs, as in Modelica's unit checking.)


def slider(law, params):
    bg = BondGraph("slider")
    j = bg.add(OneJunction("j"))
    bg.connect(Se("push", Input("F", "N"), unit="N"), j)
    bg.connect(j, I("mass", i=Parameter("mass.m", 2.0, "kg"), state=StorageState.COENERGY,
                    state_unit="m/s"))
    bg.connect(j, R("fr", effort_law=law, params=params, unit="N"))
    return bg


good = slider(lambda v, Fc, v_reg: Fc * sympy.tanh(v / v_reg),
              {"Fc": Parameter("fr.Fc", 5.0, "N"), "v_reg": Parameter("fr.v_reg", 1e-3, "m/s")})
system = good.compile()
print(system)
print("dimension of each equation:", equation_dimensions(system))

bad = slider(lambda v, Fc: Fc * sympy.tanh(v), {"Fc": Parameter("fr.Fc", 5.0, "N")})
try:
    bad.compile()
except DimensionError as exc:
    print("DimensionError:", exc)
