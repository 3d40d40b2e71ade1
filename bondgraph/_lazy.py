"""Module-level ``__getattr__`` / ``__dir__`` (PEP 562) of a package that loads its public names
on first use: :mod:`bondgraph` and :mod:`stages` share it.

Examples
--------
>>> ns = {"__name__": "bondgraph"}
>>> getattr_, dir_ = lazy_attributes("bondgraph", {"Q": "units"}, ns)
>>> getattr_("Q").__name__, "Q" in ns           # resolved once, then a plain global
('Q', True)
>>> dir_()[:2]
['Q', '__name__']
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping

__all__ = ["lazy_attributes"]


def lazy_attributes(package: str, where: Mapping[str, str], namespace: dict[str, Any]
                    ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``: a name in ``where`` is imported from its
    submodule (``where[name]``, relative to the package) on first use and stored in
    ``namespace`` (the package's globals); any other name is tried as a submodule."""

    def __getattr__(name: str) -> Any:
        sub = where.get(name)
        if sub is None:
            if name.startswith("__"):
                raise AttributeError(f"module {package!r} has no attribute {name!r}")
            try:  # a submodule, as after an explicit import of it
                return importlib.import_module(f".{name}", package)
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f".{sub}", package), name)
        namespace[name] = value  # resolved once; later lookups are plain attribute reads
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__
