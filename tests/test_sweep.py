"""Parameter grids and Monte Carlo (bondgraph.batch): physics, agreement of all execution paths,
errors a user can act on."""

from __future__ import annotations

import math
import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from bondgraph import Input, Method, Stepper, numeric_functions
from bondgraph.batch import (Adaptive, Cases, FixedStep, LogNormal, NamedArray, Normal,
                             SweepError, Uniform, grid, monte_carlo, sweep)
from bondgraph.components import (Capacitor, Ground, Model, Resistor, VoltageSensor,
                                  VoltageSource)
from bondgraph.library import motor_gear_screw_carriage


def rc_system():
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    gnd = m.add(Ground("gnd"))
    r = m.add(Resistor("R1", R=1e3))
    c = m.add(Capacitor("C1", C=1e-6, v0=0.0))
    vm = m.add(VoltageSensor("vm"))
    m.connect(src.p, r.p)
    m.connect(r.n, c.p, vm.p)
    m.connect(c.n, src.n, gnd.p, vm.n)
    return m.compile()


def stage_system():
    return motor_gear_screw_carriage().compile()


def square_wave(t: float) -> float:
    """A +-24 V square wave of period 4 ms (module-level, so it pickles)."""
    return 24.0 if (t % 4e-3) < 2e-3 else -24.0


@pytest.fixture(scope="module")
def rc():
    return rc_system()


@pytest.fixture(scope="module")
def stage():
    return stage_system()


@pytest.fixture(scope="module")
def mc_stage(stage):
    cases = monte_carlo({"motor.R.R": LogNormal(0.399, 0.1), "carriage.m": Uniform(1.0, 2.0),
                         "bearing.d": Normal(100.0, 10.0), "motor.rotor.w": Normal(0.0, 5.0),
                         "P": Uniform(-5.0, 5.0)}, 24, seed=7)
    kw = dict(inputs={"V": square_wave}, integrator=FixedStep(1e-4, Method.RK4, substeps=2),
              t_eval=np.arange(0, 81) * 1e-4, progress=False)
    return cases, kw, sweep(stage, cases, (0.0, 8e-3), **kw)


# ---------------------------------------------------------------------------- physics
def test_rc_grid_matches_time_constant(rc):
    """v_C(t) = V (1 - exp(-t / RC)) for every R and C of the grid, and every path agrees."""
    cases = grid({"R1.R": [250.0, 1e3, 4e3], "C1.C": [0.5e-6, 1e-6]})
    tau = (cases.values["R1.R"] * cases.values["C1.C"]).reshape(cases.shape)
    for ig, tol in [(FixedStep(1e-6), 1e-9), (Adaptive(rtol=1e-10, atol=1e-12), 1e-8)]:
        res = sweep(rc, cases, (0.0, 2e-3), inputs={"V": 2.0}, integrator=ig, progress=False)
        assert res.status.value == "success" and res.ok.all()
        assert res.data.dims == ("R1.R", "C1.C", "signal", "time")
        v = res["vm.v"].data
        exact = 2.0 * (1.0 - np.exp(-res.t / tau[..., None]))
        np.testing.assert_allclose(v, exact, rtol=0, atol=tol * 2.0)
        # named selection: R = 1 kOhm, C = 1 uF -> 1 ms time constant
        one = res.final("C1.v").sel({"R1.R": 1e3, "C1.C": 1e-6}).data
        assert abs(one - 2.0 * (1 - math.exp(-2.0))) < 2.0 * tol


def test_rc_initial_state_and_input_swept(rc):
    """Varying the initial voltage and the source: v(t) = V + (v0 - V) exp(-t/tau)."""
    cases = grid({"C1.v": [-1.0, 0.0, 3.0], "V": [0.0, 5.0]})
    res = sweep(rc, cases, (0.0, 1e-3), integrator=FixedStep(1e-6), progress=False)
    v0 = cases.values["C1.v"].reshape(3, 2, 1)
    V = cases.values["V"].reshape(3, 2, 1)
    exact = V + (v0 - V) * np.exp(-res.t / 1e-3)
    np.testing.assert_allclose(res["C1.v"].data, exact, atol=1e-9)


# ---------------------------------------------------------------------------- agreement
def test_vectorised_equals_case_by_case_loop(stage, mc_stage):
    """All N cases integrated at once == a loop of the core Stepper, to 1e-12."""
    cases, kw, vec = mc_stage
    loop = sweep(stage, cases, (0.0, 8e-3), vectorise=False, **kw)
    assert vec.ok.all() and loop.ok.all()
    scale = np.max(np.abs(loop.data.data), axis=(0, 2), keepdims=True)
    assert np.max(np.abs(vec.data.data - loop.data.data) / scale) < 1e-12
    # and an independent hand loop over Stepper for one case
    i = 5
    case = cases.case(i)
    x = stage.state_vector({"motor.rotor.w": case.pop("motor.rotor.w")})
    P = case.pop("P")
    st = Stepper(stage, 1e-4, Method.RK4, substeps=2, params=case)
    for k in range(80):
        x = st.step(x, [square_wave(k * 1e-4), P])
    got = np.array([vec.final(n).data[i] for n in stage.state_names])
    np.testing.assert_allclose(got, x, rtol=1e-12, atol=1e-15)


def test_process_pool_equals_local(stage, mc_stage):
    cases, kw, local = mc_stage
    pooled = sweep(stage, cases, (0.0, 8e-3), workers=2, chunk_size=5, **kw)
    np.testing.assert_array_equal(pooled.data.data, local.data.data)
    with ThreadPoolExecutor(2) as ex:  # any concurrent.futures.Executor
        threaded = sweep(stage, cases, (0.0, 8e-3), executor=ex, vectorise=False, **kw)
    np.testing.assert_allclose(threaded.data.data, local.data.data, rtol=1e-12, atol=1e-15)


def test_dask_local_cluster_equals_local(stage, mc_stage):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed "
                                      "(pip install -e '.[distributed]')")
    cases, kw, local = mc_stage
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = sweep(stage, cases, (0.0, 8e-3), executor=client.get_executor(), chunk_size=6,
                    **kw)
    np.testing.assert_array_equal(res.data.data, local.data.data)


def test_system_pickles_after_lambdify(stage):
    numeric_functions(stage)
    back = pickle.loads(pickle.dumps(stage))
    assert back.state_names == stage.state_names and back.rhs == stage.rhs


# ---------------------------------------------------------------------------- designs
def test_monte_carlo_reproducible_and_shaped():
    d = {"a": Normal(1.0, 0.1), "b": LogNormal(2.0, 0.2), "c": [1.0, 2.0, 3.0]}
    m1, m2 = monte_carlo(d, 3, seed=3), monte_carlo(d, 3, seed=3)
    assert m1.dims == ("sample",) and m1.shape == (3,)
    for k in d:
        np.testing.assert_array_equal(m1.values[k], m2.values[k])
    big = monte_carlo({"b": LogNormal(2.0, 0.2)}, 20000, seed=0).values["b"]
    assert abs(np.median(big) / 2.0 - 1) < 0.01 and abs(np.std(np.log(big)) / 0.2 - 1) < 0.02
    stats = pytest.importorskip("scipy.stats")
    assert monte_carlo({"a": stats.norm(0, 1)}, 5, seed=1).shape == (5,)


def test_grid_order_is_c_order():
    g = grid({"a": [1.0, 2.0], "b": [10.0, 20.0, 30.0]})
    assert g.shape == (2, 3) and g.size == 6
    assert g.case(1) == {"a": 1.0, "b": 20.0} and g.case(3) == {"a": 2.0, "b": 10.0}


def test_diverging_cases_are_reported_not_raised(rc):
    """RK4 with dt far above the time constant diverges for the small-tau cases only."""
    cases = grid({"R1.R": [1.0, 1e4]})
    for vec in (True, False):
        res = sweep(rc, cases, (0.0, 0.1), inputs={"V": 1.0}, integrator=FixedStep(1e-3),
                    vectorise=vec, progress=False)
        assert res.ok.tolist() == [False, True]
        assert res.status.value == "failed" and "1 of 2 case(s) failed" in res.message
        assert "non-finite" in res.failures[0][1] or "Error" in res.failures[0][1]


# ---------------------------------------------------------------------------- errors
def test_unknown_name_suggests(rc):
    with pytest.raises(SweepError, match=r"no parameter, state or input 'R1\.r'.*'R1\.R'"):
        sweep(rc, grid({"R1.r": [1.0]}), (0, 1e-3), inputs={"V": 1.0}, progress=False)


def test_missing_input_named(rc):
    with pytest.raises(SweepError, match="no value for input 'V'"):
        sweep(rc, grid({"R1.R": [1.0]}), (0, 1e-3), progress=False)


def test_vectorise_needs_explicit_fixed_step(rc):
    with pytest.raises(SweepError, match="vectorise=True needs FixedStep"):
        sweep(rc, grid({"R1.R": [1.0]}), (0, 1e-3), inputs={"V": 1}, vectorise=True,
              progress=False)
    with pytest.raises(SweepError, match="vectorise=True needs FixedStep"):
        sweep(rc, grid({"R1.R": [1.0]}), (0, 1e-3), inputs={"V": 1}, vectorise=True,
              integrator=FixedStep(1e-4, Method.IMPLICIT_EULER), progress=False)


def test_fixed_step_grid_checks(rc):
    with pytest.raises(SweepError, match="not a whole number of steps"):
        sweep(rc, grid({"R1.R": [1.0]}), (0, 1.05e-3), inputs={"V": 1},
              integrator=FixedStep(1e-4), progress=False)
    with pytest.raises(SweepError, match="t=0.00015 does not"):
        sweep(rc, grid({"R1.R": [1.0]}), (0, 1e-3), inputs={"V": 1}, t_eval=[0, 1.5e-4],
              integrator=FixedStep(1e-4), progress=False)


def test_lambda_inputs_cannot_go_to_processes(rc):
    with pytest.raises(SweepError, match="Input functions must be module-level"):
        sweep(rc, grid({"R1.R": [1.0, 2.0]}), (0, 1e-3), inputs={"V": lambda t: 1.0},
              workers=2, progress=False)


def test_bad_designs():
    with pytest.raises(SweepError, match=r"Normal\(mean=0.0, std=-1.0\)"):
        Normal(0.0, -1.0)
    with pytest.raises(SweepError, match="low < high"):
        Uniform(1.0, 1.0)
    with pytest.raises(SweepError, match="median must be > 0"):
        LogNormal(0.0, 0.1)
    with pytest.raises(SweepError, match="is not finite"):
        grid({"a": [1.0, float("nan")]})
    with pytest.raises(SweepError, match="has 2 samples, expected n=3"):
        monte_carlo({"a": [1.0, 2.0]}, 3)
    with pytest.raises(SweepError, match="positive integer"):
        monte_carlo({"a": Normal(0, 1)}, 0)
    with pytest.raises(SweepError, match="cases must come from grid"):
        sweep(rc_system(), {"R1.R": [1.0]}, (0, 1))  # type: ignore[arg-type]
    with pytest.raises(SweepError, match="either executor= or workers="):
        sweep(rc_system(), grid({"R1.R": [1.0]}), (0, 1), executor=ThreadPoolExecutor(1),
              workers=2)


def test_named_array_selection_errors():
    a = NamedArray(("R", "signal"), {"R": np.array([1.0, 2.0]), "signal": np.array(["v", "i"])},
                   np.arange(4.0).reshape(2, 2))
    assert a.sel({"R": 2.0}, signal="i").data == 3.0
    assert a.isel(R=0).dims == ("signal",)
    with pytest.raises(SweepError, match="axis 'R' has no coordinate 3.0; it has 1.0, 2.0"):
        a.sel(R=3.0)
    with pytest.raises(SweepError, match="no axis 'C'"):
        a.sel(C=1.0)
    with pytest.raises(SweepError, match="axis 'R' has length 2 but its coordinates have 3"):
        NamedArray(("R",), {"R": np.zeros(3)}, np.zeros(2))
    assert isinstance(Cases(("s",), {"s": np.arange(2)}, {"a": np.zeros(2)}).case(0), dict)
