"""Implicit algebraic blocks through every C path: the compiled module, the ticker, the batch
kernels, the standalone C export and the FMU (validated and simulated with fmpy).

References never touch the bond graph: the Wheatstone bridge's capacitor charges through the
Thevenin equivalent of the rest of the bridge (``Voc`` from two voltage dividers, ``Rth`` from
the 3 x 3 conductance matrix of the bridge with the source shorted), so
``v(t) = v_inf (1 - exp(-t / tau))`` with ``tau = (Rth || R5) C``; the numpy backend (LU in
scipy, independent of the generated C) checks everything else.
"""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from bondgraph import C as Cel
from bondgraph import AlgebraicSolveError, Method
from bondgraph.components import Component, Domain
from bondgraph.components.base import BuildContext
from bondgraph.codegen import Backend, export_c, make_backend
from bondgraph.codegen.cemit import emit_c
from bondgraph.codegen.cffi_build import compiler_available
from bondgraph.networks import from_netlist, resistor_grid, wheatstone_bridge
from bondgraph.numeric import BoundModel
from test_algebraic_loops import _diode_bridge, _modulated_grid, mna_steady

pytestmark = pytest.mark.skipif(not compiler_available() or shutil.which("gcc") is None,
                                reason="needs cffi and gcc")

Ri, R1, R2, R3, R4, R5, C = 0.5, 100.0, 220.0, 330.0, 150.0, 470.0, 1e-3


def thevenin(V: float) -> tuple[float, float]:
    """``(v_inf, tau)`` of the bridge capacitor (node a minus node b), by hand."""
    Rp = 1.0 / (1.0 / (R1 + R3) + 1.0 / (R2 + R4))
    Vt = V * Rp / (Ri + Rp)
    Voc = Vt * R3 / (R1 + R3) - Vt * R4 / (R2 + R4)
    # source shorted: nodes t, a, b; 1 A into a and out of b gives Rth = Va - Vb
    G = np.array([[1 / Ri + 1 / R1 + 1 / R2, -1 / R1, -1 / R2],
                  [-1 / R1, 1 / R1 + 1 / R3, 0.0],
                  [-1 / R2, 0.0, 1 / R2 + 1 / R4]])
    v = np.linalg.solve(G, [0.0, 1.0, -1.0])
    Rth = v[1] - v[2]
    return Voc * R5 / (Rth + R5), Rth * R5 / (Rth + R5) * C


@pytest.fixture(scope="module")
def bridge() -> Any:
    s = from_netlist(wheatstone_bridge(C=C), "bridge").compile(algebraic="implicit")
    return s, make_backend(s, Backend.C, fallback=False)


def test_compiled_bridge_matches_thevenin_and_numpy(bridge: Any) -> None:
    s, be = bridge
    assert emit_c(s).block_kinds == ("affine",)
    m = BoundModel(s)
    for x in (0.0, 0.37, -1.2):
        xa, u = np.array([x]), np.array([2.0])
        assert be.rhs(xa, u) == pytest.approx(m.rhs(xa, u), rel=1e-12, abs=1e-12)
    v_inf, tau = thevenin(2.0)
    # the Thevenin equivalent: dv/dt = (v_inf - v) / tau, so A = -1/tau exactly
    assert be.jacobian(np.array([0.3]), np.array([2.0]))[0, 0] == pytest.approx(-1 / tau,
                                                                               rel=1e-12)
    dt, n = 1e-3, 400
    res = be.simulate_fixed(s.x0, [2.0], dt, nsteps=n)
    t = np.arange(n + 1) * dt
    assert res.x[:, 0] == pytest.approx(v_inf * (1 - np.exp(-t / tau)), rel=1e-8, abs=1e-11)
    # the ticker and the batch kernel step the same trajectory
    tk = be.ticker(dt)
    tk.set_state(s.x0)
    for _ in range(n):
        tk.advance(2.0)
    assert tk.x[0] == pytest.approx(res.x[-1, 0], rel=1e-13)
    X = be.step_batch(np.zeros((3, 1)), [[2.0], [1.0], [0.0]], dt=dt, nsteps=n)
    assert X[:, 0] == pytest.approx([res.x[-1, 0], res.x[-1, 0] / 2, 0.0], rel=1e-12,
                                    abs=1e-15)
    assert be.rhs_batch(np.array([[0.1], [0.2]]), [2.0])[:, 0] == pytest.approx(
        [m.rhs(np.array([v]), np.array([2.0]))[0] for v in (0.1, 0.2)], rel=1e-12)


def test_compiled_grid_with_four_capacitors_matches_numpy() -> None:
    s = from_netlist(resistor_grid(5, capacitors=4), "grid5").compile()
    be, m = make_backend(s, Backend.C, fallback=False), BoundModel(s)
    x, u = np.array([0.3, -0.2, 0.5, 0.1]), np.array([1.5])
    assert be.rhs(x, u) == pytest.approx(m.rhs(x, u), rel=1e-11)
    assert be.jacobian(x, u) == pytest.approx(m.jacobian(x, u), rel=1e-10, abs=1e-9)
    # implicit Euler in C uses the compiled total Jacobian; its rest state is the DC solution
    res = be.simulate_fixed(x, [1.5], 0.5, nsteps=60, method=Method.IMPLICIT_EULER)
    assert be.rhs(res.x[-1], u) == pytest.approx(np.zeros(4), abs=1e-9)


def test_nonlinear_loop_is_solved_by_newton_in_c() -> None:
    s = _diode_bridge().compile()
    assert emit_c(s).block_kinds == ("newton",)
    be, m = make_backend(s, Backend.C, fallback=False), BoundModel(s)
    for x, V in ((0.0, 2.0), (0.3, 2.0), (-0.4, 5.0)):
        xa, u = np.array([x]), np.array([V])
        assert be.rhs(xa, u) == pytest.approx(m.rhs(xa, u), rel=1e-9)
        assert be.jacobian(xa, u) == pytest.approx(m.jacobian(xa, u), rel=1e-7)
    with pytest.raises(AlgebraicSolveError, match=r"Newton iterations on the algebraic loop "
                                                  r"loop0 through .*'D'.*compiled code"):
        be.rhs(np.array([0.1]), np.array([math.nan]))


def test_modulated_resistor_in_c_and_its_singular_matrix() -> None:
    mod, net = _modulated_grid()
    s = mod.compile()
    cf = emit_c(s)
    assert "direct" in cf.block_kinds
    be = make_backend(s, Backend.C, fallback=False)
    for r in (0.7, 12.0):
        ss = mna_steady(net, 2.0, resist={"Rh1_0": r})
        u = np.array([2.0 if n == "V" else r for n in s.input_names])
        assert abs(be.rhs(np.array([ss["g1_1"]]), u)[0]) < 1e-9
    dt = 0.01
    t = np.arange(100) * dt
    U = np.array([[1.0 if n == "V" else max(0.0, 1.0 - 2.0 * tk) for n in s.input_names]
                  for tk in t])
    with pytest.raises(AlgebraicSolveError, match=r"(?s)loop\d through .*'Rm'.*singular.*"
                                                  r"reached zero.*t = 0\.5 s"):
        be.simulate_fixed(s.x0, U, dt)


def _run(cmd: list[str], cwd: Path) -> str:
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_standalone_c_of_the_bridge_against_thevenin(bridge: Any, tmp_path: Path) -> None:
    s, _ = bridge
    files = export_c(s, tmp_path, prefix="bridge", inputs={"V": 2.0}, t_end=0.4, dt=1e-3,
                     substeps=1)
    _run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", files.source.name,
          files.main.name, "-lm", "-o", "bridge"], tmp_path)  # type: ignore[union-attr]
    rows = list(csv.DictReader(_run(["./bridge"], tmp_path).splitlines()))
    t = np.array([float(r["t"]) for r in rows])
    v = np.array([float(r[s.state_names[0]]) for r in rows])
    v_inf, tau = thevenin(2.0)
    assert v == pytest.approx(v_inf * (1 - np.exp(-t / tau)), rel=1e-8, abs=1e-11)


def test_fmu_of_the_bridge_validates_and_matches(bridge: Any, tmp_path: Path) -> None:
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu
    from bondgraph.codegen.fmu import export_fmu
    s, be = bridge
    ex = export_fmu(s, tmp_path / "bridge.fmu")
    assert validate_fmu(str(ex.path)) == []
    v_inf, tau = thevenin(2.0)
    name = s.state_names[0]
    for kind in ("CoSimulation", "ModelExchange"):
        res = fmpy.simulate_fmu(str(ex.path), fmi_type=kind, stop_time=0.4, output_interval=1e-3,
                                step_size=1e-3, start_values={"V": 2.0}, output=[name],
                                relative_tolerance=1e-10)
        t, v = res["time"], res[name]
        assert v == pytest.approx(v_inf * (1 - np.exp(-t / tau)), rel=1e-6, abs=1e-9)


@dataclass(frozen=True, eq=False, repr=False)
class CubicCapacitor(Component):
    """A capacitor with ``v = q / C + q^3 / Q3`` [V] (charge ``q`` [C] its state)."""

    name: str
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL))

    def build(self, ctx: BuildContext) -> None:
        ctx.bg.connect(ctx.branch(self, self.p, self.n),
                       Cel(ctx.qual(self), law=lambda q: q / C + q ** 3 / 1e-9))


def test_a_loop_fed_by_a_nonlinear_capacitor_keeps_its_factors_in_q() -> None:
    """M depends on parameters only, the right-hand side of the loop on q^3: the LU factors are
    computed once per parameter set and every evaluation is one solve."""
    m = from_netlist([b for b in wheatstone_bridge() if b.name != "Cb"], "cubic")
    cap = m.add(CubicCapacitor("Cq"))
    comps = {c.name: c for c in m.components}
    m.connect(cap.p, comps["R5"].p)
    m.connect(cap.n, comps["R5"].n)
    s = m.compile(algebraic="implicit")
    assert emit_c(s).block_kinds == ("lu",)
    be, bm = make_backend(s, Backend.C, fallback=False), BoundModel(s)
    for q in (0.0, 1e-3, -2e-3):
        x, u = np.array([q]), np.array([2.0])
        assert be.rhs(x, u) == pytest.approx(bm.rhs(x, u), rel=1e-12, abs=1e-15)
        assert be.jacobian(x, u) == pytest.approx(bm.jacobian(x, u), rel=1e-11)


def test_fmu_reports_a_singular_block_as_an_error_naming_the_loop(tmp_path: Path) -> None:
    """The modulated resistance driven to zero: the FMU's step fails with fmi2Error and a
    logged message naming the loop, instead of NaN states."""
    fmpy = pytest.importorskip("fmpy")
    from fmpy.fmi1 import FMICallException
    from bondgraph.codegen.fmu import export_fmu
    mod, _ = _modulated_grid()
    s = mod.compile()
    ex = export_fmu(s, tmp_path / "modgrid.fmu")
    rm = next(n for n in s.input_names if n != "V")
    messages: list[bytes] = []

    def logger(env: Any, name: Any, status: Any, category: Any, message: Any) -> None:
        messages.append(message)

    ok = fmpy.simulate_fmu(str(ex.path), fmi_type="CoSimulation", stop_time=0.05,
                           output_interval=1e-2, start_values={"V": 1.0, rm: 3.0},
                           output=[s.state_names[0]])
    assert np.all(np.isfinite(ok[s.state_names[0]]))
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        fmpy.simulate_fmu(str(ex.path), fmi_type="CoSimulation", stop_time=0.05,
                          output_interval=1e-2, start_values={"V": 1.0, rm: 0.0},
                          logger=logger)
    text = b" ".join(messages).decode()
    assert "singular" in text and "'Rm'" in text and "t=0" in text
