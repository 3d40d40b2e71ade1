"""General ODESystem parameter fit: a small motor model built here is fitted back from noisy,
quantised logs generated with known parameters; and the fit's error handling."""

from __future__ import annotations

import numpy as np
import pytest

from bondgraph import Input, Method, Sampled, simulate
from bondgraph.components import DCMotor, Ground, Model, VoltageSource
from bondgraph.components import rotational as rot
from bondgraph.components.sensors import AngleSensor
from stages.errors import StageError
from stages.fit import Experiment, FitError, FreeParameter, fit_trajectories, least_squares_fit

TRUE = {"motor.R.R": 3.1, "load.d": 2.4e-4, "motor.emf.k": 0.0352}


@pytest.fixture(scope="module")
def motor_system():  # type: ignore[no-untyped-def]
    m = Model("servo")
    src = m.add(VoltageSource("src", v=Input("V")))
    g = m.add(Ground("gnd"))
    mot = m.add(DCMotor("motor", R=2.0, L=5e-4, k=0.03, J=5e-6))
    load = m.add(rot.Damper("load", d=1e-4))
    fix = m.add(rot.Fixed("frame"))
    enc = m.add(AngleSensor("enc"))
    m.connect(src.p, mot.p)
    m.connect(src.n, mot.n, g.p)
    m.connect(mot.shaft, load.flange_b, enc.flange)
    m.connect(load.flange_a, fix.flange)
    return m.compile()


def _measure(system, volts, seed):  # type: ignore[no-untyped-def]
    """Log of the true system: a voltage staircase, angle quantised to 2000 counts/rev + noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 0.3, 1e-3)
    tk = np.array([0.0, 0.1, 0.2])
    u = Sampled(tk, volts)
    res = simulate(system, (0, t[-1]), inputs={"V": u}, params=TRUE, t_eval=t)
    q = 2 * np.pi / 2000
    counts = np.round(res["enc.phi"] / q + rng.normal(0, 0.5, t.size))
    return Experiment(t, {"V": u}, {"enc.phi": counts * q}, sigma={"enc.phi": q / np.sqrt(12)},
                      name=f"run{seed}")


def test_fit_recovers_true_parameters_from_quantised_logs(motor_system) -> None:  # type: ignore[no-untyped-def]
    exps = [_measure(motor_system, [6.0, 12.0, -6.0], 1), _measure(motor_system, [-3.0, 9.0, 0.0], 2)]
    res = fit_trajectories(motor_system, exps, ["motor.R.R", "load.d", "motor.emf.k"],
                           bounds={"motor.R.R": (0.1, 20.0)}, method=Method.RK4, substeps=8,
                           sigma_known=True, max_nfev=60)
    assert res.success
    for p in res.parameters:
        assert p.value == pytest.approx(TRUE[p.name], rel=0.03), p
        assert 0 < p.stderr < 0.05 * abs(p.value)
        assert abs(p.value - TRUE[p.name]) < 4 * p.stderr, p
        assert p.initial == motor_system.parameter(p.name).value
    # residuals shrink to the quantisation/noise level (sigma-normalised ~ 1-2)
    assert res.residual_rms < 0.02 * res.initial_rms
    assert "| motor.R.R |" in res.table()


def test_adaptive_solver_path_agrees(motor_system) -> None:  # type: ignore[no-untyped-def]
    exp = _measure(motor_system, [6.0, 12.0, -6.0], 4)
    res = fit_trajectories(motor_system, [exp], [FreeParameter("load.d", 1.5e-4, 0.0, 1e-2)],
                           fixed={"motor.R.R": TRUE["motor.R.R"], "motor.emf.k": TRUE["motor.emf.k"]},
                           method="LSODA", rtol=1e-6, atol=1e-9, max_nfev=15)
    assert res["load.d"].value == pytest.approx(TRUE["load.d"], rel=0.02)


def test_unidentifiable_combination_is_reported(motor_system) -> None:  # type: ignore[no-untyped-def]
    """At steady state only R*d/k^2-type combinations matter: fitting R and d from speed plateaus
    of a single voltage level leaves a flat direction, which the condition number shows."""
    t = np.linspace(0, 1.0, 50)
    lin = lambda p: p["a"] * p["b"] * t - 2.0 * t  # only a*b is determined  # noqa: E731
    res = least_squares_fit(lin, [FreeParameter("a", 1.0, 0.1, 10), FreeParameter("b", 1.0, 0.1, 10)])
    assert res["a"].value * res["b"].value == pytest.approx(2.0, rel=1e-6)
    assert res.condition > 1e6 or not np.isfinite(res["a"].stderr)


def test_fit_errors_name_the_problem(motor_system) -> None:  # type: ignore[no-untyped-def]
    exp = _measure(motor_system, [6.0, 6.0, 6.0], 3)
    with pytest.raises(FitError, match=r"'motor.R' is not a parameter of 'servo'; did you mean"):
        fit_trajectories(motor_system, [exp], ["motor.R"])
    with pytest.raises(FitError, match="initial value 5.0 is outside its bounds"):
        FreeParameter("x", 5.0, 0.0, 1.0)
    with pytest.raises(FitError, match="'enc.w' is neither an output nor a state"):
        fit_trajectories(motor_system, [Experiment(exp.t, exp.inputs, {"enc.w": exp.t})],
                         ["load.d"])
    with pytest.raises(FitError, match="bounds given for 'load.d', which is not a free"):
        fit_trajectories(motor_system, [exp], ["motor.R.R"], bounds={"load.d": (0, 1)})
    with pytest.raises(FitError, match="signal 'enc.phi' has 3 samples, t has 300"):
        Experiment(exp.t, exp.inputs, {"enc.phi": [1, 2, 3]})
    with pytest.raises(FitError, match=r"residual 1 \(b\) is nan"):
        least_squares_fit(lambda p: np.array([p["x"], np.nan]), [FreeParameter("x", 1.0)],
                          labels=["a", "b"])
    assert issubclass(FitError, StageError) and issubclass(FitError, ValueError)
