"""Re-isolation and adaptation after the first verdict, against the physics of the faults:
a friction change is a change of the one bearing (both directions scale), a sagging supply
scales the drive (the disturbance follows ``G V``), a friction change follows the friction law."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from stages import CALIBRATED
from stages.supervisor import BatchSupervisor, SupervisorConfig
from stages.supervisor.batchsim import FaultSpec, simulate_batch

CFG = SupervisorConfig.from_params(CALIBRATED, fitted=True)      # the twin is the plant's set
TW = CFG.twin
LEVEL_P, LEVEL_N = TW.Fc_pos + TW.dS_pos, TW.Fc_neg + TW.dS_neg


def _sine(n: int, amp: float = 0.3e-3, f: float = 0.5) -> np.ndarray:
    t = np.arange(n) * 1e-3
    return amp * (1 - np.cos(2 * np.pi * f * t)) + 0.1e-3 * np.sin(2 * np.pi * 1.3 * t)


class _ForcedVerdict:
    """The batch supervisor, with the verdict set to ``code`` at ``t_force`` in every run (a
    misread window, made on purpose)."""

    def __init__(self, code: float, t_force: float) -> None:
        self.inner, self.code, self.t_force = BatchSupervisor(CFG), code, t_force

    def init(self, **kw: Any) -> Any:
        return self.inner.init(**kw)

    def step(self, s: Any, t: float, c: Any, v: Any, i: Any = None) -> Any:
        s = self.inner.step(s, t, c, v, i)
        if abs(t - self.t_force) < 0.5e-3:
            s = s._replace(fault=np.full_like(s.fault, self.code), mode=np.zeros_like(s.mode))
        return s


def test_a_friction_change_adapted_one_way_is_carried_to_the_other() -> None:
    n = 950                                  # the 0.5 Hz sine moves forwards until 1 s
    t = np.arange(n) * 1e-3
    ref = (0.3e-3 * (1 - np.cos(np.pi * t)))[None, :]
    out = simulate_batch([CALIBRATED], ref, faults=[FaultSpec("friction", 0.3, 1.5)],
                         supervisor=BatchSupervisor(CFG), closed_loop=True, seed=3,
                         record=("fault", "ap", "an", "vh"))
    ex = out.extra
    assert np.all(ex["vh"][0, 300:] > -1e-4)               # never driven backwards
    assert 3.0 in ex["fault"][0]                           # isolated as a friction change
    # every level times 1.5: the backward direction has 0.5 of its own breakaway level more,
    # though the carriage never moved that way since the change
    assert abs(ex["an"][0, -1] - 0.5 * LEVEL_N) < 0.2 * 0.5 * LEVEL_N
    assert abs(ex["ap"][0, -1] - 0.5 * LEVEL_P) < 0.2 * 0.5 * LEVEL_P


def test_a_misread_supply_verdict_lets_go_of_a_friction_change_but_not_of_a_sag() -> None:
    n = 2500
    ref = np.vstack([_sine(n)] * 2)
    faults = [FaultSpec("supply", 0.3, 18.0), FaultSpec("friction", 0.3, 1.5)]
    out = simulate_batch([CALIBRATED] * 2, ref, faults=faults,
                         supervisor=_ForcedVerdict(5.0, 0.35), closed_loop=True, seed=4,
                         record=("fault", "q_n", "ap", "an"))
    ex = out.extra
    fault, qn = ex["fault"], ex["q_n"]
    assert qn[0].max() >= 2 * CFG.post_ticks               # the sag was examined twice ...
    assert np.all(fault[0, 400:] == 5.0)                   # ... and stays a sag (d follows G V)
    later = fault[1, 400:]
    assert 5.0 in later and later[-1] in (2.0, 3.0)        # the friction change let go
    k = int(np.argmax(later != 5.0)) + 400
    assert k < 400 + 1200 + 100                            # within the checks (3 x post_ticks)
    # ... and the twin adapted to it: the friction offsets approach 0.5 of the levels
    assert math.isclose(ex["ap"][1, -1], 0.5 * LEVEL_P, rel_tol=0.25) or math.isclose(
        ex["an"][1, -1], 0.5 * LEVEL_N, rel_tol=0.25)


def test_a_supervisor_file_of_the_20_feature_version_asks_for_a_refit() -> None:
    import pytest

    from stages.supervisor.learn import LearnError, shipped_forests
    forests = shipped_forests()
    assert forests is not None
    d = CFG.replace(classifier=forests).to_dict()
    d["classifier"]["features"] = d["classifier"]["features"][:20]     # the earlier version's
    with pytest.raises(LearnError, match="earlier version.*stage-twin supervisor fit"):
        SupervisorConfig.from_dict(d, "old.json")
