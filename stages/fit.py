"""Parameter fitting: any residual function, and any :class:`~bondgraph.ODESystem` against logs.

Two layers:

* :func:`least_squares_fit` fits named parameters of *any* residual function
  ``residuals(values: dict[name, float]) -> ndarray`` with :func:`scipy.optimize.least_squares`,
  in coordinates scaled by the initial values, within bounds, and reports per parameter its value,
  initial value and standard error (from the Jacobian at the optimum), the residual RMS, the
  correlation matrix and the singular values that show which combinations the data do not
  determine;
* :func:`fit_trajectories` builds that residual for an ODE system: every :class:`Experiment` is
  simulated with the candidate parameters and its outputs are compared with the measured ones.

The calibration of the stage (:mod:`stages.calibrate`) uses the first layer with residuals built
from scalar features of simulated runs; real logs go through the second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from bondgraph import Method, Stepper

from .errors import StageError

if TYPE_CHECKING:  # pragma: no cover
    from bondgraph import ODESystem

__all__ = ["FitError", "FreeParameter", "FittedParameter", "FitResult", "Experiment",
           "least_squares_fit", "fit_trajectories"]


class FitError(StageError, ValueError):
    """A fit was set up wrongly (unknown parameter, bad bounds, mismatched data) or failed."""


@dataclass(frozen=True)
class FreeParameter:
    """A parameter to fit.

    Parameters
    ----------
    name : str
        Name of the parameter (for an ODE system: its parameter name, e.g. ``"motor.R.R"``).
    initial : float
        Starting value [unit].
    lower, upper : float
        Bounds [unit]; ``initial`` must lie inside.
    unit : str
        Unit, for reports.
    description : str
        What the parameter is, for reports.
    """

    name: str
    initial: float
    lower: float = -math.inf
    upper: float = math.inf
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        for label in ("initial", "lower", "upper"):
            v = getattr(self, label)
            if not isinstance(v, (int, float)) or math.isnan(v):
                raise FitError(f"parameter {self.name!r}: {label} must be a number, got {v!r}")
        if not math.isfinite(self.initial):
            raise FitError(f"parameter {self.name!r}: initial value must be finite")
        if not self.lower < self.upper:
            raise FitError(f"parameter {self.name!r}: lower bound {self.lower} is not below the "
                           f"upper bound {self.upper}")
        if not self.lower <= self.initial <= self.upper:
            raise FitError(f"parameter {self.name!r}: initial value {self.initial} is outside "
                           f"its bounds [{self.lower}, {self.upper}]; move it inside")

    @property
    def scale(self) -> float:
        return abs(self.initial) if self.initial != 0 else 1.0


@dataclass(frozen=True)
class FittedParameter:
    """One fitted value.

    Attributes
    ----------
    name, unit, description : str
    value : float
        Fitted value [unit].
    initial : float
        Starting value [unit].
    stderr : float
        Standard error from the Jacobian at the optimum [unit] (``inf`` when the data do not
        determine the parameter).
    at_bound : bool
        The value sits on a bound (its standard error is then not meaningful).
    """

    name: str
    value: float
    initial: float
    stderr: float
    unit: str = ""
    description: str = ""
    at_bound: bool = False

    @property
    def relative_stderr(self) -> float:
        return self.stderr / abs(self.value) if self.value != 0 else math.inf


@dataclass(frozen=True)
class FitResult:
    """Outcome of a least-squares fit.

    Attributes
    ----------
    parameters : tuple of FittedParameter
    residuals : ndarray
        Residuals at the optimum [the unit the residual function returns].
    residual_rms : float
        Root mean square of the residuals [the residual function's unit].
    initial_rms : float
        Root mean square of the residuals at the initial values [the residual function's unit].
    correlation : ndarray
        Correlation matrix of the parameter estimates [-].
    singular_values : ndarray
        Singular values of the scaled Jacobian, largest first; a ratio of largest to smallest
        above ~1e6 means some combination of parameters is not identifiable from these data [-].
    success : bool
    message : str
    nfev : int
        Number of residual evaluations.
    labels : tuple of str
        A name per residual, when the residual function provides them.
    """

    parameters: tuple[FittedParameter, ...]
    residuals: np.ndarray
    residual_rms: float
    initial_rms: float
    correlation: np.ndarray
    singular_values: np.ndarray
    success: bool
    message: str
    nfev: int
    labels: tuple[str, ...] = ()

    @property
    def values(self) -> dict[str, float]:
        """Fitted values by name."""
        return {p.name: p.value for p in self.parameters}

    @property
    def condition(self) -> float:
        """Condition number of the scaled Jacobian (``inf`` if rank deficient)."""
        s = self.singular_values
        return float(s[0] / s[-1]) if s.size and s[-1] > 0 else math.inf

    def __getitem__(self, name: str) -> FittedParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"no fitted parameter {name!r}; fitted: "
                       f"{', '.join(p.name for p in self.parameters)}")

    def correlated_pairs(self, threshold: float = 0.9) -> list[tuple[str, str, float]]:
        """Pairs of parameters whose estimates correlate with ``|r| >= threshold``, strongest
        first: ``[(name_a, name_b, r), ...]`` (the concrete form of "not identifiable")."""
        names = [p.name for p in self.parameters]
        c = np.asarray(self.correlation, dtype=float)
        out = [(names[i], names[j], float(c[i, j])) for i in range(len(names))
               for j in range(i + 1, len(names))
               if np.isfinite(c[i, j]) and abs(c[i, j]) >= threshold]
        return sorted(out, key=lambda t: -abs(t[2]))

    def table(self) -> str:
        """A markdown table of the fitted parameters."""
        lines = ["| parameter | initial | fitted | std. error | unit |",
                 "| --- | --- | --- | --- | --- |"]
        for p in self.parameters:
            se = "n/a (at bound)" if p.at_bound else (
                "not determined" if not math.isfinite(p.stderr) else f"{p.stderr:.3g}")
            lines.append(f"| {p.name} | {p.initial:.6g} | {p.value:.6g} | {se} | {p.unit} |")
        lines.append(f"\nresidual RMS {self.residual_rms:.4g} (initial {self.initial_rms:.4g}),"
                     f" {self.nfev} evaluations, condition number {self.condition:.3g}")
        return "\n".join(lines)


def least_squares_fit(residuals: Callable[[dict[str, float]], np.ndarray],
                      free: Sequence[FreeParameter], *, sigma_known: bool = False,
                      max_nfev: int = 200, diff_step: float = 1e-4, loss: str = "linear",
                      progress: bool = False, labels: Sequence[str] = ()) -> FitResult:
    """Fit the named parameters ``free`` so that ``residuals(values)`` is least in the 2-norm.

    Parameters
    ----------
    residuals : callable
        ``residuals({name: value}) -> 1-D array``; weight each entry by its measurement
        uncertainty if it is known.
    free : sequence of FreeParameter
        Parameters to fit; the optimiser works on ``value / |initial|``.
    sigma_known : bool
        If True the residuals are already divided by their standard deviations, so the
        covariance is ``(J^T J)^-1``; otherwise it is scaled by the residual variance
        ``2 cost / (m - n)`` (needs more residuals than parameters).
    max_nfev : int
        Budget of residual evaluations.
    diff_step : float
        Relative finite-difference step for the Jacobian (keep it well above the simulation's
        relative tolerance) [-].
    loss : str
        ``least_squares`` loss (``"linear"``, ``"soft_l1"``, ...).
    progress : bool
        Show a tqdm progress bar of residual evaluations.
    labels : sequence of str
        Optional name per residual, kept in the result.

    Returns
    -------
    FitResult

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 20); y = 2.0 * np.exp(-3.0 * t)
    >>> res = least_squares_fit(lambda p: p["a"] * np.exp(-p["k"] * t) - y,
    ...                         [FreeParameter("a", 1.0, 0, 10), FreeParameter("k", 1.0, 0, 10)])
    >>> round(res["k"].value, 6)
    3.0
    """
    free = tuple(free)
    if not free:
        raise FitError("nothing to fit: give at least one FreeParameter")
    names = [p.name for p in free]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise FitError(f"parameter(s) {sorted(dup)} listed twice")
    scale = np.array([p.scale for p in free])
    z0 = np.array([p.initial for p in free]) / scale
    lo = np.array([p.lower for p in free]) / scale
    hi = np.array([p.upper for p in free]) / scale
    bar = _bar(progress, max_nfev * (len(free) + 1))
    count = [0]

    def fun(z: np.ndarray) -> np.ndarray:
        count[0] += 1
        if bar is not None:
            bar.update(1)
        vals = {n: float(v) for n, v in zip(names, z * scale)}
        r = np.asarray(residuals(vals), dtype=float).reshape(-1)
        if not np.all(np.isfinite(r)):
            k = int(np.flatnonzero(~np.isfinite(r))[0])
            lab = f" ({labels[k]})" if k < len(labels) else ""
            raise FitError(f"residual {k}{lab} is {r[k]} at {vals}; the model or simulation "
                           "failed there: tighten the bounds")
        return r

    if not (isinstance(max_nfev, int) and max_nfev >= 1):
        raise FitError(f"max_nfev must be a positive integer (a budget of evaluations), got "
                       f"{max_nfev!r}")
    r0 = fun(z0)
    try:
        sol = least_squares(fun, z0, bounds=(lo, hi), x_scale=1.0, diff_step=diff_step,
                            max_nfev=max_nfev, loss=loss, method="trf")
    finally:
        if bar is not None:  # the budget is an upper bound: end the bar at what was used
            bar.total = bar.n
            bar.refresh()
            bar.close()
    J = sol.jac
    m, n = J.shape
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    tol = s[0] * max(m, n) * np.finfo(float).eps if s.size else 0.0
    inv_s2 = np.where(s > tol, 1.0 / np.where(s > tol, s, 1.0) ** 2, np.inf)
    if sigma_known:
        var = 1.0
    else:
        var = 2.0 * float(sol.cost) / (m - n) if m > n else math.nan
    # covariance in scaled coordinates: V diag(1/s^2) V^T; infinite along null directions
    finite = np.isfinite(inv_s2)
    cov = (Vt[finite].T * inv_s2[finite]) @ Vt[finite] * var
    diag = np.diag(cov).copy()
    null = Vt[~finite]
    if null.size:
        diag[np.any(np.abs(null) > 1e-8, axis=0)] = math.inf
    se = np.sqrt(np.abs(diag)) * scale
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.sqrt(np.abs(np.diag(cov)))
        corr = cov / np.outer(d, d)
    active = np.asarray(sol.active_mask) != 0
    fitted = tuple(FittedParameter(p.name, float(v), p.initial, float(e), p.unit,
                                   p.description, bool(a))
                   for p, v, e, a in zip(free, sol.x * scale, se, active))
    res = np.asarray(sol.fun)
    return FitResult(fitted, res, float(np.sqrt(np.mean(res ** 2))),
                     float(np.sqrt(np.mean(r0 ** 2))), corr, s, bool(sol.success),
                     str(sol.message), count[0], tuple(labels))


def _bar(progress: bool, total: int) -> Any:
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc="fit", unit="sim", leave=False)


# ---------------------------------------------------------------------------- ODE systems
@dataclass(frozen=True)
class Experiment:
    """One logged run to fit an ODE system to.

    Parameters
    ----------
    t : array_like, shape (n,)
        Measurement instants [s], increasing.
    inputs : mapping
        Input name -> number, function of time, or :class:`bondgraph.Sampled` (as for
        :func:`bondgraph.simulate`).
    measured : mapping of str to array_like
        Output (or state) name -> measured values at ``t`` [unit of the output].
    sigma : mapping of str to float, optional
        Measurement standard deviation per signal [unit]; residuals are divided by it
        (default 1: unweighted).
    x0 : mapping or array, optional
        Initial state (default the system's) [each state in its own unit].
    name : str
        Label for messages.
    """

    t: Any
    inputs: Mapping[str, Any]
    measured: Mapping[str, Any]
    sigma: Mapping[str, float] = field(default_factory=dict)
    x0: Any = None
    name: str = "experiment"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise FitError(f"experiment {self.name!r}: t must hold at least 2 increasing times")
        object.__setattr__(self, "t", t)
        meas = {}
        for k, v in self.measured.items():
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != t.shape:
                raise FitError(f"experiment {self.name!r}: signal {k!r} has {a.size} samples, "
                               f"t has {t.size}")
            if not np.all(np.isfinite(a)):
                raise FitError(f"experiment {self.name!r}: signal {k!r} has non-finite samples")
            meas[k] = a
        if not meas:
            raise FitError(f"experiment {self.name!r}: no measured signal")
        object.__setattr__(self, "measured", meas)
        for k, s in self.sigma.items():
            if k not in meas:
                raise FitError(f"experiment {self.name!r}: sigma given for {k!r}, which is not "
                               "measured")
            if not (s > 0 and math.isfinite(s)):
                raise FitError(f"experiment {self.name!r}: sigma of {k!r} must be > 0")


def fit_trajectories(system: "ODESystem", experiments: Sequence[Experiment],
                     free: Sequence[FreeParameter | str], *,
                     bounds: Mapping[str, tuple[float, float]] | None = None,
                     fixed: Mapping[str, float] | None = None, method: Any = "LSODA",
                     substeps: int = 4, rtol: float = 1e-8, atol: float = 1e-10,
                     sigma_known: bool = False, max_nfev: int = 100,
                     progress: bool = False) -> FitResult:
    """Fit parameters of ``system`` so that simulated outputs match measured ones.

    Parameters
    ----------
    system : ODESystem
        The compiled model.
    experiments : sequence of Experiment
        Logged runs; each is simulated from its ``x0`` with its inputs.
    free : sequence of FreeParameter or str
        Parameters to fit; a bare name starts from the system's default value, with the bounds
        from ``bounds`` (default ``(0, inf)`` for a positive default, else unbounded).
    bounds : mapping of str to (float, float), optional
        Bounds for parameters given by name [unit].
    fixed : mapping of str to float, optional
        Other parameter overrides held fixed during the fit [each in SI base units].
    method : str or bondgraph.Method
        A ``solve_ivp`` method name (passed to :func:`bondgraph.simulate` with ``rtol``,
        ``atol``), or a fixed-step :class:`bondgraph.Method` (e.g. ``Method.RK4``): then each
        experiment is stepped from sample to sample with ``substeps`` steps, inputs held over
        each sample interval as a logger/controller holds them; much faster for 1 kHz logs.
    substeps : int
        Fixed steps per sample interval (fixed-step methods only).
    rtol, atol : float
        Tolerances of ``solve_ivp`` [-] relative; absolute in each state's unit.
    sigma_known : bool
        Residuals are weighted by known sigmas (see :func:`least_squares_fit`).
    max_nfev : int
        Budget of simulations.
    progress : bool
        Show a progress bar.

    Returns
    -------
    FitResult

    Examples
    --------
    The resistance of an RC circuit from its charging curve ``5 V (1 - exp(-t / RC))`` with
    ``RC = 2.2 ms`` and ``C = 1 uF`` (so ``R = 2.2 kOhm``), starting from 1 kOhm:

    >>> import numpy as np
    >>> from bondgraph import Input
    >>> from bondgraph.components import Model, Resistor, Capacitor, VoltageSource, Ground
    >>> m = Model("rc")
    >>> src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
    >>> c, gnd = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd"))
    >>> m.connect(src.p, r.p); m.connect(r.n, c.p); m.connect(c.n, src.n, gnd.p)
    >>> system = m.compile()
    >>> t = np.linspace(0.0, 5e-3, 51)
    >>> v_measured = 5.0 * (1.0 - np.exp(-t / 2.2e-3))
    >>> exp = Experiment(t, inputs={"V": 5.0}, measured={"C.v": v_measured})
    >>> res = fit_trajectories(system, [exp], ["R.R"])
    >>> round(res["R.R"].value, 3), res["R.R"].unit
    (2200.0, 'Ohm')
    """
    from bondgraph import simulate

    if not experiments:
        raise FitError("fit_trajectories: no experiments given")
    bounds = dict(bounds or {})
    specs: list[FreeParameter] = []
    for f in free:
        if isinstance(f, FreeParameter):
            _check_param(system, f.name)
            specs.append(f)
            continue
        if not isinstance(f, str):
            raise FitError(f"free parameters are names or FreeParameter objects, got {f!r}")
        p = system.parameter(_check_param(system, f))
        lo, hi = bounds.get(f, (0.0, math.inf) if p.value > 0 else (-math.inf, math.inf))
        specs.append(FreeParameter(f, float(p.value), lo, hi, p.unit, p.description))
    for k in bounds:
        if k not in [s.name for s in specs]:
            raise FitError(f"bounds given for {k!r}, which is not a free parameter")
    fixed = dict(fixed or {})
    for k in fixed:
        _check_param(system, k)
    known = set(system.output_names) | set(system.state_names)
    labels: list[str] = []
    for e in experiments:
        for k in e.measured:
            if k not in known:
                raise FitError(f"experiment {e.name!r}: {k!r} is neither an output nor a state "
                               f"of {system.name!r}; outputs: {', '.join(system.output_names)}")
            labels += [f"{e.name}:{k}[{i}]" for i in range(e.t.size)]

    fixed_step = isinstance(method, Method)
    sampled = [_sample_inputs(system, e) for e in experiments] if fixed_step else []

    def residuals(vals: dict[str, float]) -> np.ndarray:
        params = {**fixed, **vals}
        out = []
        for j, e in enumerate(experiments):
            if fixed_step:
                sig = _step_experiment(system, e, sampled[j], params, method, substeps)
            else:
                res = simulate(system, (float(e.t[0]), float(e.t[-1])), inputs=e.inputs,
                               x0=e.x0, params=params, t_eval=e.t, method=method, rtol=rtol,
                               atol=atol)
                if res.t.size != e.t.size:
                    return np.full(len(labels), np.nan)
                sig = {k: res[k] for k in e.measured}
            for k, meas in e.measured.items():
                out.append((sig[k] - meas) / e.sigma.get(k, 1.0))
        return np.concatenate(out)

    return least_squares_fit(residuals, specs, sigma_known=sigma_known, max_nfev=max_nfev,
                             progress=progress, labels=labels,
                             diff_step=1e-6 if fixed_step else 1e-4)


def _sample_inputs(system: "ODESystem", e: Experiment) -> np.ndarray:
    """Inputs at the sample instants, shape (n_t, n_inputs), for zero-order-hold stepping."""
    from bondgraph.signals import as_signal

    missing = [n for n in system.input_names if n not in e.inputs]
    if missing:
        raise FitError(f"experiment {e.name!r}: no value for input(s) {', '.join(missing)}")
    cols = []
    for n in system.input_names:
        sig = as_signal(e.inputs[n], n)
        cols.append([sig(float(tk)) for tk in e.t])
    dt = np.diff(e.t)
    if np.ptp(dt) > 1e-6 * float(np.mean(dt)):
        raise FitError(f"experiment {e.name!r}: fixed-step fitting needs uniformly sampled t; "
                       "resample the log or use a solve_ivp method such as 'LSODA'")
    return np.array(cols, dtype=float).T.reshape(e.t.size, len(system.inputs))


def _step_experiment(system: "ODESystem", e: Experiment, U: np.ndarray,
                     params: Mapping[str, float], method: Method,
                     substeps: int) -> dict[str, np.ndarray]:
    dt = float(e.t[1] - e.t[0])
    st = Stepper(system, dt, method, substeps=substeps, params=params)
    x = system.state_vector(e.x0).tolist()
    X = np.empty((system.n_states, e.t.size))
    X[:, 0] = x
    ul = U.tolist()
    step = st.step_list
    for k in range(e.t.size - 1):
        x = step(x, ul[k])
        X[:, k + 1] = x
    if not np.all(np.isfinite(X)):
        return {k: np.full(e.t.size, np.nan) for k in e.measured}
    Y = st.model.outputs_batch(X, U.T) if system.outputs else np.zeros((0, e.t.size))
    out: dict[str, np.ndarray] = {}
    for name in e.measured:
        out[name] = (Y[system.output_names.index(name)] if name in system.output_names
                     else X[system.state_names.index(name)])
    return out


def _check_param(system: "ODESystem", name: str) -> str:
    if name not in system.parameter_names:
        import difflib
        close = difflib.get_close_matches(name, system.parameter_names, n=3)
        raise FitError(f"{name!r} is not a parameter of {system.name!r}" + (
            f"; did you mean {', '.join(map(repr, close))}?" if close else
            f"; parameters: {', '.join(system.parameter_names)}"))
    return name
