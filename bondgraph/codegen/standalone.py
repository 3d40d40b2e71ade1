"""Standalone C export of an :class:`~bondgraph.odesystem.ODESystem`: a header and a source.

The files need only a C99 compiler and libm (``gcc -std=c99 -Wall -Wextra -Werror``). For a
prefix ``P`` (default: the system name as an identifier) the header declares:

* ``P_params``: a struct with one ``double`` per parameter (fields named after the parameters,
  ``.`` -> ``_``), units in comments; ``P_default_params(&prm)`` fills the model's values;
* ``P_default_state(x)``: the model's initial state;
* ``P_rhs(x, u, &prm, dx)``, ``P_outputs(x, u, &prm, y)``: ``dx/dt`` and ``y``;
* ``P_step(method, x, u, &prm, dt, substeps, work)``: advance ``x`` in place by ``dt`` [s]
  (``P_RK4``, ``P_EULER``, ``P_IMPLICIT_EULER``, ``P_TRAPEZOIDAL``; ``work`` of ``P_WORK``
  doubles, only for the implicit ones) and ``P_step_rk4(x, u, &prm, dt, substeps)``.

Arrays are ``x[P_N_STATES]``, ``u[P_N_INPUTS]``, ``y[P_N_OUTPUTS]`` in the order listed in the
header comment. A model with implicit algebraic blocks carries their solver in the source (a
dense LU with partial pivoting, Newton for nonlinear loops: :mod:`.cblocks`); ``P_rhs`` and
``P_outputs`` then factor the loop's matrix at every call, ``P_step`` once per call. The optional example ``main`` simulates with constant inputs and prints CSV.

Examples
--------
>>> from bondgraph import Input
>>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
>>> m = Model("rc")
>>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
>>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
>>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
>>> system = m.compile()
>>> files = export_c(system, "rc_c", inputs={"V": 5.0}, t_end=5e-3, dt=1e-4)
>>> files.header.name, files.source.name, files.main.name
('rc.h', 'rc.c', 'rc_main.c')
>>> text = files.header.read_text()
>>> "#define rc_N_STATES 1" in text and "double R_R; /* R.R [Ohm] resistance */" in text
True
>>> # gcc -std=c99 -Wall -Wextra -Werror rc_c/*.c -lm -o rc && ./rc > rc.csv
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

from .cemit import CodegenError, c_comment, c_identifier, emit_c
from .csteps import step_functions

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["StandaloneFiles", "export_c"]


@dataclass(frozen=True)
class StandaloneFiles:
    """Paths of an export: ``header``, ``source`` and the example ``main`` (or None)."""

    header: Path
    source: Path
    main: Path | None
    prefix: str


def _csv_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.\[\]-]", "_", name)


def _header(system: "ODESystem", P: str, fields: list[str], comment: str) -> str:
    s = system
    guard = f"{P.upper()}_H"
    rows = [f"    double {f}; /* {c_comment(q.name)} [{c_comment(q.unit or '1')}] "
            f"{c_comment(q.description)} */" for f, q in zip(fields, s.parameters)]
    if not rows:
        rows = ["    double unused_; /* the model has no parameters */"]
    return f"""#ifndef {guard}
#define {guard}
{comment}
#define {P}_N_STATES {s.n_states}
#define {P}_N_INPUTS {len(s.inputs)}
#define {P}_N_OUTPUTS {len(s.outputs)}
#define {P}_N_PARAMS {len(s.parameters)}
#define {P}_WORK {s.n_states * s.n_states + 3 * s.n_states + 1}

typedef struct {{
{chr(10).join(rows)}
}} {P}_params;

typedef enum {{ {P}_EULER = 0, {P}_RK4 = 1, {P}_IMPLICIT_EULER = 2, {P}_TRAPEZOIDAL = 3 }} {P}_method;

/* Default parameter values of the model. */
void {P}_default_params({P}_params *prm);
/* Default initial state x[{P}_N_STATES]. */
void {P}_default_state(double *x);
/* dx/dt = f(x, u, p) [units of x / s]. */
void {P}_rhs(const double *x, const double *u, const {P}_params *prm, double *dx);
/* y = g(x, u, p). */
void {P}_outputs(const double *x, const double *u, const {P}_params *prm, double *y);
/* Advance x in place by dt [s] in `substeps` fixed steps, u held constant. work: {P}_WORK
   doubles (implicit methods only; may be NULL otherwise). Returns 0, 1 (Newton did not
   converge), 2 (singular Newton matrix), 3 (unknown method), 4 (out of memory), or for a
   model with implicit algebraic blocks 16 + 2 k (block k singular: a resistance in the loop
   reached zero or infinity) and 17 + 2 k (Newton on block k did not converge). */
int {P}_step({P}_method method, double *x, const double *u, const {P}_params *prm, double dt,
             int substeps, double *work);
/* {P}_step with RK4. */
void {P}_step_rk4(double *x, const double *u, const {P}_params *prm, double dt, int substeps);

#endif /* {guard} */
"""


def _source(system: "ODESystem", P: str, fields: list[str], comment: str) -> str:
    s = system
    cf = emit_c(s)
    core = f"{P}_core"
    np_ = max(len(s.parameters), 1)
    unpack = ", ".join(f"prm->{f}" for f in fields) or "0.0"
    defaults = "\n".join(f"    prm->{f} = {float(q.value)!r};" for f, q in zip(fields, s.parameters)
                         ) or "    prm->unused_ = 0.0;"
    x0 = "\n".join(f"    x[{i}] = {float(v.start)!r};" for i, v in enumerate(s.states)
                   ) or "    (void)x;"
    return f"""{comment}
#include <math.h>
#include <stddef.h>
#include "{P}.h"

{cf.definitions(core, static=True)}
{step_functions(cf, core)}

#define {P}_UNPACK(prm) const double p[{np_}] = {{{unpack}}}

void {P}_default_params({P}_params *prm)
{{
{defaults}
}}

void {P}_default_state(double *x)
{{
{x0}
}}

void {P}_rhs(const double *x, const double *u, const {P}_params *prm, double *dx)
{{
    {P}_UNPACK(prm);
    {core}_rhs(x, u, p, dx);
}}

void {P}_outputs(const double *x, const double *u, const {P}_params *prm, double *y)
{{
    {P}_UNPACK(prm);
    {core}_outputs(x, u, p, y);
}}

int {P}_step({P}_method method, double *x, const double *u, const {P}_params *prm, double dt,
             int substeps, double *work)
{{
    {P}_UNPACK(prm);
    if (substeps < 1) return 3;
    return {core}_step((int)method, x, u, p, dt, (long)substeps, work);
}}

void {P}_step_rk4(double *x, const double *u, const {P}_params *prm, double dt, int substeps)
{{
    (void){P}_step({P}_RK4, x, u, prm, dt, substeps, NULL);
}}
"""


def _main(system: "ODESystem", P: str, u: list[float], t_end: float, dt: float,
          substeps: int) -> str:
    s = system
    cols = ["t", *map(_csv_name, s.state_names), *map(_csv_name, s.output_names)]
    nsteps = int(round(t_end / dt))
    uvals = ", ".join(repr(float(v)) for v in u) or "0.0"
    return f"""/* Example: simulate {c_comment(s.name)} with constant inputs and print CSV. */
#include <stdio.h>
#include "{P}.h"

int main(void)
{{
    {P}_params prm;
    double x[{max(s.n_states, 1)}], y[{max(len(s.outputs), 1)}];
    const double u[{max(len(s.inputs), 1)}] = {{{uvals}}};
    const double dt = {float(dt)!r};
    const long nsteps = {nsteps}L;
    {P}_default_params(&prm);
    {P}_default_state(x);
    printf("{','.join(cols)}\\n");
    for (long k = 0; k <= nsteps; ++k) {{
        {P}_outputs(x, u, &prm, y);
        printf("%.17g", (double)k * dt);
        for (int i = 0; i < {P}_N_STATES; ++i) printf(",%.17g", x[i]);
        for (int i = 0; i < {P}_N_OUTPUTS; ++i) printf(",%.17g", y[i]);
        printf("\\n");
        if (k < nsteps) {P}_step_rk4(x, u, &prm, dt, {int(substeps)});
    }}
    return 0;
}}
"""


def export_c(system: "ODESystem", directory: str | os.PathLike[str], *,
             prefix: str | None = None, inputs: Mapping[str, float] | None = None,
             t_end: float = 1.0, dt: float = 1e-3, substeps: int = 10,
             with_main: bool = True) -> StandaloneFiles:
    """Write ``P.h``, ``P.c`` and (optionally) ``P_main.c`` for ``system`` into ``directory``.

    Parameters
    ----------
    system : ODESystem
        The model.
    directory : path
        Output directory (created if missing).
    prefix : str, optional
        C identifier prefixing every name; default the system name made an identifier.
    inputs : mapping, optional
        Constant input values of the example main, by input name (default 0).
    t_end, dt : float
        Duration and output interval of the example [s].
    substeps : int
        RK4 substeps per ``dt`` in the example.
    with_main : bool
        Also write the example ``main``.

    Returns
    -------
    StandaloneFiles
    """
    P = c_identifier(system.name) if prefix is None else prefix
    if c_identifier(P) != P:
        raise CodegenError(f"prefix {P!r} is not a C identifier; use {c_identifier(P)!r}")
    if not (dt > 0 and t_end >= 0) or int(substeps) != substeps or substeps < 1:
        raise CodegenError(f"export_c: need dt > 0, t_end >= 0 and a positive integer "
                           f"substeps, got dt={dt}, t_end={t_end}, substeps={substeps}")
    fields: list[str] = []
    for q in system.parameters:
        fields.append(c_identifier(q.name, taken=fields))
    comment = emit_c(system).argument_comment()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    h, c = out / f"{P}.h", out / f"{P}.c"
    h.write_text(_header(system, P, fields, comment))
    c.write_text(_source(system, P, fields, comment))
    m = None
    if with_main:
        u = system.input_vector(dict(inputs or {})).tolist()
        m = out / f"{P}_main.c"
        m.write_text(_main(system, P, u, t_end, dt, int(substeps)))
    return StandaloneFiles(h, c, m, P)
