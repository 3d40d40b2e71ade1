"""Simulation with scipy's ``solve_ivp`` and named, plottable results."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from .errors import AlgebraicSolveError, BondGraphError, InputError, ModelError, SimulationError
from .numeric import BoundModel
from .events import Event, EventRecord, StickSlip
from .signals import Constant, Signal, as_signal

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["simulate", "SimulationResult", "Status", "Event", "EventRecord", "StickSlip"]

_SEGMENT_LIMIT = 5000  # above this many input jumps, bound the step instead of restarting


class Status(Enum):
    """Outcome of a simulation."""

    SUCCESS = "success"
    FAILED = "failed"


@dataclass(frozen=True)
class SimulationResult:
    """Trajectories of a simulation, with access by name.

    ``result["inertia.w"]`` returns the trajectory of a state, output or input, and
    ``result["R1.i"]``, ``result["damper.f"]`` that of any component variable or element
    effort/flow (:meth:`ODESystem.variable`), computed from the states and inputs.

    Attributes
    ----------
    t : ndarray, shape (nt,)
        Time [s].
    x : ndarray, shape (n_states, nt)
        States [each state in its own unit, ``system.states``].
    y : ndarray, shape (n_outputs, nt)
        Outputs [each output in its declared unit].
    u : ndarray, shape (n_inputs, nt)
        Inputs as applied [each input in its declared unit].
    status : Status
        Success or failure; ``message`` says why.
    events : tuple of EventRecord
        Located events in time order (the ``events=`` of :func:`simulate`, hard-stop impacts).
    """

    system: "ODESystem"
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    status: Status = Status.SUCCESS
    message: str = ""
    n_rhs: int = 0
    p: np.ndarray | None = None
    events: tuple[EventRecord, ...] = ()

    def __getitem__(self, name: str) -> np.ndarray:
        s = self.system
        if name in s.state_names:
            return self.x[s.state_names.index(name)]
        if name in s.output_names:
            return self.y[s.output_names.index(name)]
        if name in s.input_names:
            return self.u[s.input_names.index(name)]
        try:
            s.variable(name)
        except ModelError as exc:
            raise KeyError(f"no signal {name!r} in the result: {exc}") from None
        params = None if self.p is None else dict(zip(s.parameter_names, self.p.tolist()))
        return s.evaluate([name], self.x, self.u, params)[0]

    @property
    def names(self) -> tuple[str, ...]:
        """States, outputs, inputs and component variables, all readable by name."""
        return self.system.variable_names

    def plot(self, names: Sequence[str] | None = None, ax: Any = None, **kwargs: Any) -> Any:
        """Plot the named signals (default: all states and outputs) against time."""
        import matplotlib.pyplot as plt
        names = list(names) if names is not None else list(
            self.system.state_names + self.system.output_names)
        if ax is None:
            fig, grid = plt.subplots(len(names), 1, sharex=True,
                                     figsize=(7, 1.8 * max(len(names), 1)), squeeze=False)
            axes = list(grid[:, 0])
        else:
            axes = [ax] * len(names)
        for a, n in zip(axes, names):
            a.plot(self.t, self[n], label=n, **kwargs)
            a.set_ylabel(n)
            a.grid(True, alpha=0.3)
        axes[-1].set_xlabel("time [s]")
        return axes


def _signals(system: "ODESystem", inputs: Mapping[Any, Any] | None,
             own: Sequence[str] = ()) -> list[Signal]:
    given = dict(inputs or {})
    sig: list[Signal | None] = [None] * len(system.inputs)
    for k, v in given.items():
        i = system.input_index(k)
        if system.inputs[i].name in own:
            raise InputError(f"system {system.name!r}: input {system.inputs[i].name!r} is the "
                             "contact force of a hard stop, set by simulate itself; do not "
                             "pass it in inputs=")
        sig[i] = as_signal(v, system.inputs[i].name)
    for name in own:
        sig[system.input_names.index(name)] = Constant(0.0)
    missing = [system.inputs[i].name for i, s in enumerate(sig) if s is None]
    if missing:
        raise InputError(f"system {system.name!r}: no value given for input(s) "
                         f"{', '.join(map(repr, missing))}; pass inputs={{name: value}} with a "
                         "number, a function of time or a Sampled signal")
    return sig  # type: ignore[return-value]


def simulate(system: "ODESystem", t_span: tuple[float, float] | Sequence[float], *,
             inputs: Mapping[Any, Any] | None = None, x0: Any = None,
             params: Mapping[Any, float] | None = None, t_eval: Any = None,
             method: str = "LSODA", rtol: float = 1e-8, atol: float = 1e-10,
             max_step: float = np.inf, throw: bool = False,
             events: Sequence[Event] | None = None,
             frictions: Sequence[StickSlip] | None = None) -> SimulationResult:
    """Simulate ``system`` over ``t_span`` with scipy's ``solve_ivp``.

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    t_span : (float, float)
        Start and end time [s].
    inputs : mapping, optional
        Input name (or Input object) -> number, function of time, or :class:`Sampled` array.
        Zero-order-hold samples are honoured exactly: the solver restarts at each jump (or, for
        more than 5000 jumps, its step is bounded by the sample interval), so no jump is skipped.
    x0 : mapping or array, optional
        Initial state; default each state's ``start`` [each state in its own unit].
    params : mapping, optional
        Parameter overrides, without recompiling.
    t_eval : array_like, optional
        Output instants [s], increasing and inside ``t_span``; default 501 points over it.
    method : str
        A ``solve_ivp`` method. The default LSODA switches between non-stiff (Adams) and stiff
        (BDF) formulas by itself, with the analytic sparse Jacobian.
    rtol, atol : float
        Tolerances [-] relative; absolute in each state's unit.
    max_step : float
        Largest step [s].
    throw : bool
        What a solver failure does (the solver gives up, or a state derivative becomes NaN or
        infinite): with ``False`` (the default) the result is returned with
        ``status=Status.FAILED``, the trajectory up to the failure, and a ``message`` naming the
        time and the state that diverged; with ``True`` a :class:`SimulationError` with that
        message is raised instead.
    events : sequence of Event, optional
        Guards whose zero crossings are located (to the solver's precision, by root finding on
        its dense output) and listed in ``result.events``; a terminal one ends the run at its
        crossing (``message`` names it). See :mod:`bondgraph.events`. While guards are
        watched the step is at most 1/500 of the span (a smaller ``max_step`` is kept), so a
        guard that crosses zero and back within a shorter time can be missed. The hard stops of a
        component model (:mod:`bondgraph.components.stops`) are always enforced: their
        impacts, rests and releases are listed too, and their contact forces (the inputs
        ``"<stop>.f"``) are set here, not by the caller.
    frictions : sequence of StickSlip, optional
        Friction inputs switched exactly between sticking and sliding, every transition a
        located event (``"<friction>.stick"``, ``".slip"``, ``".reverse"`` in ``result.events``);
        their inputs are set here. See :class:`bondgraph.events.StickSlip`.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        For an infinite, reversed or empty ``t_span``, a ``t_eval`` outside it, an input function
        that raises (the original exception chained), and any failure with ``throw=True``.
    InputError
        For a missing input, or an input function returning a non-finite value.

    Examples
    --------
    >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
    >>> m = Model("rc")
    >>> src, r = m.add(VoltageSource("src", v=1.0)), m.add(Resistor("R", R=1.0))
    >>> c, gnd = m.add(Capacitor("C", C=1.0)), m.add(Ground("gnd"))
    >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    >>> res = simulate(m.compile(), (0.0, 1.0))
    >>> res.status, round(float(res["C.v"][-1]), 6)   # 1 - exp(-1)
    (<Status.SUCCESS: 'success'>, 0.632121)
    """
    from scipy.integrate import solve_ivp  # imported on use: keeps `import bondgraph` light
    from .events import StopEngine, guard_function
    t0, t1 = _span(t_span)
    model = BoundModel(system, params)
    stops = (StopEngine(system, model, _frictions(frictions)) if system.hard_stops or frictions
             else None)
    sigs = _signals(system, inputs, () if stops is None else stops.own_inputs)
    xs = system.state_vector(x0)
    te = np.linspace(t0, t1, 501) if t_eval is None else _t_eval(t_eval, t0, t1)
    if method in _EXPLICIT and 0 < system.n_states <= 200:
        _warn_if_stiff(system, model, xs, sigs, t0, t1, method)
    user_events = _events(events)
    guards = [guard_function(system, ev, model._plist) for ev in user_events]
    bps = sorted({float(b) for s in sigs for b in s.breakpoints if t0 < b < t1})
    segments = [t0, *bps, t1] if len(bps) <= _SEGMENT_LIMIT else [t0, t1]
    if len(bps) > _SEGMENT_LIMIT:
        max_step = min(max_step, float(np.min(np.diff(bps))))
    n_rhs = 0
    ts: list[np.ndarray] = []
    xsol: list[np.ndarray] = []
    usol: list[np.ndarray] = []
    records: list[EventRecord] = []
    use_jac = method in ("LSODA", "BDF", "Radau")
    reached: list[Any] = [t0, xs]  # the last time and state the solver evaluated
    if stops is not None:
        stops.start(xs, np.array([s(t0) for s in sigs]))
    for a, b in zip(segments[:-1], segments[1:]):
        frozen = [s.value_on(a, b) for s in sigs]

        def u_at(t: float, frozen: list[float | None] = frozen) -> np.ndarray:
            return np.array([f if f is not None else s(t) for f, s in zip(frozen, sigs)])

        def u_full(t: float, x: np.ndarray) -> np.ndarray:
            u = u_at(t)
            return (stops.inputs(x, u) if stops is not None and (stops.resting or stops.frictions)
                    else u)

        def fun(t: float, x: np.ndarray) -> np.ndarray:
            reached[0], reached[1] = t, x
            try:
                u = u_full(t, x)
                dx = model.rhs(x, u)
            except AlgebraicSolveError as exc:  # an implicit block: name the time
                raise AlgebraicSolveError(f"system {system.name!r}: {exc} at t = {t:.9g} s"
                                          ) from None
            except (ArithmeticError, ValueError) as exc:  # math-module overflow, domain error
                raise _Diverged(t, x, None, exc) from exc
            if not math.isfinite(dx.sum()):
                raise _Diverged(t, x, dx)
            return dx

        def jac(t: float, x: np.ndarray) -> np.ndarray:
            return model.jacobian(x, u_at(t))

        last = b == t1
        mask = (te >= a) & ((te <= b) if last else (te < b))
        pts_all = te[mask]
        if system.n_states == 0:
            ts.append(pts_all)
            xsol.append(np.zeros((0, pts_all.size)))
            usol.append(np.array([[s(tk) for tk in pts_all] for s in sigs]).reshape(
                len(sigs), pts_all.size))
            continue
        ta = a
        while True:
            pts = pts_all[pts_all > ts[-1][-1]] if ts and ts[-1].size and ts[-1][-1] >= ta \
                else pts_all[pts_all >= ta]
            ev_fns: list[Any] = []
            for ev, g in zip(user_events, guards):
                def efn(t: float, x: np.ndarray, g: Any = g) -> float:
                    return g(t, x, u_full(t, x))
                efn.terminal, efn.direction = ev.terminal, ev.direction  # type: ignore[attr-defined]
                ev_fns.append(efn)
            stop_ev = stops.events(u_at) if stops is not None else []
            ev_fns += [fn for fn, _, _ in stop_ev]
            kw: dict[str, Any] = dict(method=method, rtol=rtol, atol=atol, max_step=max_step,
                                      t_eval=np.concatenate([pts, [b]])
                                      if pts.size == 0 or pts[-1] < b else pts)
            if use_jac and not (stops is not None and (stops.resting or stops.frictions)):
                kw["jac"] = jac
            if ev_fns:  # a guard may turn back within one long step: watch at a fine pace
                kw["events"] = ev_fns
                kw["max_step"] = min(max_step, (t1 - t0) / _EVENT_PACE)
            try:
                sol = solve_ivp(fun, (ta, b), xs, **kw)
            except _Diverged as d:
                what = (f"the derivative of state {system.state_names[d.index]!r} is "
                        f"{d.dx[d.index]}" if d.exc is None else
                        f"evaluating the right-hand side raised {type(d.exc).__name__}: {d.exc}")
                msg = (f"system {system.name!r}: {method} failed at t={d.t:.9g}: {what} (state "
                       f"{_state_text(system, d.x)}; largest {_largest(system, d.x)}); the "
                       "model diverged, or a parameter or input is out of range")
                # solve_ivp drops what it computed when the right-hand side raises: the output
                # points before the failure are recovered by solving up to the last of them
                # (a state may have left its domain a little before the failing evaluation:
                # a retry that fails again is cut back to the points before that failure)
                if not throw:
                    part = _before_failure(solve_ivp, fun, ta, xs, pts[pts < d.t], kw)
                    if part is not None:
                        ts, xsol = ts + [part[0]], xsol + [part[1]]
                return _failed(system, model, sigs, ts, xsol, d.t, d.x, msg, n_rhs, throw,
                               d.exc, records)
            except BondGraphError:
                raise  # already ours and specific (e.g. an input function's InputError)
            except (ValueError, ZeroDivisionError, OverflowError, ArithmeticError) as exc:
                raise SimulationError(f"system {system.name!r}: the solver failed at t in "
                                      f"[{ta}, {b}]: {type(exc).__name__}: {exc}") from exc
            n_rhs += int(sol.nfev)
            if sol.status < 0:
                tf, xf = float(reached[0]), np.asarray(reached[1], dtype=float)
                msg = (f"system {system.name!r}: {method} failed at t={tf:.9g}: {sol.message}; "
                       f"largest state {_largest(system, xf)}; try a smaller max_step, looser "
                       "tolerances or a stiff method (BDF, Radau)")
                return _failed(system, model, sigs, ts + [sol.t], xsol + [sol.y], tf, xf, msg,
                               n_rhs, throw, None, records)
            st = np.asarray(sol.t, dtype=float).reshape(-1)
            sy = np.asarray(sol.y, dtype=float).reshape(system.n_states, st.size)
            keep = np.isin(st, pts)
            tk_, xk_ = (st, sy) if keep.all() else (st[keep], sy[:, keep])
            ts.append(tk_)
            xsol.append(xk_)
            usol.append(_inputs_at(tk_, xk_, frozen, sigs, u_full,
                                   bool(stops is not None and (stops.resting or stops.frictions))))
            hit = _first_terminal(sol, [e.terminal for e in user_events] + [True] * len(stop_ev))
            for j, ev in enumerate(user_events):
                for tk, yk in zip(sol.t_events[j], sol.y_events[j]):
                    if hit is None or tk <= hit[1]:
                        records.append(EventRecord(ev.name, float(tk), yk.copy(), yk.copy()))
            if hit is None:
                xs = sol.y[:, -1].copy()
                break
            j, t_hit, x_hit = hit
            if j < len(user_events):  # a terminal user event ends the run there
                ts.append(np.array([t_hit]))
                xsol.append(x_hit.reshape(-1, 1))
                usol.append(u_full(t_hit, x_hit).reshape(-1, 1))
                records.sort(key=lambda r: r.t)
                return _result(system, model, sigs, np.concatenate(ts),
                               np.concatenate(xsol, axis=1), Status.SUCCESS,
                               f"terminated by event {user_events[j].name!r} at t={t_hit:.9g}",
                               n_rhs, np.concatenate(usol, axis=1), tuple(records))
            assert stops is not None
            _, i, kind = stop_ev[j - len(user_events)]
            if stops.count >= _MAX_STOP_EVENTS:
                raise SimulationError(
                    f"system {system.name!r}: more than {_MAX_STOP_EVENTS} hard-stop events "
                    f"by t={t_hit:.9g} ({stops._name(i)!r} chatters); raise a stop's v_rest "
                    "so that slow rebounds come to rest")
            x_new, label = stops.act(i, kind, t_hit, x_hit, u_at(t_hit))
            records.append(EventRecord(label, float(t_hit), x_hit.copy(), x_new.copy()))
            xs, ta = x_new, t_hit
    return _result(system, model, sigs, np.concatenate(ts), np.concatenate(xsol, axis=1),
                   Status.SUCCESS, "", n_rhs, np.concatenate(usol, axis=1), tuple(records))


_MAX_STOP_EVENTS = 10000
_EVENT_PACE = 500  # while guards are watched the step is at most 1/500 of the span


def _events(events: Sequence[Event] | None) -> tuple[Event, ...]:
    evs = tuple(events or ())
    for e in evs:
        if not isinstance(e, Event):
            raise ModelError(f"events= takes bondgraph.events.Event objects, got {e!r}")
    names = [e.name for e in evs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ModelError(f"two events are named {dup[0]!r}; give each a distinct name")
    return evs


def _frictions(frictions: Sequence[StickSlip] | None) -> tuple[StickSlip, ...]:
    out = tuple(frictions or ())
    for f in out:
        if not isinstance(f, StickSlip):
            raise ModelError(f"frictions= takes bondgraph.events.StickSlip objects, got {f!r}")
    return out


def _inputs_at(t: np.ndarray, x: np.ndarray, frozen: list[float | None], sigs: list[Signal],
               u_full: Any, stateful: bool) -> np.ndarray:
    """The inputs at the output times ``t`` (states ``x``), ``(n_inputs, len(t))``: a held
    input is broadcast, a time function evaluated per point (a large model's run spent more
    time building one small array per output point than in its right-hand side)."""
    if stateful:  # a resting stop or friction overrides inputs from the state
        return np.array([u_full(tk, xk) for tk, xk in zip(t, x.T)]).T.reshape(len(sigs),
                                                                              t.size)
    out = np.empty((len(sigs), t.size))
    for j, (f, s) in enumerate(zip(frozen, sigs)):
        out[j] = f if f is not None else [s(tk) for tk in t]
    return out


def _first_terminal(sol: Any, terminal: Sequence[bool]) -> tuple[int, float, np.ndarray] | None:
    """The terminal event that ended a ``solve_ivp`` run: (index, time, state)."""
    if sol.status != 1:
        return None
    best: tuple[int, float, np.ndarray] | None = None
    for j, (tk, yk) in enumerate(zip(sol.t_events, sol.y_events)):
        if terminal[j] and len(tk) and (best is None or tk[0] < best[1]):
            best = (j, float(tk[0]), np.array(yk[0], dtype=float))
    return best


_EXPLICIT = ("RK45", "RK23", "DOP853")
_STIFF_STEPS = 1e6  # explicit steps the stability limit would force before we warn


def _warn_if_stiff(system: "ODESystem", model: BoundModel, x: np.ndarray, sigs: list[Signal],
                   t0: float, t1: float, method: str) -> None:
    """Warn when an explicit method would need more than 1e6 steps for stability alone: the
    fastest eigenvalue at the start (e.g. a friction regularised with a small ``v_reg``, whose
    slope at rest is ``F_s / v_reg``) bounds its step to about ``3 / |lambda|``."""
    import warnings
    try:
        u = np.array([s(t0) for s in sigs])
        lam = float(np.max(np.abs(np.linalg.eigvals(model.jacobian(x, u)))))
    except (ArithmeticError, ValueError, np.linalg.LinAlgError):
        return
    steps = lam * (t1 - t0) / 3.0
    if math.isfinite(steps) and steps > _STIFF_STEPS:
        warnings.warn(f"system {system.name!r} is stiff at the start (fastest rate |lambda| = "
                      f"{lam:.3g} 1/s): {method} needs about {steps:.2g} steps for stability; "
                      "use method='LSODA', 'BDF' or 'Radau' (or a larger regularisation such "
                      "as v_reg / power_reg)", RuntimeWarning, stacklevel=3)


class _Diverged(Exception):
    """Raised inside the right-hand side when a derivative is not finite (caught below)."""

    def __init__(self, t: float, x: np.ndarray, dx: np.ndarray | None,
                 exc: Exception | None = None) -> None:
        super().__init__(t)
        self.t, self.x, self.exc = float(t), np.array(x, dtype=float), exc
        self.dx = np.full(self.x.shape, np.nan) if dx is None else np.array(dx, dtype=float)
        bad = np.flatnonzero(~np.isfinite(self.dx))
        self.index = int(bad[0]) if bad.size else 0


def _span(t_span: Any) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise SimulationError(f"t_span must be two times (t0, t1) [s], got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1)):
        raise SimulationError(f"t_span must be finite, got ({t0}, {t1}); give the end time [s]")
    if not t1 > t0:
        raise SimulationError(f"t_span must increase, got ({t0}, {t1}); give (start, end) [s]")
    return t0, t1


def _t_eval(t_eval: Any, t0: float, t1: float) -> np.ndarray:
    te = np.asarray(t_eval, dtype=float).reshape(-1)
    if te.size == 0:
        raise SimulationError("t_eval is empty; give at least one output instant [s]")
    if not np.all(np.isfinite(te)):
        raise SimulationError("t_eval contains non-finite times")
    if np.any(np.diff(te) < 0):
        k = int(np.flatnonzero(np.diff(te) < 0)[0]) + 1
        raise SimulationError(f"t_eval must be sorted in increasing order; t_eval[{k}] = "
                              f"{te[k]} comes after {te[k - 1]}")
    out = te[(te < t0) | (te > t1)]
    if out.size:
        raise SimulationError(f"t_eval point {out[0]} [s] lies outside t_span ({t0}, {t1}); "
                              "drop it or widen the span")
    return te


def _before_failure(solve_ivp: Any, fun: Any, ta: float, xs: np.ndarray, before: np.ndarray,
                    kw: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """The output points ``before`` a failure, solved again from ``(ta, xs)``; ``None`` when
    none can be had (at most four tries, each cut back to the points before its failure)."""
    opts = {k: kw[k] for k in ("method", "rtol", "atol", "max_step")}
    for _ in range(4):
        before = before[before >= ta]
        if before.size == 0:
            return None
        if before[-1] == ta:                 # only the start: nothing to solve
            return before[:1], np.asarray(xs, dtype=float).reshape(-1, 1)
        try:
            sol = solve_ivp(fun, (ta, float(before[-1])), xs, t_eval=before, **opts)
        except _Diverged as d:
            before = before[before < d.t]
            continue
        return (sol.t, sol.y) if sol.status == 0 else None
    return None


def _state_text(system: "ODESystem", x: np.ndarray) -> str:
    return ", ".join(f"{n}={v:.6g}" for n, v in zip(system.state_names, x))


def _largest(system: "ODESystem", x: np.ndarray) -> str:
    bad = np.flatnonzero(~np.isfinite(x))
    k = int(bad[0]) if bad.size else int(np.argmax(np.abs(x)))
    return f"{system.state_names[k]!r} = {x[k]:.6g}"


def _failed(system: "ODESystem", model: BoundModel, sigs: list[Signal], ts: list[np.ndarray],
            xsol: list[np.ndarray], tf: float, xf: np.ndarray, msg: str, n_rhs: int,
            throw: bool, cause: Exception | None = None,
            records: Sequence[EventRecord] = ()) -> SimulationResult:
    """The result of a failed run: the trajectory kept so far plus the last state reached."""
    if throw:
        raise SimulationError(msg) from cause
    t = np.concatenate(ts) if ts else np.zeros(0)
    x = np.concatenate(xsol, axis=1) if xsol else np.zeros((system.n_states, 0))
    if t.size == 0 or tf > t[-1]:
        t = np.append(t, tf)
        x = np.concatenate([x, np.asarray(xf, float).reshape(-1, 1)], axis=1)
    keep = np.isfinite(x).all(axis=0)
    return _result(system, model, sigs, t[keep], x[:, keep], Status.FAILED, msg, n_rhs,
                   None, tuple(records))


def _result(system: "ODESystem", model: BoundModel, sigs: list[Signal], t: np.ndarray,
            x: np.ndarray, status: Status, msg: str, n_rhs: int, U: np.ndarray | None = None,
            records: tuple[EventRecord, ...] = ()) -> SimulationResult:
    if U is None or U.shape != (len(sigs), t.size):
        U = np.array([[s(tk) for tk in t] for s in sigs]).reshape(len(sigs), t.size)
    Y = (model.outputs_batch(x, U) if system.outputs and t.size else
         np.zeros((len(system.outputs), t.size)))
    return SimulationResult(system, t, x, Y, U, status, msg, n_rhs, model.p, records)
