"""Code generation: numpy and compiled C backends, standalone C export, compiled closed loops.

Layers: :mod:`.cemit` turns an :class:`~bondgraph.odesystem.ODESystem` into C statements;
:mod:`.cffi_build` compiles them (cached on disk); :mod:`.backends` offers one interface over
numpy and C (:func:`make_backend` with a :class:`Backend`); :mod:`.standalone` writes a
dependency-free C library; :mod:`.closed_loop` runs a discrete PD loop in compiled code.
"""

from .cemit import C_PREAMBLE, SIGNATURES, CFunctions, CodegenError, c_comment, c_identifier, emit_c

__all__ = ["C_PREAMBLE", "SIGNATURES", "CFunctions", "CodegenError", "c_comment", "c_identifier",
           "emit_c"]
