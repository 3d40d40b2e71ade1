"""Property tests: random passive bond graphs obey the physics they must.

Random networks of R, C and I elements hung on trees (and graphs) of 0- and 1-junctions, bridged
by transformers and gyrators, with positive random parameters and random bond orientations, are
built with the bond-graph front end (and, separately, as random circuits with the component front
end). For every network that compiles we check, from the element laws alone:

* stored energy ``H`` (``q^2/(2C)``, ``p^2/(2I)``, ``C e^2/2``, ``I f^2/2``; dependent storage
  included through ``system.bond_values``) never increases in a simulation with the sources off;
* ``dH/dt`` equals the power delivered by the sources minus the power dissipated in the
  resistors, ``sum(e*f)`` over the R bonds, at random states, inputs and parameters;
* every 0-/1-junction and every TF/GY conserves power: the signed ``e*f`` over its bonds sums to
  zero, and each junction really shares its common variable.

A random structure may be genuinely ill-posed (a dependent storage element driven by a source);
then compilation must raise our :class:`CausalityError` (or a subclass) and nothing else. Most
generated structures are well-posed, and the tests assert that most compile.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np
import pytest
import sympy

pytest.importorskip("hypothesis", reason="property tests need hypothesis (the 'test' extra)")
from hypothesis import HealthCheck, assume, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from bondgraph import (GY, TF, AlgebraicLoopError, BondGraph, C, CausalityError, I, Input, OneJunction, R, Se, Sf,
                       StorageState, ZeroJunction, simulate)
from bondgraph.components import (Capacitor, CurrentSource, Ground, Inductor, Model, Resistor,
                                  VoltageSource)
from bondgraph.elements import Element, Junction
from bondgraph.graph import Bond
from bondgraph.odesystem import ODESystem

SETTINGS = settings(max_examples=20, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ------------------------------------------------------------------------------- random choices
class Pick(Protocol):
    """The few random choices the generators need, from hypothesis or from a seeded RNG."""

    def integer(self, lo: int, hi: int) -> int: ...
    def real(self, lo: float, hi: float) -> float: ...


class HypothesisPick:
    """Choices drawn from hypothesis (so failing examples shrink)."""

    def __init__(self, data: Any) -> None:
        self.data = data

    def integer(self, lo: int, hi: int) -> int:
        return self.data.draw(st.integers(lo, hi))

    def real(self, lo: float, hi: float) -> float:
        return self.data.draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))


class RandomPick:
    """Choices from a seeded ``random.Random`` (for statistics over many structures)."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)

    def integer(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)

    def real(self, lo: float, hi: float) -> float:
        return self.rng.uniform(lo, hi)


def positive(pick: Pick) -> float:
    """A positive parameter, log-uniform in [0.2, 5]."""
    return float(math.exp(pick.real(math.log(0.2), math.log(5.0))))


# ------------------------------------------------------------------------------- bond-graph nets
@dataclass(frozen=True)
class Net:
    """A generated network: its builder and which inputs drive it."""

    bg: BondGraph
    inputs: tuple[Input, ...]


def random_bond_graph(pick: Pick, *, sources: bool) -> Net:
    """A random bond graph: a tree of junctions (plus a few loops) with R, C, I attached."""
    bg = BondGraph("random")
    n_j = pick.integer(1, 4)
    junctions: list[Junction] = []
    for k in range(n_j):
        junctions.append(bg.add((ZeroJunction if pick.integer(0, 1) else OneJunction)(f"j{k}")))
    count = {"n": 0}

    def fresh(prefix: str) -> str:
        count["n"] += 1
        return f"{prefix}{count['n']}"

    def bond(a: Element, b: Element) -> None:
        # random power direction
        if pick.integer(0, 1):
            bg.connect(a, b)
        else:
            bg.connect(b, a)

    def link(a: Junction, b: Junction, kinds: tuple[int, int] = (0, 2)) -> None:
        kind = pick.integer(*kinds)
        if kind == 0:
            bond(a, b)
            return
        two = (TF(fresh("TF"), ratio=positive(pick)) if kind == 1
               else GY(fresh("GY"), ratio=positive(pick)))
        first, second = (a, b) if pick.integer(0, 1) else (b, a)
        # the two-port's own orientation: power in at port 0, out at port 1 (either sign works)
        if pick.integer(0, 1):
            bg.connect(first, two.port(0))
        else:
            bg.connect(two.port(0), first)
        if pick.integer(0, 1):
            bg.connect(two.port(1), second)
        else:
            bg.connect(second, two.port(1))

    for k in range(1, n_j):
        link(junctions[pick.integer(0, k - 1)], junctions[k])
    # an extra link closes a loop; through a TF or GY (a loop of bare bonds between junctions
    # of one kind is degenerate: it leaves a circulating effort or flow undetermined)
    for _ in range(pick.integer(0, 1) if n_j > 2 else 0):
        a, b = pick.integer(0, n_j - 1), pick.integer(0, n_j - 1)
        if a != b:
            link(junctions[a], junctions[b], (1, 2))

    def storage(kind: int) -> Element:
        state = StorageState.COENERGY if pick.integer(0, 1) else StorageState.ENERGY
        start = pick.real(-1.0, 1.0)
        if kind == 1:
            return C(fresh("C"), c=positive(pick), state=state, start=start)
        return I(fresh("I"), i=positive(pick), state=state, start=start)

    n_storage = 0
    for j in junctions:
        for _ in range(pick.integer(0, 3)):
            kind = pick.integer(0, 2)
            bond(j, R(fresh("R"), r=positive(pick)) if kind == 0 else storage(kind))
            n_storage += kind != 0
    if n_storage == 0:
        bond(junctions[pick.integer(0, n_j - 1)], storage(pick.integer(1, 2)))
    inputs: list[Input] = []
    if sources:
        for k in range(pick.integer(1, 2)):
            u = Input(f"u{k}")
            inputs.append(u)
            effort = bool(pick.integer(0, 1))
            src = Se(fresh("Se"), u) if effort else Sf(fresh("Sf"), u)
            target: Element = junctions[pick.integer(0, n_j - 1)]
            if pick.integer(0, 3):  # mostly a real source: Thevenin (Se + series R) or Norton
                inner = bg.add((OneJunction if effort else ZeroJunction)(fresh("src")))
                bond(inner, R(fresh("R"), r=positive(pick)))
                bond(target, inner)
                target = inner
            bond(target, src)
    for j in junctions:  # a junction needs two bonds: give lonely ones a resistor
        while len([b for b in bg.bonds if j in (b.tail.element, b.head.element)]) < 2:
            bond(j, R(fresh("R"), r=positive(pick)))
    return Net(bg, tuple(inputs))


def random_circuit(pick: Pick, *, sources: bool) -> Model:
    """A random connected circuit of R, L, C branches between up to five nodes (node 0 grounded)."""
    m = Model("circuit")
    n_nodes = pick.integer(2, 5)
    nodes: list[list[Any]] = [[] for _ in range(n_nodes)]
    count = {"n": 0}

    def branch(a: int, b: int, comp: Any) -> None:
        m.add(comp)
        nodes[a].append(comp.p)
        nodes[b].append(comp.n)

    def passive() -> Any:
        count["n"] += 1
        kind = pick.integer(0, 2)
        if kind == 0:
            return Resistor(f"R{count['n']}", R=positive(pick))
        if kind == 1:
            return Capacitor(f"C{count['n']}", C=positive(pick), v0=pick.real(-1, 1))
        return Inductor(f"L{count['n']}", L=positive(pick), i0=pick.real(-1, 1))

    for k in range(1, n_nodes):  # spanning tree, then extra branches
        branch(pick.integer(0, k - 1), k, passive())
    for _ in range(pick.integer(1, 3)):
        a, b = pick.integer(0, n_nodes - 1), pick.integer(0, n_nodes - 1)
        if a != b:
            branch(a, b, passive())
    if sources:
        a, b = pick.integer(0, n_nodes - 1), pick.integer(0, n_nodes - 1)
        if a != b:
            src = (VoltageSource("V", v=Input("u0")) if pick.integer(0, 1)
                   else CurrentSource("Isrc", i=Input("u0")))
            branch(a, b, src)
    g = m.add(Ground("gnd"))
    nodes[0].append(g.p)
    for k, ports in enumerate(nodes):
        if len(ports) < 2:  # a dangling node: close it with a resistor to ground
            count["n"] += 1
            branch(k, 0, Resistor(f"R{count['n']}", R=positive(pick)))
    for ports in nodes:
        m.connect(*ports)
    return m


# ------------------------------------------------------------------------------- physics from laws
def sign_in(b: Bond, el: Element) -> int:
    """+1 if the bond's power arrow points into ``el``, else -1."""
    return 1 if b.head.element is el else -1


def power_into(system: ODESystem, b: Bond, el: Element) -> sympy.Expr:
    """Power flowing from the bond into ``el`` [W], from the bond's effort and flow."""
    e, f = system.bond_values[b.index]
    return sign_in(b, el) * e * f


def stored_energy(system: ODESystem) -> sympy.Expr:
    """Stored energy of every storage element, derived from its law (linear elements here).

    Integral-causality elements use their state (``q^2/(2C)``, ``p^2/(2I)``, ``C e^2/2``,
    ``I f^2/2``); dependent storage uses its co-energy variable from ``bond_values``.
    """
    topo = system.causality.topology
    states = dict(zip(system.state_names, system.state_symbols))
    total = sympy.Integer(0)
    for el, _ in system.causality.storage:
        (b,) = topo.bonds_of(el)
        e, f = system.bond_values[b.index]
        co = e if isinstance(el, C) else f  # effort of a C, flow of an I
        k = el.linear_c
        if el in system.causality.integral:
            x = states[el.state_name]
            total += x**2 / (2 * k) if el.state is StorageState.ENERGY else k * x**2 / 2
        else:
            total += k * co**2 / 2
    return total


def co_energy_consistency(system: ODESystem) -> list[sympy.Expr]:
    """For integral storage: the bond's co-energy variable equals the law applied to the state."""
    topo = system.causality.topology
    states = dict(zip(system.state_names, system.state_symbols))
    out = []
    for el in system.causality.integral:
        (b,) = topo.bonds_of(el)
        e, f = system.bond_values[b.index]
        co = e if isinstance(el, C) else sign_in(b, el) * f
        x = states[el.state_name]
        law = x / el.linear_c if el.state is StorageState.ENERGY else x
        out.append(co - law)
    return out


def dissipated(system: ODESystem) -> sympy.Expr:
    """Power absorbed by all resistors [W]."""
    topo = system.causality.topology
    return sympy.Add(*[power_into(system, topo.bonds_of(el)[0], el)
                       for el in topo.elements if isinstance(el, R)])


def supplied(system: ODESystem) -> sympy.Expr:
    """Power delivered by all sources [W]."""
    topo = system.causality.topology
    return sympy.Add(*[-power_into(system, topo.bonds_of(el)[0], el)
                       for el in topo.elements if isinstance(el, (Se, Sf))])


def energy_rate(system: ODESystem, H: sympy.Expr) -> sympy.Expr:
    """``dH/dt = grad H . f(x, u)`` along the system's own equations."""
    return sympy.Add(*[sympy.diff(H, x) * fx for x, fx in zip(system.state_symbols, system.rhs)])


class Evaluator:
    """Evaluate expressions of (x, u, p) at numeric points; the unknowns of implicit
    algebraic blocks (large or nonlinear loops) are solved first."""

    def __init__(self, system: ODESystem, exprs: Sequence[sympy.Expr]) -> None:
        from bondgraph.implicit import ImplicitModel
        args = (list(system.state_symbols), list(system.input_symbols),
                list(system.parameter_symbols), list(system.block_symbols))
        self.fn = sympy.lambdify(args, list(exprs), modules="math")
        self.p = system.parameter_vector().tolist()
        self.blocks = ImplicitModel(system, self.p) if system.blocks else None

    def __call__(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        z = self.blocks.solve(list(x), list(u)) if self.blocks is not None else []
        return [float(v) for v in self.fn(list(x), list(u), self.p, z)]


def compile_or_ill_posed(bg: BondGraph | Model) -> ODESystem | None:
    """Compile; a genuinely ill-posed structure must raise one of our errors.

    Ill-posed here: a CausalityError (conflicting sources, dependent storage driven by a source)
    or a structurally singular loop (two junctions joined by two parallel bonds, which leaves the
    split of the effort or flow between them undetermined for every parameter value).
    """
    system, _ = compile_and_classify(bg)
    return system


def compile_and_classify(bg: BondGraph | Model) -> tuple[ODESystem | None, str]:
    """Compile, and say what happened (for hypothesis' statistics)."""
    try:
        system = bg.compile()
    except CausalityError as exc:
        return None, f"ill-posed: {type(exc).__name__}"
    except AlgebraicLoopError as exc:
        assert "singular" in str(exc), f"a linear loop must be solvable: {exc}"
        return None, "ill-posed: singular loop"
    n = system.n_states
    return system, (f"compiled: {n if n < 4 else '4+'} states, "
                    f"{len(system.causality.derivative)} dependent storage")


def compile_for_hypothesis(bg: BondGraph | Model) -> ODESystem | None:
    system, what = compile_and_classify(bg)
    event(what)
    return system


def random_points(system: ODESystem, rng: np.random.Generator, n: int = 5
                  ) -> list[tuple[list[float], list[float]]]:
    return [(rng.uniform(-2, 2, system.n_states).tolist(),
             rng.uniform(-2, 2, len(system.inputs)).tolist()) for _ in range(n)]


def assert_balance(terms: Sequence[float], what: str) -> None:
    scale = sum(abs(t) for t in terms) + 1e-12
    assert abs(sum(terms)) <= 1e-9 * scale, f"{what}: signed powers {terms} do not sum to zero"


# ------------------------------------------------------------------------------- checks
def check_power_balance(system: ODESystem, seed: int) -> None:
    """Every junction, TF and GY conserves power; junctions share their common variable."""
    topo = system.causality.topology
    exprs: list[sympy.Expr] = []
    groups: list[tuple[str, int, int]] = []  # (label, start, count) into exprs
    for el in topo.elements:
        if isinstance(el, (Junction, TF, GY)):
            bonds = topo.bonds_of(el)
            start = len(exprs)
            exprs.extend(power_into(system, b, el) for b in bonds)
            groups.append((f"{type(el).__name__} {el.name}", start, len(bonds)))
            if isinstance(el, Junction):  # the common variable is common
                idx = 0 if isinstance(el, ZeroJunction) else 1
                vals = [system.bond_values[b.index][idx] for b in bonds]
                start = len(exprs)
                exprs.extend(v - vals[0] for v in vals)
                groups.append((f"common variable of {el.name}", start, -len(bonds)))
    ev = Evaluator(system, exprs)
    for x, u in random_points(system, np.random.default_rng(seed)):
        vals = ev(x, u)
        for label, start, count in groups:
            if count > 0:
                assert_balance(vals[start:start + count], label)
            else:
                chunk = vals[start:start - count]
                assert max(abs(v) for v in chunk) < 1e-9 * (1 + max(map(abs, chunk))), label


def check_energy_rate(system: ODESystem, seed: int) -> None:
    """dH/dt = P_sources - P_resistors, resistors only absorb, and the laws agree."""
    H = stored_energy(system)
    P_R = dissipated(system)
    parts = [energy_rate(system, H), supplied(system), P_R]
    topo = system.causality.topology
    resistor_powers = [power_into(system, topo.bonds_of(el)[0], el)
                       for el in topo.elements if isinstance(el, R)]
    consistency = co_energy_consistency(system)
    ev = Evaluator(system, parts + resistor_powers + consistency)
    for x, u in random_points(system, np.random.default_rng(seed)):
        vals = ev(x, u)
        dH, P_in, P_out = vals[:3]
        # absolute floor: a lossless network has dH/dt = 0 as a sum of cancelling terms
        scale = abs(dH) + abs(P_in) + abs(P_out) + 1e-6
        assert abs(dH - (P_in - P_out)) <= 1e-8 * scale, (
            f"dH/dt = {dH} but supplied - dissipated = {P_in} - {P_out}")
        assert all(p >= -1e-12 for p in vals[3:3 + len(resistor_powers)]), "a resistor generates"
        assert all(abs(c) < 1e-9 for c in vals[3 + len(resistor_powers):]), (
            "a storage element's bond variable disagrees with its law")


def check_energy_decays(system: ODESystem, seed: int) -> None:
    """With the sources off, the stored energy never increases along a simulation."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, system.n_states)
    res = simulate(system, (0.0, 3.0), inputs={u.name: 0.0 for u in system.inputs}, x0=x0,
                   t_eval=np.linspace(0, 3, 121), rtol=1e-10, atol=1e-12)
    H = Evaluator(system, [stored_energy(system)])
    zero = [0.0] * len(system.inputs)
    h = np.array([H(res.x[:, k].tolist(), zero)[0] for k in range(res.t.size)])
    assert np.all(h >= -1e-12), "stored energy became negative"
    rise = np.diff(h)
    assert np.all(rise <= 1e-7 * (h[0] + 1e-9)), (
        f"stored energy increased by up to {rise.max()} (from H0 = {h[0]})")


# ------------------------------------------------------------------------------- the tests
@SETTINGS
@given(st.data())
def test_random_bond_graph_is_passive(data: Any) -> None:
    net = random_bond_graph(HypothesisPick(data), sources=False)
    system = compile_for_hypothesis(net.bg)
    assume(system is not None)          # an ill-posed graph is rejected (and counted) by hypothesis
    assert system is not None
    seed = data.draw(st.integers(0, 2**31 - 1))
    check_power_balance(system, seed)
    check_energy_rate(system, seed)
    check_energy_decays(system, seed)


@SETTINGS
@given(st.data())
def test_random_bond_graph_with_sources_balances_power(data: Any) -> None:
    net = random_bond_graph(HypothesisPick(data), sources=True)
    system = compile_for_hypothesis(net.bg)
    assume(system is not None)          # an ill-posed graph is rejected (and counted) by hypothesis
    assert system is not None
    seed = data.draw(st.integers(0, 2**31 - 1))
    check_power_balance(system, seed)
    check_energy_rate(system, seed)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_random_circuit_is_passive(data: Any) -> None:
    pick = HypothesisPick(data)
    sources = bool(pick.integer(0, 1))
    system = compile_for_hypothesis(random_circuit(pick, sources=sources))
    assume(system is not None)
    assert system is not None
    seed = data.draw(st.integers(0, 2**31 - 1))
    check_power_balance(system, seed)
    check_energy_rate(system, seed)
    if system.n_states:
        check_energy_decays(system, seed)


@pytest.mark.parametrize("sources", [False, True])
def test_most_random_bond_graphs_compile(sources: bool) -> None:
    """The generator makes mostly well-posed models, and those all compile."""
    ok = sum(compile_or_ill_posed(random_bond_graph(RandomPick(s), sources=sources).bg)
             is not None for s in range(40))
    assert ok >= 34, f"only {ok} of 40 random bond graphs compiled"


def test_most_random_circuits_compile() -> None:
    ok = sum(compile_or_ill_posed(random_circuit(RandomPick(s), sources=s % 2 == 1)) is not None
             for s in range(40))
    assert ok >= 30, f"only {ok} of 40 random circuits compiled"


def test_ill_posed_structures_raise_our_error() -> None:
    """The two classic ill-posed cases are reported by name, not by a sympy traceback."""
    bg = BondGraph("two_sources")
    j = bg.add(ZeroJunction("node"))
    bg.connect(Se("Va", Input("a")), j)
    bg.connect(Se("Vb", Input("b")), j)
    bg.connect(j, R("R", 1.0))
    with pytest.raises(CausalityError, match="'node'"):
        bg.compile()
    bg = BondGraph("current_into_inductor")
    j = bg.add(OneJunction("loop"))
    bg.connect(Sf("Is", Input("i")), j)
    bg.connect(j, I("L", 1.0))
    bg.connect(j, R("R", 1.0))
    with pytest.raises(CausalityError, match="'L'.*derivative"):
        bg.compile()


def test_dependent_storage_energy_is_counted() -> None:
    """Two capacitors on one 0-junction: one is dependent, and H counts both exactly.

    Charge is shared: with C1 holding q0 and the common voltage v = q0/C1 (the reduced model's
    view of the initial state), H = (C1 + C2) v^2 / 2 and it decays as exp(-2t/((C1+C2)R)).
    """
    bg = BondGraph("cc")
    j = bg.add(ZeroJunction("v"))
    c1, c2 = C("C1", 2.0), C("C2", 3.0)
    bg.connect(j, c1)
    bg.connect(j, c2)
    bg.connect(j, R("R", 0.5))
    system = bg.compile()
    assert system.causality.derivative == (c2,)
    H = Evaluator(system, [stored_energy(system)])
    q0 = 4.0
    v = q0 / 2.0
    assert H([q0], [])[0] == pytest.approx((2.0 + 3.0) * v**2 / 2)
    res = simulate(system, (0, 1), x0=[q0], t_eval=[0.0, 1.0])
    v1 = res.x[0, -1] / 2.0
    assert v1 == pytest.approx(v * math.exp(-1.0 / (5.0 * 0.5)), rel=1e-6)


def test_algebraic_loop_through_many_two_ports() -> None:
    """One resistor's loop running through three TFs and two GYs between five junctions.

    Solving every bond variable of such a loop at once made symbolic LU and cancellation run for
    minutes; solved by tearing, it is a one-unknown equation. The result must still be passive.
    """
    bg = BondGraph("loop")
    j0, j1, j4 = (bg.add(OneJunction(n)) for n in ("j0", "j1", "j4"))
    j2, j3 = (bg.add(ZeroJunction(n)) for n in ("j2", "j3"))
    gy1, gy5 = GY("GY1", 1.7), GY("GY5", 0.6)
    tf2, tf3, tf4, tf6 = TF("TF2", 2.3), TF("TF3", 0.4), TF("TF4", 1.9), TF("TF6", 0.8)
    for tail, head in [(j0, gy1.port(0)), (j1, gy1.port(1)), (tf2.port(0), j1),
                       (tf2.port(1), j2), (tf3.port(0), j3), (j1, tf3.port(1)),
                       (j4, tf4.port(0)), (j2, tf4.port(1)), (j1, gy5.port(0)),
                       (gy5.port(1), j2), (tf6.port(0), j3), (tf6.port(1), j4)]:
        bg.connect(tail, head)
    bg.connect(j2, R("R7", 0.7))
    bg.connect(j3, I("I8", 1.3, start=0.5))
    bg.connect(j0, R("R9", 2.1))
    system = bg.compile()
    assert system.state_names == ("I8.p",)
    assert [e.name for e in system.causality.chosen] == ["R7"]
    check_power_balance(system, 1)
    check_energy_rate(system, 1)
    check_energy_decays(system, 1)
