"""The forked batch runner of the benchmark and the training: results in job order whatever
the scheduling, the progress of every worker reaches the parent, a failing job is named."""

from __future__ import annotations

import os
from typing import Callable

import pytest

from stages.supervisor.parallel import WorkerError, fork_map


def _job(j: int, progress: Callable[[int], None]) -> tuple[int, int]:
    progress(10)
    return j * j, os.getpid()


def test_results_come_back_in_job_order_from_two_processes() -> None:
    out = fork_map(_job, list(range(7)), workers=2, total=70.0, show=False)
    assert [r for r, _ in out] == [j * j for j in range(7)]
    pids = {p for _, p in out}
    assert len(pids) == 2 and os.getpid() not in pids      # really two forked workers


def test_one_worker_runs_in_this_process() -> None:
    out = fork_map(_job, [3, 4], workers=1, show=False)
    assert out == [(9, os.getpid()), (16, os.getpid())]


def _bad(j: int, progress: Callable[[int], None]) -> int:
    if j == 2:
        raise ValueError("job two is broken")
    return j


def test_a_failing_job_names_its_exception() -> None:
    with pytest.raises(WorkerError, match="ValueError: job two is broken"):
        fork_map(_bad, [0, 1, 2, 3], workers=2, show=False)
    with pytest.raises(WorkerError, match="workers must be >= 1"):
        fork_map(_bad, [0], workers=0, show=False)
