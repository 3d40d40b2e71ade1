"""Smoke test of an installed wheel (``make check-dist``; not collected by pytest).

Run from outside the source tree: imports must come from the installed wheel, the data files
(the calibrated parameter set) must be inside it, and the quick start must run."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import bondgraph
import stages
from bondgraph import Input, Q, simulate
from bondgraph.components import Capacitor, Ground, Model, Resistor, VoltageSource

here = Path.cwd().resolve()
for mod in (bondgraph, stages):
    origin = Path(mod.__file__).resolve()
    assert "site-packages" in origin.parts, f"{mod.__name__} imported from {origin}, not the wheel"
assert bondgraph.__version__ == stages.__version__, (bondgraph.__version__, stages.__version__)

m = Model("rc")
src = m.add(VoltageSource("src", v=Input("V", "V")))
r = m.add(Resistor("R", R=Q(1, "kohm")))
c = m.add(Capacitor("C", C=Q(100, "uF")))
gnd = m.add(Ground("gnd"))
m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
v = float(simulate(m.compile(), (0.0, 0.5), inputs={"V": 10.0})["C.v"][-1])
assert abs(v - 10 * (1 - math.exp(-5))) < 2e-3, v

from stages import CALIBRATED, build_stage  # noqa: E402  (reads calibrated.json from the wheel)

assert CALIBRATED.info["R"].unit == "Ohm"
assert build_stage(CALIBRATED).system.n_states == 3
print(f"wheel smoke test passed: bondgraph-twin {bondgraph.__version__}, v_C = {v:.3f} V",
      file=sys.stdout)
