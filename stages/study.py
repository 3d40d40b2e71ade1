"""Parameter sweeps and Monte Carlo over the stage's closed loop.

The case designs are :mod:`bondgraph.batch`'s (:func:`~bondgraph.batch.grid`,
:func:`~bondgraph.batch.monte_carlo`); a varied name is either a field of
:class:`~stages.params.StageParams` (``"R"``, ``"b_pos"``, ``"m"`` ...) or a numeric field of
the controller (any frozen-dataclass controller of :mod:`stages.control`: ``"kp"``, ``"kd"`` of
a :class:`~stages.control.PDController`, ``"ki"`` of a PID ...). Each case is one
:func:`~stages.sim.run_closed_loop` (compiled plant by default), run here or on any
``concurrent.futures.Executor`` (a process pool, a dask ``Client.get_executor()``), with a
progress bar; the results are arrays with named axes.

Examples
--------
>>> from bondgraph.batch import grid
>>> from stages import build_stage
>>> from stages.control import PDController
>>> study = closed_loop_study(build_stage(), grid({"kp": [5e4, 1e5]}), 1e-3, 0.2,
...                           PDController.stiff(), progress=False)
>>> err = study.metric("max_abs_error").data          # the step itself: 1 mm at t = 0
>>> [round(float(e) * 1e3, 3) for e in err]
[1.0, 1.0]
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from bondgraph.batch import Cases, NamedArray

from .control import Controller
from .errors import StageParameterError
from .model import StageModel
from .params import StageParams
from .sim import ClosedLoopResult, run_closed_loop

__all__ = ["SIGNALS", "METRICS", "ClosedLoopStudy", "closed_loop_study"]

SIGNALS = ("position", "reference", "voltage", "current", "velocity", "applied",
           "contact_force")
METRICS = ("max_abs_error", "rms_error", "max_abs_voltage", "final_error")


def _controller_fields(controller: Any) -> tuple[str, ...]:
    """The numeric fields of a dataclass controller (the ones a design may vary)."""
    if not dataclasses.is_dataclass(controller):
        return ()
    return tuple(f.name for f in dataclasses.fields(controller)
                 if f.init and isinstance(getattr(controller, f.name), (int, float))
                 and not isinstance(getattr(controller, f.name), bool))


@dataclass(frozen=True)
class ClosedLoopStudy:
    """Results of a closed-loop study.

    Attributes
    ----------
    cases : Cases
        The design.
    trajectories : NamedArray
        Axes ``(*cases.dims, "signal", "time")``; signals :data:`SIGNALS` [m, m, V, A, m/s].
    metrics : NamedArray
        Axes ``(*cases.dims, "metric")``; metrics :data:`METRICS` [m, m, V, m].
    """

    cases: Cases
    trajectories: NamedArray
    metrics: NamedArray

    def metric(self, name: str) -> NamedArray:
        """One metric over the case axes, e.g. ``study.metric("max_abs_error")``."""
        return self.metrics.sel({"metric": name})

    def signal(self, name: str) -> NamedArray:
        """One signal over the case axes and time, e.g. ``study.signal("position")``."""
        return self.trajectories.sel({"signal": name})


def _split(case: dict[str, float], params: StageParams, controller: Controller
           ) -> tuple[StageParams, Controller]:
    fields = _controller_fields(controller)
    ctl: dict[str, Any] = {k: v for k, v in case.items() if k in fields}
    plant = {k: v for k, v in case.items() if k not in fields}
    for k in ctl:
        if isinstance(getattr(controller, k), int):   # delay_samples, counts
            ctl[k] = int(round(ctl[k]))
    p = params.with_values(plant, name=f"{params.name}+study") if plant else params
    return p, dataclasses.replace(controller, **ctl) if ctl else controller  # type: ignore


def _run_case(model: StageModel, case: dict[str, float], params: StageParams,
              controller: Controller, reference: Any, duration: float,
              kw: dict[str, Any]) -> ClosedLoopResult:
    p, c = _split(case, params, controller)
    return run_closed_loop(model, reference, duration, c, params=p, **kw)


def _metrics(r: ClosedLoopResult) -> list[float]:
    err = r.reference - r.position
    return [float(np.max(np.abs(err))), float(np.sqrt(np.mean(err**2))),
            float(np.max(np.abs(r.voltage))), float(err[-1])]


def closed_loop_study(model: StageModel, cases: Cases, reference: Any, duration: float,
                      controller: Controller, *, params: StageParams | None = None,
                      executor: Executor | None = None, workers: int | None = None,
                      progress: bool = True, **run_kw: Any) -> ClosedLoopStudy:
    """Run :func:`~stages.sim.run_closed_loop` for every case of a design.

    Parameters
    ----------
    model : StageModel
        The stage (its friction realisation and obstruction structure).
    cases : Cases
        From :func:`bondgraph.batch.grid` or :func:`bondgraph.batch.monte_carlo`, over
        parameter fields and controller fields.
    reference : float, callable or array
        Reference position [m] (a module-level function or an array when a process pool runs).
    duration : float
        Length of each run [s].
    controller : Controller
        The base controller (a frozen dataclass); varied controller fields replace its values.
    params : StageParams, optional
        The base parameter set; default the model's.
    executor : concurrent.futures.Executor, optional
        Where to run the cases; ``workers=n`` makes a local process pool; default: here.
    progress : bool
        Show a progress bar.
    **run_kw
        Passed to :func:`~stages.sim.run_closed_loop` (``substeps``, ``obstruction``, ``load``,
        ``faults`` ...).

    Returns
    -------
    ClosedLoopStudy
    """
    base = params if params is not None else model.params
    n = cases.size
    if n:
        try:  # check the varied names once, before any run
            _split(cases.case(0), base, controller)
        except StageParameterError as exc:
            raise StageParameterError(f"closed_loop_study: {exc} (or a controller field: "
                                      f"{', '.join(_controller_fields(controller))})") from None
    results: list[ClosedLoopResult | None] = [None] * n
    own = None
    if executor is None and workers:
        executor = own = ProcessPoolExecutor(max_workers=workers)
    try:
        bar = tqdm(total=n, desc="closed-loop study", disable=not progress)
        if executor is None:
            for i in range(n):
                results[i] = _run_case(model, cases.case(i), base, controller, reference,
                                       duration, run_kw)
                bar.update()
        else:
            # the causal graph holds the elements' law callables, which need not pickle; the
            # equations are all a worker needs
            portable = dataclasses.replace(
                model, system=dataclasses.replace(model.system, causality=None))
            futs = {executor.submit(_run_case, portable, cases.case(i), base, controller,
                                    reference, duration, run_kw): i for i in range(n)}
            for f in as_completed(futs):
                results[futs[f]] = f.result()
                bar.update()
        bar.close()
    finally:
        if own is not None:
            own.shutdown()
    done = [r for r in results if r is not None]
    t = done[0].t
    traj = np.stack([np.stack([getattr(r, s) for s in SIGNALS]) for r in done])
    mets = np.array([_metrics(r) for r in done])
    coords = dict(cases.coords)
    trajectories = NamedArray(
        (*cases.dims, "signal", "time"),
        {**coords, "signal": np.array(SIGNALS), "time": t},
        traj.reshape(*cases.shape, len(SIGNALS), t.size))
    metrics = NamedArray((*cases.dims, "metric"), {**coords, "metric": np.array(METRICS)},
                         mets.reshape(*cases.shape, len(METRICS)))
    return ClosedLoopStudy(cases, trajectories, metrics)
