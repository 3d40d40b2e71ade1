"""Code generation: numpy and compiled C backends, standalone C export, compiled closed loops.

Layers: :mod:`.cemit` turns an :class:`~bondgraph.odesystem.ODESystem` into C statements
(:mod:`.cprint` prints expressions, :mod:`.hoist` moves parameter-only terms out of them,
:mod:`.sparse` lays out large systems as ``A(p) x`` plus a remainder, :mod:`.csteps` adds
fixed-step integrators); :mod:`.cffi_build` compiles C (cached on disk) and :mod:`.cmodule` is the module
of one system; :mod:`.backends` offers one interface over numpy and C (:func:`make_backend`
with a :class:`Backend`); :mod:`.standalone` writes a dependency-free C library;
:mod:`.closed_loop` runs a generic discrete PD law (:class:`DiscretePD`) around a plant in
compiled code.
"""

from .backends import (Backend, CBackend, CodegenWarning, CRhs, CTicker, FixedStepResult,
                       NumpyBackend, make_backend)
from .cemit import C_PREAMBLE, SIGNATURES, CFunctions, CodegenError, c_comment, c_identifier, emit_c
from .cffi_build import CompilerUnavailableError, cache_dir, compiler_available
from .closed_loop import ClosedLoop, CompiledLoopRun, DiscretePD, compile_closed_loop
from .standalone import StandaloneFiles, export_c

__all__ = ["Backend", "CBackend", "CodegenWarning", "CRhs", "CTicker", "FixedStepResult",
           "NumpyBackend",
           "make_backend", "C_PREAMBLE", "SIGNATURES", "CFunctions", "CodegenError",
           "c_comment", "c_identifier", "emit_c", "CompilerUnavailableError", "cache_dir",
           "compiler_available", "ClosedLoop", "CompiledLoopRun", "DiscretePD", "compile_closed_loop",
           "StandaloneFiles", "export_c"]
