"""Compile generated C with the system compiler through cffi, cached on disk.

A module is identified by the SHA-256 of its C source, its declarations, the compiler flags,
the compiler, the cffi version and the Python ABI; the shared object is kept in
:func:`cache_dir` (``$BONDGRAPH_CACHE`` or ``~/.cache/bondgraph``), so a second run, in the same
or another process, loads it without compiling. Writes are atomic (build in a private temporary
directory, then rename), so concurrent processes never load a half-written file.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from .cemit import CodegenError

__all__ = ["DEFAULT_FLAGS", "CompilerUnavailableError", "CompiledModule", "cache_dir",
           "compiler_available", "compile_module"]

#: Flags for generated code: optimised, strict C99 semantics, no fast-math (results stay IEEE
#: so every backend agrees to rounding; ISO C mode also turns off FMA contraction). ``-O3``
#: rather than ``-O2``: it unrolls the short loops over the states of the RK4 stages, which
#: makes the compiled closed loop of the stage about 2.4x faster; no ``-march=native``, so a
#: cached module runs on any CPU of the architecture.
DEFAULT_FLAGS: tuple[str, ...] = ("-O3", "-std=c99", "-fno-fast-math")


class CompilerUnavailableError(CodegenError):
    """No working C compiler (or cffi) is installed; install gcc/clang and cffi, or use numpy."""


def cache_dir(override: str | os.PathLike[str] | None = None) -> Path:
    """Directory of compiled modules: ``override``, ``$BONDGRAPH_CACHE`` or ``~/.cache/bondgraph``."""
    if override is not None:
        return Path(override)
    env = os.environ.get("BONDGRAPH_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "bondgraph"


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


def compile_module(source: str, cdef: str, *, tag: str = "bg",
                   flags: tuple[str, ...] = DEFAULT_FLAGS,
                   cache: str | os.PathLike[str] | None = None) -> CompiledModule:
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
    h = hashlib.sha256()
    for part in (source, cdef, repr(tuple(flags)), cc, cffi.__version__,
                 sys.implementation.cache_tag, sysconfig.get_config_var("EXT_SUFFIX") or ""):
        h.update(part.encode())
        h.update(b"\0")
    key = h.hexdigest()
    name = f"_{tag}_{key[:20]}"
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    root = cache_dir(cache)
    path = root / f"{name}{suffix}"
    compiled = False
    if not path.exists():
        ffi = cffi.FFI()
        ffi.cdef(cdef)
        root.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=root, prefix=".build-") as tmp:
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
