"""The compiled PD loop against the same loop written in Python over bondgraph's Stepper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph import Method, ModelError, Stepper, SimulationError
from bondgraph.codegen.cffi_build import compiler_available
from bondgraph.codegen.closed_loop import DiscretePD, compile_closed_loop

from test_codegen_backends import stage_model

pytestmark = pytest.mark.skipif(not compiler_available(), reason="no C compiler or cffi")

DT = 1e-3
COUNTS = 2048 / 0.002          # encoder resolution: 2048 counts per 2 mm lead [1/m]


def python_loop(system, ref, pd, substeps, p=None, delay=True):  # type: ignore[no-untyped-def]
    """The reference implementation: Stepper RK4 plus the controller in plain Python."""
    st = Stepper(system, DT, Method.RK4, substeps, params=p)
    ipos = system.state_names.index("encoder.s")
    lo, hi = pd.limits
    x = system.x0.tolist()
    pending, eprev, pos, cmd, meas = 0.0, 0.0, [], [], []
    for k, r in enumerate(ref):
        y = x[ipos]
        pos.append(y)
        yq = math.floor(y * pd.counts_per_unit + 0.5) / pd.counts_per_unit
        e = r - yq
        d = 0.0 if k == 0 else (e - eprev) / DT
        eprev = e
        c = min(max(pd.kp * e + pd.kd * d, lo), hi)
        a = pending if delay else c
        pending = c
        cmd.append(a)
        meas.append(yq)
        x = st.step_list(x, [a, 0.0])
    pos.append(x[ipos])
    return np.array(pos), np.array(cmd), np.array(meas)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):  # type: ignore[no-untyped-def]
    s = stage_model()
    loop = compile_closed_loop(s, actuator="V", position="encoder.s", substeps=8,
                               cache=tmp_path_factory.mktemp("bgloop"))
    t = np.arange(1500) * DT
    ref = 0.004 * np.sin(2 * np.pi * 0.2 * t) + 0.002 * (t > 0.3)
    return s, loop, ref


@pytest.mark.parametrize("delay", [True, False])
def test_compiled_loop_matches_python_loop(setup, delay) -> None:  # type: ignore[no-untyped-def]
    s, loop, ref = setup
    pd = DiscretePD(kp=5e4, kd=200.0, u_max=24.0, counts_per_unit=COUNTS, delay=delay)
    res = loop.run(ref, pd, dt=DT)
    pos, cmd, meas = python_loop(s, ref, pd, 8, delay=delay)
    np.testing.assert_allclose(res.position, pos, rtol=0, atol=1e-9 * np.max(np.abs(pos)))
    np.testing.assert_allclose(res.command, cmd, rtol=0, atol=1e-9 * 24.0)
    np.testing.assert_allclose(res.measured, meas, rtol=0, atol=1e-12)
    # the features under test are exercised: saturation, quantisation, tracking
    assert np.any(np.abs(res.command) == 24.0) and np.any(np.abs(res.command) < 24.0)
    assert np.any(res.measured != res.position[:-1])
    np.testing.assert_allclose(res.measured * COUNTS, np.round(res.measured * COUNTS), atol=1e-6)
    assert np.max(np.abs(ref[-500:] - res.position[-501:-1])) < 2e-4  # 0.2 mm while the stage follows


def test_run_many_equals_single_runs(setup) -> None:  # type: ignore[no-untyped-def]
    s, loop, ref = setup
    pd = DiscretePD(kp=5e4, kd=200.0, u_max=24.0, counts_per_unit=COUNTS)
    kp = np.array([2e4, 5e4, 1e5])
    P = np.tile(s.parameter_vector(), (3, 1))
    P[:, s.parameter_index("carriage.m")] = [1.0, 1.37, 2.0]
    many = loop.run_many(ref, pd, dt=DT, kp=kp, p=P, record=True)
    for r in range(3):
        one = loop.run(ref, DiscretePD(kp=kp[r], kd=200.0, u_max=24.0, counts_per_unit=COUNTS),
                       dt=DT, p=P[r])
        np.testing.assert_array_equal(many.position[r], one.position)
        np.testing.assert_allclose(many.rms_error[r],
                                   np.sqrt(np.mean((ref - one.position[:-1]) ** 2)), rtol=1e-12)
        pos, _, _ = python_loop(s, ref, DiscretePD(kp=kp[r], kd=200.0, u_max=24.0,
                                                     counts_per_unit=COUNTS), 8,
                                p={"carriage.m": P[r, s.parameter_index("carriage.m")]})
        np.testing.assert_allclose(many.position[r], pos, atol=1e-9 * np.max(np.abs(pos)))


def test_bad_arguments_are_reported(setup) -> None:  # type: ignore[no-untyped-def]
    s, loop, ref = setup
    with pytest.raises(ModelError, match="'nope' is neither a state nor an output"):
        compile_closed_loop(s, actuator="V", position="nope")
    with pytest.raises(SimulationError, match="u_min .* must be below u_max"):
        DiscretePD(kp=1.0, kd=0.0, u_max=-1.0)
    with pytest.raises(SimulationError, match="counts_per_unit must be >= 0"):
        DiscretePD(kp=1.0, kd=0.0, u_max=1.0, counts_per_unit=-2.0)
