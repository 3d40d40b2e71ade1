"""Doctest set-up for the docstring examples in bondgraph/ and stages/.

Each docstring example runs in its own temporary directory, so an example that writes a file
(a figure, a CSV, generated C) leaves nothing in the working tree.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _pytest.doctest import DoctestItem


@pytest.fixture(autouse=True)
def _doctest_in_tmp_path(request: pytest.FixtureRequest, tmp_path: Path,
                         monkeypatch: pytest.MonkeyPatch) -> None:
    if isinstance(request.node, DoctestItem):
        monkeypatch.chdir(tmp_path)


# docstring examples that compile C: they run wherever the 'codegen' extra and a C compiler are
# installed (``make test``); the base-only suite (``make test-base``) skips them with the reason
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    doctests = [it for it in items if isinstance(it, DoctestItem)
                and it.name.split(".")[0:2] == ["bondgraph", "stickslip_c"]]
    if not doctests:
        return
    from bondgraph.codegen import compiler_available
    if compiler_available():
        return
    skip = pytest.mark.skip(reason="compiles C: needs the 'codegen' extra (cffi) and a compiler")
    for it in doctests:
        it.add_marker(skip)
