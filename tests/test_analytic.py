"""Simulated trajectories against closed-form solutions of the physics.

RC charging, the undamped LC oscillator (energy conservation and the exact solution), a DC motor
voltage step (second order, two time constants), the fixed-step steppers, and zero-order-hold
pulse trains (piecewise exponential solution).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from bondgraph import Input, Method, Sampled, Stepper, simulate
from bondgraph.components import (Capacitor, DCMotor, Ground, Inductor, Model, Resistor,
                                  SpeedSensor, VoltageSource)

R_RC, C_RC = 1e3, 1e-6          # tau = 1 ms
TAU = R_RC * C_RC


def _rc():  # type: ignore[no-untyped-def]
    m = Model("rc")
    src = m.add(VoltageSource("src", v=Input("V")))
    r = m.add(Resistor("R", R=R_RC))
    cap = m.add(Capacitor("C", C=C_RC))
    gnd = m.add(Ground("gnd"))
    m.connect(src.p, r.p)
    m.connect(r.n, cap.p)
    m.connect(cap.n, src.n, gnd.p)
    return m.compile()


@pytest.fixture(scope="module")
def rc():  # type: ignore[no-untyped-def]
    return _rc()


# ------------------------------------------------------------------------------ RC
def test_rc_charging(rc) -> None:  # type: ignore[no-untyped-def]
    """v_C(t) = V (1 - exp(-t / RC)) from v_C(0) = 0."""
    V = 5.0
    t = np.linspace(0.0, 8 * TAU, 401)
    res = simulate(rc, (0.0, t[-1]), inputs={"V": V}, t_eval=t)
    np.testing.assert_allclose(res.t, t)
    np.testing.assert_allclose(res["C.v"], V * (1 - np.exp(-t / TAU)), rtol=0, atol=1e-6 * V)


def test_rc_parameter_override_changes_time_constant(rc) -> None:  # type: ignore[no-untyped-def]
    """params= takes effect without recompiling: tau = R' C."""
    V, R2 = 1.0, 3e3
    t = np.linspace(0.0, 5 * R2 * C_RC, 201)
    res = simulate(rc, (0.0, t[-1]), inputs={"V": V}, t_eval=t, params={"R.R": R2})
    np.testing.assert_allclose(res["C.v"], V * (1 - np.exp(-t / (R2 * C_RC))), atol=1e-6)


def test_rk4_stepper_against_rc_solution(rc) -> None:  # type: ignore[no-untyped-def]
    """RK4 on the linear RC: one step multiplies the error by R4(z) = 1+z+z^2/2+z^3/6+z^4/24,
    z = -h/tau, exactly; and its global error against exp() falls by 2^4 when h halves."""
    V = 5.0
    n_steps, dt = 100, 1e-4  # 10 tau
    t = dt * np.arange(1, n_steps + 1)
    exact = V * (1 - np.exp(-t / TAU))
    errors = []
    for substeps in (1, 2):
        st = Stepper(rc, dt, Method.RK4, substeps=substeps)
        x, xs = [0.0], []
        for _ in range(n_steps):
            x = st.step(x, [V])
            xs.append(x[0])
        z = -dt / substeps / TAU
        R4 = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
        discrete = V * (1 - R4 ** (substeps * np.arange(1, n_steps + 1)))
        np.testing.assert_allclose(xs, discrete, rtol=0, atol=1e-12 * V)
        errors.append(np.max(np.abs(np.array(xs) - exact)))
    assert errors[0] < 1e-6 * V
    assert 14.0 < errors[0] / errors[1] < 18.0  # fourth order


# ------------------------------------------------------------------------------ LC
L_LC, C_LC, I0 = 0.1, 1e-3, 1.0
W_LC = 1 / np.sqrt(L_LC * C_LC)
PERIOD = 2 * np.pi / W_LC


@pytest.fixture(scope="module")
def lc():  # type: ignore[no-untyped-def]
    m = Model("lc")
    ind = m.add(Inductor("L", L=L_LC, i0=I0))
    cap = m.add(Capacitor("C", C=C_LC))
    gnd = m.add(Ground("gnd"))
    m.connect(ind.p, cap.p)
    m.connect(ind.n, cap.n, gnd.p)
    return m.compile()


def _energy(lc, x) -> np.ndarray:  # type: ignore[no-untyped-def]
    x = np.asarray(x)
    i, v = x[lc.state_index("L.i")], x[lc.state_index("C.v")]
    return 0.5 * L_LC * i**2 + 0.5 * C_LC * v**2


def test_lc_conserves_energy_over_100_periods(lc) -> None:  # type: ignore[no-untyped-def]
    """Undamped LC from i(0) = I0: i = I0 cos(wt), v_C = -L I0 w sin(wt); energy constant."""
    t = np.linspace(0.0, 100 * PERIOD, 20001)
    res = simulate(lc, (0.0, t[-1]), t_eval=t, method="DOP853", rtol=1e-12, atol=1e-14)
    E = _energy(lc, res.x)
    E0 = 0.5 * L_LC * I0**2
    assert np.max(np.abs(E / E0 - 1)) < 1e-6
    np.testing.assert_allclose(res["L.i"], I0 * np.cos(W_LC * t), atol=1e-6 * I0)
    v_amp = L_LC * I0 * W_LC
    np.testing.assert_allclose(res["C.v"], -v_amp * np.sin(W_LC * t), atol=1e-6 * v_amp)


def test_trapezoidal_stepper_conserves_lc_energy(lc) -> None:  # type: ignore[no-untyped-def]
    """The trapezoidal rule is a Cayley transform: for the LC it is an exact rotation by
    2 atan(w h / 2) per step in energy coordinates, so the energy stays constant; RK4 at the
    same step loses energy measurably (the check can fail)."""
    h = PERIOD / 40
    n = 40 * 100
    E0 = 0.5 * L_LC * I0**2
    trap = Stepper(lc, h, Method.TRAPEZOIDAL)
    rk4 = Stepper(lc, h, Method.RK4)
    x_t = x_r = lc.x0
    worst_t = 0.0
    for _ in range(n):
        x_t = trap.step(x_t, [])
        x_r = rk4.step(x_r, [])
        worst_t = max(worst_t, abs(_energy(lc, x_t) / E0 - 1))
    assert worst_t < 1e-6
    assert abs(_energy(lc, x_r) / E0 - 1) > 1e-5  # RK4 is dissipative at this step
    theta = n * 2 * np.arctan(W_LC * h / 2)
    i_exp = I0 * np.cos(theta)
    v_exp = -L_LC * I0 * W_LC * np.sin(theta)
    np.testing.assert_allclose(x_t[lc.state_index("L.i")], i_exp, atol=1e-8)
    np.testing.assert_allclose(x_t[lc.state_index("C.v")], v_exp, atol=1e-8 * L_LC * W_LC)


# ------------------------------------------------------------------------------ DC motor
@pytest.mark.parametrize("R,L,k,J", [
    (0.399, 0.556e-3, 0.03525, 46.1e-7),  # the paper's motor alone: underdamped (complex roots)
    (0.399, 0.556e-3, 0.03525, 1e-4),     # with a load inertia: two real time constants
])
def test_dc_motor_voltage_step(R: float, L: float, k: float, J: float) -> None:
    """L di/dt = V - R i - k w, J dw/dt = k i, from rest, V step at t = 0.

    Characteristic polynomial L J s^2 + R J s + k^2 with roots s1, s2 (time constants
    -1/s1, -1/s2):  w(t) = V/k [1 + (s2 e^{s1 t} - s1 e^{s2 t}) / (s1 - s2)],
                    i(t) = V/L (e^{s1 t} - e^{s2 t}) / (s1 - s2)."""
    V = 24.0
    m = Model("dcm")
    src = m.add(VoltageSource("src", v=Input("V")))
    gnd = m.add(Ground("gnd"))
    mot = m.add(DCMotor("motor", R=R, L=L, k=k, J=J))
    tach = m.add(SpeedSensor("tach"))
    m.connect(src.p, mot.p)
    m.connect(mot.n, src.n, gnd.p)
    m.connect(mot.shaft, tach.flange)
    sys_ = m.compile()

    s1, s2 = np.roots([L * J, R * J, k**2]).astype(complex)
    t_end = 8 / min(-s1.real, -s2.real)
    t = np.linspace(0.0, t_end, 801)
    e1, e2 = np.exp(s1 * t), np.exp(s2 * t)
    w = (V / k * (1 + (s2 * e1 - s1 * e2) / (s1 - s2))).real
    i = (V / L * (e1 - e2) / (s1 - s2)).real
    res = simulate(sys_, (0.0, t_end), inputs={"V": V}, t_eval=t)
    for ours, exact in ((res["motor.L.i"], i), (res["motor.rotor.w"], w), (res["tach.w"], w)):
        span = np.ptp(exact)
        assert np.max(np.abs(ours - exact)) < 1e-6 * span
    assert abs(w[-1] - V / k) < 1e-2 * V / k  # settled at the no-load speed


# ------------------------------------------------------------------------------ ZOH pulses
def _pulse_train(n: int, period: float, width: float = 1e-3, amp: float = 5.0,
                 offset: float = 0.35e-3) -> tuple[np.ndarray, np.ndarray]:
    starts = offset + period * np.arange(n)
    times = np.concatenate([[0.0], np.column_stack([starts, starts + width]).ravel()])
    values = np.concatenate([[0.0], np.tile([amp, 0.0], n)])
    return times, values


def _rc_piecewise(times: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Exact RC response to a zero-order-hold input: on [t_k, t_k+1) with u = u_k,
    v(t) = u_k + (v(t_k) - u_k) exp(-(t - t_k) / tau)."""
    out = np.empty_like(t)
    v = 0.0
    edges = np.append(times[1:], np.inf)
    for a, b, u in zip(times, edges, values):
        sel = (t >= a) & (t < b)
        out[sel] = u + (v - u) * np.exp(-(t[sel] - a) / TAU)
        if np.isfinite(b):
            v = u + (v - u) * np.exp(-(b - a) / TAU)
    return out


@pytest.mark.parametrize("n_out", [2001, 11])
def test_sampled_zoh_pulse_train_on_rc(rc, n_out: int) -> None:  # type: ignore[no-untyped-def]
    """Ten 1 ms pulses, 3 ms apart, not aligned with the output grid; with only 11 output
    instants the pulses fall between outputs and are still all integrated."""
    times, values = _pulse_train(10, 3e-3)
    t_end = times[-1] + 2e-3
    t = np.linspace(0.0, t_end, n_out)
    res = simulate(rc, (0.0, t_end), inputs={"V": Sampled(times, values)}, t_eval=t)
    exact = _rc_piecewise(times, values, t)
    np.testing.assert_allclose(res["C.v"], exact, rtol=0, atol=1e-6)
    held = values[np.searchsorted(times, t, side="right") - 1]
    np.testing.assert_array_equal(res["V"], held)  # the input as applied is the held sample


def test_sampled_zoh_many_jumps_bounded_step(rc, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Above the segment limit the solver is not restarted at each jump but its step is bounded
    by the sample interval; lower the limit so a short pulse train takes that path."""
    monkeypatch.setattr(sys.modules["bondgraph.simulate"], "_SEGMENT_LIMIT", 5)
    times, values = _pulse_train(10, 3e-3)
    t_end = times[-1] + 2e-3
    t = np.linspace(0.0, t_end, 11)
    res = simulate(rc, (0.0, t_end), inputs={"V": Sampled(times, values)}, t_eval=t)
    np.testing.assert_allclose(res["C.v"], _rc_piecewise(times, values, t), rtol=0, atol=1e-6)
