"""Compile generated C with the system compiler through cffi, cached on disk.

A module is identified by the SHA-256 of its C source, its declarations, the compiler flags,
the compiler, the cffi version and the Python ABI; the shared object is kept in
:func:`cache_dir` (``$BONDGRAPH_CACHE``, ``$XDG_CACHE_HOME/bondgraph`` or
``~/.cache/bondgraph``), so a second run, in the same or another process, loads it without
compiling. Writes are atomic (build in a private temporary
directory, then rename), so concurrent processes never load a half-written file.

Two ways to build, chosen per module:

* ``"abi"`` (the default): the source is compiled by one compiler call into a plain shared
  library, loaded with cffi's ABI mode (``ffi.dlopen``). No setuptools, no CPython headers: the
  first module of a small model is ready in about a tenth of a second plus the compiler.
  The functions of the ``cdef`` are exported through thin wrappers (the generated functions keep
  internal linkage, so the compiler still inlines and prunes them).
* ``"api"``: a CPython extension module built by cffi (``ffi.set_source`` / ``ffi.compile``):
  a fixed cost of about a second per module (setuptools, the extension build), in exchange for
  calls from Python that skip libffi (a few tenths of a microsecond per call).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator, Literal

from .cemit import CodegenError

__all__ = ["DEFAULT_FLAGS", "CompilerUnavailableError", "CompiledModule", "BuildMode",
           "cache_dir", "compiler_available", "compile_module", "exported_source"]

BuildMode = Literal["abi", "api"]

#: Flags for generated code: optimised, strict C99 semantics, no fast-math (results stay IEEE
#: so every backend agrees to rounding; ISO C mode also turns off FMA contraction). ``-O3``
#: rather than ``-O2``: it unrolls the short loops over the states of the RK4 stages, which
#: makes the compiled closed loop of the stage about 2.4x faster; no ``-march=native``, so a
#: cached module runs on any CPU of the architecture.
DEFAULT_FLAGS: tuple[str, ...] = ("-O3", "-std=c99", "-fno-fast-math")


class CompilerUnavailableError(CodegenError):
    """No working C compiler (or cffi) is installed; install gcc/clang and cffi, or use numpy."""


def cache_dir(override: str | os.PathLike[str] | None = None) -> Path:
    """Directory of compiled modules: ``override``, ``$BONDGRAPH_CACHE``,
    ``$XDG_CACHE_HOME/bondgraph`` or ``~/.cache/bondgraph``."""
    from ..syscache import cache_root
    return Path(override) if override is not None else cache_root()


def _compiler() -> str | None:
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    exe = cc.split()[0] if cc.split() else "cc"
    return shutil.which(exe)


def compiler_available() -> bool:
    """Whether cffi imports and a C compiler is on ``PATH``."""
    try:
        import cffi  # noqa: F401
    except ImportError:
        return False
    return _compiler() is not None


@dataclass(frozen=True)
class CompiledModule:
    """A loaded cffi extension module.

    Attributes
    ----------
    ffi, lib : cffi objects
        ``lib`` holds the functions declared in the ``cdef``.
    path : pathlib.Path
        The shared object in the cache.
    key : str
        Its cache key (hex SHA-256).
    compiled : bool
        True when this call ran the compiler, False when it was loaded from the cache.
    """

    ffi: Any
    lib: Any
    path: Path
    key: str
    compiled: bool


def _load(name: str, path: Path) -> ModuleType:
    if name in sys.modules:
        return sys.modules[name]
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
    if spec is None:  # pragma: no cover - defensive
        raise CodegenError(f"cannot load the compiled module {path}")
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    sys.modules[name] = mod
    return mod


_DECL = re.compile(r"^(?P<ret>[\w\s\*]*?[\w\*])\s*\b(?P<name>[A-Za-z_]\w*)\s*"
                   r"\((?P<params>[^()]*)\)$")


_C_TYPES = frozenset({"void", "char", "short", "int", "long", "float", "double", "signed",
                      "unsigned", "const", "volatile"})


def _declarations(cdef: str) -> list[tuple[str, str, list[str]]]:
    """``(return type, name, [parameter declarations])`` of each function of ``cdef``."""
    out = []
    for decl in " ".join(cdef.split()).split(";"):
        decl = decl.strip()
        if not decl:
            continue
        m = _DECL.match(decl)
        if m is None:
            raise CodegenError(f"cannot export the declaration {decl!r} from a shared library "
                               "(functions only); build this module with mode='api'")
        params = [q.strip() for q in m["params"].split(",")]
        params = [] if params in ([""], ["void"]) else params
        out.append((m["ret"].strip(), m["name"], params))
    return out


def exported_source(source: str, cdef: str) -> str:
    """``source`` with every function of ``cdef`` exported under its own name.

    The generated definitions keep internal linkage (``static``): they are renamed by a macro
    while the source is compiled, and an exported wrapper of the original name calls each.

    Examples
    --------
    >>> print(exported_source("static int f(int a) { return a + 1; }", "int f(int a);"))
    #define f f__bg_internal
    static int f(int a) { return a + 1; }
    #undef f
    __attribute__((visibility("default"))) int f(int a) { return f__bg_internal(a); }
    <BLANKLINE>
    """
    decls = _declarations(cdef)
    head = "".join(f"#define {n} {n}__bg_internal\n" for _, n, _ in decls)
    tail = "".join(f"#undef {n}\n" for _, n, _ in decls)
    for ret, n, params in decls:
        names = []
        for q in params:
            ids = re.findall(r"[A-Za-z_]\w*", q)
            if len(ids) < 2 or ids[-1] in _C_TYPES or q.endswith("*") or "..." in q:
                raise CodegenError(f"parameter {q!r} of {n} has no name; name it in the cdef")
            names.append(ids[-1])
        call = f"{n}__bg_internal({', '.join(names)})"
        body = f"{call};" if ret == "void" else f"return {call};"
        tail += (f'__attribute__((visibility("default"))) {ret} {n}({", ".join(params) or "void"})'
                 f" {{ {body} }}\n")
    return f"{head}{source}\n{tail}"


@functools.lru_cache(maxsize=64)
def _dlopen(path: str, cdef: str) -> tuple[Any, Any]:
    """``(ffi, lib)`` of a shared library (one cffi handle per file and process)."""
    import cffi
    ffi = cffi.FFI()
    ffi.cdef(cdef)
    return ffi, ffi.dlopen(path)


def _build_shared(cc: str, source: str, cdef: str, flags: tuple[str, ...], tmp: str,
                  name: str) -> Path:
    src = Path(tmp) / f"{name}.c"
    out = Path(tmp) / f"{name}.so"
    src.write_text(exported_source(source, cdef))
    cmd = [cc, *flags, "-shared", "-fPIC", "-o", str(out), str(src), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        log = (done.stderr or done.stdout).strip().splitlines() or [
            f"no output, exit status {done.returncode}"]
        raise CodegenError(f"compiling module {name} with {cc} failed: {' | '.join(log[:6])}; "
                           "the generated source is reproducible with emit_c(system)")
    return out


@contextlib.contextmanager
def _build_dir(root: Path) -> Iterator[str]:
    """A temporary build folder inside the cache ``root`` (created if missing); an unwritable
    cache is a :class:`CodegenError` naming it and the fix."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = tempfile.TemporaryDirectory(dir=root, prefix=".build-")
    except OSError as exc:
        raise CodegenError(f"the module cache {str(root)!r} is not writable ({exc.strerror}); "
                           "give cache= or set BONDGRAPH_CACHE to a writable folder") from None
    with tmp as name:
        yield name


def compile_module(source: str, cdef: str, *, tag: str = "bg",
                   flags: tuple[str, ...] = DEFAULT_FLAGS,
                   cache: str | os.PathLike[str] | None = None,
                   mode: BuildMode = "abi") -> CompiledModule:
    """Compile ``source`` (C) exposing the declarations ``cdef``, or load it from the cache.

    Parameters
    ----------
    source : str
        Complete C source (generated, never user text).
    cdef : str
        Declarations of the functions Python may call (cffi syntax).
    tag : str
        Short identifier prefix of the module name (letters, digits, underscores).
    flags : tuple of str
        Extra compiler flags; part of the cache key.
    cache : path, optional
        Cache directory; default :func:`cache_dir`.
    mode : {"abi", "api"}
        A plain shared library loaded with ``ffi.dlopen`` (fast to build) or a CPython
        extension (faster calls); see the module's notes. Part of the cache key.

    Raises
    ------
    CompilerUnavailableError
        cffi or a C compiler is missing.
    CodegenError
        The compiler rejected the source (the message carries its first error lines).
    """
    try:
        import cffi
    except ImportError:
        raise CompilerUnavailableError("cffi is not installed; `pip install cffi` (extra "
                                       "'codegen') or use Backend.NUMPY") from None
    cc = _compiler()
    if cc is None:
        raise CompilerUnavailableError("no C compiler found on PATH (looked for $CC or cc); "
                                       "install gcc or clang, or use Backend.NUMPY")
    if not tag.isidentifier():
        raise CodegenError(f"module tag {tag!r} must be an identifier")
    if mode not in ("abi", "api"):
        raise CodegenError(f"mode={mode!r} is not a build mode; use 'abi' (a shared library, "
                           "fast to build) or 'api' (a CPython extension, faster calls)")
    h = hashlib.sha256()
    for part in (source, cdef, repr(tuple(flags)), cc, cffi.__version__,
                 sys.implementation.cache_tag, sysconfig.get_config_var("EXT_SUFFIX") or "",
                 mode):
        h.update(part.encode())
        h.update(b"\0")
    key = h.hexdigest()
    name = f"_{tag}_{key[:20]}"
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    root = cache_dir(cache)
    compiled = False
    if mode == "abi":
        path = root / f"{name}.abi.so"
        if not path.exists():
            with _build_dir(root) as tmp:
                os.replace(_build_shared(cc, source, cdef, tuple(flags), tmp, name), path)
            compiled = True
        ffi, lib = _dlopen(str(path), cdef)
        return CompiledModule(ffi, lib, path, key, compiled)
    path = root / f"{name}{suffix}"
    if not path.exists():
        ffi = cffi.FFI()
        ffi.cdef(cdef)
        with _build_dir(root) as tmp:
            ffi.set_source(name, source, extra_compile_args=list(flags), libraries=["m"])
            try:
                built = Path(ffi.compile(tmpdir=tmp, verbose=False))
            except Exception as exc:  # cffi.VerificationError / distutils CompileError
                log = str(exc).strip().splitlines()
                raise CodegenError(f"compiling module {name} with {cc} failed: "
                                   f"{' | '.join(log[:6])}; the generated source is "
                                   f"reproducible with emit_c(system)") from None
            os.replace(built, path)
        compiled = True
    mod = _load(name, path)
    return CompiledModule(mod.ffi, mod.lib, path, key, compiled)
