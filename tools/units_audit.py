"""Units audit of the docstrings: numeric parameters, returns and attributes without a [unit].

Walks the public modules of ``bondgraph`` and ``stages``, parses each public function's and
class's numpydoc sections (Parameters, Returns, Attributes) and lists the entries typed
``float``/``array``/``ndarray`` whose description gives no unit in brackets. It is a heuristic:
a dimensionless number (a tolerance, a count, a ratio) is listed too and should say ``[-]``.

Usage: ``python tools/units_audit.py`` (needs numpydoc, in the ``docs`` extra); exit status 0.
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import sys
import warnings

from numpydoc.docscrape import ClassDoc, FunctionDoc



def main() -> int:
    """Print the entries without a unit, by module; the count on stderr."""
    warnings.filterwarnings("ignore")
    gaps: dict[str, list[str]] = {}
    for pkg in ("bondgraph", "stages"):
        root = importlib.import_module(pkg)
        for mi in pkgutil.walk_packages(root.__path__, pkg + "."):
            if any(part.startswith("_") for part in mi.name.split(".")[1:]):
                continue
            try:
                mod = importlib.import_module(mi.name)
            except Exception:
                continue
            for name, obj in vars(mod).items():
                if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                    continue
                if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                    continue
                try:
                    doc = (ClassDoc(obj, config={"show_class_members": False}) if inspect.isclass(obj)
                           else FunctionDoc(obj))
                except Exception:
                    continue
                for sect in ("Parameters", "Returns", "Attributes"):
                    for p in doc[sect]:
                        typ = p.type or ""
                        if not re.search(r"\bfloat\b|array|ndarray", typ):
                            continue
                        text = " ".join(p.desc)
                        if "[" in text or "[" in typ:
                            continue
                        gaps.setdefault(mi.name, []).append(f"{name}: {sect[:-1].lower()} {p.name} ({typ})")
    n = 0
    for m in sorted(gaps):
        print(f"{m}:")
        for g in gaps[m]:
            print("   ", g); n += 1
    print("total", n, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
