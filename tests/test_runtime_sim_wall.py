"""The sim backend's wall: the contact force enters the wall-free compiled plant through the load
input, updated at every RK4 substep. Checked against an independent continuous-time reference:
the wall-free stage's right-hand side with the contact law of ``stages.obstruction.Wall``
(written here from its docstring) inside the ODE, integrated by scipy's adaptive Radau solver
at tight tolerance; and against the statics of a carriage pressed into the wall."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stages import build_stage
from stages.faults import WallFault
from stages.obstruction import Wall
from stages.runtime.backends.sim import SimConfig, SimStage, true_params
from stages.runtime.interfaces import VirtualClock

WALL = Wall(position=0.15e-3, side=1, t_on=0.0)
VOLTS = 12.0
T_END = 0.25


def _contact(wall: Wall, x: float, v: float) -> float:
    """Force of the wall on the carriage [N], positive towards -x (the docstring's law)."""
    d = wall.side * (x - float(wall.position or 0.0))
    s = min(max(d / wall.smoothing, 0.0), 1.0)
    ramp = wall.smoothing * s ** 2 / 2 + max(d - wall.smoothing, 0.0)
    sigma = s ** 2 * (3 - 2 * s)
    return wall.side * (wall.stiffness * ramp + wall.damping * sigma * v * wall.side)


def _backend_run(wall: Wall) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    clock = VirtualClock()
    stage = SimStage(SimConfig(realtime=False, current_noise=0.0, faults=WallFault(wall)), clock)
    stage.enable()
    stage.set_voltage(VOLTS)
    t, x, f = [], [], []
    for k in range(1, int(round(T_END / 1e-3)) + 1):
        clock.sleep_until(k * 1e-3)
        stage.read_encoder()                     # advances the plant to the clock
        t.append(stage.t)
        x.append(stage.position)
        f.append(stage.contact_force)
    stage.close()
    return np.array(t), np.array(x), np.array(f)


def test_wall_force_through_the_load_input_matches_a_continuous_reference() -> None:
    p = true_params()
    model = build_stage(p)
    sysm = model.system
    from bondgraph.numeric import numeric_functions
    nf = numeric_functions(sysm)
    pv = sysm.parameter_vector(model.parameter_values(p))
    ix = sysm.state_index(model.position_state)
    iy = sysm.output_names.index(model.velocity_output)

    def rhs(_t: float, x: np.ndarray) -> list[float]:
        v = float(nf.outputs_scalar(list(x), [VOLTS, 0.0], pv)[iy])
        return [float(r) for r in nf.rhs_scalar(list(x), [VOLTS, _contact(WALL, x[ix], v)],
                                                 pv)]

    t, x, f = _backend_run(WALL)
    ref = solve_ivp(rhs, (0.0, T_END), model.initial_state(0.0).tolist(), method="Radau",
                    t_eval=t, rtol=1e-9, atol=1e-12, max_step=2e-4)
    assert ref.success
    xr = ref.y[ix]
    touch = np.flatnonzero(f > 0.0)
    assert touch.size and 0.01 < t[touch[0]] < 0.15       # it reaches the wall
    # under one encoder count (47.6 nm) all along, the impact included (a force held over each
    # substep instead of Heun's mean would be 0.18 um off at the impact)
    assert np.max(np.abs(x - xr)) < 40e-9                 # [m]
    vr = [float(nf.outputs_scalar(list(ref.y[:, k]), [VOLTS, 0.0], pv)[iy])
          for k in range(t.size)]
    fr = np.array([_contact(WALL, xr[k], vr[k]) for k in range(t.size)])
    pressed = t > t[touch[0]] + 0.05                      # settled against the wall
    np.testing.assert_allclose(f[pressed], fr[pressed], rtol=2e-3)


def test_a_carriage_pressed_into_the_wall_holds_the_back_driven_motor_force() -> None:
    t, x, f = _backend_run(WALL)
    p = true_params()
    pressed = t > 0.15
    # Pressed into the wall the carriage is nearly at rest: no back-EMF, i = V / R, and the
    # lossless drive-train force is tau / (r_s tan(lambda) / Kg). The compressed wall pushes the
    # carriage slowly back (it creeps towards -x), so power flows from the wall into the motor
    # and the lead screw's back-drive efficiency sets the force: F = ideal / (eta_back xi_back),
    # plus at most the static friction band while it still creeps.
    ideal = p.Ka * VOLTS / p.R * p.Kg / (p.r_s * math.tan(p.lam))
    back = ideal / (p.eta_g_back * p.xi_back)
    assert np.all(np.diff(x[pressed]) < 0.0)                       # creeping back
    assert np.all((back < f[pressed]) & (f[pressed] < back + p.Fs_neg))
    assert f[-1] == pytest.approx(back, rel=0.02)


def test_a_gap_wall_is_placed_at_its_onset_and_removed_at_its_end() -> None:
    clock = VirtualClock()
    wall = Wall(gap=20e-6, side=1, t_on=0.05, t_off=0.2)
    stage = SimStage(SimConfig(realtime=False, current_noise=0.0, faults=WallFault(wall)), clock)
    stage.enable()
    stage.set_voltage(VOLTS)
    clock.sleep_until(0.05)
    stage.read_encoder()
    x_on = stage.position
    clock.sleep_until(0.19)
    stage.read_encoder()
    f = stage.contact_force
    assert f > 0.0                                               # held at the wall, F / k in it
    assert stage.position == pytest.approx(x_on + 20e-6 + f / wall.stiffness, abs=1e-6)
    clock.sleep_until(0.25)
    stage.read_encoder()
    assert stage.contact_force == 0.0 and stage.position > x_on + 100e-6     # gone: it moves on
    stage.close()
