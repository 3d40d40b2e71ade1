"""The fitting layer's failure paths and its fixed-step path on an RC circuit whose answer is known
(``RC = 2.2 ms`` with ``C = 1 uF``: ``R = 2.2 kOhm``): every malformed parameter, experiment
and call with its message; the fixed-step fit from sample to sample recovering R exactly from
data stepped with the same formula; a model that fails mid-fit naming the residual and the
values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph import Input, Method, Stepper
from bondgraph.components import Capacitor, Ground, Model, Resistor, VoltageSensor, VoltageSource
from stages.fit import (Experiment, FitError, FreeParameter, fit_trajectories,
                        least_squares_fit)


def rc():  # type: ignore[no-untyped-def]
    m = Model("rc")
    src, r = m.add(VoltageSource("src", v=Input("V"))), m.add(Resistor("R", R=1e3))
    c, gnd, vm = m.add(Capacitor("C", C=1e-6)), m.add(Ground("gnd")), m.add(VoltageSensor("vm"))
    m.connect(src.p, r.p)
    m.connect(r.n, c.p, vm.p)
    m.connect(c.n, src.n, gnd.p, vm.n)
    return m.compile()


T = np.linspace(0.0, 5e-3, 51)
V_MEAS = 5.0 * (1.0 - np.exp(-T / 2.2e-3))


@pytest.mark.parametrize("kw, message", [
    ({"initial": "1"}, r"parameter 'k': initial must be a number, got '1'"),
    ({"lower": math.nan}, r"parameter 'k': lower must be a number, got nan"),
    ({"initial": math.inf, "upper": math.inf}, r"parameter 'k': initial value must be finite"),
    ({"lower": 5.0, "upper": 5.0}, r"parameter 'k': lower bound 5.0 is not below the upper "
                                   r"bound 5.0"),
])
def test_free_parameter_errors(kw: dict, message: str) -> None:
    with pytest.raises(FitError, match=message):
        FreeParameter(**{"name": "k", "initial": 1.0, "lower": 0.0, "upper": 10.0, **kw})


def test_least_squares_fit_errors_and_a_failing_model() -> None:
    k = FreeParameter("k", 1.0, 0.0, 10.0)
    t = np.linspace(0, 1, 20)
    with pytest.raises(FitError, match=r"nothing to fit: give at least one FreeParameter"):
        least_squares_fit(lambda p: t, [])
    with pytest.raises(FitError, match=r"parameter\(s\) \['k'\] listed twice"):
        least_squares_fit(lambda p: t, [k, k])
    with pytest.raises(FitError, match=r"max_nfev must be a positive integer \(a budget of "
                                       r"evaluations\), got 0"):
        least_squares_fit(lambda p: t, [k], max_nfev=0)
    # the model fails (a NaN) where the optimiser goes: the residual and the values are named
    with pytest.raises(FitError, match=r"residual 3 \(r3\) is nan at \{'k': 1.0\}; the model or "
                                       r"simulation failed there: tighten the bounds"):
        least_squares_fit(lambda p: np.where(np.arange(5) == 3, np.nan, 1.0), [k],
                          labels=[f"r{i}" for i in range(5)])
    res = least_squares_fit(lambda p: p["k"] * np.exp(-t) - 3.0 * np.exp(-t), [k])
    assert res["k"].value == pytest.approx(3.0, rel=1e-9)
    with pytest.raises(KeyError, match=r"no fitted parameter 'q'; fitted: k"):
        res["q"]


@pytest.mark.parametrize("kw, message", [
    ({"t": [0.0]}, r"experiment 'run': t must hold at least 2 increasing times"),
    ({"t": [0.0, 0.0, 1.0]}, r"experiment 'run': t must hold at least 2 increasing times"),
    ({"measured": {"vm.v": [1.0, 2.0]}}, r"experiment 'run': signal 'vm.v' has 2 samples, t has "
                                         r"3"),
    ({"measured": {"vm.v": [1.0, math.nan, 2.0]}}, r"experiment 'run': signal 'vm.v' has "
                                                   r"non-finite samples"),
    ({"measured": {}}, r"experiment 'run': no measured signal"),
    ({"sigma": {"C.v": 0.1}}, r"experiment 'run': sigma given for 'C.v', which is not measured"),
    ({"sigma": {"vm.v": 0.0}}, r"experiment 'run': sigma of 'vm.v' must be > 0"),
])
def test_experiment_errors(kw: dict, message: str) -> None:
    base = {"t": [0.0, 1.0, 2.0], "inputs": {"V": 1.0}, "measured": {"vm.v": [0.0, 1.0, 2.0]},
            "name": "run"}
    with pytest.raises(FitError, match=message):
        Experiment(**{**base, **kw})


@pytest.mark.parametrize("call, message", [
    (lambda s, e: fit_trajectories(s, [], ["R.R"]), r"fit_trajectories: no experiments given"),
    (lambda s, e: fit_trajectories(s, [e], [3]), r"free parameters are names or FreeParameter "
                                                 r"objects, got 3"),
    (lambda s, e: fit_trajectories(s, [e], ["R.RR"]), r"'R.RR' is not a parameter of 'rc'; "
                                                      r"did you mean 'R.R'\?"),
    (lambda s, e: fit_trajectories(s, [e], ["zeta"]), r"'zeta' is not a parameter of 'rc'; "
                                                      r"parameters: R.R, C.C"),
    (lambda s, e: fit_trajectories(s, [e], [FreeParameter("L.L", 1.0, 0.0, 2.0)]),
     r"'L.L' is not a parameter of 'rc'"),
    (lambda s, e: fit_trajectories(s, [e], ["R.R"], bounds={"C.C": (0.0, 1.0)}),
     r"bounds given for 'C.C', which is not a free parameter"),
    (lambda s, e: fit_trajectories(s, [e], ["R.R"], fixed={"C.CC": 1e-6}),
     r"'C.CC' is not a parameter of 'rc'"),
    (lambda s, e: fit_trajectories(s, [Experiment(T, {"V": 5.0}, {"R.i": V_MEAS})], ["R.R"]),
     r"experiment 'experiment': 'R.i' is neither an output nor a state of 'rc'; outputs: vm.v"),
    (lambda s, e: fit_trajectories(s, [Experiment(T, {}, {"vm.v": V_MEAS})], ["R.R"],
                                   method=Method.RK4),
     r"experiment 'experiment': no value for input\(s\) V"),
    (lambda s, e: fit_trajectories(s, [Experiment(T ** 2, {"V": 5.0}, {"vm.v": V_MEAS})],
                                   ["R.R"], method=Method.RK4),
     r"fixed-step fitting needs uniformly sampled t; resample the log or use a solve_ivp "
     r"method such as 'LSODA'"),
])
def test_fit_trajectories_errors(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(FitError, match=message):
        call(rc(), Experiment(T, {"V": 5.0}, {"vm.v": V_MEAS}))


def test_fixed_step_fit_recovers_r_from_data_stepped_the_same_way() -> None:
    s = rc()
    dt = float(T[1] - T[0])
    # the data: RK4 with 2 substeps per sample at R = 2.2 kOhm (the same formula as the fit)
    st = Stepper(s, dt, Method.RK4, substeps=2, params={"R.R": 2200.0})
    x, v = [0.0], [0.0]
    for _ in range(T.size - 1):
        x = st.step_list(x, [5.0])
        v.append(x[0])
    data = Experiment(T, {"V": 5.0}, {"vm.v": np.array(v), "C.v": np.array(v)}, name="step")
    res = fit_trajectories(s, [data], [FreeParameter("R.R", 1e3, 100.0, 1e4, "Ohm")],
                           fixed={"C.C": 1e-6}, method=Method.RK4, substeps=2)
    assert res["R.R"].value == pytest.approx(2200.0, rel=1e-6)
    assert res.residual_rms < 1e-9 and res.labels[0] == "step:vm.v[0]"
    assert "| R.R | 1000 | 2200 |" in res.table()
