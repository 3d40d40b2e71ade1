"""Run a study: every case of a :class:`~bondgraph.batch.design.Cases` design, in this process
(vectorised or case by case), on a local process pool, or on any ``concurrent.futures.Executor``
(a ``dask.distributed`` client's ``get_executor()``, an MPI pool ...). We write no scheduler: the
cases are cut into chunks, each chunk is one submitted task, results are put back in order.
"""

from __future__ import annotations

import math
import pickle
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np
from tqdm.auto import tqdm

from ..signals import Constant, as_signal
from ..simulate import Status
from .design import Cases
from .errors import SweepError
from .kernels import (VECTORISABLE, Adaptive, ChunkResult, FixedStep, Plan, run_chunk,
                      run_chunk_bytes)
from .labeled import NamedArray

if TYPE_CHECKING:  # pragma: no cover
    from ..odesystem import ODESystem

__all__ = ["sweep", "SweepResult"]


@dataclass(frozen=True)
class SweepResult:
    """Trajectories of every case, on named axes.

    Attributes
    ----------
    data : NamedArray
        Axes ``(*cases.dims, "signal", "time")``; failed cases hold NaN.
    cases : Cases
        The design that was run.
    ok : ndarray of bool, shape ``cases.shape``
        Whether each case succeeded [-].
    status : Status
        ``SUCCESS`` when every case succeeded; ``message`` then lists the first failures.
    failures : tuple of (int, str)
        Flat case index and reason of each failed case.
    """

    data: NamedArray
    cases: Cases
    ok: np.ndarray
    status: Status
    message: str
    failures: tuple[tuple[int, str], ...]

    @property
    def t(self) -> np.ndarray:
        """Time [s] of the recorded samples."""
        return self.data.coords["time"]

    @property
    def signals(self) -> tuple[str, ...]:
        return tuple(self.data.coords["signal"].tolist())

    def __getitem__(self, name: str) -> NamedArray:
        """One signal: axes ``(*cases.dims, "time")``."""
        if name not in self.signals:
            raise KeyError(f"no signal {name!r} in the sweep; recorded: {', '.join(self.signals)}")
        return self.data.sel(signal=name)

    def final(self, name: str) -> NamedArray:
        """The value of ``name`` at the last recorded time, on the case axes."""
        return self[name].isel(time=-1)


def _resolve(system: "ODESystem", name: str) -> tuple[str, int]:
    if name in system.parameter_names:
        return "p", system.parameter_names.index(name)
    if name in system.state_names:
        return "x", system.state_names.index(name)
    if name in system.input_names:
        return "u", system.input_names.index(name)
    import difflib
    known = system.parameter_names + system.state_names + system.input_names
    close = difflib.get_close_matches(name, known, n=3)
    raise SweepError(f"system {system.name!r} has no parameter, state or input {name!r}" + (
        f"; did you mean {', '.join(map(repr, close))}?" if close else
        f"; parameters: {', '.join(system.parameter_names)}; states: "
        f"{', '.join(system.state_names)}; inputs: {', '.join(system.input_names) or '-'}"))


def _signal_rows(system: "ODESystem", signals: Sequence[str] | None
                 ) -> tuple[tuple[str, ...], tuple[tuple[str, int], ...]]:
    names = tuple(signals) if signals is not None else system.state_names + system.output_names
    rows = []
    for n in names:
        if n in system.state_names:
            rows.append(("x", system.state_names.index(n)))
        elif n in system.output_names:
            rows.append(("y", system.output_names.index(n)))
        elif n in system.input_names:
            rows.append(("u", system.input_names.index(n)))
        else:
            raise SweepError(f"cannot record {n!r}: it is no state, output or input of "
                             f"{system.name!r}; known: "
                             f"{', '.join(system.state_names + system.output_names)}")
    if not rows:
        raise SweepError("signals is empty: name at least one state, output or input to record")
    return names, tuple(rows)


def _time_grid(ig: FixedStep | Adaptive, t0: float, t1: float, t_eval: Any
               ) -> tuple[np.ndarray, np.ndarray | None, int]:
    if isinstance(ig, Adaptive):
        te = np.linspace(t0, t1, 501) if t_eval is None else np.asarray(t_eval, float).reshape(-1)
        if te.size == 0 or te[0] < t0 or te[-1] > t1 or np.any(np.diff(te) <= 0):
            raise SweepError(f"t_eval must increase strictly within t_span ({t0}, {t1})")
        return te, None, 0
    ratio = (t1 - t0) / ig.dt
    n_steps = int(round(ratio))
    if n_steps < 1 or abs(ratio - n_steps) > 1e-9 * max(1.0, ratio):
        raise SweepError(f"t_span ({t0}, {t1}) is not a whole number of steps dt={ig.dt}; "
                         f"choose t1 = t0 + k * dt (e.g. {t0 + max(n_steps, 1) * ig.dt})")
    if t_eval is None:
        stride = max(1, math.ceil(n_steps / 500))
        steps = np.unique(np.append(np.arange(0, n_steps + 1, stride), n_steps))
    else:
        te = np.asarray(t_eval, float).reshape(-1)
        k = np.rint((te - t0) / ig.dt)
        off = np.abs(t0 + k * ig.dt - te) > 1e-9 * max(abs(t0), abs(t1), ig.dt)
        if te.size == 0 or np.any(off) or np.any(k < 0) or np.any(k > n_steps) \
                or np.any(np.diff(k) <= 0):
            bad = te[np.flatnonzero(off)[0]] if np.any(off) else None
            raise SweepError("with FixedStep, t_eval must increase strictly and lie on the step "
                             f"grid t0 + k*dt (dt={ig.dt}) within t_span" +
                             (f"; t={bad} does not" if bad is not None else ""))
        steps = k.astype(np.int64)
    return t0 + steps * ig.dt, steps, n_steps


def _plan(system: "ODESystem", cases: Cases, t_span: Any, inputs: Mapping[Any, Any] | None,
          params: Mapping[Any, float] | None, x0: Any, t_eval: Any, ig: FixedStep | Adaptive,
          vectorise: bool | None, rows: tuple[tuple[str, int], ...]) -> Plan:
    t0, t1 = float(t_span[0]), float(t_span[-1])
    if not t1 > t0:
        raise SweepError(f"t_span must increase, got ({t0}, {t1})")
    if not isinstance(ig, (FixedStep, Adaptive)):
        raise SweepError(f"integrator must be FixedStep(dt) or Adaptive(), got {ig!r}")
    can = isinstance(ig, FixedStep) and ig.method in VECTORISABLE
    if vectorise is None:
        vectorise = can
    elif vectorise and not can:
        raise SweepError(f"vectorise=True needs FixedStep(dt, method=Method.RK4 or EULER), got "
                         f"{ig!r}; pass vectorise=False to integrate case by case")
    varied = tuple((n, *_resolve(system, n)) for n in cases.names)
    varied_inputs = {j for _, kind, j in varied if kind == "u"}
    given = {system.input_index(k): v for k, v in (inputs or {}).items()}
    sigs = []
    for j, u in enumerate(system.inputs):
        if j in given:
            sigs.append(as_signal(given[j], u.name))
        elif j in varied_inputs:
            sigs.append(Constant(0.0))
        else:
            raise SweepError(f"system {system.name!r}: no value for input {u.name!r}; pass "
                             "inputs={name: number | function of t | Sampled} or vary it")
    te, steps, n_steps = _time_grid(ig, t0, t1, t_eval)
    return Plan(t0, t1, ig, bool(vectorise), te, steps, n_steps, rows, tuple(sigs),
                system.parameter_vector(params), system.state_vector(x0), varied)


def _chunks(n: int, chunk_size: int | None, parallel: bool, workers: int) -> list[range]:
    if chunk_size is None:
        chunk_size = n if not parallel else max(1, math.ceil(n / (4 * workers)))
    if isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1:
        raise SweepError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    return [range(a, min(a + int(chunk_size), n)) for a in range(0, n, int(chunk_size))]


def sweep(system: "ODESystem", cases: Cases, t_span: tuple[float, float] | Sequence[float], *,
          inputs: Mapping[Any, Any] | None = None, params: Mapping[Any, float] | None = None,
          x0: Any = None, t_eval: Any = None,
          integrator: FixedStep | Adaptive = Adaptive(), vectorise: bool | None = None,
          executor: Executor | None = None, workers: int | None = None,
          chunk_size: int | None = None, signals: Sequence[str] | None = None,
          progress: bool = True) -> SweepResult:
    """Simulate every case of a grid or Monte Carlo design.

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    cases : Cases
        From :func:`grid` or :func:`monte_carlo`; names may be parameters, states (their initial
        value) or inputs (a constant value, overriding ``inputs``).
    t_span : (float, float)
        Start and end time [s].
    inputs : mapping, optional
        Input name -> number, function of time or ``Sampled``, common to all cases. To run on
        worker processes these must pickle (module-level functions, not lambdas).
    params, x0 : optional
        Baseline parameter overrides and initial state for what the design does not vary.
    t_eval : array_like, optional
        Recorded instants [s]; default 501 points (adaptive) or at most ~500 grid points
        (fixed step; then ``t_eval`` must lie on the grid ``t0 + k*dt``).
    integrator : FixedStep or Adaptive
        ``Adaptive()`` (solve_ivp via :func:`~bondgraph.simulate.simulate`, the default) or
        ``FixedStep(dt, method, substeps)`` (as :class:`~bondgraph.stepper.Stepper`).
    vectorise : bool, optional
        Integrate each chunk's cases at once on numpy arrays (fixed-step RK4/Euler only).
        Default: whenever the integrator allows it.
    executor : concurrent.futures.Executor, optional
        Where chunks run, e.g. ``ProcessPoolExecutor()`` or ``dask_client.get_executor()``.
        It is used, not shut down. Default: this process.
    workers : int, optional
        Instead of ``executor``: run on a local ``ProcessPoolExecutor`` of this many processes,
        created for this call.
    chunk_size : int, optional
        Cases per submitted task; default all cases in this process, else about four tasks
        per worker.
    signals : sequence of str, optional
        States, outputs, inputs or component variables (``"R1.i"``, see
        :meth:`ODESystem.variable`) to record; default all states and outputs.
    progress : bool
        Show a progress bar (tqdm) counting cases.

    Returns
    -------
    SweepResult
        ``data`` on axes ``(*cases.dims, "signal", "time")``.

    Examples
    --------
    RC charging for 5 ms with R C = 1 and 2 ms: ``1 - exp(-5) = 0.9933``, ``1 - exp(-2.5) =
    0.9179``:

    >>> from bondgraph.batch import FixedStep, grid, sweep
    >>> from bondgraph.library import rc_circuit
    >>> rc = rc_circuit(C=1e-6).compile()
    >>> cases = grid({"R.R": [1e3, 2e3]})
    >>> res = sweep(rc, cases, (0, 5e-3), inputs={"V": 1.0},
    ...             integrator=FixedStep(1e-5), progress=False)
    >>> res.final("vC.v").data.round(4)
    array([0.9933, 0.9179])
    """
    if not isinstance(cases, Cases):
        raise SweepError(f"cases must come from grid() or monte_carlo(), got {type(cases).__name__}")
    if executor is not None and workers is not None:
        raise SweepError("give either executor= or workers=, not both")
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 1):
        raise SweepError(f"workers must be a positive integer, got {workers!r}")
    if signals is not None:  # component variables ("R1.i") are recorded as extra outputs
        plain = set(system.state_names + system.output_names + system.input_names)
        extra = [s for s in signals if s not in plain and s in system.variable_names]
        system = system.with_variable_outputs(extra) if extra else system
    names, rows = _signal_rows(system, signals)
    plan = _plan(system, cases, t_span, inputs, params, x0, t_eval, integrator, vectorise, rows)
    n = cases.size
    parallel = executor is not None or workers is not None
    est = workers or getattr(executor, "_max_workers", None) or 4
    chunks = _chunks(n, chunk_size, parallel, int(est))
    data = np.empty((n, len(rows), plan.t_eval.size))
    ok = np.zeros(n, dtype=bool)
    failures: list[tuple[int, str]] = []

    def take(res: ChunkResult) -> None:
        m = res.ok.size
        data[res.start:res.start + m] = res.data
        ok[res.start:res.start + m] = res.ok
        failures.extend(res.messages)

    with tqdm(total=n, desc=f"sweep {system.name}", unit="case", disable=not progress,
              leave=False) as bar:
        if not parallel:
            for c in chunks:
                take(run_chunk(system, plan, _slice(cases, c), c.start, bar.update))
        elif workers is not None:
            with ProcessPoolExecutor(max_workers=int(workers)) as pool:
                _submit_all(pool, system, plan, cases, chunks, take, bar)
        else:
            assert executor is not None
            _submit_all(executor, system, plan, cases, chunks, take, bar)
        bar.n = n
        bar.refresh()
    failures.sort()
    status = Status.SUCCESS if not failures else Status.FAILED
    msg = "" if not failures else (f"{len(failures)} of {n} case(s) failed; first: case "
                                   f"{failures[0][0]} {cases.case(failures[0][0])}: "
                                   f"{failures[0][1]}")
    dims = (*cases.dims, "signal", "time")
    coords = {**cases.coords, "signal": np.array(names), "time": plan.t_eval}
    arr = NamedArray(dims, coords, data.reshape(*cases.shape, len(rows), plan.t_eval.size))
    return SweepResult(arr, cases, ok.reshape(cases.shape), status, msg, tuple(failures))


def _slice(cases: Cases, r: range) -> dict[str, np.ndarray]:
    return {k: v[r.start:r.stop] for k, v in cases.values.items()} or {"": np.zeros(len(r))}


def _submit_all(ex: Executor, system: "ODESystem", plan: Plan, cases: Cases,
                chunks: list[range], take: Any, bar: Any) -> None:
    # the causal graph and the lambdify cache stay here: workers need only the equations
    light = replace(system, causality=None, bond_values=())
    try:
        blob = pickle.dumps(light)
        pickle.dumps(plan)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise SweepError("the sweep cannot be sent to worker processes: "
                         f"{type(exc).__name__}: {exc}. Input functions must be module-level "
                         "(not lambdas or closures), or use a Sampled signal") from None
    futures: dict[Future[ChunkResult], range] = {
        ex.submit(run_chunk_bytes, blob, plan, _slice(cases, c), c.start): c for c in chunks}
    try:
        for fut in as_completed(futures):
            take(fut.result())
            bar.update(len(futures[fut]))
    finally:  # on an error or an interrupt, do not leave queued chunks running
        for fut in futures:
            fut.cancel()
