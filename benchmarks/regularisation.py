"""Accuracy of the regularised (smooth) realisations against non-regularised references.

Three studies, each an error table ``max |x - x_ref| / range(x_ref)`` against the regularisation
width, with the solver work (right-hand-side calls, wall time) of the same run:

* ``friction v_reg``: a 1 kg block under ``F = 3 sin(2 pi t)`` N on Coulomb friction
  (``Fc = Fs = 2`` N, so it sticks and slips every half period); the reference is the exact
  non-regularised solution, event-driven in scipy (stick while ``|F| <= Fs``; slide under
  ``F - Fc sign(v)``; each stick/slip switch located by ``solve_ivp``'s event finder).
* ``lead screw power_reg``: a torque ``0.02 sin(3 pi t)`` N*m on a shaft (1e-5 kg*m^2) that
  drives, through a 2 mm screw (efficiencies 0.8 / 0.6), a 1 kg nut held by a 200 N/m spring,
  so the power through the screw reverses four times a second (about 10 mW); the reference is
  the same model at ``power_reg = 1e-9`` W (the limit of the regularised family: the error
  halves with each halving of ``power_reg``).
* ``gear power_reg``: the same with a :class:`LossyGear` (ratio 10, 0.9 / 0.7) between two
  inertias (1e-3 and 0.1 kg*m^2) and a 50 N*m/rad torsion spring.

Usage: ``python benchmarks/regularisation.py [--json] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import machine_meta  # noqa: E402

from bondgraph import Input, simulate
from bondgraph.components import LossyGear, Model
from bondgraph.components import rotational as rot
from bondgraph.components import translational as tr
from bondgraph.components.friction import TranslationalFriction
from bondgraph.components.leadscrew import LossyLeadScrew
from bondgraph.friction import FrictionLaw

T_END = 2.0
TE = np.linspace(0.0, T_END, 2001)


def _block_reference() -> np.ndarray:
    """Exact Coulomb block: position at TE (event-driven, non-regularised)."""
    from scipy.integrate import solve_ivp
    fc = 2.0

    def force(t: float) -> float:
        return 3.0 * math.sin(2 * math.pi * t)
    t, y, stuck, d = 0.0, np.zeros(2), True, 1.0
    out = np.full(TE.size, np.nan)
    while t < T_END:
        if stuck:
            def ev(tt: float, yy: np.ndarray) -> float:
                return abs(force(tt)) - fc
            ev.direction = 1  # type: ignore[attr-defined]

            def rhs(tt: float, yy: np.ndarray) -> list[float]:
                return [0.0, 0.0]
        else:
            def ev(tt: float, yy: np.ndarray) -> float:
                return yy[1]
            ev.direction = -d  # type: ignore[attr-defined]

            def rhs(tt: float, yy: np.ndarray, d: float = d) -> list[float]:
                return [yy[1], force(tt) - fc * d]
        ev.terminal = True  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (t, T_END), y, events=ev, rtol=1e-12, atol=1e-14,
                        dense_output=True, max_step=1e-3)  # never step over a crossing
        tk = sol.t[-1]
        sel = (TE >= t) & (TE <= tk)
        out[sel] = sol.sol(TE[sel])[0]
        if sol.status != 1:
            break
        y, t = sol.y[:, -1].copy(), tk
        if stuck:
            stuck, d = False, math.copysign(1.0, force(t))
        else:
            y[1] = 0.0
            if abs(force(t)) <= fc:
                stuck = True
            else:
                d = -d
    return out


def _block(v_reg: float) -> tuple[Any, dict[str, Any], str]:
    m = Model("block")
    body = m.add(tr.Mass("body", m=1.0, s0=0.0))
    push = m.add(tr.ForceSource("push", f=Input("F", "N")))
    fr = m.add(TranslationalFriction("fr", law=FrictionLaw.symmetric(2.0), v_reg=v_reg))
    m.connect(body.flange, push.flange, fr.flange_b)
    m.connect(fr.flange_a, m.add(tr.Fixed("ground")).flange)
    return m.compile(), {"F": lambda t: 3.0 * math.sin(2 * math.pi * t)}, "body.s"


def _screw() -> tuple[Any, dict[str, Any], str]:
    m = Model("screw")
    shaft = m.add(rot.Inertia("shaft", J=1e-5))
    src = m.add(rot.TorqueSource("motor", tau=Input("tau", "N*m")))
    sc = m.add(LossyLeadScrew("screw", lead=0.002, eta_drive=0.8, eta_back=0.6))
    nut = m.add(tr.Mass("nut", m=1.0, s0=0.0))
    k = m.add(tr.Spring("k", c=200.0))
    m.connect(src.flange, shaft.flange, sc.shaft)
    m.connect(sc.nut, nut.flange, k.flange_b)
    m.connect(k.flange_a, m.add(tr.Fixed("g")).flange)
    return m.compile(), {"tau": lambda t: 0.02 * math.sin(3 * math.pi * t)}, "nut.s"


def _gear() -> tuple[Any, dict[str, Any], str]:
    m = Model("gear")
    a = m.add(rot.Inertia("a", J=1e-3))
    b = m.add(rot.Inertia("b", J=0.1, phi0=0.0))
    src = m.add(rot.TorqueSource("motor", tau=Input("tau", "N*m")))
    g = m.add(LossyGear("gear", ratio=10.0, eta_ab=0.9, eta_ba=0.7))
    k = m.add(rot.Spring("k", c=50.0))
    m.connect(src.flange, a.flange, g.flange_a)
    m.connect(g.flange_b, b.flange, k.flange_b)
    m.connect(k.flange_a, m.add(rot.Fixed("frame")).flange)
    return m.compile(), {"tau": lambda t: 0.2 * math.sin(3 * math.pi * t)}, "b.phi"


def _run(system: Any, inputs: dict[str, Any], out: str, params: dict[str, float]
         ) -> tuple[np.ndarray, int, float]:
    t0 = time.perf_counter()
    res = simulate(system, (0.0, T_END), inputs=inputs, t_eval=TE, params=params, rtol=1e-10,
                   atol=1e-12)
    return res[out], res.n_rhs, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--quick", action="store_true", help="three widths per study")
    a = ap.parse_args(argv)
    widths = [1e-2, 1e-4, 1e-6] if a.quick else [1e-2, 1e-3, 1e-4, 1e-5, 1e-6]
    rows: list[dict[str, Any]] = []
    ref_block = _block_reference()
    for label, unit, make, key, ref in (
            ("friction v_reg", "m/s", None, "fr.v_reg", ref_block),
            ("lead screw power_reg", "W", _screw, "screw.power_reg", None),
            ("gear power_reg", "W", _gear, "gear.power_reg", None)):
        system, inputs, out = make() if make is not None else _block(1e-2)
        if ref is None:
            ref = _run(system, inputs, out, {key: 1e-9})[0]
        span = float(np.ptp(ref))
        for w in widths:
            x, n_rhs, dt = _run(system, inputs, out, {key: w})
            rows.append(dict(study=label, width=w, unit=unit,
                             error=float(np.max(np.abs(x - ref)) / span), n_rhs=n_rhs,
                             seconds=dt))
    meta = machine_meta(1)
    if a.json:
        print(json.dumps(dict(meta=meta, rows=rows), indent=2))
        return 0
    print(f"regularisation accuracy ({meta['date']}, {meta['machine']}, {meta['cpus']} CPUs, "
          f"load {meta['load']:.2f}, Python {meta['python']}; LSODA rtol 1e-10)")
    print(f"{'study':22s} {'width':>8s} {'':4s} {'error/range':>11s} {'rhs calls':>9s} "
          f"{'time [s]':>8s}")
    for r in rows:
        print(f"{r['study']:22s} {r['width']:8.0e} {r['unit']:4s} {r['error']:11.2e} "
              f"{r['n_rhs']:9d} {r['seconds']:8.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
