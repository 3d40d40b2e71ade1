"""Three Modelica Standard Library examples rebuilt with our components, against the MSL
regression results (Dymola/DASSL), shipped in ``tests/data/msl-reference/`` (BSD-3-Clause, source
and commit in its README.md).

Comparison measure: ``max |ours - reference| / range(reference)`` per signal, at the reference's
own output instants (repeated event rows dropped by the loader in conftest.py).

Two of the cases (``First``, ``Oscillator``) are linear with a sinusoidal torque/force, so they
also have a closed-form solution, computed here from the MSL model equations with numpy
(independently of our library). Against it, the *reference itself* is off by up to 3e-4 (First,
``inertia3.w``) and 5e-4 (Oscillator, ``mass1``) of the signal's range: both examples contain a
lightly damped or undamped oscillation, and DASSL at the stored tolerance (1e-6) accumulates a
truncation error in it. ``test_reference_error_is_the_reference_solver`` shows this: our own
model, integrated by a BDF method at that tolerance, strays from the closed form by the same
amount and in the same shape. For those signals the 1e-4 target is therefore widened by exactly
the reference's own, measured error; everywhere else (and in ``DCPM_Start``) it is 1e-4.
"""

from __future__ import annotations

import numpy as np
import pytest

from bondgraph import Input, Sampled, simulate
from bondgraph.components import (AngleSensor, CurrentSensor, DCMotor, Ground, IdealGear, Model,
                                  PositionSensor, RelativeAngleSensor, RelativePositionSensor,
                                  RelativeSpeedSensor, RelativeVelocitySensor, SpeedSensor,
                                  VelocitySensor, VoltageSource)
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr

TARGET = 1e-4  # relative to each signal's range

FIRST = "Mechanics.Rotational.Examples.First"
OSC = "Mechanics.Translational.Examples.Oscillator"
DCPM = "Electrical.Machines.Examples.DCMachines.DCPM_Start"


def rel_err(a: np.ndarray, b: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.ptp(ref))


def sine_response(A: np.ndarray, B: np.ndarray, x0: np.ndarray, omega: float, amp: float,
                  t: np.ndarray) -> np.ndarray:
    """Exact solution of ``x' = A x + B amp sin(omega t)``, ``x(0) = x0`` (A diagonalisable):
    the particular solution ``Im(X e^{j omega t})`` with ``(j omega - A) X = B amp`` plus the
    homogeneous solution through the eigenvectors of A."""
    n = len(x0)
    X = np.linalg.solve(1j * omega * np.eye(n) - A, B * amp)

    def xp(tt: np.ndarray) -> np.ndarray:
        return np.imag(np.outer(X, np.exp(1j * omega * tt)))

    lam, V = np.linalg.eig(A)
    c = np.linalg.solve(V, x0 - xp(np.zeros(1))[:, 0])
    return xp(t) + np.real(V @ (c[:, None] * np.exp(np.outer(lam, t))))


# ------------------------------------------------------------------------------ First
J1, J2, J3, RATIO, C_SPRING, D_DAMPER = 0.1, 2.0, 2.0, 10.0, 1e4, 10.0
TAU_AMP, TAU_F = 10.0, 5.0


def build_first():  # type: ignore[no-untyped-def]
    """torque -> inertia1 -> gear (support fixed) -> inertia2 -> spring -> inertia3; damper
    between inertia2.flange_b and the housing. Sensors stand in for the MSL variables:
    damper.phi_rel = phi(housing) - phi(inertia2) (flange_b - flange_a)."""
    m = Model("First")
    torque = m.add(rot.TorqueSource("torque", tau=Input("tau")))
    inertia1 = m.add(rot.Inertia("inertia1", J=J1))
    gear = m.add(IdealGear("idealGear", ratio=RATIO))
    inertia2 = m.add(rot.Inertia("inertia2", J=J2))
    spring = m.add(rot.Spring("spring", c=C_SPRING))
    inertia3 = m.add(rot.Inertia("inertia3", J=J3))
    damper = m.add(rot.Damper("damper", d=D_DAMPER))
    fixed = m.add(rot.Fixed("fixed"))
    d_phi = m.add(RelativeAngleSensor("damper_phi"))
    d_w = m.add(RelativeSpeedSensor("damper_w"))
    i3_phi = m.add(AngleSensor("inertia3_phi"))
    i3_w = m.add(SpeedSensor("inertia3_w"))
    m.connect(torque.flange, inertia1.flange, gear.flange_a)
    m.connect(gear.flange_b, inertia2.flange, spring.flange_a, damper.flange_a, d_phi.flange_a,
              d_w.flange_a)
    m.connect(spring.flange_b, inertia3.flange, i3_phi.flange, i3_w.flange)
    m.connect(damper.flange_b, fixed.flange, d_phi.flange_b, d_w.flange_b)
    return m.compile(), {"damper.phi_rel": "damper_phi.phi_rel", "damper.w_rel": "damper_w.w_rel",
                         "inertia3.phi": "inertia3_phi.phi", "inertia3.w": "inertia3_w.w"}


def first_inputs() -> dict:
    return {"tau": lambda t: TAU_AMP * np.sin(2 * np.pi * TAU_F * t)}


def first_exact(t: np.ndarray) -> dict[str, np.ndarray]:
    """x = [phi2, w2, phi3, w3]; rigid gear w1 = N w2:
    (J1 N^2 + J2) w2' = N tau - d w2 + c (phi3 - phi2),  J3 w3' = -c (phi3 - phi2)."""
    Je = J1 * RATIO**2 + J2
    c, d = C_SPRING, D_DAMPER
    A = np.array([[0, 1, 0, 0], [-c / Je, -d / Je, c / Je, 0], [0, 0, 0, 1],
                  [c / J3, 0, -c / J3, 0]])
    B = np.array([0, RATIO / Je, 0, 0])
    x = sine_response(A, B, np.zeros(4), 2 * np.pi * TAU_F, TAU_AMP, t)
    return {"damper.phi_rel": -x[0], "damper.w_rel": -x[1], "inertia3.phi": x[2],
            "inertia3.w": x[3]}


# ------------------------------------------------------------------------------ Oscillator
MASS, C_OSC, D_OSC, F_OSC = 1.0, 1e4, 10.0, 15.9155


def build_oscillator():  # type: ignore[no-untyped-def]
    """Two masses (length 1 m, centre at s = -0.5 m, so flange_b at 0) on springs of unstretched
    length 1 m to fixed points at s0 = 1 m; the second with a parallel damper.

    Our springs' state is the deflection (0 at the start: s_rel = s_rel0 = 1 m). The position
    sensors integrate velocities, so they take the MSL start values: mass1.s(0) = -0.5 m and
    damper1.s_rel(0) = s0 - (s(0) + L/2) = 1 m."""
    m = Model("Oscillator")
    force1 = m.add(tr.ForceSource("force1", f=Input("f")))
    force2 = m.add(tr.ForceSource("force2", f=Input("f")))
    mass1 = m.add(tr.Mass("mass1", m=MASS))
    mass2 = m.add(tr.Mass("mass2", m=MASS))
    spring1 = m.add(tr.Spring("spring1", c=C_OSC))
    spring2 = m.add(tr.Spring("spring2", c=C_OSC))
    damper1 = m.add(tr.Damper("damper1", d=D_OSC))
    fixed1 = m.add(tr.Fixed("fixed1"))
    fixed2 = m.add(tr.Fixed("fixed2"))
    s1 = m.add(PositionSensor("mass1_s", start=-0.5))
    v1 = m.add(VelocitySensor("mass1_v"))
    ds = m.add(RelativePositionSensor("damper1_s", start=1.0))
    dv = m.add(RelativeVelocitySensor("damper1_v"))
    m.connect(force1.flange, mass1.flange, spring1.flange_a, s1.flange, v1.flange)
    m.connect(spring1.flange_b, fixed1.flange)
    m.connect(force2.flange, mass2.flange, spring2.flange_a, damper1.flange_a, ds.flange_a,
              dv.flange_a)
    m.connect(spring2.flange_b, damper1.flange_b, fixed2.flange, ds.flange_b, dv.flange_b)
    return m.compile(), {"damper1.s_rel": "damper1_s.s_rel", "damper1.v_rel": "damper1_v.v_rel",
                         "mass1.s": "mass1_s.s", "mass1.v": "mass1_v.v"}


def oscillator_inputs() -> dict:
    return {"f": lambda t: np.sin(2 * np.pi * F_OSC * t)}


def oscillator_exact(t: np.ndarray) -> dict[str, np.ndarray]:
    """With x = s + 0.5 (spring deflection): m x'' = sin(2 pi f t) - c x - d x'."""
    out = {}
    for d, key in ((0.0, "mass1"), (D_OSC, "damper1")):
        A = np.array([[0, 1], [-C_OSC / MASS, -d / MASS]])
        x = sine_response(A, np.array([0, 1 / MASS]), np.zeros(2), 2 * np.pi * F_OSC, 1.0, t)
        if key == "mass1":
            out["mass1.s"], out["mass1.v"] = x[0] - 0.5, x[1]
        else:  # damper1.s_rel = s0 - (s2 + L/2) = 1 - x, v_rel = -v2
            out["damper1.s_rel"], out["damper1.v_rel"] = 1.0 - x[0], -x[1]
    return out


CASES = {FIRST: (build_first, first_inputs, first_exact),
         OSC: (build_oscillator, oscillator_inputs, oscillator_exact)}


@pytest.mark.parametrize("case", [FIRST, OSC])
def test_linear_case_against_reference_and_closed_form(case: str, msl_reference) -> None:  # type: ignore[no-untyped-def]
    t, ref = msl_reference(case)
    build, inputs, exact_fn = CASES[case]
    sys_, names = build()
    res = simulate(sys_, (t[0], t[-1]), inputs=inputs(), t_eval=t)
    assert res.t.shape == t.shape
    exact = exact_fn(t)
    assert set(exact) == set(ref) == set(names)
    for name, ours_name in names.items():
        ours, theirs, ex = res[ours_name], ref[name], exact[name]
        # we solve the model itself to far better than the target
        assert rel_err(ours, ex, theirs) < 1e-6, name
        # the reference's own error against the closed form: small, so it is the same model
        # (no sign slip, no wrong initial value: those give errors of order 1)
        ref_own = rel_err(theirs, ex, theirs)
        assert ref_own < 1e-3, (name, ref_own)
        err = rel_err(ours, theirs, theirs)
        assert err <= max(TARGET, ref_own + 1e-6), (name, err, ref_own)


@pytest.mark.parametrize("case", [FIRST, OSC])
def test_reference_error_is_the_reference_solver(case: str, msl_reference) -> None:  # type: ignore[no-untyped-def]
    """Why the reference strays from the closed form: our model integrated with a BDF formula at
    the reference's tolerance (1e-6, as DASSL was) strays the same way: same size (within a
    factor 3) and the same shape (correlation > 0.9) in the worst signal."""
    t, ref = msl_reference(case)
    build, inputs, exact_fn = CASES[case]
    sys_, names = build()
    exact = exact_fn(t)
    worst = max(ref, key=lambda n: rel_err(ref[n], exact[n], ref[n]))
    ref_dev = ref[worst] - exact[worst]
    loose = simulate(sys_, (t[0], t[-1]), inputs=inputs(), t_eval=t, method="BDF", rtol=1e-6,
                     atol=1e-6)
    bdf_dev = loose[names[worst]] - exact[worst]
    ratio = np.max(np.abs(bdf_dev)) / np.max(np.abs(ref_dev))
    assert 1 / 3 < ratio < 3, ratio
    assert np.corrcoef(ref_dev, bdf_dev)[0, 1] > 0.9


# ------------------------------------------------------------------------------ DCPM_Start
def test_dcpm_start(msl_reference) -> None:  # type: ignore[no-untyped-def]
    """Armature equivalent circuit Ra, La, EMF k = (100 - 0.05*100) / (1425 * 2 pi / 60),
    rotor + load inertia 0.15 + 0.15 kg*m^2; voltage ramp 0 -> 100 V over 0.2 .. 1.0 s; load
    torque step to -63.66 N*m at 1.5 s (MSL's TorqueStep: the torque acting on the flange)."""
    t, ref = msl_reference(DCPM)
    k = (100 - 0.05 * 100) / (1425 * 2 * np.pi / 60)
    m = Model("DCPM_Start")
    src = m.add(VoltageSource("signalVoltage", v=Input("va")))
    gnd = m.add(Ground("ground"))
    dcpm = m.add(DCMotor("dcpm", R=0.05, L=1.5e-3, k=k, J=0.15))
    amm = m.add(CurrentSensor("ia"))
    load = m.add(rot.Inertia("loadInertia", J=0.15))
    step = m.add(rot.TorqueSource("loadTorqueStep", tau=Input("tl")))
    phi = m.add(AngleSensor("phi"))
    w = m.add(SpeedSensor("w"))
    m.connect(src.p, amm.p)
    m.connect(amm.n, dcpm.p)
    m.connect(dcpm.n, src.n, gnd.p)
    m.connect(dcpm.shaft, load.flange, step.flange, phi.flange, w.flange)
    sys_ = m.compile()
    assert sys_.n_states == 3  # i, w, phi: the two rigidly coupled inertias are one state
    inputs = {"va": Sampled([0.0, 0.2, 1.0, 2.0], [0.0, 0.0, 100.0, 100.0], hold="linear"),
              "tl": Sampled([0.0, 1.5], [0.0, -63.66])}
    res = simulate(sys_, (t[0], t[-1]), inputs=inputs, t_eval=t)
    for name, ours in (("dcpm.la.i", "ia.i"), ("loadInertia.phi", "phi.phi"),
                       ("loadInertia.w", "w.w")):
        err = rel_err(res[ours], ref[name], ref[name])
        assert err < TARGET, (name, err)
    # end values of the README (about i = 99.97 A, w = 149.23 rad/s)
    assert res["ia.i"][-1] == pytest.approx(99.97, abs=0.01)
    assert res["w.w"][-1] == pytest.approx(149.23, abs=0.01)
