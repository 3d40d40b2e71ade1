"""Breakaway from rest: the voltage at which the stage starts to move, against a hand calculation.

Hand calculation (at rest there is no back-EMF, the current settles at ``i = V / R`` within
``L / R`` ~ 0.1 ms): the motor torque ``Ka i`` reaches the nut through the gear and the screw with
their *driving* efficiencies (the motor is the active side at rest), so the nut pushes with
``F = Ka Kg eta_g xi V / (R p)``, ``p = r_s tan(lam)``. The carriage breaks away when ``F``
exceeds the breakaway force ``Fs`` of that direction: ``V_b = Fs R p / (Ka Kg eta_g xi)``. The
back-driven efficiencies (and self-locking, ``xi_back <= 0``) play no part: they matter only once
the nut drives the shaft.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph.stickslip import StickSlipStepper
from stages import TABLE2
from stages.model import FrictionModel, build_stage

# a set with every constant distinct, so a wrong product shows: Ka != Kb, a lossy gear
P = TABLE2.replace(R=6.0, Kb=0.025, Ka=0.021, eta_g=0.9, eta_g_back=0.8,
                   Fc_pos=900.0, Fs_pos=1000.0, vs_pos=2.5e-3, b_pos=4e4,
                   Fc_neg=1050.0, Fs_neg=1300.0, vs_neg=2.5e-3, b_neg=1e5,
                   friction_exponent=0.0)


def _hand(p, direction: int) -> float:
    fs = p.Fs_pos if direction > 0 else p.Fs_neg
    lead_ratio = p.r_s * math.tan(p.lam)
    return fs * p.R * lead_ratio / (p.Ka * p.Kg * p.eta_g * p.xi)


@pytest.fixture(scope="module")
def stage():
    return build_stage(P, friction=FrictionModel.STICK_SLIP)


def _travel(stage, p, V: float, T: float = 0.05) -> float:
    """Carriage travel [m] after ``T`` s at constant ``V`` from rest (Karnopp stick-slip)."""
    st = StickSlipStepper(stage.system, stage.friction_input, stage.velocity_output,
                          p.friction_law(), 1e-3, 8, stage.parameter_values(p))
    x = list(stage.initial_state())
    u = [0.0] * len(stage.system.input_names)
    u[stage.system.input_names.index(stage.voltage_input)] = V
    for _ in range(int(T / 1e-3)):
        x = st.step_list(x, list(u))
    return x[stage.system.state_names.index(stage.position_state)]


def test_hand_formula_matches_params_method():
    for d in (1, -1):
        assert P.breakaway_voltage(d) == pytest.approx(_hand(P, d), rel=1e-12)


@pytest.mark.parametrize("direction", [1, -1])
def test_breakaway_voltage_from_rest(stage, direction):
    vb = _hand(P, direction)
    assert abs(_travel(stage, P, 0.97 * direction * vb)) < 1e-8          # held (< 0.2 counts)
    assert direction * _travel(stage, P, 1.03 * direction * vb) > 1e-6   # breaks away


@pytest.mark.parametrize("xi_back", [0.74, 0.0, -0.3])
def test_self_locking_never_eases_breakaway(stage, xi_back):
    p = P.replace(xi_back=xi_back)
    vb = _hand(p, 1)
    assert abs(_travel(stage, p, 0.97 * vb)) < 1e-8
    assert _travel(stage, p, 1.03 * vb) > 1e-6


def test_ka_and_kb_act_separately(stage):
    """Terminal speed beyond the band: Ka sets the thrust, Kb the back-EMF (hand balance)."""
    V = 20.0
    x = _travel(stage, P, V, T=0.6) - _travel(stage, P, V, T=0.5)
    v = x / 0.1
    p = P
    lr = p.r_s * math.tan(p.lam)
    alpha = p.Ka * p.Kg * p.eta_g * p.xi / (p.R * lr)   # thrust per volt [N/V]
    beta = alpha * p.Kb * p.Kg / lr                      # back-EMF damping [N*s/m]
    v_hand = (alpha * V - p.Fc_pos) / (beta + p.b_pos)   # alpha V - beta v = Fc + b v
    assert v == pytest.approx(v_hand, rel=2e-3)
