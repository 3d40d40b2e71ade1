"""Algebraic loops at scale: implicit blocks against an independent nodal analysis.

The references here never touch the bond graph: node potentials from the conductance matrix of
the netlist (a numpy Schur complement onto the capacitor nodes for RC grids, modified nodal
analysis with the generalized eigenproblem ``A w = s E w`` for networks with inductors), scipy's
``fsolve`` for a nonlinear bridge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Sequence

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from bondgraph import (AlgebraicLoopError, AlgebraicSolveError, ImplicitBlockError, Input,
                       ModelError, R, SimulationError, simulate)
from bondgraph.components import Component, Domain
from bondgraph.components.base import BuildContext
from bondgraph.linear import linearize
from bondgraph.networks import (Branch, from_netlist, resistor_grid, resistor_ladder,
                                wheatstone_bridge)
from bondgraph.numeric import BoundModel
from bondgraph.stepper import Method, Stepper


# ------------------------------------------------------------------------------ references
def _nodes(net: Sequence[Branch]) -> list[str]:
    out: list[str] = []
    for b in net:
        for n in (b.p, b.n):
            if n != "0" and n not in out:
                out.append(n)
    return out


def mna(net: Sequence[Branch], resist: dict[str, float] | None = None
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], list[str]]:
    """Modified nodal analysis ``E dw/dt = A w + B V``, ``w = [node potentials, inductor
    currents (p -> n), source currents]``; returns E, A, B, node names, inductor names."""
    nodes = _nodes(net)
    ind = [b for b in net if b.kind == "L"]
    src = [b for b in net if b.kind == "V"]
    N, nl, nv = len(nodes), len(ind), len(src)
    n = N + nl + nv
    E, A, B = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, 1))
    ix = {k: i for i, k in enumerate(nodes)}

    def stamp(M: np.ndarray, b: Branch, g: float) -> None:
        for a, sa in ((b.p, 1.0), (b.n, -1.0)):
            for c, sc in ((b.p, 1.0), (b.n, -1.0)):
                if a != "0" and c != "0":
                    M[ix[a], ix[c]] += sa * sc * g
    for b in net:
        if b.kind == "R":
            stamp(A, b, -1.0 / (resist or {}).get(b.name, b.value))
        elif b.kind == "C":
            stamp(E, b, b.value)
    for k, b in enumerate(ind + src):
        row = N + k
        for node, s in ((b.p, 1.0), (b.n, -1.0)):
            if node != "0":
                A[ix[node], row] -= s      # KCL: the branch current leaves p
                A[row, ix[node]] += s      # branch equation: v_p - v_n
        if b.kind == "L":
            E[row, row] = b.value
        else:
            B[row, 0] = -1.0
    return E, A, B, nodes, [b.name for b in ind]


def mna_poles(net: Sequence[Branch]) -> np.ndarray:
    E, A, _, _, _ = mna(net)
    ev = scipy.linalg.eigvals(A, E)
    ev = ev[np.isfinite(ev)]
    return np.sort_complex(ev)


def mna_steady(net: Sequence[Branch], V: float, resist: dict[str, float] | None = None
               ) -> dict[str, float]:
    """Node potentials and inductor currents at rest (``E dw/dt = 0``)."""
    E, A, B, nodes, inds = mna(net, resist)
    w = np.linalg.solve(A, -B[:, 0] * V)
    out = {n: float(w[i]) for i, n in enumerate(nodes)}
    out["0"] = 0.0
    out.update({f"{n}.i": float(w[len(nodes) + k]) for k, n in enumerate(inds)})
    return out


def schur_rc(net: Sequence[Branch]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``dv_c/dt = A v_c + B V`` of an RC network whose capacitors go to ground: the Schur
    complement of the conductance matrix onto the capacitor nodes."""
    src = next(b for b in net if b.kind == "V")
    caps = [b for b in net if b.kind == "C"]
    nodes = [n for n in _nodes(net) if n != src.p]
    ix = {k: i for i, k in enumerate(nodes + [src.p])}
    G = np.zeros((len(ix), len(ix)))
    for b in net:
        if b.kind == "R":
            for a, sa in ((b.p, 1.0), (b.n, -1.0)):
                for c, sc in ((b.p, 1.0), (b.n, -1.0)):
                    if a != "0" and c != "0":
                        G[ix[a], ix[c]] += sa * sc / b.value
    c = [ix[b.p] for b in caps]
    r = [ix[n] for n in nodes if ix[n] not in c]
    s = [ix[src.p]]
    Grr_inv = np.linalg.inv(G[np.ix_(r, r)])
    S = G[np.ix_(c, c)] - G[np.ix_(c, r)] @ Grr_inv @ G[np.ix_(r, c)]
    Bs = G[np.ix_(c, s)] - G[np.ix_(c, r)] @ Grr_inv @ G[np.ix_(r, s)]
    Cinv = np.diag([1.0 / b.value for b in caps])
    return -Cinv @ S, -Cinv @ Bs, [f"{b.name}.v" for b in caps]


def _close(a: np.ndarray, b: np.ndarray, rel: float) -> None:
    a, b = np.asarray(a, complex), list(np.asarray(b, complex))
    assert a.shape == (len(b),)
    for v in a:  # each eigenvalue against its nearest reference (conjugates in any order)
        k = int(np.argmin([abs(v - w) for w in b]))
        assert abs(v - b[k]) < rel * abs(b[k]), (v, b[k])
        b.pop(k)


# ------------------------------------------------------------------------------ grids
@pytest.mark.parametrize("n, caps", [(3, 1), (4, 1), (4, 4), (5, 4)])
def test_grid_matches_the_schur_complement(n: int, caps: int) -> None:
    net = resistor_grid(n, capacitors=caps)
    s = from_netlist(net, f"grid{n}").compile()
    assert s.blocks and all(r.solution == "implicit" for r in s.loops)
    assert all(b.linear and b.parametric for b in s.blocks)
    Aref, Bref, names = schur_rc(net)
    lin = linearize(s)
    order = [s.state_index(k) for k in names]
    assert np.allclose(lin.A[np.ix_(order, order)], Aref, rtol=1e-9, atol=1e-9 * abs(Aref).max())
    assert np.allclose(lin.B[order, 0], Bref[:, 0], rtol=1e-9)
    _close(np.linalg.eigvals(lin.A), np.linalg.eigvals(Aref), 1e-9)
    # steady state: the rhs (one block solve) vanishes at the nodal solution
    V = 3.3
    ss = mna_steady(net, V)
    xs = np.zeros(s.n_states)
    for b in net:
        if b.kind == "C":
            xs[s.state_index(f"{b.name}.v")] = ss[b.p] - ss[b.n]
    m = BoundModel(s)
    assert np.max(np.abs(m.rhs(xs, np.array([V])) * np.array(
        [next(b.value for b in net if f"{b.name}.v" == k) for k in s.state_names]))) < 1e-9 * V


def test_grid_simulation_against_the_matrix_exponential() -> None:
    net = resistor_grid(4, capacitors=4)
    s = from_netlist(net, "grid4").compile()
    Aref, Bref, names = schur_rc(net)
    x0 = np.array([0.1, -0.2, 0.3, 0.05])
    V = 2.0
    res = simulate(s, (0.0, 0.004), inputs={"V": V}, x0=dict(zip(names, x0)),
                   t_eval=[0.0, 0.002, 0.004], rtol=1e-10, atol=1e-12)
    xss = -np.linalg.solve(Aref, Bref[:, 0] * V)
    for k, t in enumerate(res.t):
        ref = xss + scipy.linalg.expm(Aref * t) @ (x0 - xss)
        got = np.array([res[nm][k] for nm in names])
        assert np.allclose(got, ref, rtol=1e-7, atol=1e-9)


def test_purely_resistive_grid_outputs_the_node_potentials() -> None:
    net = resistor_grid(4, capacitors=0)
    s = from_netlist(net, "grid4r", sensors=[("g1_2", "0"), ("g2_1", "g0_3")]).compile()
    assert s.n_states == 0 and s.blocks
    y = BoundModel(s).outputs(np.zeros(0), np.array([5.0]))
    ss = mna_steady(net, 5.0)
    assert y == pytest.approx([ss["g1_2"], ss["g2_1"] - ss["g0_3"]], rel=1e-12)


# ------------------------------------------------------------------------------ ladders
@pytest.mark.parametrize("caps, inds", [(True, False), (False, True), (True, True)])
def test_ladder_poles_and_rest_match_nodal_analysis(caps: bool, inds: bool) -> None:
    net = resistor_ladder(5, capacitors=caps, inductors=inds)
    s = from_netlist(net, "ladder").compile()
    lin = linearize(s)
    _close(lin.poles(), mna_poles(net), 1e-9)
    V = 1.5
    ss = mna_steady(net, V)
    xs = s.x0
    for b in net:
        if b.kind == "C":
            xs[s.state_index(f"{b.name}.v")] = ss[b.p] - ss[b.n]
        elif b.kind == "L":
            xs[s.state_index(f"{b.name}.i")] = ss[f"{b.name}.i"]
    assert np.max(np.abs(BoundModel(s).rhs(xs, np.array([V])))) < 1e-9


def test_linearize_of_an_implicit_block_against_finite_differences() -> None:
    net = resistor_ladder(4, capacitors=True, inductors=True)
    s = from_netlist(net, "ladder", sensors=[("a2", "0")]).compile(algebraic="implicit")
    m = BoundModel(s)
    x0 = np.linspace(0.1, 0.7, s.n_states)
    u0 = np.array([0.8])
    lin = linearize(s, x0, u0)
    h = 1e-6
    for j in range(s.n_states):
        dx = np.zeros(s.n_states)
        dx[j] = h
        fd = (m.rhs(x0 + dx, u0) - m.rhs(x0 - dx, u0)) / (2 * h)
        assert np.allclose(lin.A[:, j], fd, rtol=1e-6, atol=1e-6 * np.abs(lin.A).max())
        fy = (m.outputs(x0 + dx, u0) - m.outputs(x0 - dx, u0)) / (2 * h)
        assert np.allclose(lin.C[:, j], fy, rtol=1e-6, atol=1e-8)
    fu = (m.rhs(x0, u0 + h) - m.rhs(x0, u0 - h)) / (2 * h)
    assert np.allclose(lin.B[:, 0], fu, rtol=1e-6, atol=1e-8)
    assert np.allclose(m.jacobian(x0, u0), lin.A, rtol=1e-12)


# ------------------------------------------------------------------------------ the bridge
@pytest.fixture(scope="module")
def bridges() -> tuple[Any, Any, Any]:
    """The bridge compiled in closed form (a few seconds), implicitly and by default."""
    model = from_netlist(wheatstone_bridge(), "bridge", sensors=[("a", "b")])
    return (model.compile(algebraic="symbolic"), model.compile(algebraic="implicit"),
            model.compile())


def test_wheatstone_symbolic_and_implicit_agree(bridges: tuple[Any, Any, Any]) -> None:
    sym, imp, auto = bridges
    assert not sym.blocks and imp.blocks and auto.blocks
    assert [r.solution for r in sym.loops] == ["symbolic"]
    assert "implicit block loop0" in str(imp) and "0 = " in str(imp)
    ms, mi = BoundModel(sym), BoundModel(imp)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x, u = rng.normal(size=1), rng.normal(size=1)
        assert mi.rhs(x, u) == pytest.approx(ms.rhs(x, u), rel=1e-12, abs=1e-14)
        assert mi.outputs(x, u) == pytest.approx(ms.outputs(x, u), rel=1e-12, abs=1e-14)
    a, b = linearize(sym), linearize(imp)
    assert np.allclose(a.A, b.A, rtol=1e-12) and np.allclose(a.B, b.B, rtol=1e-12)
    _close(b.poles(), mna_poles(wheatstone_bridge()), 1e-9)
    r1 = simulate(sym, (0, 0.5), inputs={"V": 1.0}, t_eval=[0.5])
    r2 = simulate(imp, (0, 0.5), inputs={"V": 1.0}, t_eval=[0.5])
    assert r2.x[0, -1] == pytest.approx(r1.x[0, -1], rel=1e-9)


def test_implicit_blocks_through_the_steppers(bridges: tuple[Any, Any, Any]) -> None:
    sym, imp, _ = bridges
    for method in Method:
        a, b = Stepper(imp, 1e-3, method), Stepper(sym, 1e-3, method)
        xa, xb = imp.x0, sym.x0
        for _ in range(20):
            xa, xb = a.step(xa, [1.0]), b.step(xb, [1.0])
        assert xa == pytest.approx(xb, rel=1e-9)


@dataclass(frozen=True, eq=False, repr=False)
class Diode(Component):
    """A diode-like resistor ``i = Is (exp(v / Vt) - 1)`` between ``p`` and ``n``."""

    name: str
    Is: float = 1e-3
    Vt: float = 0.5
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL))

    def build(self, ctx: BuildContext) -> None:
        import sympy
        Is, Vt = self.Is, self.Vt
        ctx.bg.connect(ctx.branch(self, self.p, self.n),
                       R(ctx.qual(self), flow_law=lambda e: Is * (sympy.exp(e / Vt) - 1),
                         effort_law=lambda f: Vt * sympy.log(1 + f / Is)))


def _diode_bridge() -> Any:
    """The bridge with the diode in place of R3 (from node a to ground)."""
    net = [b for b in wheatstone_bridge() if b.name != "R3"]
    m = from_netlist(net, "diode_bridge")
    d = m.add(Diode("D"))
    comps = {c.name: c for c in m.components}
    m.connect(d.p, comps["R1"].n)
    m.connect(d.n, comps["gnd"].p)
    return m


def test_nonlinear_bridge_against_fsolve_and_solve_ivp() -> None:
    s = _diode_bridge().compile()
    assert any(not r.linear and r.solution == "implicit" for r in s.loops)
    with pytest.raises(AlgebraicLoopError, match=r"nonlinear.*algebraic='auto' or 'implicit'"):
        _diode_bridge().compile(algebraic="symbolic")
    R = {b.name: b.value for b in wheatstone_bridge() if b.kind == "R"}
    Cb = next(b.value for b in wheatstone_bridge() if b.kind == "C")

    def nodal(w: np.ndarray, vab: float, V: float) -> np.ndarray:
        vt, va, ic = w                      # ic: capacitor current a -> b
        vb = va - vab
        i_d = 1e-3 * (math.exp(va / 0.5) - 1)
        return np.array([(V - vt) / R["Ri"] - (vt - va) / R["R1"] - (vt - vb) / R["R2"],
                         (vt - va) / R["R1"] - i_d - vab / R["R5"] - ic,
                         (vt - vb) / R["R2"] + vab / R["R5"] + ic - vb / R["R4"]])

    def rhs(t: float, y: np.ndarray, V: float, guess: list[np.ndarray]) -> list[float]:
        sol = fsolve(nodal, guess[0], args=(y[0], V), xtol=1e-11)
        guess[0] = sol
        return [sol[2] / Cb]
    V = 2.0
    ref = solve_ivp(rhs, (0, 0.3), [0.0], args=(V, [np.array([V, V / 2, 0.0])]), rtol=1e-10,
                    atol=1e-12, t_eval=[0.1, 0.3])
    got = simulate(s, (0, 0.3), inputs={"V": V}, t_eval=[0.1, 0.3], rtol=1e-10, atol=1e-12)
    assert got["Cb.v"] == pytest.approx(ref.y[0], rel=1e-6)
    # the derivative through a nonlinear block is exact too
    m = BoundModel(s)
    x0, u0 = np.array([0.3]), np.array([V])
    fd = (m.rhs(x0 + 1e-6, u0) - m.rhs(x0 - 1e-6, u0)) / 2e-6
    assert linearize(s, x0, u0).A[0, 0] == pytest.approx(fd[0], rel=1e-6)


# ------------------------------------------------------------------------------ modulated
@dataclass(frozen=True, eq=False, repr=False)
class ModulatedResistor(Component):
    """``v = r(t) * i`` with the resistance an input ``r`` [Ohm]."""

    name: str
    r: Input = Input("r", "Ohm")
    PORTS: ClassVar = (("p", Domain.ELECTRICAL), ("n", Domain.ELECTRICAL))

    def build(self, ctx: BuildContext) -> None:
        r = self.r.symbol
        ctx.bg.connect(ctx.branch(self, self.p, self.n),
                       R(ctx.qual(self), effort_law=lambda f: r * f,
                         flow_law=lambda e: e / r, uses=[self.r]))


def _modulated_grid() -> tuple[Any, tuple[Branch, ...]]:
    net = resistor_grid(3, capacitors=1)
    keep = tuple(b for b in net if b.name != "Rh1_0")
    m = from_netlist(keep, "modgrid")
    rm = m.add(ModulatedResistor("Rm"))
    comps = {c.name: c for c in m.components}
    m.connect(rm.p, comps["Rv0_0"].n)        # node g1_0
    m.connect(rm.n, comps["Rv0_1"].n)        # node g1_1
    return m, net


def test_modulated_resistor_in_a_grid_matches_nodal_analysis() -> None:
    m, net = _modulated_grid()
    s = m.compile()
    assert any(not b.parametric for b in s.blocks)
    mod = BoundModel(s)
    for r in (0.7, 3.0, 12.0):
        ss = mna_steady(net, 2.0, resist={"Rh1_0": r})
        x = np.array([ss["g1_1"]])
        u = np.array([2.0 if n == "V" else r for n in s.input_names])
        assert abs(mod.rhs(x, u)[0]) < 1e-9


def test_modulated_resistance_reaching_zero_names_the_loop_and_the_time() -> None:
    m, _ = _modulated_grid()
    s = m.compile()
    with pytest.raises(SimulationError, match=r"(?s)algebraic loop loop\d through .*'Rm'.*"
                                              r"resistance in it reached zero.*t = 0\.5"):
        simulate(s, (0, 1), inputs={"V": 1.0, "r": lambda t: max(0.0, 1.0 - 2.0 * t)},
                 t_eval=[0, 1], method="RK45")


# ------------------------------------------------------------------------------ errors
def test_a_short_across_an_ideal_source_is_rejected_at_compile_time() -> None:
    from bondgraph.components import Ground, Model, Resistor, VoltageSource
    m = Model("shorted")
    v = m.add(VoltageSource("src", v=Input("V", "V")))
    r1, r2, g = m.add(Resistor("R1", R=2.0)), m.add(Resistor("R2", R=3.0)), m.add(Ground("gnd"))
    m.connect(v.p, v.n, r1.p, r2.p)       # the source's pins on one node
    m.connect(r1.n, r2.n, g.p)
    for mode in ("auto", "implicit"):
        with pytest.raises(AlgebraicLoopError, match=r"(?s)src.*singular.*short across"):
            m.compile(algebraic=mode)


def test_unknown_algebraic_option() -> None:
    with pytest.raises(ModelError, match=r"algebraic='fast' is not an option; use 'auto'"):
        from_netlist(wheatstone_bridge()).compile(algebraic="fast")


def test_symbolic_linearization_of_an_implicit_block_says_so() -> None:
    from bondgraph.codegen import Backend, make_backend
    s = from_netlist(wheatstone_bridge(), "bridge").compile(algebraic="implicit")
    with pytest.raises(ImplicitBlockError, match=r"linearize_symbolic.*loop0"):
        s.linearize_symbolic()
    np_be = make_backend(s, Backend.NUMPY)
    m = BoundModel(s)
    x, u = np.array([0.2]), np.array([1.0])
    assert np_be.rhs(x, u) == pytest.approx(m.rhs(x, u), rel=1e-14)
    assert np_be.jacobian(x, u) == pytest.approx(m.jacobian(x, u), rel=1e-14)
    assert np_be.rhs_batch(np.array([[0.2], [0.4]]), u)[1] == pytest.approx(
        m.rhs(np.array([0.4]), u), rel=1e-14)


def test_newton_failure_names_the_loop_and_the_residual() -> None:
    s = _diode_bridge().compile()
    with pytest.raises(AlgebraicSolveError, match=r"Newton iterations on the algebraic loop "
                                                  r"loop0 through .*'D'.*residual norm nan"):
        BoundModel(s).rhs(np.array([0.1]), np.array([math.nan]))
