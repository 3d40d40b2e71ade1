"""A persistent cache of derived systems: a model compiled once is ready in milliseconds after.

Deriving a model (causality, algebraic loops, ``cancel`` of the reduced equations) costs tenths
of a second to seconds of sympy; the result depends only on the model's structure and on this
package's code. :func:`cached_system` stores the derived :class:`~bondgraph.odesystem.ODESystem`
in a JSON file keyed by both and loads it in later processes.

Key (invalidation)
    sha256 of: the caller's structural description of the model (``key``, any JSON data: for
    the stage its friction realisation, friction exponent, wall side and the default parameter
    set), the package version, the sympy and Python versions, the storage format, and the
    **source text of every module of** :mod:`bondgraph` plus the caller's own ``sources`` (the
    modules that define the model). Any code change gives another key, so a stale system is
    never served; old entries are simply never read again (delete the directory to reclaim
    them).

Format and trust model
    Plain JSON: names, units, numbers, and the expressions as a node table of
    :mod:`bondgraph.exprjson` (a fixed table of sympy classes, rebuilt with ``evaluate=False``
    from exactly the stored arguments, so every number the system gives is bit-identical).
    Loading never evaluates, parses or unpickles anything: no string becomes code. The cache
    lives in the user's own cache directory; someone who can write there can make the
    equations wrong (as they could by editing the installed sources), not run code.

Robustness
    An unreadable or corrupt entry (or one whose key does not match) is rebuilt with a
    :class:`SystemCacheWarning`, never an error. Writes go to a temporary file in the same
    directory and are moved into place with ``os.replace`` (atomic on POSIX and Windows), so two
    processes compiling the same model at once both end with a complete entry. A directory that
    cannot be written only costs the rebuild (with a warning).

Artifacts: a system that came through the cache (loaded or stored) remembers its entry, and
products derived from its equations alone are stored beside it under the same key
(:func:`load_artifact` / :func:`store_artifact`): :func:`bondgraph.codegen.emit_c` keeps the
generated C there, so a fresh process that loads the stage and its compiled module (from the
codegen cache) runs no sympy at all before the first tick. ``with_parameters`` keeps the
link (the C reads parameters from ``p[]``; their values are not in it).

What is stored: names, states, inputs, parameters (values, units, ranges), rhs, outputs, bond
values, component variables, loop reports and the parameter-only denominators. Systems with
implicit algebraic blocks or hard stops, or whose expressions use a symbol that is not one of
their states, inputs or parameters, are not stored (they are rebuilt each time). The causal
bond graph (element objects) is not stored: give ``causality``, a zero-argument picklable
callable that rebuilds it, and the loaded system carries it as a
:class:`~bondgraph.odesystem.Deferred` value, rebuilt only when something reads it.

Directory: the ``cache`` argument, else ``$BONDGRAPH_SYSTEM_CACHE``, else ``systems/`` under
:func:`cache_root` (``$BONDGRAPH_CACHE``, ``$XDG_CACHE_HOME/bondgraph`` or
``~/.cache/bondgraph``, shared with the compiled modules of :mod:`bondgraph.codegen`).
``cache=False`` or ``BONDGRAPH_SYSTEM_CACHE=off`` disables it.

Examples
--------
>>> from bondgraph.library import rc_circuit
>>> d = "systems-demo"        # a directory of its own (default: the user's cache directory)
>>> first = cached_system({"model": "rc"}, lambda: rc_circuit().compile(), cache=d)
>>> again = cached_system({"model": "rc"}, lambda: rc_circuit().compile(), cache=d)
>>> again.rhs == first.rhs, again.causality is None
(True, True)
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

from ._version import __version__
from .errors import BondGraphError

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["SystemCacheWarning", "cached_system", "cache_root", "system_cache_dir",
           "system_key", "system_to_data", "system_from_data", "load_artifact",
           "store_artifact", "FORMAT"]

FORMAT = 1  #: version of the stored layout; part of the key


class SystemCacheWarning(UserWarning):
    """A cache entry could not be read or written; the system was (re)built instead."""


class _Unstorable(BondGraphError, ValueError):
    """The system holds something the cache does not store (it is then rebuilt each time)."""


def cache_root() -> Path:
    """The package's cache directory: ``$BONDGRAPH_CACHE``, ``$XDG_CACHE_HOME/bondgraph`` or
    ``~/.cache/bondgraph`` (compiled modules, and ``systems/`` for derived systems)."""
    env = os.environ.get("BONDGRAPH_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache") / "bondgraph"


def system_cache_dir(override: str | os.PathLike[str] | None = None) -> Path | None:
    """Directory of stored systems, or ``None`` when the cache is off (see the module notes)."""
    if override is not None:
        return Path(override)
    env = os.environ.get("BONDGRAPH_SYSTEM_CACHE")
    if env is not None and env.strip().lower() in ("off", "0", "no", "false", ""):
        return None
    if env:
        return Path(env)
    return cache_root() / "systems"


@functools.lru_cache(maxsize=8)
def _source_digest(extra: tuple[str, ...]) -> str:
    """sha256 over the source of every bondgraph module and of the ``extra`` files."""
    root = Path(__file__).resolve().parent
    files = sorted(root.rglob("*.py")) + [Path(p).resolve() for p in extra]
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(root) if f.is_relative_to(root) else f.name).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def system_key(key: Any, sources: Sequence[str | os.PathLike[str]] = ()) -> str:
    """The cache key (hex sha256) of a structural description ``key`` (JSON data) and the
    model-defining ``sources``, with this package's code and versions."""
    import sympy
    desc = json.dumps({"key": key, "format": FORMAT, "bondgraph": __version__,
                       "sympy": sympy.__version__, "python": sys.implementation.cache_tag,
                       "code": _source_digest(tuple(str(s) for s in sources))},
                      sort_keys=True, allow_nan=False)
    return hashlib.sha256(desc.encode()).hexdigest()


# ---------------------------------------------------------------- the system as data
def system_to_data(system: "ODESystem") -> dict[str, Any]:
    """The system's equations, names and values as JSON-ready data (see the module notes).

    Raises ``ValueError`` (a :class:`~bondgraph.errors.BondGraphError`) for a system with
    implicit blocks or hard stops, or an expression outside the storable classes.
    """
    from .exprjson import ExprFormatError, encode
    from .paramcheck import parameter_denominators
    if system.blocks or system.hard_stops:
        raise _Unstorable(f"system {system.name!r} has implicit blocks or hard stops")
    exprs: list[Any] = [s.symbol for s in system.states]
    exprs += list(system.rhs)
    exprs += [o.expr for o in system.outputs]
    exprs += [v.expr for v in system.variables]
    exprs += [x for pair in system.bond_values for x in pair]
    dens = parameter_denominators(system)
    exprs += list(dens)
    try:
        table = encode(exprs)
    except ExprFormatError as exc:
        raise _Unstorable(str(exc)) from None
    names = {n[1] for n in table["nodes"] if n[0] == "S"}
    stray = names - set(system.state_names) - set(system.input_names) - set(
        system.parameter_names)
    if stray:  # loading refuses these (see system_from_data): not stored at all
        raise _Unstorable(f"system {system.name!r} uses {sorted(stray)}, which are not its "
                          "states, inputs or parameters")
    return {
        "name": system.name,
        "states": [[s.name, s.start, s.unit, s.element] for s in system.states],
        "inputs": [[u.name, u.unit, u.description] for u in system.inputs],
        "parameters": [[p.name, p.value, p.unit, p.description, p.minimum, p.maximum,
                        p.exclusive_minimum] for p in system.parameters],
        "outputs": [[o.name, o.unit] for o in system.outputs],
        "variables": [[v.name, v.unit] for v in system.variables],
        "n_bond_values": len(system.bond_values),
        "n_denominators": len(dens),
        "loops": [[list(r.elements), r.n_variables, r.n_unknowns, r.solution, r.linear, r.reason]
                  for r in system.loops],
        "expressions": table,
    }


def system_from_data(data: dict[str, Any], causality: Any = None) -> "ODESystem":
    """The system of :func:`system_to_data` (``causality``: its value, e.g. a ``Deferred``)."""
    import sympy
    from .algebraic import LoopReport
    from .exprjson import decode
    from .odesystem import ODESystem
    from .symbols import Input, Output, Parameter, StateVar
    ex = decode(data["expressions"])
    n = len(data["states"])
    syms, ex = ex[:n], ex[n:]
    rhs, ex = ex[:n], ex[n:]
    k = len(data["outputs"])
    outs, ex = ex[:k], ex[k:]
    k = len(data["variables"])
    var, ex = ex[:k], ex[k:]
    k = 2 * int(data["n_bond_values"])
    bonds, dens = ex[:k], ex[k:]
    if len(dens) != int(data["n_denominators"]):
        raise ValueError("expression count does not match the layout")
    states = tuple(StateVar(str(nm), sym, float(start), str(unit), str(el))
                   for (nm, start, unit, el), sym in zip(data["states"], syms))
    if not all(isinstance(s.symbol, sympy.Symbol) for s in states):
        raise ValueError("a state symbol is not a symbol")
    system = ODESystem(
        name=str(data["name"]), states=states,
        inputs=tuple(Input(str(nm), str(unit), str(desc)) for nm, unit, desc in data["inputs"]),
        parameters=tuple(Parameter(str(nm), float(v), str(unit), str(desc),
                                   None if lo is None else float(lo),
                                   None if hi is None else float(hi), bool(excl))
                         for nm, v, unit, desc, lo, hi, excl in data["parameters"]),
        rhs=tuple(rhs),
        outputs=tuple(Output(str(nm), e, str(unit))
                      for (nm, unit), e in zip(data["outputs"], outs)),
        causality=causality,
        bond_values=tuple(zip(bonds[0::2], bonds[1::2])),
        loops=tuple(LoopReport(tuple(map(str, el)), int(nv), int(nu), str(sol), bool(lin),
                               str(why)) for el, nv, nu, sol, lin, why in data["loops"]),
        variables=tuple(Output(str(nm), e, str(unit))
                        for (nm, unit), e in zip(data["variables"], var)))
    known = (set(system.state_symbols) | set(system.input_symbols)
             | set(system.parameter_symbols))
    # every symbol of the table (a walk of the table, not of the trees: they share nodes)
    used = {sympy.Symbol(n[1], **n[2]) for n in data["expressions"]["nodes"] if n[0] == "S"}
    if used - known:  # every printer (lambdify's too) then only sees the system's arguments
        raise ValueError(f"an expression uses {sorted(map(str, used - known))}, which are "
                         "not states, inputs or parameters")
    if any(e.free_symbols - set(system.parameter_symbols) for e in dens):
        raise ValueError("a parameter denominator uses more than parameters")
    fn = sympy.lambdify([list(system.parameter_symbols)], list(dens), modules="math")
    object.__setattr__(system, "_param_denominators", (tuple(dens), fn))  # a cache
    return system


def _same(a: "ODESystem", b: "ODESystem") -> bool:
    return (a.states == b.states and a.rhs == b.rhs and a.outputs == b.outputs
            and a.variables == b.variables and a.bond_values == b.bond_values
            and a.parameter_names == b.parameter_names and a.input_names == b.input_names
            and [p.value for p in a.parameters] == [p.value for p in b.parameters]
            and a.loops == b.loops)


# ---------------------------------------------------------------- the cache
_MARK = "_syscache_entry"  # (directory, digest) of a system that came through the cache


def _mark(system: "ODESystem", directory: Path, digest: str) -> "ODESystem":
    object.__setattr__(system, _MARK, (str(directory), digest))  # a link, not state
    return system


def _artifact_path(system: "ODESystem", name: str) -> tuple[Path, str] | None:
    mark = system.__dict__.get(_MARK)
    if mark is None or not name.replace("-", "").replace("_", "").isalnum():
        return None
    return Path(mark[0]) / f"{name}-{mark[1][:40]}.json", mark[1]


def load_artifact(system: "ODESystem", name: str) -> Any:
    """The data stored as ``name`` beside the system's cache entry, or ``None`` (no entry, a
    miss, or an unreadable file: then with a :class:`SystemCacheWarning`)."""
    got = _artifact_path(system, name)
    if got is None:
        return None
    path, digest = got
    try:
        data = _read(path, digest)
    except Exception as exc:  # noqa: BLE001 - an unreadable artifact is rebuilt, never fatal
        warnings.warn(f"system cache artifact {path} is unreadable ({type(exc).__name__}: "
                      f"{exc}); rebuilding it", SystemCacheWarning, stacklevel=2)
        return None
    return data


def store_artifact(system: "ODESystem", name: str, data: Any) -> None:
    """Store JSON ``data`` as ``name`` beside the system's cache entry (nothing for a system
    that did not come through the cache; a write error only warns)."""
    got = _artifact_path(system, name)
    if got is None:
        return
    path, digest = got
    try:
        _write(path.parent, path, {"format": FORMAT, "key": digest, "system": data})
    except OSError as exc:
        warnings.warn(f"cannot write the system cache artifact {path} ({exc})",
                      SystemCacheWarning, stacklevel=2)


def _read(path: Path, key: str) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except (FileNotFoundError, NotADirectoryError):
        return None  # a miss
    doc = json.loads(text)
    if not isinstance(doc, dict) or doc.get("key") != key or doc.get("format") != FORMAT:
        raise ValueError("the entry's key or format does not match its name")
    return doc["system"]


def _write(directory: Path, path: Path, doc: dict[str, Any]) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, separators=(",", ":"), allow_nan=True)
        os.replace(tmp, path)  # atomic: readers see the old entry or the whole new one
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def cached_system(key: Any, build: Callable[[], "ODESystem"], *,
                  cache: str | os.PathLike[str] | bool | None = None,
                  sources: Sequence[str | os.PathLike[str]] = (),
                  causality: Callable[[], Any] | None = None) -> "ODESystem":
    """The system ``build()`` returns, from the persistent cache when it holds it.

    Parameters
    ----------
    key : JSON data
        What determines the model's structure besides the code (names, options, default
        values); two models with equal keys and equal code must derive the same system.
    build : callable
        Builds and compiles the model (called on a miss).
    cache : path or bool, optional
        Cache directory; ``False`` to bypass the cache, ``None``/``True`` for the default
        (see the module notes).
    sources : sequence of paths
        Source files that define the model (hashed into the key beside bondgraph's own).
    causality : callable, optional
        Rebuilds the causal bond graph of a loaded system on first use (picklable, e.g. a
        ``functools.partial`` of a module-level function); without it a loaded system has
        ``causality=None``.

    Returns
    -------
    ODESystem
        Built, or loaded (equal equations and names; the numbers it gives are bit-identical).

    Examples
    --------
    >>> from bondgraph.library import rc_circuit
    >>> s = cached_system({"model": "rc"}, lambda: rc_circuit().compile(), cache=False)
    >>> s.state_names
    ('C.v',)
    """
    directory = None if cache is False else system_cache_dir(
        None if cache is None or cache is True else cache)
    if directory is None:
        return build()
    digest = system_key(key, sources)
    path = directory / f"system-{digest[:40]}.json"
    try:
        data = _read(path, digest)
        if data is not None:
            from .odesystem import Deferred
            if not isinstance(data, dict):
                raise ValueError("no system in the entry")
            return _mark(system_from_data(data, None if causality is None else
                                          Deferred(causality)), directory, digest)
    except Exception as exc:  # noqa: BLE001 - any unreadable entry is rebuilt, never fatal
        warnings.warn(f"system cache entry {path} is unreadable ({type(exc).__name__}: "
                      f"{exc}); rebuilding it", SystemCacheWarning, stacklevel=2)
    system = build()
    try:
        data = system_to_data(system)
        back = system_from_data(json.loads(json.dumps(data)))
    except _Unstorable:
        return system
    if not _same(system, back):  # pragma: no cover - exprjson rebuilds node for node
        warnings.warn(f"system {system.name!r} does not survive the cache's round trip; it "
                      "is not stored", SystemCacheWarning, stacklevel=2)
        return system
    try:
        _write(directory, path, {"format": FORMAT, "key": digest, "system": data})
    except OSError as exc:
        warnings.warn(f"cannot write the system cache entry {path} ({exc}); the model is "
                      "derived again next time", SystemCacheWarning, stacklevel=2)
        return system
    return _mark(system, directory, digest)
