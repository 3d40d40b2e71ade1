"""``simulate``'s remaining paths, against closed forms: a system without states (only its
outputs of the inputs), a math-module domain error inside the model becoming a FAILED result at
the time it happened, malformed events and frictions, non-finite output instants, and the plot
of a result (one axis per signal, or all on a given axis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from bondgraph import Input, ModelError, SimulationError, Status, simulate
from bondgraph.library import rc_circuit
from bondgraph.odesystem import ODESystem
from bondgraph.symbols import Output, StateVar, real_symbol


def test_a_system_without_states_gives_its_outputs_of_the_inputs() -> None:
    u = Input("u")
    s = ODESystem("gain", (), (u,), (), (), (Output("y", 3 * u.symbol),))
    res = simulate(s, (0.0, 1.0), inputs={"u": lambda t: 2.0 * t}, t_eval=[0.0, 0.5, 1.0])
    assert res.status is Status.SUCCESS
    assert res["y"].tolist() == pytest.approx([0.0, 3.0, 6.0], abs=1e-15)


@pytest.mark.parametrize("x0", [0.5, 0.5037])
def test_a_domain_error_inside_the_model_keeps_the_trajectory_up_to_it(x0: float) -> None:
    # x' = -1 + 1e-300 sqrt(x): x = x0 - t (the sqrt term is below any rounding) until x < 0,
    # where the square root of the state is a math-module domain error
    x = real_symbol("x")
    s = ODESystem("sink", (StateVar("x", x, x0),), (), (),
                  (-1 + sympy.Float(1e-300) * sympy.sqrt(x),))
    res = simulate(s, (0.0, 1.0), method="RK45", max_step=1e-2)
    assert res.status is Status.FAILED
    assert res.message.startswith(f"system 'sink': RK45 failed at t={x0:.2f}")
    assert "raised ValueError: math domain error (state x=-" in res.message
    # the output points before the failure (every 2 ms from 0), then the failing state
    t, xs = res.t[:-1], res["x"][:-1]
    assert t[0] == 0.0 and x0 - 4e-3 < t[-1] <= x0     # up to within two points of x = 0
    assert np.allclose(np.diff(t), 2e-3, rtol=0, atol=1e-12)
    assert np.allclose(xs, x0 - t, rtol=0, atol=1e-12) and np.all(xs >= -1e-12)
    assert x0 <= res.t[-1] < x0 + 0.011 and res["x"][-1] < 0


def test_malformed_events_and_frictions() -> None:
    from bondgraph.events import Event
    s = rc_circuit().compile()
    with pytest.raises(ModelError, match=r"events= takes bondgraph.events.Event objects, got "
                                         r"'C.v > 1'"):
        simulate(s, (0.0, 1.0), inputs={"V": 1.0}, events=["C.v > 1"])  # type: ignore[list-item]
    ev = Event("full", real_symbol("C.v") - 0.5)
    with pytest.raises(ModelError, match=r"two events are named 'full'; give each a distinct "
                                         r"name"):
        simulate(s, (0.0, 1.0), inputs={"V": 1.0}, events=[ev, ev])
    with pytest.raises(ModelError, match=r"frictions= takes bondgraph.events.StickSlip objects, "
                                         r"got 3"):
        simulate(s, (0.0, 1.0), inputs={"V": 1.0}, frictions=[3])      # type: ignore[list-item]


def test_non_finite_output_instants_are_refused() -> None:
    with pytest.raises(SimulationError, match=r"t_eval contains non-finite times"):
        simulate(rc_circuit().compile(), (0.0, 1.0), inputs={"V": 1.0}, t_eval=[0.0, math.nan])


def test_plot_one_axis_per_signal_or_all_on_one() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s = rc_circuit(R=1.0, C=1.0).compile()
    res = simulate(s, (0.0, 1.0), inputs={"V": 1.0}, t_eval=np.linspace(0, 1, 11))
    axes = res.plot()
    assert [a.get_ylabel() for a in axes] == list(s.state_names + s.output_names)
    line = axes[0].get_lines()[0]
    assert np.allclose(line.get_ydata(), 1 - np.exp(-line.get_xdata()), atol=1e-6)
    assert axes[-1].get_xlabel() == "time [s]"
    fig, ax = plt.subplots()
    assert res.plot(["C.v"], ax=ax, color="k") == [ax]
    assert ax.get_lines()[0].get_color() == "k"
    plt.close("all")
