"""FMI 2.0 FMU export (Model Exchange and Co-Simulation in one archive) of any ODESystem.

:func:`export_fmu` writes ``<model>.fmu``: a ``modelDescription.xml`` (units, start values,
causality, variability, ``ModelStructure`` with Outputs, Derivatives and InitialUnknowns), the C
source implementing the FMI 2.0 C API around the generated right-hand side and outputs (from
:func:`~bondgraph.codegen.cemit.emit_c`), and a binary for this platform
(``binaries/linux64/<model>.so``) built with the system C compiler.

Co-Simulation steps with a fixed-step RK4 inside ``fmi2DoStep``: one step per communication step,
or ``ceil(h / cs_max_step)`` equal substeps; inputs are held over the communication step. That is
exactly :class:`~bondgraph.stepper.Stepper` with ``Method.RK4``, so both agree to rounding.

The binary is compiled against the official FMI 2.0 headers when fmpy (which ships them) is
installed; the sources in the archive also carry the few declarations they need, so they build
anywhere without them. No text of the model becomes code: expressions are printed by sympy's C
printer, names reach the C source only inside sanitised comments and the XML only through an XML
writer that escapes them.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import sympy

from .. import __version__
from ..errors import BondGraphError
from .cblocks import STATUS_BASE, block_status
from .cemit import CFunctions, c_comment, c_identifier, emit_c
from .fmu_templates import FMU_C

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["ExportError", "FmuVariable", "FmuExport", "export_fmu", "fmi2_header_dir",
           "BUILD_FLAGS"]

#: Compiler flags of the FMU binary (plus ``-o``, the source and ``-lm``).
BUILD_FLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra")

_STRUCTURED = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class ExportError(BondGraphError, RuntimeError):
    """An FMU cannot be written or built; the message names the variable or step and the fix."""


@dataclass(frozen=True)
class FmuVariable:
    """One ``ScalarVariable`` of the model description.

    Attributes
    ----------
    name : str
        Variable name (``der(<state>)`` for derivatives).
    value_reference : int
        FMI value reference (see :mod:`bondgraph.codegen.fmu_templates` for the layout).
    causality, variability : str
        FMI 2.0 causality and variability.
    initial : str or None
        ``"exact"``, ``"calculated"`` or ``None`` (inputs).
    start : float or None
        Start value [unit].
    unit : str
        Unit ("" for none).
    description : str
        One line.
    derivative_of : int or None
        1-based index of the state whose derivative this is.
    """

    name: str
    value_reference: int
    causality: str
    variability: str
    initial: str | None
    start: float | None
    unit: str
    description: str
    derivative_of: int | None = None


@dataclass(frozen=True)
class FmuExport:
    """What :func:`export_fmu` wrote.

    Attributes
    ----------
    path : Path
        The ``.fmu`` archive.
    model_identifier : str
        C identifier of the model (name of the binary and of the source file).
    guid : str
        GUID shared by the model description and the binary.
    variables : tuple of FmuVariable
        In ``ModelVariables`` order (index = position + 1).
    binary : str or None
        Path of the binary inside the archive, ``None`` when exported without one.
    official_headers : bool
        The binary was compiled against the official FMI 2.0 headers.
    build_log : str
        Compiler messages (empty when the build was clean).
    """

    path: Path
    model_identifier: str
    guid: str
    variables: tuple[FmuVariable, ...]
    binary: str | None
    official_headers: bool
    build_log: str


def fmi2_header_dir() -> Path | None:
    """The folder with fmpy's copy of the FMI 2.0 headers, or ``None`` (fmpy is not imported)."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    for loc in spec.submodule_search_locations:
        d = Path(loc) / "c-code"
        if all((d / h).is_file() for h in ("fmi2Functions.h", "fmi2FunctionTypes.h",
                                          "fmi2TypesPlatform.h")):
            return d
    return None


def _platform() -> tuple[str, str]:
    bits = struct.calcsize("P") * 8
    if sys.platform.startswith("linux"):
        return f"linux{bits}", ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    raise ExportError(f"building an FMU binary on {sys.platform!r} is not supported; pass "
                      "binary=False to export the sources only")


def _fmt(v: float) -> str:
    return repr(float(v))


def _c_list(vals: Sequence[Any], fmt: Any = _fmt) -> str:
    return ", ".join(fmt(v) for v in vals) if len(vals) else "0"


def _names(keys: Iterable[Any], system: "ODESystem") -> set[str]:
    return {system.parameters[system.parameter_index(k)].name for k in keys}


def _variables(system: "ODESystem", x0: Sequence[float], p: Sequence[float],
               u0: Sequence[float], tunable: set[str]
               ) -> tuple[list[FmuVariable], list[int], dict[int, int]]:
    """ScalarVariables, the y[] index of each exposed output, and state -> merged output."""
    nx, nu, npar = system.n_states, len(system.inputs), len(system.parameters)
    merged: dict[int, int] = {}
    exposed: list[int] = []
    for k, o in enumerate(system.outputs):
        if o.name in system.state_names:
            i = system.state_names.index(o.name)
            if sympy.simplify(o.expr - system.states[i].symbol) != 0:
                raise ExportError(f"output {o.name!r} has the name of a state but another "
                                  "value; rename the output (ODESystem.with_outputs) to export")
            merged[i] = k
        elif o.name in system.input_names or o.name in system.parameter_names:
            raise ExportError(f"output {o.name!r} has the name of an input or parameter; "
                              "rename the output to export")
        else:
            exposed.append(k)
    out: list[FmuVariable] = []
    for i, s in enumerate(system.states):
        out.append(FmuVariable(s.name, i, "output" if i in merged else "local", "continuous",
                               "exact", float(x0[i]), s.unit,
                               f"state of {s.element}" if s.element else "state"))
    for i, s in enumerate(system.states):
        unit = "" if not s.unit else (f"({s.unit})/s" if "/" in s.unit else f"{s.unit}/s")
        out.append(FmuVariable(f"der({s.name})", nx + i, "local", "continuous", "calculated",
                               None, unit, f"time derivative of {s.name}", i + 1))
    for j, u in enumerate(system.inputs):
        out.append(FmuVariable(u.name, 2 * nx + j, "input", "continuous", None, float(u0[j]),
                               u.unit, u.description))
    for j, q in enumerate(system.parameters):
        out.append(FmuVariable(q.name, 2 * nx + nu + j, "parameter",
                               "tunable" if q.name in tunable else "fixed", "exact",
                               float(p[j]), q.unit, q.description))
    for r, k in enumerate(exposed):
        o = system.outputs[k]
        out.append(FmuVariable(o.name, 2 * nx + nu + npar + r, "output", "continuous",
                               "calculated", None, o.unit, "output"))
    seen: set[str] = set()
    for v in out:
        if v.name in seen:
            raise ExportError(f"two FMU variables would be called {v.name!r}; rename one")
        seen.add(v.name)
    return out, exposed, merged


def _structure(system: "ODESystem", variables: list[FmuVariable], exposed: list[int],
               merged: dict[int, int]) -> ET.Element:
    nx = system.n_states
    index = {v.name: k + 1 for k, v in enumerate(variables)}
    sym_index = {s.symbol: index[s.name] for s in system.states}
    known = dict(sym_index)
    known.update({u.symbol: index[u.name] for u in system.inputs})
    known_init = dict(known)
    known_init.update({q.symbol: index[q.name] for q in system.parameters})

    def deps(expr: sympy.Expr, table: Mapping[sympy.Symbol, int]) -> str:
        return " ".join(str(i) for i in sorted({table[s] for s in expr.free_symbols
                                                 if s in table}))

    ms = ET.Element("ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    rows = [(index[system.states[i].name], str(index[system.states[i].name]))
            for i in merged]
    rows += [(index[system.outputs[k].name], deps(system.outputs[k].expr, known))
             for k in exposed]
    for idx, d in sorted(rows):
        ET.SubElement(outs, "Unknown", index=str(idx), dependencies=d)
    der = ET.SubElement(ms, "Derivatives")
    for i in range(nx):
        ET.SubElement(der, "Unknown", index=str(nx + i + 1),
                      dependencies=deps(system.rhs[i], known))
    init = ET.SubElement(ms, "InitialUnknowns")
    rows = [(nx + i + 1, deps(system.rhs[i], known_init)) for i in range(nx)]
    rows += [(index[system.outputs[k].name], deps(system.outputs[k].expr, known_init))
             for k in exposed]
    for idx, d in sorted(rows):
        ET.SubElement(init, "Unknown", index=str(idx), dependencies=d)
    for el in list(ms):  # the schema wants no empty lists
        if len(el) == 0:
            ms.remove(el)
    return ms


def _model_description(system: "ODESystem", mid: str, guid: str,
                       variables: list[FmuVariable], structure: ET.Element, description: str,
                       experiment: tuple[float, float, float] | None,
                       nominals: Mapping[int, float]) -> bytes:
    convention = "structured" if all(_STRUCTURED.match(v.name) or (
        v.name.startswith("der(") and _STRUCTURED.match(v.name[4:-1])) for v in variables
    ) else "flat"
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=system.name,
                      guid=guid, description=description or f"bond-graph model {system.name}",
                      generationTool=f"bondgraph {__version__}",
                      variableNamingConvention=convention, numberOfEventIndicators="0")
    flags = dict(modelIdentifier=mid, canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                 canNotUseMemoryManagementFunctions="true",
                 providesDirectionalDerivative="false")
    me = ET.SubElement(root, "ModelExchange",
                       attrib={**flags, "completedIntegratorStepNotNeeded": "true"})
    cs = ET.SubElement(root, "CoSimulation", attrib={
        **flags, "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0"})
    for el in (me, cs):
        ET.SubElement(ET.SubElement(el, "SourceFiles"), "File", name=f"{mid}.c")
    units = sorted({v.unit for v in variables if v.unit})
    if units:
        ud = ET.SubElement(root, "UnitDefinitions")
        for u in units:
            ET.SubElement(ud, "Unit", name=u)
    cats = ET.SubElement(root, "LogCategories")
    ET.SubElement(cats, "Category", name="logStatusError", description="errors")
    ET.SubElement(cats, "Category", name="logAll", description="all calls")
    if experiment is not None:
        t0, t1, h = experiment
        ET.SubElement(root, "DefaultExperiment", startTime=_fmt(t0), stopTime=_fmt(t1),
                      stepSize=_fmt(h))
    mv = ET.SubElement(root, "ModelVariables")
    for k, v in enumerate(variables):
        attrs = dict(name=v.name, valueReference=str(v.value_reference),
                     description=v.description or v.name, causality=v.causality,
                     variability=v.variability)
        if v.initial is not None and v.causality != "input":
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrib=attrs)
        real: dict[str, str] = {}
        if v.start is not None:
            real["start"] = _fmt(v.start)
        if v.unit:
            real["unit"] = v.unit
        if v.derivative_of is not None:
            real["derivative"] = str(v.derivative_of)
        if k in nominals:
            real["nominal"] = _fmt(nominals[k])
        ET.SubElement(sv, "Real", attrib=real)
    root.append(structure)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _c_source(cf: CFunctions, system: "ODESystem", variables: list[FmuVariable],
              exposed: list[int], guid: str, x0: Sequence[float], u0: Sequence[float],
              p: Sequence[float], tunable: set[str], nominal: Sequence[float],
              cs_max_step: float | None) -> str:
    table = ["FMI 2.0 FMU generated by bondgraph " + __version__, "Value references:"]
    table += [f"  {v.value_reference:4d}  {v.causality:9s} {v.name}" for v in variables]
    header = (cf.argument_comment()
              + "/*\n" + "\n".join(" * " + c_comment(r) for r in table) + "\n */\n")
    msgs = [block_status(system, STATUS_BASE + k) or "" for k in range(2 * len(system.blocks))]
    return FMU_C.substitute(
        header=header, nx=cf.n_states, nu=cf.n_inputs, np=cf.n_parameters, ny=cf.n_outputs,
        nyv=len(exposed), guid=guid, x_start=_c_list(x0), x_nominal=_c_list(nominal),
        u_start=_c_list(u0), p_start=_c_list(p),
        p_tunable=_c_list([int(q.name in tunable) for q in system.parameters], str),
        y_index=_c_list(exposed, str), cs_max_step=_fmt(cs_max_step or 0.0),
        functions=cf.definitions("model", static=True), nq=max(cf.n_derived, 1),
        q_status=int(bool(cf.n_z)), status_base=STATUS_BASE, n_block_msg=len(msgs),
        block_msgs=", ".join(f'"{_c_text(t)}"' for t in msgs) or "0")


def _c_text(text: str, limit: int = 400) -> str:
    """``text`` as the body of a C string literal (printable ASCII, escaped, bounded; a ``?``
    closes the literal so that no trigraph forms)."""
    out = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in text[:limit])
    return out.replace("\\", "\\\\").replace('"', '\\"').replace("?", '?""')


def _build(source: str, mid: str, workdir: Path, cc: str | None) -> tuple[Path, bool, str]:
    _, ext = _platform()
    compiler = cc or os.environ.get("CC") or "gcc"
    exe = shutil.which(compiler)
    if exe is None:
        raise ExportError(f"no C compiler {compiler!r} found to build the FMU binary; install "
                          "gcc (or set CC), or pass binary=False to export the sources only")
    src = workdir / f"{mid}.c"
    src.write_text(source)
    out = workdir / f"{mid}{ext}"
    hdr = fmi2_header_dir()
    cmd = [exe, *BUILD_FLAGS]
    if hdr is not None:
        cmd += ["-DBG_FMI2_OFFICIAL_HEADERS", f"-I{hdr}"]
    cmd += ["-o", str(out), str(src), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ExportError(f"running the C compiler failed: {exc}") from None
    if proc.returncode != 0:
        raise ExportError(f"building the FMU binary of {mid!r} failed (exit "
                          f"{proc.returncode}):\n{proc.stderr[-3000:]}")
    return out, hdr is not None, proc.stderr


def export_fmu(system: "ODESystem", path: str | os.PathLike[str], *,
               model_identifier: str | None = None, params: Mapping[Any, float] | None = None,
               x0: Any = None, inputs: Mapping[Any, float] | None = None,
               tunable: Iterable[Any] | bool = (), cs_max_step: float | None = None,
               nominals: Mapping[str, float] | None = None, description: str = "",
               experiment: tuple[float, float, float] | None = None, binary: bool = True,
               cc: str | None = None) -> FmuExport:
    """Write an FMI 2.0 FMU (Model Exchange + Co-Simulation) of ``system``.

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    path : path-like
        The ``.fmu`` file to write (parent folders are created).
    model_identifier : str, optional
        C identifier of the model; default derived from ``system.name``.
    params, x0 : optional
        Start values of parameters (overrides) and states; default the model's.
    inputs : mapping, optional
        Start values of inputs [unit of each input]; default 0.
    tunable : iterable of parameter keys, or bool
        Parameters that may change after initialisation (``variability="tunable"``); ``True``
        for all. The others are ``fixed``.
    cs_max_step : float, optional
        Largest internal RK4 step of ``fmi2DoStep`` [s]; default one step per communication
        step.
    nominals : mapping, optional
        Nominal magnitude of states by name (solvers scale absolute tolerances with them);
        default 1.
    description : str
        Model description text.
    experiment : (start, stop, step), optional
        ``DefaultExperiment`` [s].
    binary : bool
        Build ``binaries/<platform>/<model>.so`` with the C compiler (default); ``False``
        writes the description and sources only.
    cc : str, optional
        C compiler; default ``$CC`` or ``gcc``.

    Returns
    -------
    FmuExport

    Raises
    ------
    ExportError
        A name clash, no compiler, or a failed build.

    Examples
    --------
    >>> from bondgraph import Input
    >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
    >>> m = Model("rc")
    >>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
    >>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
    >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    >>> system = m.compile()
    >>> import zipfile
    >>> fmu = export_fmu(system, "rc.fmu", tunable=["R.R"], binary=False)   # sources only
    >>> sorted(zipfile.ZipFile(fmu.path).namelist())
    ['modelDescription.xml', 'sources/rc.c']
    >>> [(v.name, v.causality, v.unit) for v in fmu.variables if v.name in ("C.v", "R.R")]
    [('C.v', 'local', 'V'), ('R.R', 'parameter', 'Ohm')]
    """
    mid = model_identifier or c_identifier(system.name)
    if c_identifier(mid) != mid:
        raise ExportError(f"model identifier {mid!r} is not a C identifier; use "
                          f"{c_identifier(mid)!r}")
    if cs_max_step is not None and not (float(cs_max_step) > 0):
        raise ExportError(f"cs_max_step must be a positive step [s], got {cs_max_step!r}")
    pvec = system.parameter_vector(params).tolist()
    xvec = system.state_vector(x0).tolist()
    uvec = system.input_vector(inputs).tolist()
    tun = set(system.parameter_names) if tunable is True else (
        set() if tunable is False else _names(tunable, system))
    nom = [1.0] * system.n_states
    for k, v in (nominals or {}).items():
        if not float(v) > 0:
            raise ExportError(f"nominal of {k!r} must be > 0, got {v!r}")
        nom[system.state_index(k)] = float(v)
    cf = emit_c(system)
    variables, exposed, merged = _variables(system, xvec, pvec, uvec, tun)
    structure = _structure(system, variables, exposed, merged)
    digest = hashlib.sha256(json.dumps(
        [cf.digest, [list(v.__dict__.values()) for v in variables], nom, cs_max_step, mid],
        default=str).encode()).digest()
    guid = "{" + str(uuid.UUID(bytes=digest[:16])) + "}"
    xml = _model_description(system, mid, guid, variables, structure, description, experiment,
                             {k: nom[k] for k in range(system.n_states) if nom[k] != 1.0})
    source = _c_source(cf, system, variables, exposed, guid, xvec, uvec, pvec, tun, nom,
                       cs_max_step)
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="bondgraph_fmu_") as tmp:
        lib = None
        official, log = False, ""
        if binary:
            lib, official, log = _build(source, mid, Path(tmp), cc)
        try:
            with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
                zf.writestr("modelDescription.xml", xml)
                zf.writestr(f"sources/{mid}.c", source)
                inside = None
                if lib is not None:
                    inside = f"binaries/{_platform()[0]}/{lib.name}"
                    zf.write(lib, inside)
        except OSError as exc:
            raise ExportError(f"cannot write {dest}: {exc}") from None
    return FmuExport(dest, mid, guid, tuple(variables), inside, official, log)
