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
