"""Batches of simulated runs over forked worker processes, with one progress bar.

The benchmark and the classifier's training run dozens of independent numpy batches; on a
two-core machine two processes halve the wall time. :func:`fork_map` forks the workers *after*
the caller has compiled the plant (``fork`` copies the loaded module, so no worker compiles
again), deals the jobs round-robin, and returns the results in job order (deterministic
whatever the scheduling). Each job gets a ``progress(k)`` callback (``k`` run-ticks done) that
feeds one :mod:`tqdm` bar in the parent.

Examples
--------
>>> fork_map(lambda j, progress: j * j, [1, 2, 3], workers=2, show=False)
[1, 4, 9]
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import sys
from typing import Any, Callable, Sequence

from ..errors import StageError

__all__ = ["fork_map", "WorkerError"]


class WorkerError(StageError, RuntimeError):
    """A worker process failed (its exception, by name and message) or died."""


def _run(w: int, workers: int, fn: Callable[..., Any], jobs: Sequence[Any], out_q: Any,
         ticks: Any) -> None:
    def progress(k: int) -> None:
        with ticks.get_lock():
            ticks.value += k
    try:
        for i in range(w, len(jobs), workers):
            out_q.put(("ok", i, fn(jobs[i], progress)))
        out_q.put(("done", w, None))
    except BaseException as exc:                  # report, so that the parent does not hang
        out_q.put(("error", w, f"{type(exc).__name__}: {exc}"))


def fork_map(fn: Callable[[Any, Callable[[int], None]], Any], jobs: Sequence[Any], *,
             workers: int = 2, total: float | None = None, desc: str = "batches",
             show: bool = True) -> list[Any]:
    """``[fn(job, progress) for job in jobs]``, computed by ``workers`` forked processes.

    Parameters
    ----------
    fn : callable
        ``fn(job, progress)``; ``progress(k)`` reports ``k`` more run-ticks [-] done. Its result
        must be picklable (it comes back through a queue).
    jobs : sequence
        The jobs (any objects: the workers inherit them, nothing is pickled on the way in).
    workers : int
        Processes (1: in this process, no fork).
    total : float, optional
        Run-ticks of all jobs, for the bar (``None``: the bar counts jobs).
    desc : str
        The bar's label.
    show : bool
        Whether to show the bar (on standard error).

    Raises
    ------
    WorkerError
        A job raised (the message names the worker and the exception) or a worker died.
    """
    from tqdm import tqdm
    if workers < 1:
        raise WorkerError(f"fork_map: workers must be >= 1, got {workers}")
    bar = tqdm(total=total if total is not None else len(jobs), desc=desc, file=sys.stderr,
               disable=not show, unit="run-tick" if total is not None else "job",
               unit_scale=total is not None, smoothing=0.05)
    out: dict[int, Any] = {}
    try:
        if workers == 1 or len(jobs) <= 1:
            def step(k: int) -> None:
                if total is not None:
                    bar.update(k)
            for i, j in enumerate(jobs):
                out[i] = fn(j, step)
                if total is None:
                    bar.update(1)
            return [out[i] for i in range(len(jobs))]
        ctx = mp.get_context("fork")
        out_q = ctx.Queue()
        ticks = ctx.Value("d", 0.0)
        procs = [ctx.Process(target=_run, args=(w, workers, fn, jobs, out_q, ticks),
                             daemon=True) for w in range(min(workers, len(jobs)))]
        for p in procs:
            p.start()
        done = 0
        try:
            while done < len(procs):
                try:
                    kind, i, payload = out_q.get(timeout=1.0)
                except queue.Empty:
                    if not any(p.is_alive() for p in procs) and out_q.empty():
                        raise WorkerError("fork_map: a worker died without a report") from None
                    kind = ""
                if kind == "error":
                    raise WorkerError(f"fork_map: worker {i}: {payload}")
                if kind == "ok":
                    out[i] = payload
                elif kind == "done":
                    done += 1
                bar.n = int(ticks.value) if total is not None else len(out)
                bar.refresh()
        finally:
            for p in procs:
                if p.is_alive():
                    p.terminate()
                p.join()
        return [out[i] for i in range(len(jobs))]
    finally:
        bar.close()
