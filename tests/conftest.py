"""Shared test fixtures: the Modelica Standard Library reference results."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

#: Copied verbatim into the repository (source, commit and licence in its README.md), so every
#: clone runs the reference tests.
MSL_DIR = Path(__file__).resolve().parent / "data" / "msl-reference"


def load_msl(case: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Time and signals of one reference case (e.g. ``"Mechanics.Rotational.Examples.First"``).

    The CSV repeats a row at event instants (left and right limits); only the first row of each
    time stamp is kept, so the time axis is strictly increasing. The signals listed in the case's
    ``comparisonSignals.txt`` are returned by name.
    """
    folder = MSL_DIR / case
    names = [s.strip() for s in (folder / "comparisonSignals.txt").read_text().splitlines()
             if s.strip()]
    (csv_path,) = folder.glob("*.csv")
    with csv_path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = [h.strip().strip('"') for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    t, first = np.unique(data[:, 0], return_index=True)
    data = data[first]
    cols = {h: data[:, j] for j, h in enumerate(header)}
    assert names[0] == "time"
    return t, {n: cols[n] for n in names[1:]}


@pytest.fixture(scope="session")
def msl_reference() -> Callable[[str], tuple[np.ndarray, dict[str, np.ndarray]]]:
    """``msl_reference(case) -> (t, {signal: values})`` (the data ship in ``tests/data``)."""
    return load_msl


# Hypothesis: the same examples on every run and every clone (a fresh CI clone has no example
# database, so random generation made each CI run test different graphs, and one random graph
# sent sympy's cancel into a heuristic-gcd recursion for minutes; see issue 8's note).
# HYPOTHESIS_PROFILE=explore draws new examples, for local bug hunting.
try:
    from hypothesis import settings as _hypothesis_settings
except ImportError:  # the base-only suite: the property tests skip
    pass
else:
    import os as _os

    _hypothesis_settings.register_profile("repeatable", derandomize=True, database=None)
    _hypothesis_settings.register_profile("explore")
    _hypothesis_settings.load_profile(_os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))
