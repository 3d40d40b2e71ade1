"""Sphinx configuration of the bondgraph-twin documentation (``make docs``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

from bondgraph import __version__  # noqa: E402

project = "bondgraph-twin"
author = "the bondgraph-twin authors"
copyright = "2026, the bondgraph-twin authors"
version = release = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "API_SUMMARY_FOR_DEVELOPERS.md", "gallery/README.rst",
                    "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.md5", "auto_examples/*.codeobj.json"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

templates_path = ["_templates"]
autosummary_generate = True
# each object is documented once, on the page of the module that defines it (a package's
# __all__ re-exports are not repeated)
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_typehints = "none"          # numpydoc shows the documented types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

sphinx_gallery_conf = {
    "examples_dirs": ["gallery"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "capture_repr": (),
    "matplotlib_animations": False,
    "download_all_examples": False,
    "show_memory": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "alabaster"
html_title = f"bondgraph-twin {__version__}"
html_static_path: list[str] = []
html_theme_options = {"description": "Acausal bond graphs, units checked, and a linear-stage "
                                     "digital twin", "fixed_sidebar": True}


#: pages other parts of the project add; listed in the index's toctree when they exist
OPTIONAL_PAGES = ("anomaly", "runtime")


def _optional_pages(app: object, docname: str, source: list[str]) -> None:
    """Put the optional pages that exist where index.md says ``optional-pages``."""
    if docname == "index":
        here = Path(__file__).resolve().parent
        pages = "\n".join(p for p in OPTIONAL_PAGES if (here / f"{p}.md").exists())
        source[0] = source[0].replace("<!-- optional-pages -->", pages)


def _reread_index(app: object, env: object, added: set[str], changed: set[str],
                  removed: set[str]) -> list[str]:
    """The index depends on which optional pages exist: read it on every (incremental) build."""
    return ["index"]


def setup(app: object) -> None:
    app.connect("source-read", _optional_pages)  # type: ignore[attr-defined]
    app.connect("env-get-outdated", _reread_index)  # type: ignore[attr-defined]
