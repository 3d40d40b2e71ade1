"""The compiled, immutable ODE system: ``dx/dt = f(x, u, p)``, ``y = g(x, u, p)``."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence, TypeAlias

import numpy as np
import sympy

from .errors import InputError, ModelError, ParameterError
from .symbols import Input, Output, Parameter, StateVar, as_expr

if TYPE_CHECKING:  # pragma: no cover
    from .algebraic import AlgebraicBlock, LoopReport
    from .causality import Causality
    from .linear import LinearSystem, SymbolicLinearSystem

__all__ = ["ODESystem", "ParamKey", "Deferred"]

ParamKey: TypeAlias = "str | Parameter | sympy.Symbol"
# Parameter maps are typed ``Mapping[Any, float]``: a Mapping is invariant in its key, so
# ``Mapping[ParamKey, float]`` would reject a plain ``dict[str, float]``. Keys are ParamKey.


def _lookup(kind: str, key: Any, names: Sequence[str], symbols: Sequence[sympy.Symbol],
            objects: Sequence[Any], err: type[Exception]) -> int:
    if isinstance(key, str):
        try:
            return list(names).index(key)
        except ValueError:
            pass
        close = difflib.get_close_matches(key, names, n=3)
        hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else (
            f"; known: {', '.join(names[:12])}{' ...' if len(names) > 12 else ''}")
        raise err(f"unknown {kind} {key!r}{hint}")
    for i, (s, o) in enumerate(zip(symbols, objects)):
        if key is o or key == s:
            return i
    sym = getattr(key, "symbol", key)
    for i, s in enumerate(symbols):
        if sym == s:
            return i
    raise err(f"{key!r} is not a {kind} of this system")


@dataclass(frozen=True)
class Deferred:
    """A field value computed on first read: ``make()`` (picklable whenever ``make`` is).

    A system loaded from :mod:`bondgraph.syscache` carries its causal bond graph this way: the
    equations are stored, the graph (element objects with their law callables) is rebuilt only
    when something asks for it (drawing, ``variable("<element>.effort")``).
    """

    make: Callable[[], Any]


class _DeferredField:
    """Data descriptor of a dataclass field that may hold a :class:`Deferred` (resolved once,
    on first read; ``dataclasses.replace`` reads it, :meth:`ODESystem._evolve` keeps it)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = f"_{name}_value"

    def __get__(self, obj: Any, owner: Any = None) -> Any:
        if obj is None:
            return None  # the field's default
        v = obj.__dict__.get(self.slot)
        if isinstance(v, Deferred):
            v = v.make()
            obj.__dict__[self.slot] = v  # resolved once: a cache of a derived value
        return v

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.slot] = None if value is self else value


@dataclass(frozen=True)
class ODESystem:
    """An explicit state-space model derived from a bond graph or a component model.

    Attributes
    ----------
    name : str
        Model name.
    states : tuple of StateVar
        States ``x``, named after the elements that own them.
    inputs : tuple of Input
        Inputs ``u``.
    parameters : tuple of Parameter
        Parameters ``p`` with their default values.
    rhs : tuple of sympy.Expr
        ``f(x, u, p)``, one expression per state.
    outputs : tuple of Output
        ``g(x, u, p)``: sensors and detectors.
    causality : Causality or None
        The causal bond graph the system was derived from (for inspection and drawing).
    bond_values : tuple of (effort, flow)
        Per bond of ``causality.topology``, its effort and flow as expressions of states,
        inputs and parameters (for power-balance checks and teaching).
    blocks : tuple of AlgebraicBlock
        Implicit algebraic blocks ``r(x, u, p, z) = 0``: their unknowns ``z`` appear in ``rhs``,
        ``outputs`` and ``bond_values`` and are solved numerically at every evaluation.
    loops : tuple of LoopReport
        How each algebraic loop of the model was solved (closed form or implicit) and why.
    variables : tuple of Output
        Named quantities of the components (``"R1.i"``, ``"damper.f"``, ``"inertia.a"``) as
        expressions of states, inputs and parameters, filled in by a component model's
        ``compile``; see :meth:`variable` (which also knows ``"<element>.effort"`` and
        ``"<element>.flow"`` of every bond-graph element).
    hard_stops : tuple of HardStopSpec
        The hard stops of a component model (:mod:`bondgraph.components.stops`), enforced by
        :func:`~bondgraph.simulate.simulate` with events; their force inputs are its own.
    """

    name: str
    states: tuple[StateVar, ...]
    inputs: tuple[Input, ...]
    parameters: tuple[Parameter, ...]
    rhs: tuple[sympy.Expr, ...]
    outputs: tuple[Output, ...] = ()
    causality: "Causality | None" = field(default=_DeferredField(),  # type: ignore[assignment]
                                          compare=False, repr=False)
    bond_values: tuple[tuple[sympy.Expr, sympy.Expr], ...] = field(default=(), compare=False,
                                                                  repr=False)
    blocks: "tuple[AlgebraicBlock, ...]" = ()
    loops: "tuple[LoopReport, ...]" = field(default=(), compare=False, repr=False)
    variables: tuple[Output, ...] = field(default=(), compare=False, repr=False)
    hard_stops: tuple[Any, ...] = field(default=(), compare=False, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        # lambdified functions cached by bondgraph.numeric do not pickle; they are rebuilt
        # (as is the C code cached by bondgraph.codegen.emit_c)
        state = dict(self.__dict__)
        state.pop("_numeric_functions", None)
        state.pop("_codegen", None)
        state.pop("_implicit_functions", None)
        state.pop("_param_denominators", None)
        state.pop("_variables", None)
        return state

    def _evolve(self, **changes: Any) -> "ODESystem":
        """``dataclasses.replace`` that keeps a :class:`Deferred` causality unresolved."""
        changes.setdefault("causality", self.__dict__.get("_causality_value"))
        return replace(self, **changes)

    def __post_init__(self) -> None:
        if len(self.rhs) != len(self.states):
            raise ModelError(f"system {self.name!r}: {len(self.rhs)} equations for "
                             f"{len(self.states)} states")
        seen: dict[str, str] = {}
        for kind, names in (("state", self.state_names), ("input", self.input_names),
                            ("parameter", self.parameter_names)):
            for n in names:
                if n in seen:
                    raise ModelError(f"system {self.name!r}: the name {n!r} is used by a "
                                     f"{seen[n]} and a {kind}; rename one")
                seen[n] = kind
        outs = [o.name for o in self.outputs]
        dup = {n for n in outs if outs.count(n) > 1}
        if dup:
            raise ModelError(f"system {self.name!r}: duplicate output names {sorted(dup)}")

    # ------------------------------------------------------------------ names and symbols
    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(u.name for u in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.outputs)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def state_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(s.symbol for s in self.states)

    @property
    def input_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(u.symbol for u in self.inputs)

    @property
    def parameter_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(p.symbol for p in self.parameters)

    @property
    def block_symbols(self) -> tuple[sympy.Symbol, ...]:
        """Unknowns of all implicit algebraic blocks, in block order."""
        return tuple(z for b in self.blocks for z in b.unknowns)

    def require_explicit(self, what: str) -> None:
        """Raise :class:`~bondgraph.errors.ImplicitBlockError` if the system has implicit blocks.

        For the code paths that need explicit equations (``what`` names them in the message).
        """
        if self.blocks:
            from .errors import ImplicitBlockError
            b = self.blocks[0]
            raise ImplicitBlockError(
                f"{what} needs explicit equations, but system {self.name!r} keeps "
                f"{b.describe()} implicit ({b.size} unknowns"
                f"{f', and {len(self.blocks) - 1} more block(s)' if len(self.blocks) > 1 else ''}"
                "); use the numeric path (simulate, Stepper, linearize, the numpy or C backend) "
                "or compile with algebraic='symbolic' for a small loop")

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def x0(self) -> np.ndarray:
        """Default initial state [units of each state]."""
        return np.array([s.start for s in self.states], dtype=float)

    def state_index(self, key: str | sympy.Symbol) -> int:
        """Index of a state by name or symbol."""
        return _lookup("state", key, self.state_names, self.state_symbols, self.states,
                       ModelError)

    def input_index(self, key: str | Input | sympy.Symbol) -> int:
        """Index of an input by name, object or symbol."""
        return _lookup("input", key, self.input_names, self.input_symbols, self.inputs,
                       InputError)

    def parameter_index(self, key: ParamKey) -> int:
        """Index of a parameter by name, object or symbol."""
        return _lookup("parameter", key, self.parameter_names, self.parameter_symbols,
                       self.parameters, ParameterError)

    def parameter(self, key: ParamKey) -> Parameter:
        """The parameter called ``key``."""
        return self.parameters[self.parameter_index(key)]

    # ------------------------------------------------------------------ numeric vectors
    def parameter_vector(self, overrides: Mapping[Any, float] | None = None) -> np.ndarray:
        """Parameter values in the order of :attr:`parameters`, with ``overrides`` applied.

        Raises :class:`ParameterError` for an unknown or out-of-range override, and for values
        that make a denominator of the equations zero or denormal (e.g. a 0-Ohm resistor in
        series with an inductor), naming the parameters.
        """
        p = np.array([q.value for q in self.parameters], dtype=float)
        for k, v in (overrides or {}).items():
            i = self.parameter_index(k)
            p[i] = self.parameters[i].check(v)  # a number, finite, in the parameter's range
        from .paramcheck import check_denominators
        check_denominators(self, p)  # no parameter-only denominator is zero or denormal
        return p

    def state_vector(self, x: Mapping[str, float] | Sequence[float] | np.ndarray | None = None
                     ) -> np.ndarray:
        """Initial state: defaults, a full sequence, or a mapping of state names to values."""
        if x is None:
            return self.x0
        if isinstance(x, Mapping):
            out = self.x0
            for k, v in x.items():
                out[self.state_index(k)] = float(v)
            return out
        arr = np.asarray(x, dtype=float).reshape(-1)
        if arr.shape != (self.n_states,):
            raise ModelError(f"system {self.name!r}: initial state has {arr.size} entries, "
                             f"expected {self.n_states} ({', '.join(self.state_names)})")
        return arr.copy()

    def with_parameters(self, overrides: Mapping[Any, float]) -> "ODESystem":
        """A copy whose parameter defaults are replaced by ``overrides``."""
        vals = self.parameter_vector(overrides)
        new = self._evolve(parameters=tuple(p.with_value(v) for p, v in
                                            zip(self.parameters, vals)))
        for k in ("_param_denominators", "_syscache_entry"):
            got = self.__dict__.get(k)
            if got is not None:  # they depend on the equations only, not on the values
                object.__setattr__(new, k, got)
        return new

    def with_outputs(self, outputs: Mapping[str, Any]) -> "ODESystem":
        """A copy with extra outputs ``name -> expression`` of states, inputs and parameters."""
        allowed = (set(self.state_symbols) | set(self.input_symbols)
                   | set(self.parameter_symbols) | set(self.block_symbols))
        new = list(self.outputs)
        for n, ex in outputs.items():
            e = as_expr(ex)
            bad = e.free_symbols - allowed
            if bad:
                raise ModelError(f"output {n!r} uses {sorted(map(str, bad))}, which are not "
                                 f"states, inputs or parameters of {self.name!r}")
            new.append(Output(n, e))
        return self._evolve(outputs=tuple(new))

    # ------------------------------------------------------------------ named variables
    @property
    def variable_names(self) -> tuple[str, ...]:
        """Every name :meth:`variable` knows besides the ``<element>.effort/.flow`` pairs."""
        return (self.state_names + self.output_names + self.input_names
                + tuple(v.name for v in self.variables))

    def variable(self, name: str) -> sympy.Expr:
        """The expression (of states, inputs and parameters) of the quantity called ``name``.

        ``name`` is a state, output or input, a component variable (:attr:`variables`, e.g.
        ``"R1.i"``, ``"spring.f"``), or ``"<element>.effort"`` / ``"<element>.flow"`` of a
        bond-graph element (power positive into the element).

        Raises
        ------
        ModelError
            For an unknown name, with the closest known names; for an angle or position that
            no state carries, with how to add one.

        Examples
        --------
        >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
        >>> m = Model("rc")
        >>> src, r = m.add(VoltageSource("src", v=1.0)), m.add(Resistor("R", R=2.0))
        >>> c, gnd = m.add(Capacitor("C", C=1.0)), m.add(Ground("gnd"))
        >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
        >>> system = m.compile()
        >>> system.variable("R.i")
        (-C.v + src.V)/R.R
        """
        if name in self.state_names:
            return self.state_symbols[self.state_names.index(name)]
        if name in self.output_names:
            return self.outputs[self.output_names.index(name)].expr
        if name in self.input_names:
            return self.input_symbols[self.input_names.index(name)]
        for v in self.variables:
            if v.name == name:
                return v.expr
        got = self._element_variable(name)
        if got is not None:
            return got
        raise ModelError(self._unknown_variable(name))

    def _element_variable(self, name: str) -> sympy.Expr | None:
        head, _, tail = name.rpartition(".")
        if tail not in ("effort", "flow") or self.causality is None or not self.bond_values:
            return None
        topo = self.causality.topology
        for el in topo.elements:
            if el.name == head:
                bonds = topo.bonds_of(el)
                if len(bonds) != 1:
                    raise ModelError(f"element {head!r} has {len(bonds)} bonds; its "
                                     f"{tail} is per port: read system.bond_values[k] of the "
                                     "bond k you mean (see bondgraph.drawing's bond indices)")
                e, f = self.bond_values[bonds[0].index]
                return e if tail == "effort" else (f if bonds[0].points_into(el) else -f)
        return None

    def _unknown_variable(self, name: str) -> str:
        head, _, tail = name.rpartition(".")
        if tail in ("phi", "s") and f"{head}.{'w' if tail == 'phi' else 'v'}" in self.state_names:
            start = "phi0" if tail == "phi" else "s0"
            sensor = "AngleSensor" if tail == "phi" else "PositionSensor"  # "an" fits both
            return (f"{name!r} is not computed in {self.name!r}: the {'angle' if tail == 'phi' else 'position'} "
                    f"is the integral of the velocity {head}.{'w' if tail == 'phi' else 'v'} and "
                    f"no state carries it; give the component {start}=<initial value> (it adds "
                    f"the state {name!r}) or connect an {sensor} to its flange")
        close = difflib.get_close_matches(name, self.variable_names, n=3)
        return (f"no variable {name!r} in {self.name!r}" + (
            f"; did you mean {', '.join(map(repr, close))}?" if close else
            f"; known: {', '.join(self.variable_names[:20])}"
            f"{' ...' if len(self.variable_names) > 20 else ''}"))

    def with_variable_outputs(self, names: Sequence[str]) -> "ODESystem":
        """A copy whose outputs also include the named variables (see :meth:`variable`), so
        that fixed-step steppers, :meth:`linearize` (rows of C and D), batch runs, generated
        code and the FMU produce them."""
        have = set(self.output_names)
        new = {n: self.variable(n) for n in names if n not in have}
        return self.with_outputs(new) if new else self

    def evaluate(self, names: Sequence[str], x: Any, u: Any = None,
                 params: Mapping[Any, float] | None = None) -> np.ndarray:
        """Values of the named variables at states ``x`` and inputs ``u``.

        ``x`` is ``(n_states,)`` or ``(n_states, N)`` (e.g. a stepper's trajectory stacked
        column-wise); ``u`` the same with ``n_inputs`` rows (default zero). Returns an array of
        shape ``(len(names),)`` or ``(len(names), N)``.
        """
        X = np.asarray(x, dtype=float)
        single = X.ndim == 1
        X = X.reshape(self.n_states, -1)
        n = X.shape[1]
        U = (np.zeros((len(self.inputs), n)) if u is None or not self.inputs else
             np.asarray(u, dtype=float).reshape(len(self.inputs), -1))
        if U.shape[1] != n:
            U = np.broadcast_to(U, (len(self.inputs), n))
        p = self.parameter_vector(params)
        cache = self.__dict__.setdefault("_variables", {})  # lambdified functions, a cache
        rows = []
        for nm in names:
            fn = cache.get(nm)
            if fn is None:
                fn = sympy.lambdify((list(self.state_symbols), list(self.input_symbols),
                                     list(self.parameter_symbols)), self.variable(nm),
                                    modules="numpy")
                cache[nm] = fn
            rows.append(np.broadcast_to(np.asarray(fn(X, U, p[:, None] if p.size else p),
                                                   dtype=float), (n,)))
        out = np.array(rows, dtype=float).reshape(len(names), n)
        return out[:, 0] if single else out

    # ------------------------------------------------------------------ presentation
    def equations(self) -> list[sympy.Eq]:
        """The state equations as ``Eq(Derivative(x, t), f)``, for printing."""
        t = sympy.Symbol("t", real=True)
        return [sympy.Eq(sympy.Derivative(sympy.Function(s.name)(t), t), f)
                for s, f in zip(self.states, self.rhs)]

    def __str__(self) -> str:
        lines = [f"ODESystem {self.name}: {self.n_states} state(s), {len(self.inputs)} "
                 f"input(s), {len(self.outputs)} output(s), {len(self.parameters)} parameter(s)"]
        for s, f in zip(self.states, self.rhs):
            lines.append(f"  d/dt {s.name} = {f}")
        for o in self.outputs:
            lines.append(f"  {o.name} = {o.expr}")
        for b in self.blocks:
            lines.extend(b.lines())
        return "\n".join(lines)

    # ------------------------------------------------------------------ analysis
    def jacobian_entries(self, wrt: str = "x") -> dict[tuple[int, int], sympy.Expr]:
        """Sparse symbolic Jacobian of ``f`` w.r.t. ``x`` or ``u``: only non-zero entries.

        For a system with implicit blocks these are the partial derivatives at fixed block
        unknowns ``z`` (the total derivative is in :func:`bondgraph.linear.linearize`).
        """
        cols = {"x": self.state_symbols, "u": self.input_symbols}[wrt]
        index = {s: j for j, s in enumerate(cols)}
        out: dict[tuple[int, int], sympy.Expr] = {}
        for i, f in enumerate(self.rhs):
            for s in f.free_symbols:
                j = index.get(s)
                if j is not None:
                    d = sympy.diff(f, s)
                    if d != 0:
                        out[(i, j)] = d
        return out

    def linearize_symbolic(self) -> "SymbolicLinearSystem":
        """Symbolic A, B, C, D (functions of the operating point and parameters)."""
        self.require_explicit("linearize_symbolic")
        from .linear import linearize_symbolic
        return linearize_symbolic(self)

    def linearize(self, x0: Any = None, u0: Any = None,
                  params: Mapping[Any, float] | None = None) -> "LinearSystem":
        """Numeric A, B, C, D at the operating point ``(x0, u0)``.

        Parameters
        ----------
        x0 : mapping or array, optional
            Operating state; default the initial state.
        u0 : mapping or array, optional
            Operating input; default zero.
        params : mapping, optional
            Parameter overrides.
        """
        from .linear import linearize
        return linearize(self, x0, u0, params)

    def input_vector(self, u: Mapping[Any, float] | Sequence[float] | None) -> np.ndarray:
        """Constant input vector from a mapping (by name or object) or a sequence."""
        out = np.zeros(len(self.inputs))
        if u is None:
            return out
        if isinstance(u, Mapping):
            for k, v in u.items():
                out[self.input_index(k)] = float(v)
            return out
        arr = np.asarray(u, dtype=float).reshape(-1)
        if arr.shape != out.shape:
            raise InputError(f"system {self.name!r}: {arr.size} input values for "
                             f"{len(self.inputs)} inputs ({', '.join(self.input_names)})")
        return arr
