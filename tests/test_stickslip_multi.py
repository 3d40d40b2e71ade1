"""Stick-slip with two friction elements at once: hand derivation, an independent event-driven
reference in scipy, and the compiled (C) stepper against the Python one.

The model: mass m1 pushed by a constant force F, joined by a spring k to mass m2; each mass
rubs on the ground with its own friction (Coulomb Fc_i, breakaway Fs_i). With the spring
deflection x = s2 - s1 (starting unstressed) the applied forces are ``F + k x`` on m1 and
``-k x`` on m2. By hand, while m2 is stuck and m1 slides (F > Fs1):
``m1 v1' = F - Fc1 + k x``, ``x' = -v1``, so ``x = -(F - Fc1) (1 - cos wt) / k`` and
``v1 = (F - Fc1) sin(wt) / (m1 w)`` with ``w = sqrt(k / m1)``; the spring force on m2 peaks at
``2 (F - Fc1)`` when m1 stops at ``t = pi / w``. If that peak stays below Fs2, m2 never moves
and m1 sticks there (``|F - 2 (F - Fc1)| < Fs1``), held by ``F1 = 2 Fc1 - F`` while m2's
friction holds ``2 (F - Fc1)``. Otherwise m2 breaks away when
``(F - Fc1)(1 - cos wt) = Fs2``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondgraph.components import Model
from bondgraph.components import translational as tr
from bondgraph.components.friction import FrictionRealisation, TranslationalFriction
from bondgraph.errors import ModelError
from bondgraph.friction import FrictionLaw
from bondgraph.stickslip import StickSlipStepper

M1, M2, K, F = 1.0, 2.0, 100.0, 5.0
FC1, FS1, FC2 = 2.0, 3.0, 4.0
W = math.sqrt(K / M1)
DT = 1e-4


def _system(law1: FrictionLaw, law2: FrictionLaw):
    m = Model("two")
    a, b = m.add(tr.Mass("m1", m=M1)), m.add(tr.Mass("m2", m=M2))
    spring = m.add(tr.Spring("k", c=K))
    push = m.add(tr.ForceSource("push", f=F))
    f1 = m.add(TranslationalFriction("fr1", law=law1, realisation=FrictionRealisation.INPUT))
    f2 = m.add(TranslationalFriction("fr2", law=law2, realisation=FrictionRealisation.INPUT))
    m.connect(a.flange, push.flange, f1.flange_b, spring.flange_a)
    m.connect(b.flange, spring.flange_b, f2.flange_b)
    m.connect(f1.flange_a, f2.flange_a, m.add(tr.Fixed("ground")).flange)
    return m.compile()


def _laws(fs2: float) -> tuple[FrictionLaw, FrictionLaw]:
    # a Stribeck velocity of 1 um/s: Coulomb friction as soon as the mass moves
    return (FrictionLaw.symmetric(FC1, FS1, stribeck_velocity=1e-6),
            FrictionLaw.symmetric(FC2, fs2, stribeck_velocity=1e-6))


def _stepper(fs2: float) -> StickSlipStepper:
    laws = _laws(fs2)
    return StickSlipStepper(_system(*laws), ["fr1.f", "fr2.f"], ["m1.v", "m2.v"], list(laws),
                            dt=DT, stick_velocity=1e-3)


def _run(st: StickSlipStepper, n: int) -> tuple[np.ndarray, list]:
    x = list(st.system.x0)
    xs, infos = [x], []
    for _ in range(n):
        x, info = st.step_info(x, [0.0, 0.0])
        xs.append(x)
        infos.append(info)
    return np.array(xs), infos


@pytest.fixture(scope="module")
def stuck_case():
    st = _stepper(8.0)  # 2 (F - Fc1) = 6 N < 8 N: m2 never moves
    return st, *_run(st, 4000)


def test_two_frictions_by_hand(stuck_case):
    st, xs, infos = stuck_case
    t = np.arange(xs.shape[0]) * DT
    iv1, iv2, ix = (st.system.state_names.index(n) for n in ("m1.v", "m2.v", "k.deflection"))
    t_stop = math.pi / W
    sliding = t < t_stop - 3 * DT
    v1 = (F - FC1) * np.sin(W * t) / (M1 * W)
    assert np.abs(xs[sliding, iv1] - v1[sliding]).max() < 1e-3 * v1.max()
    assert np.abs(xs[:, iv2]).max() < 1e-6  # m2 held throughout
    after = t > t_stop + 3 * DT
    assert np.abs(xs[after, iv1]).max() < 1e-6  # m1 sticks where it stopped
    assert xs[-1, ix] == pytest.approx(-2 * (F - FC1) / K, rel=1e-3)
    stuck, force = infos[-1]
    assert stuck == (True, True)
    assert force[0] == pytest.approx(2 * FC1 - F, abs=1e-3)  # m1's friction holds -1 N
    assert force[1] == pytest.approx(2 * (F - FC1), rel=1e-3)  # m2's holds the spring
    assert infos[10][0] == (False, True)  # m1 slides while m2 sticks: each on its own


def _reference(fs2: float, t_end: float, t_out: np.ndarray) -> np.ndarray:
    """Event-driven Karnopp-free reference: exact stick/slip switching located by solve_ivp."""
    from scipy.integrate import solve_ivp
    laws = _laws(fs2)
    fs = (FS1, fs2)
    masses = (M1, M2)
    stuck = [True, True]
    dirs = [1, 1]

    def applied(y: np.ndarray) -> tuple[float, float]:
        return F + K * y[2], -K * y[2]

    def rhs(t: float, y: np.ndarray) -> list[float]:
        ap = applied(y)
        acc = [0.0 if stuck[i] else
               (ap[i] - laws[i].sliding(y[i], direction=dirs[i])) / masses[i] for i in (0, 1)]
        return [acc[0], acc[1], y[1] - y[0]]

    def mk(i: int):
        if stuck[i]:
            def g(t: float, y: np.ndarray) -> float:
                return abs(applied(y)[i]) - fs[i]
            g.direction = 1
        else:
            def g(t: float, y: np.ndarray) -> float:
                return y[i]
            g.direction = -dirs[i]
        g.terminal = True
        return g

    y = np.zeros(3)
    for i in (0, 1):  # the push breaks m1 away at once
        if abs(applied(y)[i]) > fs[i]:
            stuck[i], dirs[i] = False, int(np.sign(applied(y)[i]))
    t, out_t, out_y = 0.0, [], []
    while t < t_end:
        sel = t_out[(t_out >= t) & (t_out <= t_end)]
        sol = solve_ivp(rhs, (t, t_end), y, events=[mk(0), mk(1)], rtol=1e-11, atol=1e-13,
                        dense_output=True)
        t_hit = sol.t[-1]
        keep = sel[sel <= t_hit]
        out_t.append(keep)
        out_y.append(sol.sol(keep) if keep.size else np.zeros((3, 0)))
        if sol.status != 1:
            break
        y = sol.y[:, -1].copy()
        for i in (0, 1):
            if len(sol.t_events[i]):
                ap = applied(y)[i]
                if stuck[i]:
                    stuck[i], dirs[i] = False, int(np.sign(ap))
                else:
                    y[i] = 0.0
                    if abs(ap) <= fs[i]:
                        stuck[i] = True
                    else:
                        dirs[i] = int(np.sign(ap))
        t = t_hit
        t_out = t_out[t_out > (keep[-1] if keep.size else -1.0)]
    return np.concatenate(out_y, axis=1)


def test_two_frictions_against_event_driven_reference():
    fs2 = 5.0  # the spring breaks m2 away
    st = _stepper(fs2)
    n = 4000
    xs, infos = _run(st, n)
    t = np.arange(n + 1) * DT
    t_break = math.acos(1 - fs2 / (F - FC1)) / W
    first = next(k for k, (stk, _) in enumerate(infos) if not stk[1])
    assert first * DT == pytest.approx(t_break, abs=2 * DT)
    ref = _reference(fs2, n * DT, t)
    names = st.system.state_names
    order = [names.index(nm) for nm in ("m1.v", "m2.v", "k.deflection")]
    for row, j in enumerate(order):
        err = np.abs(xs[:, j] - ref[row]).max()
        assert err < 5e-3 * np.ptp(ref[row]), names[j]


def test_compiled_two_frictions_match_python(stuck_case):
    pytest.importorskip("cffi")
    from bondgraph.codegen.cffi_build import compiler_available
    if not compiler_available():
        pytest.skip("no C compiler")
    from bondgraph.stickslip_c import compiled_stick_slip
    for st, xs in ((stuck_case[0], stuck_case[1]), (_stepper(5.0), None)):
        if xs is None:
            xs = _run(st, 3000)[0]
        fast = compiled_stick_slip(st)
        traj = fast.run(st.system.x0, [0.0, 0.0], xs.shape[0] - 1)
        assert np.abs(traj - xs).max() <= 1e-12 * max(1.0, np.abs(xs).max())


def test_stickslip_site_lists_must_match():
    laws = _laws(8.0)
    system = _system(*laws)
    with pytest.raises(ModelError, match="one velocity and one law per friction input"):
        StickSlipStepper(system, ["fr1.f", "fr2.f"], ["m1.v"], list(laws), dt=DT)
    with pytest.raises(ModelError, match="listed twice"):
        StickSlipStepper(system, ["fr1.f", "fr1.f"], ["m1.v", "m2.v"], list(laws), dt=DT)


def test_simulate_locates_every_stick_slip_transition():
    """The variable-step simulate with both frictions exact (events, no regularisation)."""
    from bondgraph import StickSlip, simulate
    fs2 = 5.0
    laws = _laws(fs2)
    system = _system(*laws)
    t = np.linspace(0.0, 0.6, 601)
    res = simulate(system, (0.0, 0.6), t_eval=t, frictions=[
        StickSlip("fr1.f", "m1.v", laws[0]), StickSlip("fr2.f", "m2.v", laws[1])])
    slips = [e.t for e in res.events if e.name == "fr2.slip"]
    # analytic for pure Coulomb; the 1 um/s Stribeck start shifts it by about 1e-7 s
    assert slips[0] == pytest.approx(math.acos(1 - fs2 / (F - FC1)) / W, abs=1e-6)
    ref = _reference(fs2, 0.6, t)
    for row, name in enumerate(("m1.v", "m2.v", "k.deflection")):
        assert np.abs(res[name] - ref[row]).max() < 1e-5 * np.ptp(ref[row]), name
    # while m2 sticks its friction holds the spring exactly: no creep
    before = t < slips[0] - 1e-6
    assert np.all(res["m2.v"][before] == 0.0)
    assert np.allclose(res["fr2.f"][before], -K * res["k.deflection"][before], rtol=1e-9,
                       atol=1e-12)
