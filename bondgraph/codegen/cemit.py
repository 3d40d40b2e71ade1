"""C statements for an :class:`~bondgraph.odesystem.ODESystem`: right-hand side, outputs, Jacobian.

:func:`emit_c` turns the symbolic equations into C99 statements with common-subexpression
elimination. The statements are plain bodies that read the arrays ``x[]`` (states), ``u[]``
(inputs) and ``p[]`` (parameters), indexed in the order of ``system.states``,
``system.inputs`` and ``system.parameters``, and write one result array:

=================  ====================  =====================================================
body               writes                meaning
=================  ====================  =====================================================
``rhs_body``       ``dx[n_states]``      ``dx/dt = f(x, u, p)``
``outputs_body``   ``y[n_outputs]``      ``y = g(x, u, p)``
``jac_body``       ``jac[n_jac]``        non-zero entries of ``df/dx`` at :attr:`CFunctions.jac_index`
=================  ====================  =====================================================

A system with implicit algebraic blocks (:attr:`ODESystem.blocks
<bondgraph.odesystem.ODESystem.blocks>`) gets their solver in C too (:mod:`.cblocks`: a dense
LU with partial pivoting, factored once per parameter set in ``P_pre`` when the loop's matrix
depends on parameters only, Newton for nonlinear loops); its functions return a status (0, or a
code naming the failed loop) and its Jacobian is the dense total derivative.

No name of the model ever reaches the C code: symbols are replaced by array elements, the
printer is sympy's own (so no string is evaluated) and names appear only in comments, after
sanitising. :meth:`CFunctions.definitions` wraps the bodies into complete C functions with the
signatures in :data:`SIGNATURES`; the compiled backend, the standalone export and the FMU
exporter all build on that.

Examples
--------
>>> from bondgraph import Input
>>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
>>> m = Model("rc")
>>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
>>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
>>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
>>> system = m.compile()
>>> from bondgraph.codegen import emit_c
>>> cf = emit_c(system)
>>> print(cf.definitions("rc").splitlines()[0])
void rc_rhs(const double *x, const double *u, const double *p, double *dx)
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import sympy

from .cprint import CodegenError, body
from .hoist import hoist
from .sparse import affine_parts, sparse_bodies

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["CodegenError", "CFunctions", "emit_c", "c_identifier", "c_comment", "SIGNATURES",
           "C_PREAMBLE", "SPARSE_MIN_STATES"]

#: Argument order of the generated functions; ``{prefix}`` is replaced by the function prefix.
SIGNATURES: Mapping[str, str] = {
    "rhs": "void {prefix}_rhs(const double *x, const double *u, const double *p, double *dx)",
    "outputs": "void {prefix}_outputs(const double *x, const double *u, const double *p, "
               "double *y)",
    "jac": "void {prefix}_jac(const double *x, const double *u, const double *p, double *jac)",
}

#: Headers the generated bodies need (C99, no dependencies beyond libm).
C_PREAMBLE = "#include <math.h>\n"


_IDENT = re.compile(r"[^A-Za-z0-9_]")


def c_identifier(name: str, *, taken: Iterable[str] = ()) -> str:
    """A valid, unique C identifier derived from ``name`` (``"motor.R.R"`` -> ``"motor_R_R"``).

    Every character outside ``[A-Za-z0-9_]`` becomes ``_``; a leading digit gets a ``_``
    prefix; a clash with ``taken`` gets a numeric suffix.
    """
    ident = _IDENT.sub("_", name) or "_"
    if ident[0].isdigit():
        ident = "_" + ident
    taken = set(taken)
    base, k = ident, 1
    while ident in taken or ident in _C_KEYWORDS:
        ident = f"{base}_{k}"
        k += 1
    return ident


def c_comment(text: str) -> str:
    """``text`` made safe for a ``/* ... */`` comment (printable ASCII, no comment markers)."""
    safe = "".join(c if 32 <= ord(c) < 127 else "?" for c in text)
    return safe.replace("*/", "* /").replace("/*", "/ *")


_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split())


@dataclass(frozen=True)
class CFunctions:
    """Generated C statements of one system (see the module docstring for the contract).

    Attributes
    ----------
    name : str
        System name (for comments only).
    n_states, n_inputs, n_parameters, n_outputs : int
        Lengths of ``x[]``, ``u[]``, ``p[]``, ``y[]``.
    rhs_body, outputs_body, jac_body : str
        C99 statements (one per line) writing ``dx[]``, ``y[]`` and ``jac[]``.
    jac_index : tuple of (int, int)
        ``(row, column)`` of each entry of ``jac[]`` in ``df/dx``, sorted row-major.
    state_names, input_names, parameter_names, output_names : tuple of str
        The order of the arrays, as in the system.
    n_derived : int
        Length of ``q[]``: parameter-only subexpressions hoisted out of ``f`` and ``df/dx``
        (see :mod:`.hoist`).
    pre_body : str
        Statements writing ``q[]`` from ``p[]`` (once per parameter set).
    rhs_q_body, jac_q_body : str
        ``rhs_body`` and ``jac_body`` rewritten to read ``q[]`` too: the same values, fewer
        divisions per call.
    rhs_q_block_body : str
        ``rhs_q_body`` for a block of ``BG_B`` samples in structure-of-arrays layout (element
        ``i`` of sample ``b`` at ``[i * BG_B + b]`` of ``x``, ``u``, ``p``, ``q``, ``dx``), to be
        placed in a loop over ``b`` (the compiler interleaves or vectorises the samples); empty
        for the sparse layout.
    outputs_q_body : str
        Statements writing ``y[]`` that may read ``q[]`` and ``z[]`` (systems with implicit
        blocks; empty otherwise: ``P_outputs_q`` then calls ``P_outputs``).
    n_z : int
        Unknowns of the implicit algebraic blocks (0 for an explicit system).
    blocks_c : str
        The C of the blocks (:mod:`.cblocks`, ``@P@`` for the prefix): LU helpers,
        ``P_zsolve`` and ``P_zjac``.
    block_kinds : tuple of str
        Per block, how the C solves it (``"affine"``, ``"lu"``, ``"direct"``, ``"newton"``).
    sparse : bool
        The sparse layout of :mod:`.sparse`: ``q[]`` starts with the coefficients of the
        state-linear part ``A(p)``, the bodies loop over its pattern, and ``rhs_body`` and
        ``jac_body`` compute ``q[]`` on the stack first.
    """

    name: str
    n_states: int
    n_inputs: int
    n_parameters: int
    n_outputs: int
    rhs_body: str
    outputs_body: str
    jac_body: str
    jac_index: tuple[tuple[int, int], ...]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    output_names: tuple[str, ...]
    n_derived: int = 0
    pre_body: str = ""
    rhs_q_body: str = ""
    jac_q_body: str = ""
    sparse: bool = False
    rhs_q_block_body: str = ""
    outputs_q_body: str = ""
    n_z: int = 0
    blocks_c: str = ""
    block_kinds: tuple[str, ...] = ()

    @property
    def n_jac(self) -> int:
        """Number of structurally non-zero Jacobian entries."""
        return len(self.jac_index)

    @property
    def digest(self) -> str:
        """SHA-256 of the generated statements and sizes (a cache key for compiled code)."""
        h = hashlib.sha256()
        for part in (self.n_states, self.n_inputs, self.n_parameters, self.n_outputs,
                     self.rhs_body, self.outputs_body, self.jac_body, self.jac_index,
                     self.n_derived, self.pre_body, self.rhs_q_body, self.jac_q_body,
                     self.sparse, self.rhs_q_block_body, self.outputs_q_body, self.n_z,
                     self.blocks_c):
            h.update(repr(part).encode())
            h.update(b"\0")
        return h.hexdigest()

    def argument_comment(self) -> str:
        """A C comment listing the order of ``x[]``, ``u[]``, ``p[]`` and ``y[]``."""
        rows = [f"Generated by bondgraph.codegen for system {self.name}.", "Argument order:"]
        for arr, names in (("x", self.state_names), ("u", self.input_names),
                           ("p", self.parameter_names), ("y", self.output_names)):
            for i, n in enumerate(names):
                rows.append(f"  {arr}[{i}] = {n}")
        if self.jac_index:
            rows.append("Jacobian entries jac[k] = d dx[i] / d x[j]:")
            rows.extend(f"  jac[{k}] = ({i}, {j})" for k, (i, j) in enumerate(self.jac_index))
        return "/*\n" + "\n".join(" * " + c_comment(r) for r in rows) + "\n */\n"

    def definitions(self, prefix: str, *, static: bool = False) -> str:
        """Complete C function definitions ``{prefix}_rhs``, ``_outputs`` and ``_jac``.

        Also ``{prefix}_pre(p, q)`` and ``{prefix}_rhs_q(x, u, p, q, dx)``,
        ``{prefix}_jac_q(x, u, p, q, jac)``: the same functions with the parameter-only
        subexpressions ``q[]`` computed beforehand.

        Parameters
        ----------
        prefix : str
            Function-name prefix; must be a C identifier (see :func:`c_identifier`).
        static : bool
            Prefix the definitions with ``static inline`` (for a single translation unit).
        """
        if c_identifier(prefix) != prefix:
            raise CodegenError(f"function prefix {prefix!r} is not a C identifier; use "
                               f"{c_identifier(prefix)!r}")
        qual = "static inline " if static else ""
        if self.n_z:
            from .cblocks import block_definitions
            return block_definitions(self, prefix, qual)
        out = []
        for kind, code, res in (("rhs", self.rhs_body, "dx"), ("outputs", self.outputs_body, "y"),
                                ("jac", self.jac_body, "jac")):
            sig = SIGNATURES[kind].format(prefix=prefix)
            out.append(f"{qual}{sig}\n{{\n    (void)x; (void)u; (void)p; (void){res};\n"
                       + "".join(f"    {ln}\n" for ln in code.splitlines()) + "}\n")
        nq = max(self.n_derived, 1)
        out.append(f"{qual}void {prefix}_pre(const double *p, double *q)\n{{\n"
                   "    (void)p; (void)q;\n"
                   + "".join(f"    {ln}\n" for ln in self.pre_body.splitlines()) + "}\n")
        for kind, code, res in (("rhs", self.rhs_q_body, "dx"), ("jac", self.jac_q_body, "jac")):
            out.append(f"{qual}int {prefix}_{kind}_q(const double *x, const double *u, "
                       f"const double *p, const double q[{nq}], double *{res})\n{{\n"
                       f"    (void)x; (void)u; (void)p; (void)q; (void){res};\n"
                       + "".join(f"    {ln}\n" for ln in code.splitlines())
                       + "    return 0;\n}\n")
        out.append(f"{qual}int {prefix}_outputs_q(const double *x, const double *u, "
                   f"const double *p, const double *q, double *y)\n{{\n    (void)q;\n"
                   f"    {prefix}_outputs(x, u, p, y);\n    return 0;\n}}\n")
        return "\n".join(out)


#: From this many states on, :func:`emit_c` uses the sparse layout of :mod:`.sparse`
#: (``A(p) x`` as loops over coefficient arrays, CSE only on the nonlinear remainder).
SPARSE_MIN_STATES = 32

#: Outputs are eliminated jointly only up to this many (CSE cost grows faster than linearly).
_CSE_MAX_OUTPUTS = 64


def emit_c(system: "ODESystem", *, cse: bool = True, sparse: bool | None = None) -> CFunctions:
    """Generate C statements for the right-hand side, outputs and sparse Jacobian of ``system``.

    The result is cached on the system (a second call returns the same object; the cache is
    dropped when the system is pickled).

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    cse : bool
        Eliminate common subexpressions (default; each body is eliminated separately).
    sparse : bool, optional
        Emit the state-linear part ``A(p) x`` as loops over coefficient arrays and eliminate
        subexpressions only in the remainder (:mod:`.sparse`): linear cost in the model size.
        Default: for systems of :data:`SPARSE_MIN_STATES` states or more.

    Returns
    -------
    CFunctions
        The bodies, the Jacobian pattern and the argument order.

    Raises
    ------
    CodegenError
        An expression uses a symbol that is not a state, input or parameter, or a function
        without a C99 equivalent.

    Examples
    --------
    >>> from bondgraph import Input
    >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
    >>> m = Model("rc")
    >>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
    >>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
    >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    >>> system = m.compile()
    >>> cf = emit_c(system)
    >>> system.parameter_names               # p[0], p[1]
    ('R.R', 'C.C')
    >>> print(cf.rhs_body)                   # dv/dt = (V - v) / (R C)
    dx[0] = (-x[0] + u[0])/(p[1]*p[0]);
    """
    mode = system.n_states >= SPARSE_MIN_STATES if sparse is None else bool(sparse)
    if system.blocks:
        mode = False  # the blocks' own layout (:mod:`.cblocks`)
    cache = system.__dict__.get("_codegen")
    if cache is None:
        cache = {}
        object.__setattr__(system, "_codegen", cache)  # a cache, not state (see __getstate__)
    key = ("emit_c", bool(cse), mode)
    got = cache.get(key)
    if got is None:
        got = cache[key] = _stored_emit(system, bool(cse), mode)
    return got


def _stored_emit(system: "ODESystem", cse: bool, sparse: bool) -> CFunctions:
    """``_emit``, kept beside the system's entry of the persistent system cache (if it came
    through it, :mod:`bondgraph.syscache`): the C depends on the equations and names only."""
    from ..syscache import load_artifact, store_artifact
    name = f"emit_c-{int(cse)}{int(sparse)}"
    data = load_artifact(system, name)
    if isinstance(data, dict):
        try:
            got = CFunctions(**{k: _tuples(v) for k, v in data.items()})
        except TypeError:
            pass  # an entry of another layout: generate again (and overwrite it)
        else:
            if _well_typed(got):
                return got
    got = _emit(system, cse, sparse)
    store_artifact(system, name, dataclasses.asdict(got))
    return got


def _well_typed(cf: CFunctions) -> bool:
    kinds = {"str": str, "int": int, "bool": bool}
    for f in dataclasses.fields(cf):
        v = getattr(cf, f.name)
        want = kinds.get(str(f.type), tuple)
        if type(v) is not want:
            return False
    return True


def _tuples(v: Any) -> Any:
    """JSON's lists back to the tuples of :class:`CFunctions`."""
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def _emit(system: "ODESystem", cse: bool, sparse: bool) -> CFunctions:
    names: dict[sympy.Symbol, str] = {}
    for arr, syms in (("x", system.state_symbols), ("u", system.input_symbols),
                      ("p", system.parameter_symbols)):
        for i, s in enumerate(syms):
            names[s] = f"{arr}[{i}]"
    outs = [o.expr for o in system.outputs]
    common = dict(
        name=system.name,
        n_states=system.n_states,
        n_inputs=len(system.inputs),
        n_parameters=len(system.parameters),
        n_outputs=len(system.outputs),
        state_names=system.state_names,
        input_names=system.input_names,
        parameter_names=system.parameter_names,
        output_names=system.output_names,
    )
    if system.blocks:
        from .cblocks import block_fields
        return CFunctions(outputs_body="", **common,  # type: ignore[arg-type]
                          **block_fields(system, names, cse))
    if sparse:
        parts = affine_parts(system)
        fields = sparse_bodies(system, parts, names, cse)
        return CFunctions(outputs_body=body(outs, "y", names, "outputs", system.name,
                                            cse and len(outs) <= _CSE_MAX_OUTPUTS),
                          sparse=True, **common, **fields)  # type: ignore[arg-type]
    jac = system.jacobian_entries("x")
    idx = tuple(sorted(jac))
    jexprs = [jac[k] for k in idx]
    derived, rewritten = hoist(list(system.rhs) + jexprs, system.parameter_symbols)
    qnames = dict(names)
    for k, (q, _) in enumerate(derived):
        qnames[q] = f"q[{k}]"
    n = system.n_states
    return CFunctions(
        rhs_body=body(system.rhs, "dx", names, "right-hand side", system.name, cse),
        outputs_body=body(outs, "y", names, "outputs", system.name, cse),
        jac_body=body(jexprs, "jac", names, "Jacobian", system.name, cse),
        jac_index=idx,
        n_derived=len(derived),
        pre_body=body([e for _, e in derived], "q", names, "derived parameters", system.name,
                      cse),
        rhs_q_body=body(rewritten[:n], "dx", qnames, "right-hand side", system.name, cse),
        jac_q_body=body(rewritten[n:], "jac", qnames, "Jacobian", system.name, cse),
        rhs_q_block_body=body(rewritten[:n], "dx", _block_names(qnames), "right-hand side",
                              system.name, cse, rows=[f"{i} * BG_B + b" for i in range(n)]),
        **common,  # type: ignore[arg-type]
    )


_ELEMENT = re.compile(r"^([a-z]+)\[(\d+)\]$")


def _block_names(names: Mapping[sympy.Symbol, str]) -> dict[sympy.Symbol, str]:
    """``x[i]`` -> ``x[i * BG_B + b]``: element ``i`` of sample ``b`` in a block of ``BG_B``."""
    out = {}
    for s, n in names.items():
        m = _ELEMENT.match(n)
        assert m is not None  # names are array elements built above
        out[s] = f"{m.group(1)}[{m.group(2)} * BG_B + b]"
    return out
