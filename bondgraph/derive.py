"""From a causal bond graph to an explicit, reduced ODE.

Every bond ``k`` has an effort ``e_k`` and a flow ``f_k``. With causality assigned, each element
contributes explicit assignments (``variable := expression``) and each integral-causality storage
element a state equation. The assignments are sorted by their dependency graph; a strongly
connected component of it is an algebraic loop, solved as a (small) linear system. Dependent
storage (derivative causality) is first represented by a placeholder ``z`` for its output; once the
state derivatives are known as functions of ``z``, the placeholders are solved from
``z = I * d/dt f(x)`` (a small linear system), which yields the reflected inertias exactly.

All numbers are parameters (symbols), so no floating-point round-off ever enters the derivation.
Every step is local to the elements involved: the cost grows linearly with the model size.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Callable

import sympy

from .algebraic import (SYMBOLIC_MAX_OPS, SYMBOLIC_MAX_TEARS, SYMBOLIC_MAX_VARIABLES,
                        SYMBOLIC_SMALL_LOOP,
                        AlgebraicBlock, AlgebraicMode, LoopReport, check_mode, eliminate,
                        make_block, strongly_connected, subs_raw, symbolic_solve)
from .causality import Causality, StorageCausality
from .derive_exprs import invert_law, subs_keep_minmax, tidy_fraction
from .elements import GY, TF, C, De, Df, Element, I, Junction, R, Se, Sf, StorageState, ZeroJunction
from .errors import AlgebraicLoopError, DerivativeCausalityError, ModelError
from .graph import Bond
from .symbols import Input, Output, Parameter, StateVar, real_symbol

__all__ = ["derive"]

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem


@dataclass
class _Work:
    assign: dict[sympy.Symbol, sympy.Expr]
    owner: dict[sympy.Symbol, Element]


def _sign_in(b: Bond, el: Element) -> int:
    return 1 if b.head.element is el else -1


def _solve_linear_block(eqs: list[sympy.Expr], unknowns: list[sympy.Symbol], what: str,
                        err: type[Exception]) -> dict[sympy.Symbol, sympy.Expr]:
    sol = symbolic_solve(eqs, unknowns, what, err)
    if sol is None:
        raise err(f"{what} is nonlinear in its unknowns and has no closed-form solution; "
                  "compile with algebraic='auto' or 'implicit' to solve it numerically (Newton), "
                  "give the resistor law in the other form (effort_law/flow_law) or break the "
                  "loop with a small storage element")
    return sol


def derive(causality: Causality, *, name: str = "model",
           algebraic: AlgebraicMode = "auto") -> "ODESystem":
    """Derive the ODE ``dx/dt = f(x, u, p)``, ``y = g(x, u, p)`` of a causal bond graph.

    Parameters
    ----------
    causality : Causality
        The causal bond graph.
    name : str
        Name of the system.
    algebraic : {"auto", "symbolic", "implicit"}
        How algebraic loops are solved: ``"auto"`` keeps the closed form of small linear loops
        (a few tear variables, a bounded expression) and leaves larger or nonlinear ones implicit
        (:class:`~bondgraph.algebraic.AlgebraicBlock`, solved numerically at each evaluation);
        ``"symbolic"`` solves every loop in closed form (exponential in the loop's size);
        ``"implicit"`` keeps every loop implicit. ``ODESystem.loops`` reports the choice.

    Raises
    ------
    DerivativeCausalityError
        If dependent storage would need an input's derivative or has a nonlinear law.
    AlgebraicLoopError
        If an algebraic loop is singular, or nonlinear with ``algebraic="symbolic"``.
    ModelError
        If an expression uses a symbol that is neither a parameter nor an input of the model.
    """
    from .odesystem import ODESystem

    mode = check_mode(algebraic)
    topo = causality.topology
    nb = len(topo.bonds)
    E = [sympy.Dummy(f"e{k}", real=True) for k in range(nb)]
    F = [sympy.Dummy(f"f{k}", real=True) for k in range(nb)]
    w = _Work({}, {})

    def put(var: sympy.Symbol, expr: sympy.Expr, el: Element) -> None:
        if var in w.assign:  # pragma: no cover - guaranteed by causality
            raise ModelError(f"internal: variable of {el.name!r} assigned twice")
        w.assign[var] = expr
        w.owner[var] = el

    # ------------------------------------------------------------- parameters and inputs
    params: dict[str, Parameter] = {}
    inputs: dict[str, Input] = {}
    for el in topo.elements:
        for p in el.parameters:
            q = params.setdefault(p.name, p)
            if q is not p and q.value != p.value:
                raise ModelError(f"two different parameters are named {p.name!r} "
                                 f"(values {q.value} and {p.value}); rename one")
        for u in el.inputs:
            inputs.setdefault(u.name, u)
    known = {p.symbol for p in params.values()} | {u.symbol for u in inputs.values()}
    for el in topo.elements:
        for ex in el.expressions():
            extra = ex.free_symbols - known - {getattr(el, "arg", None)}
            if extra:
                names = ", ".join(sorted(str(s) for s in extra))
                raise ModelError(
                    f"element {el.name!r} uses {names}, which is neither one of its parameters "
                    "nor an input; pass the Parameter objects it uses (uses=...) or the Input"
                )

    # ------------------------------------------------------------- element assignments
    states: list[StateVar] = []
    xdot: dict[sympy.Symbol, sympy.Expr] = {}
    z_of: dict[C | I, sympy.Symbol] = {}
    deriv_input: dict[C | I, sympy.Expr] = {}
    outputs: list[tuple[str, sympy.Expr, str]] = []
    storage_c = dict(causality.storage)
    eta_law: dict[sympy.Symbol, tuple[TF, sympy.Expr]] = {}
    sets = causality.sets_effort

    for el in topo.elements:
        bonds = topo.bonds_of(el)
        if isinstance(el, Se):
            put(E[bonds[0].index], el.expr, el)
        elif isinstance(el, Sf):
            put(F[bonds[0].index], el.expr, el)
        elif isinstance(el, (De, Df)):
            b = bonds[0]
            if isinstance(el, De):
                put(F[b.index], sympy.Integer(0), el)
                sig: sympy.Expr = E[b.index]
            else:
                put(E[b.index], sympy.Integer(0), el)
                sig = _sign_in(b, el) * F[b.index]
            sig = sympy.Float(el.gain) * sig if el.gain != 1.0 else sig
            oname = str(el.output)
            if el.integrate:
                x = real_symbol(oname)
                states.append(StateVar(oname, x, el.start, el.unit, el.name))
                xdot[x] = sig
                outputs.append((oname, x, el.unit))
            else:
                outputs.append((oname, sig, el.unit))
        elif isinstance(el, R):
            b = bonds[0]
            s = _sign_in(b, el)
            if sets(b, el):  # R imposes effort: e = phi(f)
                law = el.e_of_f if el.e_of_f is not None else invert_law(el, el.f_of_e, "effort")
                put(E[b.index], law.xreplace({el.arg: s * F[b.index]}), el)
            else:
                law = el.f_of_e if el.f_of_e is not None else invert_law(el, el.e_of_f, "flow")
                put(F[b.index], s * law.xreplace({el.arg: E[b.index]}), el)
        elif isinstance(el, (C, I)):
            b = bonds[0]
            s = _sign_in(b, el)
            is_c = isinstance(el, C)
            own, other = (E, F) if is_c else (F, E)  # integral: C sets e, I sets f
            if storage_c[el] is StorageCausality.INTEGRAL:
                sname = str(el.state_name)
                x = real_symbol(sname)
                states.append(StateVar(sname, x, el.start, el.state_unit, el.name))
                if el.state is StorageState.ENERGY:
                    co = el.e_of_q.xreplace({el.arg: x})
                    rate = other[b.index] * (s if is_c else 1)
                else:  # co-energy state: linear only, d(co)/dt = rate / k
                    co = x
                    rate = other[b.index] * (s if is_c else 1) / el.linear_c
                put(own[b.index], co * (1 if is_c else s), el)
                xdot[x] = rate
            else:
                if el.linear_c is None:
                    raise DerivativeCausalityError(
                        f"{type(el).__name__} {el.name!r} is in derivative causality (dependent "
                        "storage) and has a nonlinear law, which cannot be reduced; give it a "
                        "linear law or add compliance so that it keeps integral causality"
                    )
                z = sympy.Dummy(f"z_{el.name}", real=True)
                z_of[el] = z
                # C: receives e, outputs f = s*z ; I: receives f, outputs e = z
                if is_c:
                    put(F[b.index], s * z, el)
                    deriv_input[el] = E[b.index]
                else:
                    put(E[b.index], z, el)
                    deriv_input[el] = s * F[b.index]
        elif isinstance(el, TF):
            b1, b2 = topo.bond_at(el, 0), topo.bond_at(el, 1)
            s1 = _sign_in(b1, el)
            t2 = -_sign_in(b2, el)
            eta = el.eta
            if el.arg is not None:  # efficiency of the power direction: resolved below
                eta = sympy.Dummy(f"eta_{el.name}", real=True)
                # power out of port 2, or (other causality) into port 1: never the unknown
                power = (t2 * E[b2.index] * F[b2.index] if sets(b1, el)
                         else s1 * E[b1.index] * F[b1.index])
                eta_law[eta] = (el, power)
            if sets(b1, el):  # TF receives f1: f2 = n f1, e1 = n e2 / eta
                put(F[b2.index], t2 * el.n * s1 * F[b1.index], el)
                put(E[b1.index], el.n * E[b2.index] / eta, el)
            else:             # TF receives e1: e2 = eta e1 / n, f1 = f2 / n
                put(E[b2.index], eta * E[b1.index] / el.n, el)
                put(F[b1.index], s1 * t2 * F[b2.index] / el.n, el)
        elif isinstance(el, GY):
            b1, b2 = topo.bond_at(el, 0), topo.bond_at(el, 1)
            s1 = _sign_in(b1, el)
            t2 = -_sign_in(b2, el)
            if sets(b1, el):  # GY receives both flows
                put(E[b1.index], el.r * t2 * F[b2.index], el)
                put(E[b2.index], el.r * s1 * F[b1.index], el)
            else:             # GY receives both efforts
                put(F[b2.index], t2 * E[b1.index] / el.r, el)
                put(F[b1.index], s1 * E[b2.index] / el.r, el)
        elif isinstance(el, Junction):
            zero = isinstance(el, ZeroJunction)
            strong = None
            for b in bonds:
                by_j = sets(b, el)
                if by_j != zero:
                    strong = b
                    break
            assert strong is not None
            common, summed = (E, F) if zero else (F, E)
            for b in bonds:
                if b is not strong:
                    put(common[b.index], common[strong.index], el)
            total = sympy.Add(*[_sign_in(b, el) * summed[b.index] for b in bonds if b is not strong])
            put(summed[strong.index], -_sign_in(strong, el) * total, el)
        else:  # pragma: no cover
            raise ModelError(f"element {el.name!r} of type {type(el).__name__} is not supported")

    # ------------------------------------------------------------- sort and substitute
    zs = set(z_of.values())
    loops = _Loops(mode, zs | set(eta_law), [], [])
    sol, tainted = _resolve(w, f"bond graph {name!r}", loops)
    block_syms = {z for b in loops.blocks for z in b.unknowns}
    # power-dependent efficiencies stay symbols through the reduction (compact fractions) and
    # are substituted at the end
    eta_values = _resolve_efficiencies(sol, eta_law, zs) if eta_law else {}

    def final(ex: sympy.Expr) -> sympy.Expr:
        out = ex.xreplace(_sub(ex, sol))
        return tidy_fraction(out) if tainted and ex.free_symbols & tainted else out

    xd = {x: final(ex) for x, ex in xdot.items()}
    outs = [(n, final(ex), u) for n, ex, u in outputs]

    # ------------------------------------------------------------- dependent storage
    if z_of:
        state_syms = [s.symbol for s in states]
        u_syms = [u.symbol for u in inputs.values()]
        zeqs: dict[sympy.Symbol, sympy.Expr] = {}
        for el, z in z_of.items():
            g = deriv_input[el].xreplace(_sub(deriv_input[el], sol))
            if g.free_symbols & block_syms:
                raise DerivativeCausalityError(
                    f"{type(el).__name__} {el.name!r} is dependent storage driven through an "
                    "implicit algebraic loop, which cannot be differentiated in closed form; "
                    "compile with algebraic='symbolic' or add compliance so that it keeps "
                    "integral causality")
            if g.free_symbols & zs:
                raise DerivativeCausalityError(
                    f"{type(el).__name__} {el.name!r} is dependent storage whose input depends on "
                    "other dependent storage through a resistor; this structure is not supported")
            imposed, output = ("effort", "flow") if isinstance(el, C) else ("flow", "effort")
            for u in u_syms:
                if g.has(u):
                    raise DerivativeCausalityError(
                        f"{type(el).__name__} {el.name!r} is forced into derivative causality by "
                        f"the input {u}: its {imposed} is imposed by that input, so its {output} "
                        "would need the input's time derivative. This is ill-posed (e.g. a current "
                        "source in series with an inductor, a velocity source on a mass); add a "
                        "resistance or compliance between them")
            if g.free_symbols and not (g.free_symbols & set(state_syms)):
                srcs = ", ".join(sorted(str(q) for q in g.free_symbols))
                raise DerivativeCausalityError(
                    f"{type(el).__name__} {el.name!r} has its {imposed} fixed by a source "
                    f"(through {srcs}), not by the states: its own initial value would be "
                    "ignored. This is ill-posed (e.g. a current source in series with an "
                    "inductor); add a resistance or compliance between them")
            dg = sympy.Integer(0)
            for x in state_syms:
                if g.has(x):
                    dg += sympy.diff(g, x) * xd[x]
            zeqs[z] = el.linear_c * dg
        zsol = _solve_z(zeqs, z_of)
        # the reduced equations are small rational expressions: cancel them into one fraction
        # so that the reflected inertia (J + m*p**2/eta ...) appears as a single denominator
        xd = {x: tidy_fraction(ex.xreplace(zsol)) if ex.free_symbols & zs else ex for x, ex in xd.items()}
        outs = [(n, tidy_fraction(ex.xreplace(zsol)) if ex.free_symbols & zs else ex, u)
                for n, ex, u in outs]
    else:
        zsol = {}

    def bond_value(v: sympy.Symbol) -> sympy.Expr:
        ex = sol[v]
        return ex.xreplace(zsol) if zsol and ex.free_symbols & zs else ex

    bond_values = tuple((bond_value(E[k]), bond_value(F[k])) for k in range(nb))
    def put_eta(ex: sympy.Expr) -> sympy.Expr:
        return ex.xreplace(eta_values) if ex.free_symbols & eta_values.keys() else ex

    if eta_values:
        xd = {x: put_eta(ex) for x, ex in xd.items()}
        outs = [(n, put_eta(ex), u) for n, ex, u in outs]
        bond_values = tuple((put_eta(e), put_eta(f)) for e, f in bond_values)

    blocks = _finish_blocks(loops.blocks, {s.symbol for s in states},
                            {u.symbol for u in inputs.values()},
                            put_eta)
    implicit = iter(blocks)
    reports = tuple(r if r.solution != "implicit" else replace(r, linear=next(implicit).linear)
                    for r in loops.reports)
    allowed = {s.symbol for s in states} | known | block_syms
    for x, ex in xd.items():
        bad = ex.free_symbols - allowed
        if bad:  # pragma: no cover - internal consistency
            raise ModelError(f"internal: state equation of {x} still contains {bad}")
    return ODESystem(
        name=name,
        states=tuple(states),
        inputs=tuple(inputs.values()),
        parameters=tuple(params.values()),
        rhs=tuple(xd[s.symbol] for s in states),
        outputs=tuple(Output(n, ex, u) for n, ex, u in outs),
        causality=causality,
        bond_values=bond_values,
        blocks=blocks,
        loops=reports,
    )


def _finish_blocks(raw: list["_RawBlock"], states: set[sympy.Symbol], inputs: set[sympy.Symbol],
                   fix: Callable[[sympy.Expr], sympy.Expr]) -> tuple[AlgebraicBlock, ...]:
    out: list[AlgebraicBlock] = []
    earlier: set[sympy.Symbol] = set()
    for k, b in enumerate(raw):
        out.append(make_block(f"loop{k}", b.elements, b.unknowns, [fix(r) for r in b.residuals],
                              states, inputs, set(earlier)))
        earlier.update(b.unknowns)
    return tuple(out)


def _resolve_efficiencies(sol: dict[sympy.Symbol, sympy.Expr],
                          eta_law: dict[sympy.Symbol, tuple[TF, sympy.Expr]],
                          zs: set[sympy.Symbol]) -> dict[sympy.Symbol, sympy.Expr]:
    """Values of the power-dependent efficiencies (``TF(efficiency_law=...)``).

    Each efficiency is its law evaluated at the power through its transformer, with the inertial
    forces of dependent storage (the placeholders ``zs``) left out of the direction argument, so
    the dependent-storage equations stay linear. Chains of such transformers are resolved in
    dependency order.
    """
    zero = {z: sympy.Integer(0) for z in zs}
    pending = dict(eta_law)
    values: dict[sympy.Symbol, sympy.Expr] = {}
    while pending:
        done = {}
        for e, (el, power) in pending.items():
            p = power.xreplace(_sub(power, sol)).xreplace(zero).xreplace(values)
            if p.free_symbols & set(pending):
                continue
            done[e] = subs_keep_minmax(el.eta, {el.arg: p})
        if not done:
            names = ", ".join(sorted(el.name for el, _ in pending.values()))
            raise AlgebraicLoopError(f"the power-dependent efficiencies of {names} depend on "
                                     "each other in a loop; give one of them a fixed efficiency")
        values.update(done)
        for e in done:
            del pending[e]
    return values


def _sub(expr: sympy.Expr, sol: dict[sympy.Symbol, sympy.Expr]) -> dict[sympy.Symbol, sympy.Expr]:
    return {s: sol[s] for s in expr.free_symbols if s in sol}


@dataclass(frozen=True)
class _RawBlock:
    elements: tuple[str, ...]
    unknowns: list[sympy.Symbol]
    residuals: list[sympy.Expr]


@dataclass
class _Loops:
    """What :func:`_resolve` found: implicit blocks (still raw) and a report per loop."""

    mode: AlgebraicMode
    special: set[sympy.Symbol]  # placeholders that only a closed form can carry
    blocks: list[_RawBlock]
    reports: list[LoopReport]


def _resolve(w: _Work, what: str, loops: _Loops
             ) -> tuple[dict[sympy.Symbol, sympy.Expr], set[sympy.Symbol]]:
    """Express every assigned variable in states, inputs, parameters, placeholders and the
    unknowns of implicit blocks (collected in ``loops``)."""
    assign = w.assign
    users: dict[sympy.Symbol, list[sympy.Symbol]] = {v: [] for v in assign}
    for v, ex in assign.items():
        for d in ex.free_symbols:
            if d in assign:
                users[d].append(v)
    sol: dict[sympy.Symbol, sympy.Expr] = {}
    tainted: set[sympy.Symbol] = set()  # variables whose value comes through a closed-form loop
    for vs in strongly_connected(users):
        if len(vs) == 1 and vs[0] not in assign[vs[0]].free_symbols:
            v = vs[0]
            ex = assign[v]
            sol[v] = ex.xreplace(_sub(ex, sol))
            if tainted and any(d in tainted for d in ex.free_symbols):
                tainted.add(v)
            continue
        elements = sorted({w.owner[v].name for v in vs if not isinstance(w.owner[v], Junction)})
        elements = elements or sorted({w.owner[v].name for v in vs})
        loop = f"the algebraic loop through {', '.join(repr(n) for n in elements)}"
        block = _solve_loop(vs, w, sol, loop, tuple(elements), loops)
        if block is not None:
            sol.update({v: sympy.cancel(ex) for v, ex in block.items()})
            tainted.update(vs)
    return sol, tainted


def _solve_loop(vs: list[sympy.Symbol], w: _Work, sol: dict[sympy.Symbol, sympy.Expr],
                what: str, elements: tuple[str, ...], loops: _Loops
                ) -> dict[sympy.Symbol, sympy.Expr] | None:
    """Solve one algebraic loop: in closed form (returned) or as an implicit block (recorded in
    ``loops``, its variables put into ``sol`` in terms of the block's unknowns; ``None``)."""
    assign = w.assign
    mode = loops.mode
    exprs = {v: assign[v].xreplace(_sub(assign[v], sol)) for v in vs}
    carries = any(ex.free_symbols & loops.special for ex in exprs.values())
    if carries and mode == "implicit":
        raise AlgebraicLoopError(
            f"{what} carries dependent storage or a power-dependent efficiency, which only a "
            "closed-form solution can reduce; compile with algebraic='auto' or 'symbolic'")
    reason = ""
    if mode == "implicit":
        reason = "algebraic='implicit' was asked for"
    elif mode == "auto" and not carries and len(vs) > SYMBOLIC_MAX_VARIABLES:
        reason = (f"{len(vs)} variables, above the closed-form limit of "
                  f"{SYMBOLIC_MAX_VARIABLES}")
    if not reason:
        # the greedy tearing depends on the order of the variables: keep the best of a few.
        # In 'auto' only a loop of one or two tear variables is solved in closed form, so the
        # tearing stops as soon as it needs more (a large mesh would need hundreds)
        limit = (None if mode == "symbolic" or carries else
                 max(SYMBOLIC_MAX_TEARS, 2 if len(vs) <= SYMBOLIC_SMALL_LOOP else 0))
        tears, local = min((_tear(order, assign, sol, limit) for order in
                            (vs, vs[::-1], sorted(vs, key=lambda v: -len(assign[v].args)))),
                           key=lambda got: len(got[0]))
        small = len(tears) <= SYMBOLIC_MAX_TEARS or (len(tears) == 2
                                                      and len(vs) <= SYMBOLIC_SMALL_LOOP)
        if mode == "auto" and not carries and not small:
            reason = (f"more than {len(tears) - 1} tear variables in {len(vs)} variables: the "
                      f"closed form would grow with the loop's spanning trees (limit: "
                      f"{SYMBOLIC_MAX_TEARS}, or 2 in at most {SYMBOLIC_SMALL_LOOP} variables)")
        else:
            known = {**sol, **local}
            eqs = [t - assign[t].xreplace(_sub(assign[t], known)) for t in tears]
            if mode == "symbolic" or carries:
                ts = _solve_linear_block(eqs, tears, what, AlgebraicLoopError)
            else:
                got = symbolic_solve(eqs, tears, what, AlgebraicLoopError)
                if got is None:
                    reason = "nonlinear in its tear variables: solved by Newton"
                else:
                    ops = sum(sympy.count_ops(ex) for ex in got.values())
                    if ops > SYMBOLIC_MAX_OPS:
                        reason = (f"its closed form has {ops} operations, above the limit of "
                                  f"{SYMBOLIC_MAX_OPS}")
                    ts = got
            if not reason:
                out = {v: ex.xreplace(_sub(ex, ts)) for v, ex in local.items()}
                out.update(ts)
                loops.reports.append(LoopReport(elements, len(vs), len(tears), "symbolic", True,
                                                f"{len(tears)} tear variable(s)"
                                                + (", forced" if mode == "symbolic" else "")))
                return out
    unknowns, final, residuals = eliminate(vs, exprs)
    ren = {z: sympy.Dummy(f"{w.owner[z].name}.{z.name[0]}{z.name[1:]}", real=True)
           for z in unknowns}
    for v, ex in final.items():
        sol[v] = subs_raw(ex, ren)
    res = [subs_raw(r, ren) for r in residuals]
    loops.blocks.append(_RawBlock(elements, [ren[z] for z in unknowns], res))
    # linear: set from the block's Jacobian when the block is finished
    loops.reports.append(LoopReport(elements, len(vs), len(unknowns), "implicit", True,
                                    reason))
    return None


def _tear(vs: list[sympy.Symbol], assign: dict[sympy.Symbol, sympy.Expr],
          sol: dict[sympy.Symbol, sympy.Expr], limit: int | None = None
          ) -> tuple[list[sympy.Symbol], dict[sympy.Symbol, sympy.Expr]]:
    """Tear a (small) loop.

    A few *tear* variables are kept as unknowns (greedily, until the rest of the loop is acyclic);
    every other variable of the loop is substituted in dependency order, so only a small linear
    system in the tear variables is solved. Solving all bond variables of a loop at once makes
    symbolic LU and cancellation blow up on loops through several two-ports. With ``limit``,
    the tearing gives up after ``limit + 1`` tear variables (returned without substitutions):
    the caller only needs to know that the loop is too large for a closed form.
    """
    order = {v: k for k, v in enumerate(vs)}
    inloop = set(vs)
    succ: dict[sympy.Symbol, set[sympy.Symbol]] = {v: set() for v in vs}  # d -> its users
    for v in vs:
        for d in assign[v].free_symbols:
            if d in inloop:
                succ[d].add(v)
    tears: list[sympy.Symbol] = []
    while True:
        graph = {v: sorted(succ[v], key=order.__getitem__) for v in vs}
        comps = strongly_connected(graph)
        cyclic = [c for c in comps if len(c) > 1 or c[0] in succ[c[0]]]
        if not cyclic:
            break
        if limit is not None and len(tears) > limit:
            return tears, {}
        comp = max(cyclic, key=lambda c: (len(c), -min(order[v] for v in c)))
        indeg = {v: 0 for v in comp}
        for d in vs:
            for v in succ[d]:
                if v in indeg:
                    indeg[v] += 1
        t = max(sorted(comp, key=order.__getitem__), key=lambda v: indeg[v] * len(succ[v]))
        tears.append(t)
        succ[t] = set()
    local: dict[sympy.Symbol, sympy.Expr] = {}
    for comp in comps:  # acyclic now: the components are single variables, in order
        v = comp[0]
        if v not in tears:
            ex = assign[v]
            local[v] = ex.xreplace({s: sol[s] if s in sol else local[s]
                                    for s in ex.free_symbols if s in sol or s in local})
    return tears, local


def _solve_z(zeqs: dict[sympy.Symbol, sympy.Expr], z_of: dict[C | I, sympy.Symbol]
             ) -> dict[sympy.Symbol, sympy.Expr]:
    """Solve the placeholders of dependent storage, block by block."""
    names = {z: el.name for el, z in z_of.items()}
    users: dict[sympy.Symbol, list[sympy.Symbol]] = {z: [] for z in zeqs}
    for z, ex in zeqs.items():
        for d in ex.free_symbols & set(zeqs):
            users[d].append(z)
    sol: dict[sympy.Symbol, sympy.Expr] = {}
    for vs in strongly_connected(users):
        eqs = [z - zeqs[z].xreplace({k: v for k, v in sol.items()}) for z in vs]
        what = "the dependent storage of " + ", ".join(repr(names[z]) for z in vs)
        sol.update(_solve_linear_block(eqs, vs, what, DerivativeCausalityError))
    return sol
