"""The study designs and labelled results of ``bondgraph.batch``: what a varied quantity may be,
the samples each distribution draws (against numpy's own generator with the same seed, and the
moments of a large draw), and every malformed design or selection with its message."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from bondgraph import Input, Parameter
from bondgraph.batch import (Cases, LogNormal, NamedArray, Normal, SweepError, Uniform, grid,
                             monte_carlo)
from bondgraph.batch.design import key_name


def test_a_varied_quantity_by_name_symbol_or_object() -> None:
    assert key_name("R1.R") == "R1.R"
    assert key_name(sympy.Symbol("C1.C")) == "C1.C"
    assert key_name(Parameter("R1.R", 1e3)) == "R1.R"
    assert key_name(Input("V")) == "V"
    for bad in ("", 3.0, None, object()):
        with pytest.raises(SweepError, match=r"cannot vary .*: give a parameter, state or "
                                             r"input by name or by its Parameter/StateVar/Input "
                                             r"object"):
            key_name(bad)


def test_grid_by_objects_is_the_full_factorial_in_c_order() -> None:
    cases = grid({Parameter("R1.R", 1.0): [1.0, 2.0], sympy.Symbol("C1.C"): [10.0, 20.0, 30.0]})
    assert cases.dims == ("R1.R", "C1.C") and cases.shape == (2, 3) and cases.size == 6
    assert cases.names == ("R1.R", "C1.C")
    assert [cases.case(i) for i in (0, 2, 3)] == [{"R1.R": 1.0, "C1.C": 10.0},
                                                  {"R1.R": 1.0, "C1.C": 30.0},
                                                  {"R1.R": 2.0, "C1.C": 10.0}]


@pytest.mark.parametrize("axes, message", [
    ({}, r"grid: give at least one quantity to vary, e.g. grid\({'R1.R': \[1, 2\]}\)"),
    ({"R": [1.0], sympy.Symbol("R"): [2.0]}, r"grid: 'R' is given twice"),
    ({"R": ["a", "b"]}, r"'R': values \['a', 'b'\] are not numbers"),
    ({"R": []}, r"'R': no values given; give at least one"),
    ({"R": [1.0, math.inf]}, r"'R': value inf at position 1 is not finite"),
])
def test_grid_errors(axes: dict, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        grid(axes)


def test_each_distribution_draws_what_numpy_draws_with_the_same_seed() -> None:
    mc = monte_carlo({"a": Normal(2.0, 0.5), "b": Uniform(-1.0, 3.0),
                      "c": LogNormal(1e3, 0.1)}, 5, seed=7)
    rng = np.random.default_rng(7)                  # drawn in the given order
    assert np.array_equal(mc.values["a"], rng.normal(2.0, 0.5, 5))
    assert np.array_equal(mc.values["b"], rng.uniform(-1.0, 3.0, 5))
    assert np.array_equal(mc.values["c"], rng.lognormal(math.log(1e3), 0.1, 5))
    assert mc.dims == ("sample",) and mc.coords["sample"].tolist() == [0, 1, 2, 3, 4]


def test_moments_of_large_draws() -> None:
    n = 200_000
    mc = monte_carlo({"n": Normal(2.0, 0.5), "u": Uniform(-1.0, 3.0),
                      "l": LogNormal(1e3, 0.1)}, n, seed=np.random.default_rng(1))
    tol = 5 / math.sqrt(n)                          # five standard errors of a unit spread
    assert abs(mc.values["n"].mean() - 2.0) < 0.5 * tol
    assert abs(mc.values["n"].std() - 0.5) < 0.5 * tol
    u = mc.values["u"]
    assert u.min() >= -1.0 and u.max() < 3.0
    assert abs(u.mean() - 1.0) < 4 / math.sqrt(12) * tol       # mean (a+b)/2, std (b-a)/sqrt 12
    assert abs(np.median(mc.values["l"]) - 1e3) < 1e3 * 0.1 * 2 * tol
    assert abs(np.log(mc.values["l"]).std() - 0.1) < 0.1 * tol


def test_given_samples_and_scipy_distributions() -> None:
    stats = pytest.importorskip("scipy.stats")
    mc = monte_carlo({"x": [1.0, 2.0, 3.0], "y": stats.norm(0.0, 1.0)}, 3, seed=4)
    assert mc.values["x"].tolist() == [1.0, 2.0, 3.0]
    assert np.array_equal(mc.values["y"],
                          stats.norm(0.0, 1.0).rvs(size=3, random_state=np.random.default_rng(4)))


@pytest.mark.parametrize("dists, n, message", [
    ({"x": Normal(0, 1)}, 0, r"monte_carlo: n must be a positive integer, got 0"),
    ({"x": Normal(0, 1)}, 2.5, r"monte_carlo: n must be a positive integer, got 2.5"),
    ({"x": Normal(0, 1)}, True, r"monte_carlo: n must be a positive integer, got True"),
    ({}, 3, r"monte_carlo: give at least one quantity, e.g. {'R1.R': Normal\(1e3, 10\)}"),
    ({"x": Normal(0, 1), sympy.Symbol("x"): Normal(0, 1)}, 3, r"monte_carlo: 'x' is given "
                                                              r"twice"),
    ({"x": [1.0, 2.0]}, 3, r"monte_carlo: 'x' has 2 samples, expected n=3"),
    ({"x": [1.0, math.nan, 2.0]}, 3, r"'x': value nan at position 1 is not finite"),
])
def test_monte_carlo_errors(dists: dict, n: object, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        monte_carlo(dists, n, seed=0)                   # type: ignore[arg-type]


@pytest.mark.parametrize("make, message", [
    (lambda: Normal(0.0, -1.0), r"Normal\(mean=0.0, std=-1.0\): mean must be finite and std a "
                                r"finite number >= 0"),
    (lambda: Normal(math.nan, 1.0), r"Normal\(mean=nan, std=1.0\)"),
    (lambda: Uniform(2.0, 2.0), r"Uniform\(low=2.0, high=2.0\): bounds must be finite with "
                                r"low < high"),
    (lambda: Uniform(0.0, math.inf), r"Uniform\(low=0.0, high=inf\)"),
    (lambda: LogNormal(0.0, 0.1), r"LogNormal\(median=0.0, sigma=0.1\): median must be > 0 "
                                  r"and sigma a finite number >= 0"),
    (lambda: LogNormal(1.0, -0.1), r"LogNormal\(median=1.0, sigma=-0.1\)"),
    (lambda: Cases(("a",), {"b": np.arange(2)}, {}), r"Cases: coords \['b'\] do not match "
                                                     r"dims \['a'\]"),
    (lambda: Cases(("a",), {"a": np.arange(2)}, {"x": np.zeros(3)}), r"Cases: 'x' has 3 values "
                                                                     r"for 2 cases"),
])
def test_distribution_and_case_errors(make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SweepError, match=message):
        make()


def _arr() -> NamedArray:
    return NamedArray(("R1.R", "time"), {"R1.R": np.array([1.0, 2.0]),
                                         "time": np.array([0.0, 0.5, 1.0])},
                      np.array([[0.0, 1.0, 2.0], [0.0, 2.0, 4.0]]))


def test_named_array_selection() -> None:
    a = _arr()
    assert a.shape == (2, 3) and a.sizes == {"R1.R": 2, "time": 3}
    row = a.sel({"R1.R": 2.0})
    assert row.dims == ("time",) and row.data.tolist() == [0.0, 2.0, 4.0]
    assert float(a.sel({"R1.R": 2.0 * (1 + 1e-13)}, time=0.5).data) == 2.0   # 1e-12 relative
    assert a.isel(time=2).data.tolist() == [2.0, 4.0]
    words = NamedArray(("case",), {"case": np.array(["a", "b"])}, np.array([3.0, 4.0]))
    assert float(words.sel(case="b").data) == 4.0


@pytest.mark.parametrize("make, message", [
    (lambda: NamedArray(("a", "a"), {"a": np.arange(2)}, np.zeros((2, 2))),
     r"NamedArray: repeated axis names in \('a', 'a'\)"),
    (lambda: NamedArray(("a",), {"a": np.arange(2)}, np.zeros((2, 2))),
     r"NamedArray: data has 2 axes but dims are \('a',\)"),
    (lambda: NamedArray(("a",), {}, np.zeros(2)),
     r"NamedArray: axis 'a' has length 2 but its coordinates have None"),
    (lambda: NamedArray(("a",), {"a": np.arange(3)}, np.zeros(2)),
     r"NamedArray: axis 'a' has length 2 but its coordinates have 3"),
    (lambda: _arr().isel(speed=0), r"no axis 'speed'; axes are 'R1.R', 'time'"),
    (lambda: _arr().sel(time=0.25), r"axis 'time' has no coordinate 0.25; it has 0.0, 0.5, 1.0$"),
    (lambda: NamedArray(("k",), {"k": np.arange(12.0)}, np.zeros(12)).sel(k=99.0),
     r"axis 'k' has no coordinate 99.0; it has 0.0, 1.0, .*, 9.0 \.\.\.$"),
])
def test_named_array_errors(make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SweepError, match=message):
        make()


def test_named_array_to_xarray_or_how_to_get_it() -> None:
    try:
        import xarray  # noqa: F401
    except ImportError:
        with pytest.raises(SweepError, match=r"^to_xarray needs xarray: pip install xarray$"):
            _arr().to_xarray()
    else:
        x = _arr().to_xarray()
        assert x.dims == ("R1.R", "time") and float(x.sel({"R1.R": 2.0, "time": 1.0})) == 4.0


# ------------------------------------------------------------------------------ sweep
def _rc():  # type: ignore[no-untyped-def]
    from bondgraph.library import rc_circuit
    return rc_circuit(R=1.0, C=1.0).compile()


@pytest.mark.parametrize("kw, message", [
    ({"t_span": (1.0, 1.0)}, r"t_span must increase, got \(1.0, 1.0\)"),
    ({"integrator": "rk4"}, r"integrator must be FixedStep\(dt\) or Adaptive\(\), got 'rk4'"),
    ({"t_eval": [0.5, 0.2]}, r"t_eval must increase strictly within t_span \(0.0, 1.0\)"),
    ({"t_eval": [0.0, 2.0]}, r"t_eval must increase strictly within t_span \(0.0, 1.0\)"),
    ({"signals": ["R.q"]}, r"cannot record 'R.q': it is no state, output or input of 'rc'; "
                           r"known: C.v"),
    ({"signals": []}, r"signals is empty: name at least one state, output or input to record"),
    ({"chunk_size": 0}, r"chunk_size must be a positive integer, got 0"),
    ({"chunk_size": True}, r"chunk_size must be a positive integer, got True"),
    ({"workers": 0}, r"workers must be a positive integer, got 0"),
])
def test_sweep_argument_errors(kw: dict, message: str) -> None:
    from bondgraph.batch import sweep
    args = {"t_span": (0.0, 1.0), "inputs": {"V": 1.0}, "progress": False, **kw}
    with pytest.raises(SweepError, match=message):
        sweep(_rc(), grid({"R.R": [1.0, 2.0]}), **args)


def test_sweep_records_an_input_and_names_unknown_signals_by_key() -> None:
    from bondgraph.batch import sweep
    res = sweep(_rc(), grid({"R.R": [1.0, 2.0]}), (0.0, 1.0), inputs={"V": 1.0},
                t_eval=[0.0, 1.0], signals=["C.v", "V"], progress=False)
    assert res.signals == ("C.v", "V")
    assert res["V"].data.tolist() == [[1.0, 1.0], [1.0, 1.0]]      # the held input
    v1 = res["C.v"].sel({"R.R": 2.0}).data                        # tau = R C = 2 s
    assert v1[-1] == pytest.approx(1 - math.exp(-0.5), rel=1e-5)
    with pytest.raises(KeyError, match=r"no signal 'C.q' in the sweep; recorded: C.v, V"):
        res["C.q"]


@pytest.mark.parametrize("kw, message", [
    ({"dt": 0.0}, r"FixedStep: dt must be a positive number of seconds, got 0.0"),
    ({"dt": 1e-3, "method": "rk4"}, r"FixedStep: method must be a Method, got 'rk4'"),
    ({"dt": 1e-3, "substeps": 0}, r"FixedStep: substeps must be a positive integer, got 0"),
])
def test_fixed_step_settings(kw: dict, message: str) -> None:
    from bondgraph import SimulationError
    from bondgraph.batch import FixedStep
    with pytest.raises(SimulationError, match=message):
        FixedStep(**kw)
