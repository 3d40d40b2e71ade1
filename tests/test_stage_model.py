"""The stage model: parameter sets, the compiled ODE against the hand derivation of Eq. (1)-(4)
with energy-consistent lead-screw terms (TARGETS.md), open-loop behaviour vs the paper's numbers,
encoder quantisation, the wall obstruction."""

import json
import math

import numpy as np
import pytest
import sympy

from bondgraph import simulate
from stages import (CALIBRATED, TABLE2, Encoder, FrictionModel, Obstruction, StageModelError,
                    StageParameterError, StageParams, Wall, build_stage)

sym = sympy.Symbol


def S(name):
    return sympy.Symbol(name, real=True)


@pytest.fixture(scope="module")
def smooth():
    return build_stage(CALIBRATED)


@pytest.fixture(scope="module")
def karnopp():
    return build_stage(CALIBRATED, friction=FrictionModel.STICK_SLIP)


# ------------------------------------------------------------------------------ parameter sets
def test_table2_is_the_paper_literally():
    t = TABLE2
    assert (t.L, t.R, t.Kb, t.Ka, t.Kg) == (0.556e-3, 0.399, 0.03525, 0.03525, 21.0)
    assert t.J == pytest.approx(46.1e-3 * 1e-4)            # 46.1 g*cm^2 in kg*m^2
    assert (t.lam, t.m, t.r_s, t.xi, t.mu_s) == (0.0794, 1.37, 4e-3, 0.79, 0.02)
    assert "rotor inertia" in t.info["J"].description
    # TARGETS.md: r_s tan(lam) = 0.318 mm/rad (a 2 mm lead); frictionless no-load 10.32 mm/s
    assert t.screw_ratio == pytest.approx(0.318e-3, rel=2e-3)
    assert 24.0 * t.screw_ratio / (t.Kb * t.Kg) == pytest.approx(10.32e-3, rel=2e-3)


def test_every_calibrated_value_has_unit_and_provenance():
    for name, info in CALIBRATED.info.items():
        assert info.unit and info.description and info.fitted_to, name


def test_params_roundtrip_json_and_replace(tmp_path):
    path = tmp_path / "p.json"
    p = CALIBRATED.replace(R=4.5, fitted_to="test")
    p.to_json(path)
    q = StageParams.from_json(path)
    assert q.values() == p.values() and q.info["R"].fitted_to == "test"
    assert CALIBRATED.R != 4.5  # immutable


def test_params_errors_name_the_parameter(tmp_path):
    with pytest.raises(StageParameterError, match="did you mean 'Kb'"):
        CALIBRATED.replace(Kbb=0.03)
    with pytest.raises(StageParameterError, match="'R' must be > 0"):
        CALIBRATED.replace(R=-1.0)
    with pytest.raises(StageParameterError, match="'xi' is an efficiency"):
        CALIBRATED.replace(xi=1.3)
    data = CALIBRATED.to_dict()
    data["parameters"]["L"]["unit"] = "F"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(StageParameterError, match=r"parameter 'L' \(its 'unit' entry\): \[F\] cannot be converted to \[H\]"):
        StageParams.from_json(path)


def test_build_errors():
    with pytest.raises(StageModelError, match="StageParams"):
        build_stage({"R": 1.0})
    stage = build_stage(CALIBRATED)
    with pytest.raises(StageModelError, match="friction_exponent is structural"):
        stage.parameter_values(CALIBRATED.replace(
            friction_exponent=1.0 if CALIBRATED.friction_exponent != 1.0 else 2.0))


# ------------------------------------------------------------------------------ Eq. (1)-(4)
def _hand(kappa, kappa_g=1):
    """Eq. (1)-(4), energy consistent: states i, w = Kg dtheta/dt; kappa = 1/xi driving (the
    screw), kappa_g = 1/eta_g (the gear); torque ``Ka i = (Ka/Kb) Kb i``."""
    i, w = S("motor.L.i"), S("motor.rotor.w")
    V, P = S("V"), S("P")
    L, R, k, J = S("motor.L.L"), S("motor.R.R"), S("motor.emf.k"), S("motor.rotor.J")
    Kg, m, rs, lam = S("gear.ratio"), S("carriage.m"), S("screw.r_s"), S("screw.lead_angle")
    Vs, Ff = S("hbridge.V_supply"), S("bearing.f")
    p = rs * sympy.tan(lam)                                   # Eq. (3): x = p theta
    eq1 = (sympy.Min(sympy.Max(V, -Vs), Vs) - R * i - k * Kg * (w / Kg)) / L
    T = S("motor.torque.ratio") * k * Kg * i                  # Eq. (2), Ka = ratio * Kb
    kk = kappa * kappa_g
    theta_dd = (T - p * kk * Ff - p * kk * P) / (J * Kg ** 2 + m * p ** 2 * kk)  # (4)
    return eq1, Kg * theta_dd, p * w / Kg


def test_compiled_ode_is_eq_1_to_4(karnopp):
    s = karnopp.system
    assert s.state_names == ("motor.L.i", "motor.rotor.w", "position.s")
    # the direction switch w = tanh(max(-P, 0) / power_reg)^2: 0 driving, 1 back-driven
    tanh_to = {"drive": 0, "back": 1}
    eta_d, eta_b = S("screw.eta_drive"), S("screw.eta_back")
    g_d, g_b = S("gear.eta_drive"), S("gear.eta_back")
    for regime, kappa, kappa_g in (("drive", 1 / eta_d, 1 / g_d), ("back", eta_b, g_b)):
        rhs = [f.replace(sympy.tanh, lambda a: tanh_to[regime]).xreplace(
            {sympy.Max(0, eta_b): eta_b, sympy.Max(0, g_b): g_b}) for f in s.rhs]
        for got, want in zip(rhs, _hand(kappa, kappa_g)):
            assert sympy.simplify(got - want) == 0, (regime, got, want)
    text = str(s)
    assert "motor.emf.k*motor.rotor.w" in text and "Min(hbridge.V_supply" in text


def test_smooth_model_uses_the_friction_law_in_eq_4(smooth):
    """Numerically: the smooth ODE equals Eq. (4) with F_f = the sliding law (v >> v_reg)."""
    s = smooth.system
    from bondgraph.numeric import BoundModel
    bm = BoundModel(s)
    p = CALIBRATED
    law = p.friction_law()
    pr = p.screw_ratio
    for v in (8e-3, -6e-3):
        w = v * p.Kg / pr
        i = 0.7
        x = [i, w, 0.0]
        u = [0.0] * len(s.inputs)
        u[s.input_names.index("V")] = 20.0
        got = bm.rhs_list(x, u)
        Ff = law.smooth(v, p.v_reg)     # the smooth law's own numeric formula
        kappa = 1 / p.xi
        theta_dd = (p.Ka * p.Kg * i - pr * kappa * Ff) / (p.J * p.Kg ** 2 + p.m * pr ** 2 * kappa)
        assert got[1] == pytest.approx(p.Kg * theta_dd, rel=1e-9)
        assert got[0] == pytest.approx((20.0 - p.R * i - p.Kb * w) / p.L, rel=1e-12)


# ------------------------------------------------------------------------------ open loop
def _settling(t, v, band=0.05):
    """Last exit from the +-5 % band (the paper gives no band for its 0.05-0.15 s)."""
    out = np.nonzero(np.abs(v - v[-1]) > band * abs(v[-1]))[0]
    return t[out[-1] + 1]


@pytest.mark.parametrize("V, v_paper", [(24.0, 12.2e-3), (-24.0, -10.3e-3)])
def test_calibrated_open_loop_reaches_the_papers_terminal_velocity(smooth, V, v_paper):
    r = simulate(smooth.system, (0, 0.6), inputs={"V": V, "P": 0.0},
                 t_eval=np.linspace(0, 0.6, 1201))
    v = r[smooth.velocity_output]
    assert v[-1] == pytest.approx(v_paper, rel=0.05)        # Fig. 2b
    assert 0.05 <= _settling(r.t, v) <= 0.15                # Sec. 4.1


def test_table2_literally_cannot_reach_12_2_mm_per_s(smooth):
    r = simulate(smooth.system, (0, 0.1), inputs={"V": 24.0, "P": 0.0},
                 params=smooth.parameter_values(TABLE2))
    v = r[smooth.velocity_output][-1]
    # TARGETS.md: with Kb Kg = 0.740 V s/rad the frictionless no-load speed at 24 V is
    # 24 / 0.740 * 2 mm / 2 pi = 10.32 mm/s, below the paper's measured 12.2 mm/s
    v_limit = 24.0 / (TABLE2.Kb * TABLE2.Kg) * 2e-3 / (2 * np.pi)
    assert v_limit == pytest.approx(10.32e-3, rel=1e-3)
    assert 0 < v < v_limit < 12.2e-3


def test_parameter_change_without_recompiling(smooth):
    fast = smooth.parameter_values(CALIBRATED.replace(b_pos=CALIBRATED.b_pos / 2))
    r1 = simulate(smooth.system, (0, 0.4), inputs={"V": 24.0, "P": 0.0})
    r2 = simulate(smooth.system, (0, 0.4), inputs={"V": 24.0, "P": 0.0}, params=fast)
    assert r2[smooth.velocity_output][-1] > r1[smooth.velocity_output][-1]


def test_load_force_opposes_positive_motion(smooth):
    """A load P that balances the stall force holds the carriage: P = xi Kg Ka (V/R) / p."""
    p = CALIBRATED
    P_stall = p.xi * p.Kg * p.Ka * (24.0 / p.R) / p.screw_ratio
    r = simulate(smooth.system, (0, 0.3), inputs={"V": 24.0, "P": 2 * P_stall})
    assert r[smooth.velocity_output][-1] < 0                 # pushed back


# ------------------------------------------------------------------------------ encoder
def test_encoder_counts():
    enc = Encoder.for_params(CALIBRATED)
    assert enc.counts_per_rev == 2000
    assert enc.counts_per_metre == pytest.approx(2000 * 21 / CALIBRATED.lead)
    x = np.linspace(-1e-3, 1e-3, 997)
    c = enc.counts(x)
    assert c.dtype == np.int64
    assert np.all(enc.position(c) <= x + 1e-15) and np.all(x < enc.position(c + 1))
    with pytest.raises(StageParameterError, match="quadrature"):
        Encoder(quadrature=3)


# ------------------------------------------------------------------------------ wall
def test_wall_stops_the_carriage_at_stall_force_over_stiffness():
    wall = Wall(position=0.3e-3, stiffness=1e8)
    st = build_stage(CALIBRATED, obstruction=Obstruction(wall=wall))
    assert st.wall_input == "wall.active"
    r = simulate(st.system, (0, 0.6), inputs={"V": 24.0, "P": 0.0, "wall.active": 1.0},
                 x0=st.initial_state(0.0), t_eval=[0.0, 0.6])
    p = CALIBRATED
    # held against the wall by a lossy screw, the nut force lies in the static range of the
    # screw: between xi * T / p (driving) and T / (p * xi_back) (back-driven), T = Kg Ka V / R
    T = p.Kg * p.Ka * 24.0 / p.R
    lo, hi = p.xi * T / p.screw_ratio, T / (p.screw_ratio * p.xi_back)
    x_end = r[st.position_output][-1]
    assert 0.3e-3 + lo / 1e8 <= x_end <= 0.3e-3 + hi / 1e8
    free = simulate(st.system, (0, 0.6), inputs={"V": 24.0, "P": 0.0, "wall.active": 0.0},
                    x0=st.initial_state(0.0), t_eval=[0.0, 0.6])
    assert free[st.position_output][-1] > 5e-3
    with pytest.raises(StageParameterError, match="side must be"):
        Wall(position=0.0, side=0)


def test_wall_contact_force_is_zero_off_the_wall_and_dissipative_on_it():
    from bondgraph import BoundModel
    k, c, delta, x_w = 1e8, 3e5, 1e-6, 0.3e-3
    wall = Wall(position=x_w, stiffness=k, damping=c, smoothing=delta)
    st = build_stage(CALIBRATED, obstruction=Obstruction(wall=wall))
    s = st.system
    bm = BoundModel(s, st.parameter_values())
    iw, iF = s.state_index("motor.rotor.w"), s.output_names.index("wall.force")
    p = CALIBRATED
    w_of = lambda v: v * p.Kg / p.screw_ratio  # noqa: E731  carriage velocity -> motor speed

    def state(x, v):
        return s.state_vector({"motor.L.i": 0.0, "motor.rotor.w": w_of(v), "position.s": x,
                               "wall.q": x})

    def force(x, v, gate=1.0):
        return bm.outputs(state(x, v), np.array([0.0, 0.0, gate]))[iF]

    def accel(x, v, gate=1.0):
        return bm.rhs(state(x, v), np.array([0.0, 0.0, gate]))[iw]

    # off the wall (and at the wall's surface) the contact does nothing, whatever the velocity
    for x in (x_w - 1e-3, x_w - 1e-6, x_w):
        for v in (-10e-3, 0.0, 10e-3):
            assert force(x, v) == 0.0
            assert accel(x, v) == accel(x, v, gate=0.0)
    # penetrating by d >> delta at rest: the spring alone, k (d - delta / 2) (C1 ramp-in)
    d = 20e-6
    assert force(x_w + d, 0.0) == pytest.approx(k * (d - delta / 2), rel=1e-12)
    # moving, the damper adds c v: it opposes the motion both ways (power c v^2 >= 0) ...
    for v in (-5e-3, 5e-3):
        assert force(x_w + d, v) - force(x_w + d, 0.0) == pytest.approx(c * v, rel=1e-9)
        # ... and in the dynamics it decelerates the carriage, more with more damping
        weak = build_stage(CALIBRATED, obstruction=Obstruction(wall=Wall(
            position=x_w, stiffness=k, damping=0.0, smoothing=delta)))
        bw = BoundModel(weak.system, weak.parameter_values())
        a_none = bw.rhs(state(x_w + d, v), np.array([0.0, 0.0, 1.0]))[iw]
        assert (accel(x_w + d, v) - a_none) * v < 0
    # continuous at first touch and through the ramp-in (no impulsive force for the solvers)
    assert force(x_w + 1e-12, 5e-3) < 1e-3
    below, above = force(x_w + delta * (1 - 1e-9), 5e-3), force(x_w + delta * (1 + 1e-9), 5e-3)
    assert below == pytest.approx(above, rel=1e-6)
    with pytest.raises(StageParameterError, match="damping must be"):
        Wall(position=0.0, damping=-1.0)
